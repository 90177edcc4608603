//! The data set review window driven headless by egui_kittest: a recorded set opens with its
//! episodes and their still/jerky flags, an episode plays (its frames decoded by ffmpeg) and
//! one episode is deleted, after which the set still passes the table and video checks.
#![allow(clippy::unwrap_used)]

use crate::steps::step_until;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use eframe::egui;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;
use pfp_gui::review::{
    DELETE_MARKED_LABEL, OPEN_SET_LABEL, PLAY_LABEL, ReviewWindow, episode_label, mark_label,
};
use pfp_gui::{PfpApp, Settings};
use pfp_lerobot::{CameraFeature, DatasetSpec, FrameData, Recorder};

use crate::dataset;

/// Three episodes: a smooth motion, one that never moves, one with a 40° jump.
fn record_set(root: &Path) {
    let spec = DatasetSpec::so101(30, vec![CameraFeature::new("front", 64, 48)]);
    let mut rec = Recorder::open(root, spec, false).unwrap();
    for kind in 0..3 {
        let mut ep = rec.start_episode("pick").unwrap();
        for t in 0..24 {
            let mut action = [match kind {
                1 => 5.0,
                _ => t as f32 * 2.0,
            }; 6];
            if kind == 2 && t >= 12 {
                action[1] += 40.0;
            }
            let image = Arc::new(vec![(t * 9) as u8; 64 * 48 * 3]);
            ep.push(FrameData {
                vectors: &[&action, &action],
                images: &[image],
                capture_time_s: t as f64 / 30.0,
            })
            .unwrap();
        }
        rec.finish_episode(ep).unwrap();
    }
}

fn review(app: &PfpApp) -> &ReviewWindow {
    app.review.as_ref().unwrap()
}

#[test]
fn a_recorded_set_is_listed_played_and_an_episode_deleted() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("demo");
    record_set(&root);
    let mut h = Harness::builder()
        .with_size(egui::vec2(1400.0, 900.0))
        .build_eframe(|_cc| PfpApp::new(Settings::default()));
    h.state_mut().review = Some(ReviewWindow::new(&root.display().to_string()));
    h.run();
    h.get_by_label(OPEN_SET_LABEL).click();
    // Opening and decoding run on worker threads; the window keeps drawing meanwhile.
    step_until(&mut h, "the set", |a| {
        review(a).set.is_some() && !review(a).is_busy()
    });
    h.run();
    let set = review(h.state()).set.as_ref().expect("the set opened");
    assert_eq!(set.summary.total_episodes, 3);
    let flags: Vec<String> = set.flags.iter().map(|f| f.label()).collect();
    assert_eq!(flags, ["", "still", "jerky"]);
    // Not recorded in the simulator: no success to replay.
    assert_eq!(set.success, [None; 3]);
    h.get_by_label("still");
    h.get_by_label("jerky");

    // Play episode 2: its decoded frames follow the recorded images (grey level 9 t).
    h.get_by_label(&episode_label(2)).click();
    step_until(&mut h, "the episode", |a| review(a).loaded.is_some());
    h.run();
    // The frames are streamed: the decoder goes to the frame asked for.
    let frame = |a: &PfpApp, k: u64| {
        let loaded = &review(a).loaded.as_ref().expect("episode loaded").1;
        loaded.frames.as_ref().expect("a camera").get(k)
    };
    step_until(&mut h, "frame 10 decoded", |a| frame(a, 10).is_some());
    let loaded = &review(h.state()).loaded.as_ref().expect("episode loaded").1;
    let frames = loaded.frames.as_ref().expect("a camera");
    assert_eq!(frames.source.len, 24);
    let grey = |f: &[u8]| f.iter().map(|&v| f64::from(v)).sum::<f64>() / f.len() as f64;
    assert!((grey(&frames.get(10).expect("decoded")) - 90.0).abs() < 5.0);
    assert!(frames.peak_held() <= pfp_lab::review::WINDOW_FRAMES);
    assert_eq!(loaded.vectors[1].frames[12][1], 24.0 + 40.0);
    h.get_by_label(PLAY_LABEL).click();
    step_until(&mut h, "playing on", |a| review(a).frame >= 6);
    step_until(&mut h, "the end of the episode", |a| {
        !review(a).is_playing()
    });
    assert_eq!(review(h.state()).frame, 23);

    // Mark episode 1 (the still one) and delete it.
    h.get_by_label(&mark_label(1)).click();
    h.run();
    h.get_by_label(DELETE_MARKED_LABEL).click();
    step_until(&mut h, "the deletion", |a| {
        review(a).message.is_some() && !review(a).is_busy()
    });
    h.run();
    let set = review(h.state()).set.as_ref().unwrap();
    assert_eq!(set.summary.total_episodes, 2);
    let flags: Vec<String> = set.flags.iter().map(|f| f.label()).collect();
    assert_eq!(flags, ["", "jerky"]);
    assert_eq!(dataset::videos_match_rows(&root), 2);
}

/// After a recording: "Adapt the policy to these demonstrations" runs `pfp adapt --demos` in
/// the background with progress, and its model becomes the policy on a click.
#[test]
fn a_recorded_set_adapts_the_policy_in_the_background_and_offers_the_model() {
    use pfp_gui::adapt_job::{ADAPT_LABEL, USE_ADAPTED_LABEL};
    let dir = tempfile::tempdir().unwrap();
    let ds = dir.path().join("demos");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_pfp"))
        .args([
            "run",
            "--sim",
            "--domain",
            "real",
            "--policy",
            "oracle",
            "--episodes",
            "1",
        ])
        .args(["--seed", "9000000", "--record"])
        .arg(&ds)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut settings = Settings {
        pfp_binary: Some(env!("CARGO_BIN_EXE_pfp").into()),
        adapt_flags: ["--episodes", "1", "--epochs", "1"]
            .map(String::from)
            .into(),
        ..Settings::default()
    };
    settings.record.dir = ds.display().to_string();
    let mut h = Harness::builder()
        .with_size(egui::vec2(1400.0, 900.0))
        .build_eframe(|_cc| PfpApp::new(settings));
    h.step();
    h.get_by_label(ADAPT_LABEL).click();
    h.step();
    assert!(h.state().adapt.is_some(), "the adaptation started");
    let start = Instant::now();
    while h
        .state()
        .adapt
        .as_ref()
        .is_some_and(|j| j.state().outcome.is_none())
    {
        assert!(
            start.elapsed() < Duration::from_secs(180),
            "the adaptation took too long"
        );
        std::thread::sleep(Duration::from_millis(100));
        h.step();
    }
    let job = h.state().adapt.as_ref().unwrap().state();
    let model = job.outcome.unwrap().unwrap();
    assert_eq!(job.steps_done, 4);
    assert!(model.is_file(), "{}", model.display());
    h.step();
    h.get_by_label(USE_ADAPTED_LABEL).click();
    h.step();
    assert_eq!(h.state().settings.policy, model.display().to_string());
    assert!(h.state().adapt.is_none());

    // The review window shows what the adapted model believes about each recorded frame.
    let mut window = ReviewWindow::new(&ds.display().to_string());
    window.beliefs.model = h.state().settings.policy.clone();
    h.state_mut().review = Some(window);
    for _ in 0..3 {
        h.step();
    }
    h.get_by_label(OPEN_SET_LABEL).click();
    step_until(&mut h, "the set", |a| {
        review(a).set.is_some() && !review(a).is_busy()
    });
    h.step();
    h.get_by_label(&episode_label(0)).click();
    step_until(&mut h, "the beliefs", |a| {
        review(a).beliefs.shown.is_some() || review(a).beliefs.error.is_some()
    });
    let beliefs = &review(h.state()).beliefs;
    assert_eq!(beliefs.error, None);
    let (k, _, states) = beliefs.shown.as_ref().unwrap();
    let frames = review(h.state()).set.as_ref().unwrap().summary.episodes[0].frames;
    assert_eq!((*k, states.len() as u64), (0, frames));
    assert!(
        states
            .iter()
            .all(|s| s.is_some_and(|s| s.0.iter().all(|v| v.is_finite())))
    );
    h.step();
    h.get_by_label(pfp_gui::belief::BELIEF_MAP_LABEL);
}
