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

pub(crate) fn info(root: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(root.join("meta/info.json")).unwrap()).unwrap()
}

pub(crate) fn pyarrow_check(root: &Path) -> Option<serde_json::Value> {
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
    // Packed: both episodes in one data file and one video file.
    assert_eq!(
        (&a.data_file, &a.video_files),
        (&b.data_file, &b.video_files)
    );
    assert_eq!(count_video_frames(&b.video_files[0]).unwrap(), 45);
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

/// The green level of a decoded frame (the test images carry `t * 9 % 256` in green).
fn decoded_green(video: &Path, at_s: f64) -> f64 {
    let out = Command::new("ffmpeg")
        .args(["-v", "error", "-ss", &format!("{at_s:.6}"), "-i"])
        .arg(video)
        .args(["-frames:v", "1", "-f", "rawvideo", "-pix_fmt", "rgb24", "-"])
        .output()
        .unwrap();
    assert!(out.status.success() && out.stdout.len() == (W * H * 3) as usize);
    out.stdout
        .chunks_exact(3)
        .map(|p| f64::from(p[1]))
        .sum::<f64>()
        / f64::from(W * H)
}

fn episode_rows(root: &Path) -> Vec<serde_json::Value> {
    let summary = pfp_lerobot::summarize(root).unwrap();
    let value = serde_json::to_value(&summary).unwrap();
    value["episodes"].as_array().unwrap().clone()
}

#[test]
fn episodes_pack_into_shared_files_and_resume_cuts_an_uncommitted_one_off() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("ds");
    // A video limit of about three episodes' videos, so that files fill and the next starts.
    let mut s = spec();
    s.limits = pfp_lerobot::FileLimits {
        data_bytes: 1 << 20,
        video_bytes: 12_000,
    };
    let mut rec = Recorder::open(&root, s.clone(), false).unwrap();
    let lengths = [20, 23, 17, 21, 22, 19, 16];
    let summaries: Vec<_> = lengths
        .iter()
        .map(|&n| record(&mut rec, n, "pick"))
        .collect();
    drop(rec);
    let videos: std::collections::BTreeSet<_> =
        summaries.iter().map(|s| s.video_files[0].clone()).collect();
    let data: std::collections::BTreeSet<_> =
        summaries.iter().map(|s| s.data_file.clone()).collect();
    assert_eq!(data.len(), 1, "all frames fit one data file: {data:?}");
    let sizes: Vec<u64> = videos
        .iter()
        .map(|v| std::fs::metadata(v).unwrap().len())
        .collect();
    assert!(
        videos.len() > 1 && videos.len() < lengths.len(),
        "7 episodes in {} video files ({sizes:?} bytes)",
        videos.len()
    );
    let i = info(&root);
    assert_eq!(
        i["video_files_size_in_mb"].as_f64().unwrap() * 1048576.0,
        12_000.0
    );
    if let Some(summary) = pyarrow_check(&root) {
        assert_eq!(summary["episodes"], 7);
        assert_eq!(summary["video_files"], videos.len());
    }
    // Each episode's frames are where its row says: frame j of episode k decodes to image j
    // (green j * 9, so a frame off by one is 9 levels off; episodes stay below 24 frames, where
    // green would near the top of video range).
    let rows = episode_rows(&root);
    for (k, &n) in lengths.iter().enumerate() {
        let from = rows[k]["videos"][0]["from_s"].as_f64().unwrap();
        for j in [0, n / 2, n - 1] {
            let green = decoded_green(&summaries[k].video_files[0], from + j as f64 / 30.0);
            let want = (j * 9 % 256) as f64;
            assert!(
                (green - want).abs() < 5.0,
                "episode {k} frame {j}: green {green:.1}, want {want}"
            );
        }
    }

    // A commit killed after growing the files but before info.json: the files hold episode 7,
    // the metadata does not. Resume cuts it off again and appends the next episode after 6.
    let meta = dir.path().join("meta-before");
    copy_dir(&root.join("meta"), &meta);
    let committed_in_last: u64 = rows
        .iter()
        .filter(|r| r["videos"][0]["file"] == rows[6]["videos"][0]["file"])
        .map(|r| r["frames"].as_u64().unwrap())
        .sum();
    let mut rec = Recorder::open(&root, s.clone(), true).unwrap();
    let grown = record(&mut rec, 4, "pick");
    drop(rec);
    assert_eq!(
        grown.video_files[0],
        *videos.last().unwrap(),
        "appended to the last file"
    );
    assert_eq!(
        count_video_frames(&grown.video_files[0]).unwrap(),
        committed_in_last + 4
    );
    std::fs::remove_dir_all(root.join("meta")).unwrap();
    copy_dir(&meta, &root.join("meta"));
    let mut rec = Recorder::open(&root, s, true).unwrap();
    assert_eq!(rec.episodes(), 7);
    assert_eq!(
        count_video_frames(videos.last().unwrap()).unwrap(),
        committed_in_last
    );
    let next = record(&mut rec, 12, "pick");
    assert_eq!(next.index, 7);
    if let Some(summary) = pyarrow_check(&root) {
        assert_eq!(summary["episodes"], 8);
        assert_eq!(summary["frames"], lengths.iter().sum::<usize>() + 12);
    }
}

#[test]
fn deleting_from_a_packed_set_repacks_the_kept_episodes() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("ds");
    let mut s = spec();
    s.limits.video_bytes = 12_000;
    let mut rec = Recorder::open(&root, s, false).unwrap();
    let lengths = [20, 25, 17, 30, 22];
    for &n in &lengths {
        record(&mut rec, n, "pick");
    }
    drop(rec);
    // A tool's own note in meta/ (this app's joint units) survives the rebuild.
    std::fs::write(root.join("meta/pfp_units.json"), "{\"arm\": \"degrees\"}").unwrap();
    let report = pfp_lerobot::delete_episodes(&root, &[1, 3]).unwrap();
    assert_eq!((report.kept, report.deleted, report.frames), (3, 2, 59));
    assert_eq!(
        std::fs::read_to_string(root.join("meta/pfp_units.json")).unwrap(),
        "{\"arm\": \"degrees\"}"
    );
    if let Some(summary) = pyarrow_check(&root) {
        assert_eq!(summary["episodes"], 3);
        assert_eq!(summary["frames"], 59);
    }
    // The kept episodes 0, 2 and 4 are now 0, 1 and 2, their frames where their rows say.
    let rows = episode_rows(&root);
    for (k, (&n, old)) in [20usize, 17, 22].iter().zip([0, 2, 4]).enumerate() {
        assert_eq!(rows[k]["frames"], n);
        let video = root.join(rows[k]["videos"][0]["file"].as_str().unwrap());
        let from = rows[k]["videos"][0]["from_s"].as_f64().unwrap();
        let green = decoded_green(&video, from + (n - 1) as f64 / 30.0);
        let want = ((n - 1) * 9 % 256) as f64;
        assert!(
            (green - want).abs() < 5.0,
            "kept episode {old}: green {green:.1}"
        );
    }
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let dest = to.join(e.file_name());
        if e.path().is_dir() {
            copy_dir(&e.path(), &dest);
        } else {
            std::fs::copy(e.path(), dest).unwrap();
        }
    }
}

#[test]
fn a_set_written_one_file_per_episode_resumes_and_packs_on() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("ds");
    // Limits of 0 write every episode to its own files, as this recorder did before packing.
    let mut s = spec();
    s.limits = pfp_lerobot::FileLimits {
        data_bytes: 0,
        video_bytes: 0,
    };
    let mut rec = Recorder::open(&root, s, false).unwrap();
    let a = record(&mut rec, 10, "pick");
    let b = record(&mut rec, 12, "pick");
    drop(rec);
    assert_ne!(a.data_file, b.data_file);
    assert_ne!(a.video_files, b.video_files);
    // Such a set's info.json names LeRobot's default limits.
    let path = root.join("meta/info.json");
    let mut i = info(&root);
    i["data_files_size_in_mb"] = 100.into();
    i["video_files_size_in_mb"] = 200.into();
    std::fs::write(&path, serde_json::to_string_pretty(&i).unwrap()).unwrap();
    let mut rec = Recorder::open(&root, spec(), true).unwrap();
    let c = record(&mut rec, 14, "pick");
    assert_eq!(
        (c.index, &c.data_file, &c.video_files),
        (2, &b.data_file, &b.video_files)
    );
    assert_eq!(count_video_frames(&c.video_files[0]).unwrap(), 26);
    if let Some(summary) = pyarrow_check(&root) {
        assert_eq!(summary["episodes"], 3);
        assert_eq!(summary["data_files"], 2);
        assert_eq!(summary["video_files"], 2);
    }
}

#[test]
fn splitting_writes_two_renumbered_sets_and_leaves_the_source_alone() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("ds");
    let mut s = spec();
    s.limits.video_bytes = 12_000;
    let mut rec = Recorder::open(&root, s, false).unwrap();
    for &n in &[20, 25, 17, 30, 22] {
        record(&mut rec, n, "pick");
    }
    drop(rec);
    std::fs::write(root.join("meta/pfp_units.json"), "{\"arm\": \"degrees\"}").unwrap();
    let before = episode_rows(&root);
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    // A leftover of a killed earlier run is cleared; existing destinations and empty parts are
    // refused before anything is written.
    std::fs::create_dir_all(dir.path().join(".a.rewrite/junk")).unwrap();
    let all = pfp_lerobot::split_episodes(&root, &[0, 1, 2, 3, 4], &a, &b);
    assert!(all.unwrap_err().to_string().contains("both parts"));
    assert!(pfp_lerobot::split_episodes(&root, &[7], &a, &b).is_err());
    let report = pfp_lerobot::split_episodes(&root, &[1, 3], &a, &b).unwrap();
    assert_eq!(report.episodes, [2, 3]);
    assert_eq!(report.frames, [55, 59]);
    assert!(!dir.path().join(".a.rewrite").exists());
    assert!(pfp_lerobot::split_episodes(&root, &[1], &a, &dir.path().join("c")).is_err());
    assert_eq!(episode_rows(&root), before, "the source set is unchanged");
    for (part, lengths, olds) in [
        (&a, vec![25, 30], vec![1, 3]),
        (&b, vec![20, 17, 22], vec![0, 2, 4]),
    ] {
        assert_eq!(
            std::fs::read_to_string(part.join("meta/pfp_units.json")).unwrap(),
            "{\"arm\": \"degrees\"}"
        );
        if let Some(summary) = pyarrow_check(part) {
            assert_eq!(summary["episodes"], lengths.len());
            assert_eq!(summary["frames"], lengths.iter().sum::<usize>());
        }
        let rows = episode_rows(part);
        for (k, (&n, old)) in lengths.iter().zip(olds).enumerate() {
            assert_eq!(rows[k]["episode"], k);
            assert_eq!(rows[k]["frames"], n);
            let video = part.join(rows[k]["videos"][0]["file"].as_str().unwrap());
            let from = rows[k]["videos"][0]["from_s"].as_f64().unwrap();
            // A middle frame: its green stays clear of the ends that the YUV range clips.
            let t = n / 2;
            let green = decoded_green(&video, from + t as f64 / 30.0);
            let want = (t * 9 % 256) as f64;
            assert!(
                (green - want).abs() < 5.0,
                "episode {old}: green {green:.1}"
            );
        }
    }
    assert_eq!(
        pfp_lerobot::first_fraction(5, 0.8).unwrap(),
        vec![0, 1, 2, 3]
    );
    assert_eq!(pfp_lerobot::first_fraction(5, 0.01).unwrap(), vec![0]);
    assert!(pfp_lerobot::first_fraction(5, 1.0).is_err());
}

#[test]
fn merging_joins_sets_with_their_tasks_and_refuses_sets_recorded_differently() {
    let dir = tempfile::tempdir().unwrap();
    let (x, y) = (dir.path().join("x"), dir.path().join("y"));
    let mut rec = Recorder::open(&x, spec(), false).unwrap();
    for &n in &[20, 25] {
        record(&mut rec, n, "pick");
    }
    drop(rec);
    let mut rec = Recorder::open(&y, spec(), false).unwrap();
    record(&mut rec, 17, "place");
    record(&mut rec, 22, "pick");
    drop(rec);
    let out = dir.path().join("merged");
    let report = pfp_lerobot::merge_sets(&[x.clone(), y.clone()], &out).unwrap();
    assert_eq!((report.episodes, report.frames, report.tasks), (4, 84, 2));
    // The renumbered columns' statistics are the new set's, not the sources'.
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("meta/stats.json")).unwrap()).unwrap();
    assert_eq!(stats["episode_index"]["max"][0], 3.0);
    assert_eq!(stats["index"]["max"][0], 83.0);
    assert_eq!(stats["task_index"]["max"][0], 1.0);
    // Each frame's task index points at its episode's task (the check reads every frame).
    if let Some(summary) = pyarrow_check(&out) {
        assert_eq!(summary["episodes"], 4);
        assert_eq!(summary["tasks"], 2);
    }
    let rows = episode_rows(&out);
    for (k, (n, task)) in [(20, "pick"), (25, "pick"), (17, "place"), (22, "pick")]
        .iter()
        .enumerate()
    {
        assert_eq!(rows[k]["episode"], k);
        assert_eq!(rows[k]["frames"], *n);
        assert_eq!(rows[k]["tasks"][0], *task);
        let video = out.join(rows[k]["videos"][0]["file"].as_str().unwrap());
        let from = rows[k]["videos"][0]["from_s"].as_f64().unwrap();
        let t = n / 2;
        let green = decoded_green(&video, from + t as f64 / 30.0);
        assert!(
            (green - (t * 9 % 256) as f64).abs() < 5.0,
            "episode {k}: green {green:.1}"
        );
    }
    assert!(
        pfp_lerobot::merge_sets(&[x.clone(), y.clone()], &out).is_err(),
        "out exists"
    );
    // A set with another frame rate, or other joints' units, is refused with the reason.
    let z = dir.path().join("z");
    let mut other = spec();
    other.fps = 15;
    let mut rec = Recorder::open(&z, other, false).unwrap();
    record(&mut rec, 10, "pick");
    drop(rec);
    let err = pfp_lerobot::merge_sets(&[x.clone(), z], &dir.path().join("m2")).unwrap_err();
    assert!(err.to_string().contains("15 fps against 30 fps"), "{err}");
    std::fs::write(y.join("meta/pfp_units.json"), "{\"arm\": \"degrees\"}").unwrap();
    let err = pfp_lerobot::merge_sets(&[x, y], &dir.path().join("m3")).unwrap_err();
    assert!(err.to_string().contains("units"), "{err}");
    assert!(!dir.path().join("m2").exists() && !dir.path().join("m3").exists());
}

#[test]
fn task_texts_change_per_episode_or_by_renaming_and_frames_follow() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("ds");
    let mut rec = Recorder::open(&root, spec(), false).unwrap();
    record(&mut rec, 12, "pick");
    record(&mut rec, 14, "pick");
    record(&mut rec, 10, "place");
    drop(rec);
    std::fs::write(root.join("meta/pfp_units.json"), "{\"arm\": \"degrees\"}").unwrap();
    let tasks_of = |root: &Path| -> Vec<String> {
        episode_rows(root)
            .iter()
            .map(|r| r["tasks"][0].as_str().unwrap().to_string())
            .collect()
    };
    let set = pfp_lerobot::TaskChange::Set {
        episodes: vec![1],
        task: "grasp the cube".into(),
    };
    let r = pfp_lerobot::modify_tasks(&root, &set).unwrap();
    assert_eq!((r.episodes, r.tasks), (1, 3));
    assert_eq!(tasks_of(&root), ["pick", "grasp the cube", "place"]);
    // Every frame's task index points at its episode's task (the check reads every frame).
    if let Some(summary) = pyarrow_check(&root) {
        assert_eq!(summary["tasks"], 3);
        assert_eq!(summary["frames"], 36);
    }
    // Renaming onto an existing text joins the two; the unused text is dropped.
    let rename = pfp_lerobot::TaskChange::Rename(vec![("place".into(), "pick".into())]);
    let r = pfp_lerobot::modify_tasks(&root, &rename).unwrap();
    assert_eq!((r.episodes, r.tasks), (1, 2));
    assert_eq!(tasks_of(&root), ["pick", "grasp the cube", "pick"]);
    if let Some(summary) = pyarrow_check(&root) {
        assert_eq!(summary["tasks"], 2);
    }
    assert_eq!(
        std::fs::read_to_string(root.join("meta/pfp_units.json")).unwrap(),
        "{\"arm\": \"degrees\"}"
    );
    // Bad requests change nothing.
    let unknown = pfp_lerobot::TaskChange::Rename(vec![("fly".into(), "x".into())]);
    assert!(pfp_lerobot::modify_tasks(&root, &unknown).is_err());
    let missing = pfp_lerobot::TaskChange::Set {
        episodes: vec![9],
        task: "x".into(),
    };
    assert!(pfp_lerobot::modify_tasks(&root, &missing).is_err());
    assert_eq!(tasks_of(&root), ["pick", "grasp the cube", "pick"]);
}

#[test]
fn removing_a_feature_drops_its_column_stats_and_listing_and_refuses_required_ones() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("ds");
    let mut rec = Recorder::open(&root, spec(), false).unwrap();
    record(&mut rec, 12, "pick");
    record(&mut rec, 9, "pick");
    drop(rec);
    let env = "observation.environment_state";
    let info = |root: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(root.join("meta/info.json")).unwrap()).unwrap()
    };
    assert!(info(&root)["features"][env].is_object());
    for required in ["action", "observation.state", "timestamp"] {
        assert!(
            pfp_lerobot::remove_feature(&root, required).is_err(),
            "{required}"
        );
    }
    let err = pfp_lerobot::remove_feature(&root, "observation.velocity").unwrap_err();
    assert!(err.to_string().contains("no feature"), "{err}");
    let left = pfp_lerobot::remove_feature(&root, env).unwrap();
    assert!(!left.iter().any(|k| k == env) && left.iter().any(|k| k == "action"));
    assert!(info(&root)["features"][env].is_null());
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(root.join("meta/stats.json")).unwrap()).unwrap();
    assert!(stats[env].is_null() && stats["action"].is_object());
    // No data file holds the column any more; every frame is still read (the check).
    let vectors = pfp_lerobot::read_episode_vectors(&root, 1, &["action"]).unwrap();
    assert_eq!(vectors[0].frames.len(), 9);
    assert!(pfp_lerobot::read_episode_vectors(&root, 0, &[env]).is_err());
    if let Some(summary) = pyarrow_check(&root) {
        assert_eq!(summary["episodes"], 2);
        assert_eq!(summary["frames"], 21);
    }
    // A camera goes with its videos.
    pfp_lerobot::remove_feature(&root, "observation.images.front").unwrap();
    assert!(info(&root)["features"]["observation.images.front"].is_null());
    assert!(!root.join("videos").exists());
    assert_eq!(info(&root)["total_frames"], 21);
}

#[test]
fn recomputed_statistics_match_the_recorded_frames() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("ds");
    let mut rec = Recorder::open(&root, spec(), false).unwrap();
    record(&mut rec, 12, "pick");
    record(&mut rec, 18, "pick");
    drop(rec);
    let read = |root: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(root.join("meta/stats.json")).unwrap()).unwrap()
    };
    let recorded = read(&root);
    std::fs::write(root.join("meta/stats.json"), "{}").unwrap();
    assert_eq!(pfp_lerobot::recompute_stats(&root).unwrap(), 2);
    let again = read(&root);
    // The vectors exactly, from the data files; the camera from its decoded video, whose
    // compression smooths the test pattern (its extremes and spread change), so its mean.
    for key in [
        "action",
        "observation.state",
        "observation.environment_state",
        "index",
    ] {
        assert_eq!(again[key], recorded[key], "{key}");
    }
    let image = "observation.images.front";
    for c in 0..3 {
        let mean = |s: &serde_json::Value| s[image]["mean"][c][0][0].as_f64().unwrap();
        let (a, b) = (mean(&again), mean(&recorded));
        assert!((a - b).abs() < 0.05, "mean[{c}]: {a} against {b}");
    }
    if let Some(summary) = pyarrow_check(&root) {
        assert_eq!(summary["frames"], 30);
    }
}

#[test]
fn merge_then_split_gives_back_the_originals_frames() {
    let dir = tempfile::tempdir().unwrap();
    let (x, y) = (dir.path().join("x"), dir.path().join("y"));
    let mut s = spec();
    s.limits.video_bytes = 12_000;
    let mut rec = Recorder::open(&x, s.clone(), false).unwrap();
    for &n in &[20, 25, 17] {
        record(&mut rec, n, "pick");
    }
    drop(rec);
    let mut rec = Recorder::open(&y, s, false).unwrap();
    for &n in &[30, 22] {
        record(&mut rec, n, "place");
    }
    drop(rec);
    let merged = dir.path().join("merged");
    pfp_lerobot::merge_sets(&[x.clone(), y.clone()], &merged).unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    pfp_lerobot::split_episodes(&merged, &[0, 1, 2], &a, &b).unwrap();
    let keys = [
        "action",
        "observation.state",
        "observation.environment_state",
    ];
    for (original, back) in [(&x, &a), (&y, &b)] {
        let want = pfp_lerobot::read_all_episode_vectors(original, &keys).unwrap();
        let got = pfp_lerobot::read_all_episode_vectors(back, &keys).unwrap();
        assert_eq!(got, want);
        let (rows_want, rows_got) = (episode_rows(original), episode_rows(back));
        assert_eq!(rows_got.len(), rows_want.len());
        for (g, w) in rows_got.iter().zip(&rows_want) {
            assert_eq!(g["frames"], w["frames"]);
            assert_eq!(g["tasks"], w["tasks"]);
            let n = g["frames"].as_u64().unwrap() as usize;
            let green = |root: &Path, r: &serde_json::Value| {
                let video = root.join(r["videos"][0]["file"].as_str().unwrap());
                decoded_green(
                    &video,
                    r["videos"][0]["from_s"].as_f64().unwrap() + (n / 2) as f64 / 30.0,
                )
            };
            assert!((green(back, g) - green(original, w)).abs() < 1.0);
        }
        if let Some(summary) = pyarrow_check(back) {
            assert_eq!(summary["episodes"], rows_want.len());
        }
    }
}
