//! Data-set checks shared by the recording tests: ffprobe for the videos, pyarrow (through
//! `scripts/check_dataset.py`) for the tables.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).expect("read json")).expect("valid json")
}

/// Frames in an mp4, counted by ffprobe (decoding every frame).
pub fn ffprobe_frames(path: &Path) -> u64 {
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
pub fn pyarrow_check(root: &Path) -> serde_json::Value {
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

/// The set passes the table and video check, and its videos (decoded) hold as many frames
/// as its rows; returns the number of episodes.
pub fn videos_match_rows(root: &Path) -> u64 {
    let info = json(&root.join("meta/info.json"));
    let episodes = info["total_episodes"].as_u64().expect("total_episodes");
    let summary = pyarrow_check(root);
    assert_eq!(summary["episodes"], episodes);
    let camera = summary["videos"][0]
        .as_str()
        .expect("one camera")
        .to_string();
    let mut frames = 0;
    for chunk in std::fs::read_dir(root.join("videos").join(&camera)).expect("videos") {
        for file in std::fs::read_dir(chunk.expect("chunk").path()).expect("chunk") {
            frames += ffprobe_frames(&file.expect("file").path());
        }
    }
    assert_eq!(frames, info["total_frames"].as_u64().expect("total_frames"));
    episodes
}
