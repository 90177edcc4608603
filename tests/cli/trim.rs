//! `pfp dataset trim` on a set whose episodes start and end still, as a teleoperated one does
//! while the operator takes the leader and lets it go.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::sync::Arc;

use pfp_lerobot::{CameraFeature, DatasetSpec, FrameData, Pushed, Recorder};

use crate::dataset;
use crate::run_pfp::{pfp, text};

/// Two episodes: 40 still frames, 30 moving, 25 still; then 50 moving frames only.
fn record(root: &Path) {
    let spec = DatasetSpec::so101(30, vec![CameraFeature::new("front", 32, 24)]);
    let mut rec = Recorder::open(root, spec, false).unwrap();
    for (e, pan) in [
        (0..95)
            .map(|t| t.clamp(39, 69) as f32 * 1.5)
            .collect::<Vec<_>>(),
        (0..50).map(|t| t as f32).collect(),
    ]
    .iter()
    .enumerate()
    {
        let mut ep = rec.start_episode("pick").unwrap();
        for (t, &p) in pan.iter().enumerate() {
            let action = [p, -10.0, 20.0, 0.0, 0.0, 40.0];
            let vectors: [&[f32]; 2] = [&action, &action];
            let images = [Arc::new(vec![(t * 7 + e * 50) as u8; 32 * 24 * 3])];
            let frame = || FrameData {
                vectors: &vectors,
                images: &images,
                capture_time_s: t as f64 / 30.0,
            };
            while ep.push(frame()).unwrap() == Pushed::Dropped {
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
        }
        rec.finish_episode(ep).unwrap();
    }
}

#[test]
fn trim_prints_its_rule_cuts_still_ends_and_a_second_run_cuts_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let ds = dir.path().join("ds");
    record(&ds);
    let ds_arg = ds.to_str().unwrap();
    let frames = || dataset::json(&ds.join("meta/info.json"))["total_frames"].clone();

    let o = pfp(&["dataset", "trim", ds_arg, "--dry-run"]);
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("spans less than 2") && out.contains("0.50 s"),
        "{out}"
    );
    assert!(
        out.contains("episode    0: 40 frames cut at the start"),
        "{out}"
    );
    assert!(out.contains("dry run: nothing changed"), "{out}");
    assert_eq!(frames(), 145);

    let o = pfp(&["dataset", "trim", ds_arg]);
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    // The still start: frames 0 ..= 40 (the first step, 1.5, is under 2); the still end:
    // frames 68 ..= 94. Frames 40 ..= 68 are kept.
    assert!(
        out.contains("40 frames cut at the start, 26 at the end; 29 of 95 kept"),
        "{out}"
    );
    assert_eq!(frames(), 145 - 66);
    assert_eq!(dataset::videos_match_rows(&ds), 2);

    let o = pfp(&["dataset", "trim", ds_arg]);
    assert!(
        o.status.success() && text(&o).contains("nothing to cut"),
        "{}",
        text(&o)
    );
    for (args, why) in [
        (vec!["--min-still-s=-1"], "--min-still-s must be"),
        (vec!["--episodes", "9"], "no episode 9"),
    ] {
        let o = pfp(&[&["dataset", "trim", ds_arg][..], &args].concat());
        assert!(
            !o.status.success() && text(&o).contains(why),
            "{}",
            text(&o)
        );
    }
}
