//! `pfp run --sim --record`: LeRobot v3.0 data sets written by the deployment loop, checked by
//! independent readers (ffprobe for the videos, pyarrow for the tables), and what a SIGKILL in
//! the middle of an episode leaves.

use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn pfp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pfp"))
        .args(args)
        .output()
        .expect("run pfp")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

use crate::dataset;
use dataset::{json, videos_match_rows};

#[test]
fn recorded_sim_episodes_agree_across_tables_videos_and_metadata() {
    let dir = tempfile::tempdir().expect("temp dir");
    let ds = dir.path().join("ds");
    let ds_arg = ds.to_str().expect("utf-8");
    let out = pfp(&[
        "run",
        "--sim",
        "--policy",
        "oracle",
        "--episodes",
        "2",
        "--record",
        ds_arg,
        "--frame-side",
        "64",
    ]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}\n{stdout}", text(&out.stderr));
    assert!(stdout.contains("recorded episode 1:"), "{stdout}");
    assert_eq!(videos_match_rows(&ds), 2);
    let info = json(&ds.join("meta/info.json"));
    assert_eq!(
        info["features"]["observation.images.overview"]["shape"],
        serde_json::json!([64, 64, 3])
    );
    assert_eq!(
        info["features"]["observation.environment_state"]["shape"][0],
        15
    );

    // A second run without --resume refuses the folder; with it, it appends.
    let again = pfp(&[
        "run",
        "--sim",
        "--policy",
        "oracle",
        "--record",
        ds_arg,
        "--frame-side",
        "64",
    ]);
    assert!(!again.status.success());
    assert!(
        text(&again.stderr).contains("resume"),
        "{}",
        text(&again.stderr)
    );
    let resumed = pfp(&[
        "run",
        "--sim",
        "--policy",
        "oracle",
        "--seed",
        "7",
        "--record",
        ds_arg,
        "--resume",
        "--frame-side",
        "64",
    ]);
    assert!(resumed.status.success(), "{}", text(&resumed.stderr));
    assert_eq!(videos_match_rows(&ds), 3);
    // Packed: three episodes, one data file and one video file.
    assert!(ds.join("data/chunk-000/file-000.parquet").is_file());
    assert!(!ds.join("data/chunk-000/file-001.parquet").exists());

    // Each episode keeps its simulator origin, and replaying its goals there from that scene
    // succeeds as the oracle did, step for step.
    let summary = pfp(&["dataset", "info", ds_arg, "--json"]);
    let summary: serde_json::Value = serde_json::from_slice(&summary.stdout).expect("json");
    assert_eq!(summary["episodes"][2]["sim"]["seed"], 7);
    assert_eq!(summary["episodes"][1]["sim"]["domain"], "train");
    for (episode, seed) in [(0usize, 0), (2, 7)] {
        let n = episode.to_string();
        // Episode 2 also goes to a live view's file.
        let view = ds.with_file_name(format!("replay{episode}.rrd"));
        let display = format!("rerun={}", view.display());
        let mut args = vec!["replay", "--dataset", ds_arg, "--episode", &n, "--sim"];
        if episode == 2 {
            args.extend(["--display", &display]);
        }
        let replay = pfp(&args);
        let said = text(&replay.stdout);
        assert!(replay.status.success(), "{}", text(&replay.stderr));
        assert!(
            said.contains(&format!("seed {seed}, as recorded")) && said.contains(": success after"),
            "{said}"
        );
        let frames = summary["episodes"][episode]["frames"]
            .as_u64()
            .expect("frames");
        assert!(
            said.contains(&format!("success after {frames} steps")),
            "{said}"
        );
        if episode == 2 {
            // Every step was logged or, where the queue was full, counted as dropped.
            let counts: Vec<u64> = said
                .split("Rerun view: ")
                .nth(1)
                .expect("the view's line")
                .split(|c: char| !c.is_ascii_digit())
                .filter_map(|w| w.parse().ok())
                .take(2)
                .collect();
            assert_eq!(counts.iter().sum::<u64>(), frames, "{said}");
            assert!(counts[0] > 0 && std::fs::metadata(&view).expect("the .rrd").len() > 0);
        }
    }
    // The app's review replays them too: every oracle episode succeeds.
    let review = pfp_lab::review::ReviewSet::open(&ds).expect("review");
    assert_eq!(review.success, [Some(true); 3]);
    // Without --sim, replay needs the follower.
    let no_arm = pfp(&["replay", "--dataset", ds_arg, "--episode", "0"]);
    assert!(!no_arm.status.success());
    assert!(
        text(&no_arm.stderr).contains("--follower"),
        "{}",
        text(&no_arm.stderr)
    );
    // A set in LeRobot's range units (or one LeRobot recorded, gripper in percent) is not
    // appended to in degrees: the resume is refused and the set is left as it was.
    let marker = ds.join("meta").join(pfp_deploy::joint_units::MARKER_FILE);
    std::fs::write(&marker, r#"{"arm":"range_m100_100","gripper":"percent"}"#).expect("marker");
    let mixed = resume_oracle(ds_arg);
    assert!(!mixed.status.success());
    assert!(
        text(&mixed.stderr).contains("cannot resume")
            && text(&mixed.stderr).contains("range_m100_100"),
        "{}",
        text(&mixed.stderr)
    );
    assert_eq!(videos_match_rows(&ds), 3);
}

/// `pfp run` of the oracle in the simulator, appending to the set at `ds`.
fn resume_oracle(ds: &str) -> std::process::Output {
    pfp(&[
        "run",
        "--sim",
        "--policy",
        "oracle",
        "--record",
        ds,
        "--resume",
        "--frame-side",
        "64",
    ])
}

#[test]
fn sigkill_in_episode_three_keeps_episodes_one_and_two() {
    let dir = tempfile::tempdir().expect("temp dir");
    let ds = dir.path().join("ds");
    let ds_arg = ds.to_str().expect("utf-8");
    let mut child = Command::new(env!("CARGO_BIN_EXE_pfp"))
        .args([
            "run",
            "--sim",
            "--policy",
            "oracle",
            "--episodes",
            "6",
            "--record",
            ds_arg,
        ])
        .args(["--frame-side", "64"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start pfp");
    // Wait until two episodes are committed and the third is being recorded.
    let partial = ds.join(".recording/episode_000002_camera0.mp4");
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let committed = std::fs::read(ds.join("meta/info.json"))
            .ok()
            .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
            .and_then(|i| i["total_episodes"].as_u64());
        if committed == Some(2) && partial.exists() {
            break;
        }
        assert!(
            committed.unwrap_or(0) < 3,
            "episode 3 finished before the kill"
        );
        assert!(
            Instant::now() < deadline,
            "the recorder never reached episode 3"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(300));
    child.kill().expect("SIGKILL");
    child.wait().expect("reap");
    assert!(partial.exists(), "episode 3 was in progress at the kill");
    assert_eq!(videos_match_rows(&ds), 2);

    // Resuming removes the leftovers and appends as episode 3.
    let out = resume_oracle(ds_arg);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(!partial.exists());
    assert_eq!(videos_match_rows(&ds), 3);
}
