//! The recorder against the real ffmpeg/ffprobe and, where the set-up installed it, pyarrow as
//! an independent reader of the tables.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;

use pfp_lerobot::{
    CameraFeature, DatasetSpec, FrameData, LeRobotError, Pushed, Recorder, VectorFeature,
    count_video_frames,
};

const W: u32 = 64;
const H: u32 = 48;

fn spec() -> DatasetSpec {
    let mut s = DatasetSpec::so101(30, vec![CameraFeature::new("front", W, H)]);
    let names: Vec<String> = (0..15).map(|i| format!("s{i}")).collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    s.vectors
        .push(VectorFeature::new("observation.environment_state", &names));
    s
}

fn image(t: usize) -> Arc<Vec<u8>> {
    let mut v = vec![0u8; (W * H * 3) as usize];
    for (i, p) in v.chunks_exact_mut(3).enumerate() {
        p[0] = ((i + t * 7) % 256) as u8;
        p[1] = (t * 9 % 256) as u8;
        p[2] = 200;
    }
    Arc::new(v)
}

fn record(rec: &mut Recorder, frames: usize, task: &str) -> pfp_lerobot::EpisodeSummary {
    let mut ep = rec.start_episode(task).unwrap();
    for t in 0..frames {
        let state = [t as f32; 6];
        let action = [t as f32 + 0.5; 6];
        let env = [ep.index() as f32; 15];
        let images = [image(t)];
        let frame = FrameData {
            vectors: &[&action, &state, &env],
            images: &images,
            capture_time_s: t as f64 / 30.0,
        };
        // The queue holds 2 s of frames, so 40 frames never overflow it.
        assert_eq!(ep.push(frame).unwrap(), Pushed::Recorded);
    }
    rec.finish_episode(ep).unwrap()
}

fn info(root: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(root.join("meta/info.json")).unwrap()).unwrap()
}

fn pyarrow_check(root: &Path) -> Option<serde_json::Value> {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let python = repo.join("third_party/pycheck/bin/python");
    if !python.exists() {
        eprintln!("third_party/pycheck missing (run scripts/setup.sh): pyarrow check skipped");
        return None;
    }
    let out = Command::new(python)
        .arg(repo.join("scripts/check_dataset.py"))
        .arg(root)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "check_dataset.py: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(serde_json::from_slice(&out.stdout).unwrap())
}

#[test]
fn episodes_commit_whole_and_resume_appends() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("ds");
    let mut rec = Recorder::open(&root, spec(), false).unwrap();
    let a = record(&mut rec, 20, "pick");
    let b = record(&mut rec, 25, "pick");
    assert_eq!((a.frames, b.frames), (20, 25));
    assert_eq!(count_video_frames(&a.video_files[0]).unwrap(), 20);
    assert_eq!(count_video_frames(&b.video_files[0]).unwrap(), 25);
    let i = info(&root);
    assert_eq!(
        (i["total_episodes"].as_u64(), i["total_frames"].as_u64()),
        (Some(2), Some(45))
    );

    // A discarded (re-recorded) episode leaves nothing behind and takes no index.
    let mut ep = rec.start_episode("other task").unwrap();
    let images = [image(0)];
    let v = [0.0f32; 6];
    let env = [0.0f32; 15];
    ep.push(FrameData {
        vectors: &[&v, &v, &env],
        images: &images,
        capture_time_s: 0.0,
    })
    .unwrap();
    rec.discard_episode(ep);
    drop(rec);

    // Same spec: resume appends with continuing indices; the discarded task is not listed.
    let mut rec = Recorder::open(&root, spec(), true).unwrap();
    assert_eq!(rec.episodes(), 2);
    let c = record(&mut rec, 30, "place");
    assert_eq!(c.index, 2);
    let i = info(&root);
    assert_eq!(i["total_frames"].as_u64(), Some(75));
    assert_eq!(i["total_tasks"].as_u64(), Some(2));
    assert_eq!(i["splits"]["train"], "0:3");
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("meta/stats.json")).unwrap())
            .unwrap();
    assert_eq!(stats["observation.state"]["count"][0], 75);
    assert_eq!(stats["observation.state"]["max"][0], 29.0);
    assert_eq!(
        stats["observation.images.front"]["mean"]
            .as_array()
            .unwrap()
            .len(),
        3
    );
    assert!(!root.join(".recording").read_dir().unwrap().any(|_| true));

    if let Some(summary) = pyarrow_check(&root) {
        assert_eq!(summary["episodes"], 3);
        assert_eq!(summary["frames"], 75);
        assert_eq!(summary["tasks"], 2);
    }
}

#[test]
fn other_settings_and_existing_sets_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("ds");
    let mut rec = Recorder::open(&root, spec(), false).unwrap();
    record(&mut rec, 5, "pick");
    drop(rec);
    let err = Recorder::open(&root, spec(), false).unwrap_err();
    assert!(matches!(err, LeRobotError::Mismatch { .. }), "{err}");
    let mut other = spec();
    other.fps = 15;
    let err = Recorder::open(&root, other, true).unwrap_err();
    assert!(err.to_string().contains("fps"), "{err}");
    let mut other = spec();
    other.cameras[0].width = 32;
    assert!(Recorder::open(&root, other, true).is_err());
    // A frame that does not fit the spec is an error, not a panic.
    let mut rec = Recorder::open(&root, spec(), true).unwrap();
    let mut ep = rec.start_episode("pick").unwrap();
    let short = [0.0f32; 5];
    let images = [image(0)];
    let err = ep
        .push(FrameData {
            vectors: &[&short, &short],
            images: &images,
            capture_time_s: 0.0,
        })
        .unwrap_err();
    assert!(matches!(err, LeRobotError::Frame { .. }), "{err}");
    assert!(matches!(
        rec.finish_episode(ep),
        Err(LeRobotError::EmptyEpisode)
    ));
}

fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        if e.path().is_dir() {
            out.extend(files_under(&e.path()));
        } else {
            out.push(e.path());
        }
    }
    out
}

#[test]
fn resume_removes_what_an_interrupted_commit_left() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("ds");
    let mut rec = Recorder::open(&root, spec(), false).unwrap();
    let a = record(&mut rec, 10, "pick");
    drop(rec);
    // A commit killed after moving its data and video files but before info.json.
    let orphan_data = a.data_file.with_file_name("file-001.parquet");
    std::fs::copy(&a.data_file, &orphan_data).unwrap();
    let orphan_video = a.video_files[0].with_file_name("file-001.mp4");
    std::fs::copy(&a.video_files[0], &orphan_video).unwrap();
    std::fs::write(root.join(".recording/episode_000001_camera0.mp4"), b"half").unwrap();
    let before = files_under(&root).len();
    let mut rec = Recorder::open(&root, spec(), true).unwrap();
    assert!(!orphan_data.exists() && !orphan_video.exists());
    assert_eq!(files_under(&root).len(), before - 3);
    let b = record(&mut rec, 12, "pick");
    assert_eq!((b.index, b.frames), (1, 12));
    if let Some(summary) = pyarrow_check(&root) {
        assert_eq!(summary["frames"], 22);
    }
}
