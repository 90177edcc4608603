//! Observation shapes and ranges, and the privileged state against MuJoCo's own positions.

use crate::common;

use pfp_api::{IMAGE_SIDE, PROPRIO_DIM};
use pfp_sim::Oracle;

#[test]
fn observation_has_the_documented_shapes_and_ranges() {
    let mut env = common::env();
    env.reset(3, "train").expect("reset");
    let obs = env.observation().expect("render");
    assert_eq!(obs.image.len(), IMAGE_SIDE * IMAGE_SIDE * 3);
    let (min, max) = obs
        .image
        .iter()
        .fold((255u8, 0u8), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    assert!(max - min > 100, "the image has contrast ({min}..{max})");
    assert_eq!(obs.proprio.len(), PROPRIO_DIM);
    let model = env.data().model();
    let ranges = model.jnt_range();
    for (i, name) in [
        "shoulder_pan",
        "shoulder_lift",
        "elbow_flex",
        "wrist_flex",
        "wrist_roll",
        "gripper",
    ]
    .iter()
    .enumerate()
    {
        let j = model.joint(name).expect("joint").id;
        let q = f64::from(obs.proprio[if i < 5 { i } else { 10 }]);
        assert!(
            q >= ranges[j][0] - 0.06 && q <= ranges[j][1] + 0.06,
            "{name} = {q} outside its range"
        );
    }
    assert!(obs.proprio.iter().all(|v| v.is_finite()));
    // Velocities are zero at reset and move once the oracle acts.
    assert!(obs.proprio[5..10].iter().all(|v| *v == 0.0));
    let (a, _, _) = Oracle.act(&env);
    env.step(a);
    assert!(env.proprio()[5..10].iter().any(|v| v.abs() > 1e-3));
}

#[test]
fn scene_state_matches_mujoco_positions() {
    let mut env = common::env();
    env.reset(11, "target").expect("reset");
    for _ in 0..40 {
        let (a, label, _) = Oracle.act(&env);
        assert_eq!(
            label,
            env.scene_state(),
            "the oracle labels the state it acts on"
        );
        env.step(a);
    }
    let s = env.scene_state().0.map(f64::from);
    let d = env.data();
    let m = d.model();
    let cube_q = m.jnt_qposadr()[m.joint("cube").expect("cube joint").id] as usize;
    let cube = &d.qpos()[cube_q..cube_q + 3];
    let target = d.mocap_pos()[0];
    // p_ee: midpoint of the fingertip pads at 40 mm, which the grasp point tracks.
    let ee = env.grasp_point();
    for i in 0..3 {
        assert!((s[i] - cube[i]).abs() < 1e-6, "p_obj[{i}]");
        assert!(
            (s[3 + i] - [target[0], target[1], 0.0][i]).abs() < 1e-6,
            "p_tgt[{i}]"
        );
        assert!((s[6 + i] - (s[i] - s[3 + i])).abs() < 1e-6, "p_obj - p_tgt");
        assert!((s[9 + i] - (ee[i] - cube[i])).abs() < 1e-6, "p_ee - p_obj");
    }
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!((s[12] - norm(&s[9..12])).abs() < 1e-6);
    assert!((s[13] - norm(&s[6..9])).abs() < 1e-6);
    assert_eq!(s[14], if env.status().held { 1.0 } else { 0.0 });
    let site = d.site_xpos()[m.site("gripperframe").expect("site").id];
    assert!(
        (0..3)
            .map(|i| (site[i] - ee[i]).powi(2))
            .sum::<f64>()
            .sqrt()
            < 0.05,
        "grasp point near the fingertip frame"
    );
}
