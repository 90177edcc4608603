//! `pfp train --data` on recorded LeRobot sets: one recorded in the simulator by
//! `pfp run --record`, one recorded by teleoperating the emulated arm. Each trains an ACT
//! whose checkpoint then runs in `pfp run`, and a PFP that learns their actions only. The
//! import reads no privileged column, resumes, and refuses a set whose units it cannot tell.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::run_pfp::{pfp, text};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `pfp train --arch act` for two steps of two samples on `data`, into `out`.
fn train_act(data: &[&Path], out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["train", "--arch", "act"];
    for d in data {
        args.extend_from_slice(&["--data", s(d)]);
    }
    args.extend_from_slice(&[
        "--out",
        s(out),
        "--steps",
        "2",
        "--batch",
        "2",
        "--chunk-size",
        "5",
    ]);
    args.extend_from_slice(extra);
    pfp(&args)
}

/// The episode files an import wrote under `out/imported/`, sorted.
fn imported_files(out: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for dir in std::fs::read_dir(out.join("imported")).unwrap() {
        for f in std::fs::read_dir(dir.unwrap().path()).unwrap() {
            let p = f.unwrap().path();
            if p.extension().is_some_and(|e| e == "pfpep") {
                files.push(p);
            }
        }
    }
    files.sort();
    files
}

/// One episode of the checkpoint in the simulator.
fn runs_in_sim(ck: &Path) {
    let o = pfp(&[
        "run",
        "--sim",
        "--policy",
        s(ck),
        "--episodes",
        "1",
        "--hz",
        "300",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("episode 1"), "{}", text(&o));
}

#[test]
fn a_set_recorded_in_the_simulator_trains_act_and_pfp_without_its_privileged_columns() {
    let dir = tempfile::tempdir().unwrap();
    let ds = dir.path().join("ds");
    let o = pfp(&[
        "run",
        "--sim",
        "--policy",
        "oracle",
        "--episodes",
        "2",
        "--record",
        s(&ds),
    ]);
    assert!(o.status.success(), "{}", text(&o));

    let act = dir.path().join("act");
    let o = train_act(&[&ds], &act, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("2 episodes") && t.contains("(2 converted now)"),
        "{t}"
    );
    assert!(t.contains("no scene-state labels"), "{t}");
    assert!(t.contains("ACT: 2 steps (2 this run)"), "{t}");
    runs_in_sim(&act);
    // The oracle closed the gripper on the cube in both episodes: the recorded gripper goal is
    // the close command (not the jaw's angle on the cube), so the PFP's actions say "close".
    let imported = imported_files(&act);
    let ds_open = pfp_dataset::Dataset::open(&[imported[0].parent().unwrap().to_path_buf()]);
    let ds_open = ds_open.unwrap();
    for e in ds_open.episodes() {
        let closes = (e.first_sample..e.first_sample + e.header.steps)
            .filter(|&i| ds_open.action(i)[5] == 1.0)
            .count();
        assert!(
            closes > 10,
            "{closes} closing steps in {}",
            e.path.display()
        );
    }
    // Run again: the import is reused, and training resumes (nothing left to do).
    let o = train_act(&[&ds], &act, &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("(0 converted now)"), "{}", text(&o));

    // The data-set tools take folders named relative to where they run: a split into bare
    // names, then an in-place rewrite of one of them.
    let in_dir = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_pfp"))
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let o = in_dir(&[
        "dataset",
        "split",
        "ds",
        "--episodes",
        "0",
        "--out",
        "a",
        "--rest",
        "b",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = in_dir(&["dataset", "recompute-stats", "a"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(crate::dataset::videos_match_rows(&dir.path().join("a")), 1);
    assert_eq!(crate::dataset::videos_match_rows(&dir.path().join("b")), 1);

    // The same set without its privileged columns imports to the same bytes: nothing the
    // simulator knows is read.
    let stripped = dir.path().join("stripped");
    let cp = Command::new("cp")
        .args(["-r", s(&ds), s(&stripped)])
        .status()
        .unwrap();
    assert!(cp.success());
    let o = pfp(&[
        "dataset",
        "remove-feature",
        s(&stripped),
        "--feature",
        "observation.environment_state",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let act2 = dir.path().join("act2");
    let o = train_act(&[&stripped], &act2, &[]);
    assert!(o.status.success(), "{}", text(&o));
    // And it adapts the PFP's perception as the whole set does.
    let o = pfp(&[
        "adapt",
        "--demos",
        s(&stripped),
        "--recipe",
        "bc",
        "--epochs",
        "1",
        "--out",
        s(&dir.path().join("adapted")),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let (a, b) = (imported_files(&act), imported_files(&act2));
    assert_eq!(a.len(), 2);
    assert_eq!(b.len(), 2);
    for (x, y) in a.iter().zip(&b) {
        assert!(
            std::fs::read(x).unwrap() == std::fs::read(y).unwrap(),
            "{} and {} differ",
            x.display(),
            y.display()
        );
    }

    // The PFP family learns the recorded actions; with no labels its state terms are zero.
    let net = dir.path().join("pfp");
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/pfp_int8.onnx");
    let train_pfp = |data: &Path, out: &Path, extra: &[&str]| {
        let mut args = vec!["train", "--init", s(&shipped)];
        args.extend(["--data", s(data), "--out", s(out)]);
        args.extend(["--epochs", "1", "--batch", "16", "--warmup-steps", "2"]);
        args.extend(extra);
        pfp(&args)
    };
    let o = train_pfp(&ds, &net, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("state 0.0000") && t.contains("cube 0.0 mm"),
        "{t}"
    );
    assert!(net.join("model.safetensors").is_file(), "{t}");
    // With hindsight labels (from the joints alone: the set without its privileged columns),
    // both episodes are labelled and the state loss has terms.
    let labelled = dir.path().join("pfp-hindsight");
    let o = train_pfp(&stripped, &labelled, &["--hindsight-labels"]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("hindsight labels on 2 episodes"), "{t}");
    assert!(
        !t.contains("state 0.0000") && !t.contains("cube 0.0 mm"),
        "{t}"
    );

    // Without this app's marker, arm joints all within ±100 (as the oracle's are) could be
    // degrees or LeRobot's range units: refused, until --units says which.
    std::fs::remove_file(ds.join("meta").join(pfp_act::UNITS_FILE)).unwrap();
    let o = train_act(&[&ds], &dir.path().join("act3"), &[]);
    assert!(!o.status.success());
    assert!(text(&o).contains("--units"), "{}", text(&o));
    assert!(!text(&o).contains("panicked"), "{}", text(&o));
    let o = train_act(&[&ds], &dir.path().join("act3"), &["--units", "degrees"]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn a_set_teleoperated_on_the_emulated_arm_trains_an_act_and_adapts_the_pfp() {
    let dir = tempfile::tempdir().unwrap();
    let (leader, follower, lcal, fcal) = crate::arms::calibrated_pair(dir.path());
    let ds = dir.path().join("ds");
    let o = pfp(&[
        "run",
        "--follower",
        &follower.port(),
        "--calibration",
        s(&fcal),
        "--leader",
        &leader.port(),
        "--leader-calibration",
        s(&lcal),
        "--policy",
        "leader",
        "--camera",
        "pattern:64x48@60",
        "--hz",
        "60",
        "--yes",
        "--record",
        s(&ds),
        "--record-fps",
        "30",
        "--episodes",
        "2",
        "--episode-time",
        "3",
        "--reset-time",
        "0.3",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let act = dir.path().join("act");
    let o = train_act(&[&ds], &act, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("arm in degrees, gripper in degrees"), "{t}");
    assert!(t.contains("camera observation.images."), "{t}");
    runs_in_sim(&act);

    // The recorded targets are the recorded actions, in radians.
    let imported = imported_files(&act);
    let ds_open = pfp_dataset::Dataset::open(&[imported[0].parent().unwrap().to_path_buf()]);
    let ds_open = ds_open.unwrap();
    let recorded = pfp_lerobot::read_episode_actions(&ds, 0).unwrap();
    assert_eq!(ds_open.episodes()[0].header.steps, recorded.frames.len());
    for (i, row) in recorded.frames.iter().enumerate() {
        let target = ds_open.target(i).unwrap();
        for j in 0..6 {
            assert!((target[j].to_degrees() - row[j]).abs() < 1e-3, "frame {i}");
        }
        assert!(!ds_open.labelled(i));
    }

    // The same recording adapts the shipped PFP's perception (hindsight labels where its grasps
    // give them).
    let adapted = dir.path().join("adapted");
    let o = pfp(&[
        "adapt",
        "--demos",
        s(&ds),
        "--recipe",
        "bc",
        "--epochs",
        "1",
        "--out",
        s(&adapted),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(adapted.join("model_int8.onnx").is_file(), "{}", text(&o));
}

/// `pfp adapt --demos`: a tiny adaptation from a set recorded on the stand-in desk, end to end
/// into an int8 model that `pfp eval` runs; run again, it resumes with nothing left to do.
#[test]
fn pfp_adapt_demos_fits_the_perception_to_a_recorded_set_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let ds = dir.path().join("demos");
    let o = pfp(&[
        "run",
        "--sim",
        "--domain",
        "real",
        "--policy",
        "oracle",
        "--episodes",
        "2",
        "--seed",
        "9000000",
        "--record",
        s(&ds),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let out = dir.path().join("adapted");
    let adapt_into = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "adapt",
            "--demos",
            s(&ds),
            "--out",
            s(out),
            "--episodes",
            "1",
            "--epochs",
            "1",
        ];
        args.extend_from_slice(extra);
        pfp(&args)
    };
    let adapt = |extra: &[&str]| adapt_into(&out, extra);
    let o = adapt(&[]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("--train-only perception"), "{t}");
    // The recordings' hindsight labels are on by default.
    assert!(
        t.contains("--train-only perception --hindsight-labels"),
        "{t}"
    );
    let int8 = out.join("model_int8.onnx");
    assert!(int8.is_file(), "{t}");
    let o = pfp(&[
        "eval",
        "--policy",
        s(&int8),
        "--domain",
        "real",
        "--episodes",
        "1",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = adapt(&[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("(0 s this run"), "{}", text(&o));
    // The recordings may teach through their hindsight labels alone.
    let o = adapt_into(
        &dir.path().join("labels-only"),
        &[
            "--recorded-action-weight",
            "0",
            "--keep-train-episodes",
            "1",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("--hindsight-labels --recorded-action-weight 0"),
        "{}",
        text(&o)
    );
    assert!(
        text(&o).contains("collect --domain train --episodes 1 --seed 8100000"),
        "{}",
        text(&o)
    );

    for (extra, message) in [
        (&["--dagger-rounds", "1"][..], "--dagger-rounds"),
        (
            &["--recipe", "bc", "--model", "no-such.onnx"][..],
            "no-such.onnx",
        ),
        (
            &["--no-hindsight-labels", "--hindsight-labels"][..],
            "cannot be used with",
        ),
        (
            &["--no-hindsight-labels", "--recorded-action-weight", "0"][..],
            "nothing to teach",
        ),
        (
            &["--recipe", "bc", "--keep-train-episodes", "2"][..],
            "not for --recipe bc",
        ),
    ] {
        let o = adapt(extra);
        assert!(!o.status.success());
        assert!(text(&o).contains(message), "{}", text(&o));
    }
    let o = pfp(&["adapt", "--demos", s(dir.path()), "--out", s(&out)]);
    assert!(!o.status.success());
    assert!(text(&o).contains("not a LeRobot data set"), "{}", text(&o));
    std::fs::remove_file(ds.join("meta").join(pfp_act::UNITS_FILE)).unwrap();
    let o = adapt_into(&dir.path().join("again"), &[]);
    assert!(!o.status.success());
    assert!(text(&o).contains("--units"), "{}", text(&o));
}
