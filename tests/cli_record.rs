//! `pfp run --sim --record`: LeRobot v3.0 data sets written by the deployment loop, checked by
//! independent readers (ffprobe for the videos, pyarrow for the tables), and what a SIGKILL in
//! the middle of an episode leaves.

use std::path::{Path, PathBuf};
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

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).expect("read json")).expect("valid json")
}

/// Frames in an mp4, counted by ffprobe (decoding every frame).
fn ffprobe_frames(path: &Path) -> u64 {
    let out = Command::new("ffprobe")
        .args(["-v", "error", "-select_streams", "v:0", "-count_frames"])
        .args(["-show_entries", "stream=nb_read_frames", "-of", "csv=p=0"])
        .arg(path)
        .output()
        .expect("ffprobe (Debian ffmpeg) is installed by the set-up");
    assert!(
        out.status.success(),
        "ffprobe {}: {}",
        path.display(),
        text(&out.stderr)
    );
    text(&out.stdout).trim().parse().expect("a frame count")
}

/// The independent table check (`scripts/check_dataset.py` with pyarrow).
fn pyarrow_check(root: &Path) -> serde_json::Value {
    let python = repo().join("third_party/pycheck/bin/python");
    assert!(
        python.exists(),
        "run scripts/setup.sh: it installs pyarrow into third_party/pycheck"
    );
    let out = Command::new(python)
        .arg(repo().join("scripts/check_dataset.py"))
        .arg(root)
        .output()
        .expect("run check_dataset.py");
    assert!(
        out.status.success(),
        "check_dataset.py: {}",
        text(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("summary json")
}

/// Every episode's video holds as many frames as its rows.
fn videos_match_rows(root: &Path) -> u64 {
    let info = json(&root.join("meta/info.json"));
    let episodes = info["total_episodes"].as_u64().expect("total_episodes");
    let summary = pyarrow_check(root);
    assert_eq!(summary["episodes"], episodes);
    let mut frames = 0;
    for e in 0..episodes {
        let video = root.join(format!(
            "videos/observation.images.overview/chunk-000/file-{e:03}.mp4"
        ));
        frames += ffprobe_frames(&video);
    }
    assert_eq!(frames, info["total_frames"].as_u64().expect("total_frames"));
    episodes
}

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
    let out = pfp(&[
        "run",
        "--sim",
        "--policy",
        "oracle",
        "--record",
        ds_arg,
        "--resume",
        "--frame-side",
        "64",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(!partial.exists());
    assert_eq!(videos_match_rows(&ds), 3);
}
