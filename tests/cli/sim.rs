//! The `pfp` binary's simulator commands, run as a user runs them: eval, render, bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn pfp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pfp"))
        .args(args)
        .output()
        .expect("run pfp")
}

fn pfp_in(root: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pfp"))
        .env("PFP_ROOT", root)
        .args(args)
        .output()
        .expect("run pfp")
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("repo root")
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pfp-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn eval_writes_the_summary_and_does_not_depend_on_workers() {
    let dir = temp("eval");
    let run = |workers: &str, file: &str| {
        let json = dir.join(file);
        let j = json.to_str().expect("utf-8");
        let out = pfp(&[
            "eval",
            "--policy",
            "oracle",
            "--domain",
            "train",
            "--episodes",
            "6",
            "--seed",
            "40",
            "--workers",
            workers,
            "--json",
            j,
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        let line = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(line.contains("success rate"), "{line}");
        let v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(json).expect("json")).expect("valid json");
        v
    };
    let one = run("1", "one.json");
    let two = run("2", "two.json");
    assert!(
        !dir.join("one.json.partial").exists(),
        "a finished evaluation leaves no journal"
    );
    assert_eq!(one["measured"], 6);
    for key in [
        "policy",
        "domain",
        "episodes",
        "successes",
        "success_rate",
        "wilson95",
        "mean_steps",
        "steps_per_s",
    ] {
        assert!(one.get(key).is_some(), "missing {key}");
    }
    assert_eq!(one["policy"], "oracle");
    assert_eq!(one["episodes"], 6);
    let w = one["wilson95"].as_array().expect("interval");
    let rate = one["success_rate"].as_f64().expect("rate");
    assert!(w[0].as_f64().expect("low") <= rate && rate <= w[1].as_f64().expect("high"));
    assert_eq!(
        one["results"], two["results"],
        "per-episode results are independent of the workers"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// An evaluation killed after its first episodes resumes from its journal and ends with the
/// results of an uninterrupted run.
#[test]
fn a_killed_evaluation_resumes_from_its_journal() {
    let dir = temp("eval-resume");
    let json = |name: &str| dir.join(name).to_str().expect("utf-8").to_string();
    let args = |file: &str| {
        [
            "eval",
            "--policy",
            "oracle",
            "--domain",
            "target",
            "--episodes",
            "5",
            "--seed",
            "70",
            "--workers",
            "1",
            "--json",
        ]
        .map(String::from)
        .into_iter()
        .chain([json(file)])
        .collect::<Vec<_>>()
    };
    let whole = pfp(&args("whole.json")
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>());
    assert!(whole.status.success(), "{}", stderr(&whole));

    let journal = dir.join("cut.json.partial");
    let mut child = Command::new(env!("CARGO_BIN_EXE_pfp"))
        .args(args("cut.json"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("run pfp");
    // Kill it once the journal holds its header and one finished episode.
    let lines = || std::fs::read_to_string(&journal).map_or(0, |t| t.lines().count());
    while lines() < 2 {
        assert!(
            child.try_wait().expect("wait").is_none(),
            "the evaluation ended before it could be killed"
        );
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().expect("kill");
    child.wait().expect("wait");
    let held = lines() - 1;
    assert!((1..5).contains(&held), "{held} episodes in the journal");
    assert!(!dir.join("cut.json").exists());

    let resumed = pfp(&args("cut.json")
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>());
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    let out = String::from_utf8_lossy(&resumed.stdout).into_owned();
    assert!(
        out.contains(&format!("resuming: {held} of 5 episodes")),
        "{out}"
    );
    let read = |name: &str| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(dir.join(name)).expect("json")).expect("valid json")
    };
    let (whole, cut) = (read("whole.json"), read("cut.json"));
    assert_eq!(cut["results"], whole["results"]);
    assert_eq!(cut["successes"], whole["successes"]);
    assert_eq!(cut["measured"], 5 - held);
    assert!(
        !journal.exists(),
        "the journal is removed once the summary is written"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn render_writes_a_png_of_the_requested_size() {
    let dir = temp("render");
    let file = dir.join("overview.png");
    let out = pfp(&[
        "render",
        "--domain",
        "target",
        "--seed",
        "3",
        "--size",
        "160",
        "--out",
        file.to_str().expect("utf-8"),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&file).expect("png"),
    ));
    let reader = decoder.read_info().expect("png header");
    assert_eq!((reader.info().width, reader.info().height), (160, 160));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_input_gives_a_clear_error_and_a_non_zero_exit() {
    let unknown = pfp(&[
        "eval",
        "--policy",
        "oracle",
        "--domain",
        "tropics",
        "--episodes",
        "1",
    ]);
    assert!(!unknown.status.success());
    assert!(
        stderr(&unknown).contains("unknown domain `tropics`"),
        "{}",
        stderr(&unknown)
    );

    let policy = pfp(&["eval", "--policy", "nowhere.bin", "--episodes", "1"]);
    assert!(!policy.status.success());
    assert!(
        stderr(&policy).contains("unknown policy"),
        "{}",
        stderr(&policy)
    );

    let too_big = pfp(&["render", "--out", "/dev/null", "--size", "4096"]);
    assert!(!too_big.status.success());

    // A root whose domain file is malformed.
    let root = temp("malformed");
    std::fs::create_dir_all(root.join("assets")).expect("assets");
    std::os::unix::fs::symlink(
        repo().join("assets/scene.xml"),
        root.join("assets/scene.xml"),
    )
    .expect("link");
    std::os::unix::fs::symlink(repo().join("third_party"), root.join("third_party")).expect("link");
    std::fs::write(root.join("assets/domains.toml"), "[train]\ncamera = 3\n").expect("write");
    let malformed = pfp_in(&root, &["eval", "--policy", "oracle", "--episodes", "1"]);
    assert!(!malformed.status.success());
    assert!(
        stderr(&malformed).contains("invalid domain file"),
        "{}",
        stderr(&malformed)
    );
    std::fs::remove_dir_all(&root).ok();

    // A root where the set-up has not been run.
    let bare = temp("bare");
    std::fs::create_dir_all(bare.join("assets")).expect("assets");
    for f in ["scene.xml", "domains.toml"] {
        std::fs::copy(repo().join("assets").join(f), bare.join("assets").join(f)).expect("copy");
    }
    for args in [
        &["eval", "--policy", "oracle", "--episodes", "1"][..],
        &["render", "--out", "/dev/null"][..],
    ] {
        let missing = pfp_in(&bare, args);
        assert!(!missing.status.success());
        let text = stderr(&missing);
        assert!(
            text.contains("missing set-up file") && text.contains("setup"),
            "{text}"
        );
        assert!(!text.contains("panicked"), "{text}");
    }
    std::fs::remove_dir_all(&bare).ok();
}

/// The desk workflow on the target domain as the stand-in desk: a nominal snapshot and the
/// calibration target's clicks from the simulator, the camera solved, a domain made from the
/// view, and that domain file evaluated like a named domain.
#[test]
fn a_domain_made_from_a_calibrated_view_runs_like_a_named_one() {
    let dir = temp("desk");
    let p = |name: &str| dir.join(name).display().to_string();
    let o = pfp(&[
        "render",
        "--domain",
        "target",
        "--seed",
        "5",
        "--size",
        "320",
        "--nominal",
        "--out",
        &p("snap.png"),
        "--pairs",
        &p("clicks.toml"),
        "--click-noise-px",
        "0.5",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = pfp(&[
        "camera-calibrate",
        "--pairs",
        &p("clicks.toml"),
        "--out",
        &p("camera.toml"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let from_camera = |out: &str, extra: &[&str]| {
        let (pose, snap) = (p("camera.toml"), p("snap.png"));
        let mut args = vec![
            "domain",
            "from-camera",
            "--pose",
            &pose,
            "--snapshot",
            &snap,
            "--base",
            "train",
            "--out",
            out,
        ];
        args.extend_from_slice(extra);
        pfp(&args)
    };
    let o = from_camera(&p("desk/mydesk.toml"), &["--masks", &p("masks.png")]);
    let said = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{}", stderr(&o));
    for surface in ["table", "cube", "target"] {
        assert!(said.contains(surface), "{said}");
    }
    assert!(dir.join("masks.png").is_file());
    let file = p("desk/mydesk.toml");
    let text = std::fs::read_to_string(&file).expect("domain file");
    assert!(
        text.contains("cube_rgb") && text.contains("# table:"),
        "{text}"
    );
    let o = pfp(&[
        "eval",
        "--policy",
        "oracle",
        "--domain",
        &file,
        "--episodes",
        "2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // What each estimate contributes can be measured: keep the base's camera or colours.
    let domains = pfp_sim::DomainSet::load(&repo().join("assets/domains.toml")).expect("domains");
    let train = domains.get("train").expect("train").clone();
    let estimated = pfp_sim::Domain::load_file(Path::new(&file)).expect("estimated domain");
    for (flag, kept) in [
        ("--keep-base-camera", "Camera kept from `train`"),
        ("--keep-base-colours", "colours kept from `train`"),
    ] {
        let out = p(&format!("desk/{}.toml", &flag[2..]));
        let o = from_camera(&out, &[flag]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(
            std::fs::read_to_string(&out).expect("file").contains(kept),
            "{flag}"
        );
        let d = pfp_sim::Domain::load_file(Path::new(&out)).expect("domain file");
        let (camera, colours) = if flag == "--keep-base-camera" {
            (&train, &estimated)
        } else {
            (&estimated, &train)
        };
        assert_eq!(d.camera, camera.camera, "{flag}");
        assert_eq!(
            [d.table_rgb, d.cube_rgb, d.target_rgb],
            [colours.table_rgb, colours.cube_rgb, colours.target_rgb],
            "{flag}"
        );
    }
    // The cube as measured: its size and mass from the flags, friction still the base's.
    let out = p("desk/cube.toml");
    let o = from_camera(&out, &["--cube-edge-mm", "35", "--cube-mass-g", "90"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let d = pfp_sim::Domain::load_file(Path::new(&out)).expect("domain file");
    let near = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()) < 1e-9;
    assert!(near(d.cube_half_size_m, [0.017, 0.018]), "{:?}", d);
    assert!(near(d.cube_mass_kg, [0.081, 0.099]), "{:?}", d);
    assert_eq!(d.cube_friction, train.cube_friction);
    assert_eq!(d.camera, estimated.camera);
    let bad = from_camera(&p("desk/bad.toml"), &["--cube-edge-mm", "-4"]);
    assert!(
        !bad.status.success() && stderr(&bad).contains("--cube-edge-mm"),
        "{}",
        stderr(&bad)
    );
    assert!(!dir.join("desk/bad.toml").exists());
    // A cluttered desk: the simulator's distractors on the table, every other effect neutral.
    let out = p("desk/clutter.toml");
    let o = from_camera(&out, &["--distractors", "2-4"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let d = pfp_sim::Domain::load_file(Path::new(&out)).expect("domain file");
    let expected = pfp_sim::Realism {
        distractors: [2, 4],
        ..Default::default()
    };
    assert_eq!(d.realism, Some(expected));
    assert_eq!(d.camera, estimated.camera);
    let bad = from_camera(&p("desk/bad.toml"), &["--distractors", "3-5"]);
    assert!(
        !bad.status.success() && stderr(&bad).contains("MIN-MAX"),
        "{}",
        stderr(&bad)
    );
    // A snapshot that is not a PNG is a clear error.
    let bad = pfp(&[
        "domain",
        "from-camera",
        "--pose",
        &p("camera.toml"),
        "--snapshot",
        &p("clicks.toml"),
        "--out",
        &p("x.toml"),
    ]);
    assert!(
        !bad.status.success() && stderr(&bad).contains("not a PNG"),
        "{}",
        stderr(&bad)
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `pfp adapt` on a tiny run: collection in the domain, fine-tuning from the shipped int8
/// model, one DAgger round, export and quantization; the result evaluates, stays near the
/// model it started from, and a second run resumes with nothing left to do.
#[test]
fn adapt_fine_tunes_the_shipped_model_in_a_domain_and_resumes() {
    let dir = temp("adapt");
    let out = dir.join("desk");
    let run = || {
        pfp(&[
            "adapt",
            "--domain",
            "target",
            "--out",
            out.to_str().expect("utf-8"),
            "--episodes",
            "2",
            "--epochs",
            "1",
            "--dagger-rounds",
            "1",
            "--dagger-episodes",
            "2",
        ])
    };
    let o = run();
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    for step in [
        "pfp collect",
        "pfp train",
        "pfp dagger",
        "pfp export",
        "pfp quantize",
    ] {
        assert!(stdout.contains(&format!("[adapt] {step}")), "{stdout}");
    }
    let int8 = out.join("model_int8.onnx");
    let shipped = repo().join("assets/models/pfp_int8.onnx");
    let read = |p: &Path| pfp_onnx::import(&std::fs::read(p).expect("model")).expect("import");
    let (a, b) = (read(&shipped), read(&int8));
    let norm = |v: &[f32]| v.iter().map(|x| f64::from(*x).powi(2)).sum::<f64>().sqrt();
    let diff: Vec<f32> = a
        .params
        .data
        .iter()
        .zip(&b.params.data)
        .map(|(x, y)| x - y)
        .collect();
    let relative = norm(&diff) / norm(&a.params.data);
    assert!(
        relative > 0.0 && relative < 0.05,
        "fine-tuned from the shipped weights: relative change {relative}"
    );
    let eval = pfp(&[
        "eval",
        "--policy",
        int8.to_str().expect("utf-8"),
        "--domain",
        "target",
        "--episodes",
        "1",
    ]);
    assert!(eval.status.success(), "{}", stderr(&eval));
    let again = run();
    assert!(again.status.success(), "{}", stderr(&again));
    assert!(
        !String::from_utf8_lossy(&again.stdout).contains("[adapt] pfp"),
        "a finished adaptation runs nothing again"
    );
    let record: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("adapt.json")).expect("adapt.json"))
            .expect("json");
    assert_eq!(record["steps"].as_array().expect("steps").len(), 5);
    std::fs::remove_dir_all(&dir).ok();
}
