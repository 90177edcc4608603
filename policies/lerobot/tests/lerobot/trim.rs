//! `trim`: still starts and ends cut, the kept frames re-timed, the cut episodes' videos
//! re-encoded so that each kept frame is still its own, the others copied, and the result read
//! by pyarrow.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::sync::Arc;

use pfp_lerobot::{CameraFeature, DatasetSpec, FrameData, Pushed, Recorder, TrimRule};

use super::recorder::{info, pyarrow_check};

const W: u32 = 32;
const H: u32 = 24;
const RULE: TrimRule = TrimRule {
    still_range: 2.0,
    min_still_s: 0.5,
};

/// Frame `t` of episode `e` in green: far from its neighbours' levels, so a frame off by one
/// is told apart after compression.
fn green(e: usize, t: usize) -> u8 {
    ((t * 37 + e * 101) % 200 + 28) as u8
}

/// Episode 0: 30 still frames, a ramp of 40 one-degree steps, 20 still; episode 1: a ramp of
/// 20 from its first frame; episode 2: still throughout.
fn shoulder(e: usize) -> Vec<f32> {
    match e {
        0 => (0..90)
            .map(|t| 10.0 + t.clamp(29, 69) as f32 - 29.0)
            .collect(),
        1 => (0..20).map(|t| 10.0 + t as f32).collect(),
        _ => vec![10.0; 25],
    }
}

fn record(root: &Path) {
    let spec = DatasetSpec::so101(30, vec![CameraFeature::new("front", W, H)]);
    let mut rec = Recorder::open(root, spec, false).unwrap();
    for e in 0..3 {
        let mut ep = rec.start_episode("pick").unwrap();
        for (t, &s) in shoulder(e).iter().enumerate() {
            let action = [s, 0.0, 0.0, 0.0, 0.0, 30.0];
            let images = [Arc::new(
                [green(e, t), green(e, t), 90].repeat((W * H) as usize),
            )];
            let vectors: [&[f32]; 2] = [&action, &action];
            let frame = || FrameData {
                vectors: &vectors,
                images: &images,
                capture_time_s: 5.0 + t as f64 / 30.0,
            };
            // The encoder's queue holds 2 s of frames: wait for it rather than drop one.
            while ep.push(frame()).unwrap() == Pushed::Dropped {
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
        }
        rec.finish_episode(ep).unwrap();
    }
}

/// The mean green of frame `k` of the video, decoded from its start.
fn decoded_green(video: &Path, k: u64) -> f64 {
    let mut level = None;
    let n = pfp_lerobot::decode_frames(video, 0.0, k + 1, (W, H), |f| {
        let sum: f64 = f.chunks_exact(3).map(|p| f64::from(p[1])).sum();
        level = Some(sum / f64::from(W * H));
    })
    .unwrap();
    assert_eq!(n, k + 1);
    level.unwrap()
}

fn stats(root: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(root.join("meta/stats.json")).unwrap()).unwrap()
}

#[test]
fn still_ends_are_cut_and_every_kept_frame_keeps_its_image() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("ds");
    record(&root);
    assert_eq!(stats(&root)["action"]["max"][0], 50.0);

    // The dry run's plan is what the trim then does, and it changes nothing.
    let before = std::fs::read(root.join("meta/info.json")).unwrap();
    let plan = pfp_lerobot::plan_trim(&root, &RULE, None).unwrap();
    assert_eq!(std::fs::read(root.join("meta/info.json")).unwrap(), before);
    let cuts: Vec<(u64, u64, bool)> = plan
        .iter()
        .map(|t| (t.head, t.tail, t.still_throughout))
        .collect();
    // Episode 0's still start runs to the ramp's first degree (frames 0 ..= 30), its still end
    // back to the ramp's last but one (frames 68 ..= 89): it keeps frames 30 ..= 68.
    assert_eq!(cuts, [(30, 21, false), (0, 0, false), (0, 0, true)]);
    assert_eq!(
        pfp_lerobot::trim_episodes(&root, &RULE, None).unwrap(),
        plan
    );

    let i = info(&root);
    assert_eq!(i["total_episodes"], 3);
    assert_eq!(i["total_frames"], 39 + 20 + 25);
    let s = pfp_lerobot::summarize(&root).unwrap();
    let lengths: Vec<u64> = s.episodes.iter().map(|e| e.frames).collect();
    assert_eq!(lengths, [39, 20, 25]);
    let a = pfp_lerobot::read_episode_actions(&root, 0).unwrap();
    let first: Vec<f32> = a.frames.iter().map(|f| f[0]).collect();
    assert_eq!(first, shoulder(0)[30..69]);

    // Statistics follow the kept frames: the cut still end at 50 is gone.
    let st = stats(&root);
    assert_eq!(st["action"]["max"][0], 49.0);
    assert_eq!(st["frame_index"]["max"][0], 38.0);

    // One video holds the three episodes; each kept frame decodes to its own image.
    let video = root.join(&s.episodes[0].videos[0].file);
    let video = &video;
    assert_eq!(pfp_lerobot::count_video_frames(video).unwrap(), 84);
    for (k, (e, t)) in [
        (0, (0, 30)),
        (38, (0, 68)),
        (39, (1, 0)),
        (58, (1, 19)),
        (59, (2, 0)),
    ] {
        let got = decoded_green(video, k);
        let want = f64::from(green(e, t));
        assert!(
            (got - want).abs() < 8.0,
            "video frame {k}: green {got:.1}, want {want}"
        );
    }
    if let Some(summary) = pyarrow_check(&root) {
        assert_eq!(summary["frames"], 84);
    }

    // A second trim finds nothing to cut and leaves the set as it is.
    let before = std::fs::read(root.join("meta/info.json")).unwrap();
    let again = pfp_lerobot::trim_episodes(&root, &RULE, None).unwrap();
    assert!(again.iter().all(|t| !t.cut()), "{again:?}");
    assert_eq!(std::fs::read(root.join("meta/info.json")).unwrap(), before);
}

#[test]
fn only_the_episodes_named_are_trimmed_and_an_unknown_one_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("ds");
    record(&root);
    let err = pfp_lerobot::trim_episodes(&root, &RULE, Some(&[7])).unwrap_err();
    assert!(err.to_string().contains("no episode 7"), "{err}");
    let plan = pfp_lerobot::trim_episodes(&root, &RULE, Some(&[1, 2])).unwrap();
    assert_eq!(plan.len(), 2);
    assert!(plan.iter().all(|t| !t.cut()), "{plan:?}");
    assert_eq!(info(&root)["total_frames"], 90 + 20 + 25);
}
