//! Each target-domain knob really changes the loaded MuJoCo model, between episodes.

use crate::common;

use pfp_sim::Env;

struct Knobs {
    cam_pos: [f64; 3],
    cam_quat: [f64; 4],
    fovy: f64,
    diffuse: [f32; 3],
    ambient: [f32; 3],
    rgba: Vec<[f32; 4]>,
    cube_size: [f64; 3],
    cube_mass: f64,
    cube_friction: f64,
    cube_z: f64,
}

fn knobs(env: &Env) -> Knobs {
    let m = env.data().model();
    let cam = m.camera("overview").expect("camera").id;
    let light = m.light("key").expect("light").id;
    let geom = m.geom("cube").expect("geom").id;
    let body = m.body("cube").expect("body").id;
    let mats = ["cube", "table", "target"].map(|n| m.material(n).expect("material").id);
    Knobs {
        cam_pos: m.cam_pos()[cam],
        cam_quat: m.cam_quat()[cam],
        fovy: m.cam_fovy()[cam],
        diffuse: m.light_diffuse()[light],
        ambient: m.light_ambient()[light],
        rgba: mats.iter().map(|&i| m.mat_rgba()[i]).collect(),
        cube_size: m.geom_size()[geom],
        cube_mass: m.body_mass()[body],
        cube_friction: m.geom_friction()[geom][0],
        cube_z: env.cube_pos()[2],
    }
}

#[test]
fn every_target_knob_changes_the_model() {
    let mut env = common::env();
    env.reset(9, "train").expect("train");
    let train = knobs(&env);
    let train_image = env.observation().expect("render").image;
    env.reset(9, "target").expect("target");
    let target = knobs(&env);
    let target_image = env.observation().expect("render").image;

    assert_ne!(train.cam_pos, target.cam_pos, "camera position");
    assert_ne!(train.cam_quat, target.cam_quat, "camera orientation");
    assert!((train.fovy - target.fovy).abs() > 1.0, "field of view");
    assert_ne!(train.diffuse, target.diffuse, "light diffuse");
    assert_ne!(train.ambient, target.ambient, "light ambient");
    for (i, name) in ["cube", "table", "target"].iter().enumerate() {
        assert_ne!(train.rgba[i], target.rgba[i], "{name} colour");
    }
    assert!(target.cube_size[0] > train.cube_size[0], "cube size");
    assert!(
        (target.cube_z - target.cube_size[0]).abs() < 1e-9,
        "the cube rests on the table at its new size"
    );
    assert!(target.cube_mass > train.cube_mass, "cube mass");
    assert!(target.cube_friction < train.cube_friction, "cube friction");
    let differing = train_image
        .iter()
        .zip(&target_image)
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        differing > train_image.len() / 4,
        "the picture changes ({differing} bytes)"
    );

    // Switching back restores the training values: knobs never leak between episodes.
    env.reset(9, "train").expect("train again");
    let again = knobs(&env);
    assert_eq!(again.cam_pos, train.cam_pos);
    assert_eq!(again.cube_size, train.cube_size);
    assert_eq!(again.cube_mass, train.cube_mass);
}

#[test]
fn unknown_domain_is_a_clear_error() {
    let mut env = common::env();
    let err = env.reset(0, "tropics").expect_err("unknown");
    let text = err.to_string();
    assert!(
        text.contains("tropics") && text.contains("target") && text.contains("train"),
        "{text}"
    );
}

#[test]
fn a_domain_file_path_works_where_a_domain_name_does() {
    let dir = tempfile::tempdir().expect("temp dir");
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/domains.toml"),
    )
    .expect("domains.toml");
    // The train domain's keys at the top level, with a blue cube and no colour jitter.
    let train: String = text
        .split("[train]")
        .nth(1)
        .and_then(|t| t.split("[target]").next())
        .expect("a [train] table")
        .replace(
            "cube_rgb = [0.85, 0.15, 0.15]",
            "cube_rgb = [0.1, 0.2, 0.9]",
        )
        .replace("color_jitter = 0.06", "color_jitter = 0.0");
    let file = dir.path().join("desk.toml");
    std::fs::write(&file, &train).expect("write");
    let mut env = common::env();
    let path = file.to_str().expect("utf-8");
    env.reset(3, path).expect("reset from a domain file");
    let cube = knobs(&env).rgba[0];
    assert!(
        (cube[0] - 0.1).abs() < 1e-6 && (cube[2] - 0.9).abs() < 1e-6,
        "{cube:?}"
    );
    // A broken file names the file and the problem.
    std::fs::write(&file, train.replace("cube_friction", "cube_frictoin")).expect("write");
    let mut fresh = common::env();
    let err = fresh.reset(3, path).expect_err("a bad key");
    assert!(
        err.to_string().contains("desk.toml") && err.to_string().contains("cube_frictoin"),
        "{err}"
    );
}

/// The stand-in for a real camera and desk changes the images, and leaves nothing behind: a
/// `train` episode after a `real` one renders as in a fresh environment, and its physics (the
/// oracle's run) is the same as in `train`, so the seed's task is unchanged.
#[test]
#[allow(clippy::unwrap_used)]
fn the_real_standin_changes_only_what_the_camera_sees() {
    let mut fresh = common::env();
    fresh.reset(5, "train").unwrap();
    let train_image = fresh.render_overview(96).unwrap();

    let mut env = common::env();
    env.reset(5, "real").unwrap();
    let real = env.render_overview(96).unwrap();
    let differing = real
        .iter()
        .zip(&train_image)
        .filter(|(a, b)| a.abs_diff(**b) > 12)
        .count();
    assert!(differing > real.len() / 4, "only {differing} values differ");
    // The sensor noise differs from frame to frame.
    assert_ne!(env.render_overview(96).unwrap(), real);

    env.reset(5, "train").unwrap();
    assert_eq!(
        env.render_overview(96).unwrap(),
        train_image,
        "a real episode left its mark"
    );

    // The physics is the same in `real`: the oracle's privileged run gives the same steps.
    let run = |env: &mut pfp_sim::Env, domain: &str| {
        env.reset(5, domain).unwrap();
        let mut steps = Vec::new();
        loop {
            let (action, _, _) = pfp_sim::Oracle.act(env);
            let s = env.step(action);
            steps.push((s, env.cube_pos()));
            if s.done {
                break steps;
            }
        }
    };
    let (a, b) = (run(&mut env, "train"), run(&mut env, "real"));
    assert!(a.last().unwrap().0.success);
    assert_eq!(a, b);
}
