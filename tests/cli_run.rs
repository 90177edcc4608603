//! `pfp run --sim`: the headless deployment loop, run as a user runs it.

use std::process::{Command, Output};

fn pfp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pfp"))
        .args(args)
        .output()
        .expect("run pfp")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[test]
fn run_sim_oracle_reports_each_episode_and_the_loop_timing() {
    let dir = tempfile::tempdir().expect("temp dir");
    let json = dir.path().join("run.json");
    let out = pfp(&[
        "run",
        "--sim",
        "--policy",
        "oracle",
        "--episodes",
        "2",
        "--json",
        json.to_str().expect("utf-8"),
    ]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}\n{stdout}", text(&out.stderr));
    for want in [
        "episode 1:",
        "episode 2:",
        "Hz achieved",
        "inference median",
        "missed deadlines",
    ] {
        assert!(stdout.contains(want), "missing `{want}` in:\n{stdout}");
    }
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).expect("json")).expect("valid json");
    let episodes = report["episodes"].as_array().expect("episodes");
    assert_eq!(episodes.len(), 2);
    assert!(
        episodes[0]["source"]
            .as_str()
            .expect("source")
            .contains("seed 0")
    );
    assert!(
        episodes[1]["source"]
            .as_str()
            .expect("source")
            .contains("seed 1")
    );
    let steps: u64 = episodes
        .iter()
        .map(|e| e["steps"].as_u64().expect("steps"))
        .sum();
    assert_eq!(report["actions_applied"].as_u64(), Some(steps));
    let hz = report["achieved_hz"].as_f64().expect("rate");
    assert!(hz > 5.0 && hz < 31.0, "achieved {hz} Hz at a nominal 30 Hz");
}

#[test]
fn a_missing_model_is_a_clear_error() {
    let out = pfp(&["run", "--sim", "--policy", "no/such/model.onnx"]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert!(
        err.contains("no/such/model.onnx") && err.contains("not found"),
        "{err}"
    );
}

#[test]
fn run_needs_a_source() {
    let out = pfp(&["run", "--policy", "oracle"]);
    assert!(!out.status.success());
    assert!(text(&out.stderr).contains("--sim"), "{}", text(&out.stderr));
}
