//! The desktop app on the hardware code path, driven headless by egui_kittest: emulated
//! follower and leader buses (pseudo-terminals), a synthetic camera, teleoperation with
//! recording (end an episode by key, re-record one, stop), then the emergency stop, after which
//! the follower's bus receives no goal.
#![allow(clippy::unwrap_used)]

use std::time::{Duration, Instant};

use eframe::egui;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;
use pfp_app::deploy::RunState;
use pfp_app::gui::{
    ESTOP_LABEL, HardwareSettings, PfpApp, RERECORD_LABEL, RecordSettings, Settings, SourceKind,
};

#[path = "common/arms.rs"]
mod arms;
#[path = "common/dataset.rs"]
mod dataset;

fn step_until(h: &mut Harness<'_, PfpApp>, what: &str, done: impl Fn(&PfpApp) -> bool) {
    let start = Instant::now();
    while !done(h.state()) {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "timed out waiting for {what}; error: {:?}",
            h.state().error()
        );
        std::thread::sleep(Duration::from_millis(20));
        h.step();
    }
}

fn discarded(app: &PfpApp) -> u64 {
    app.snapshot().recording.as_ref().map_or(0, |r| r.discarded)
}

fn recording(app: &PfpApp) -> (u64, usize) {
    app.snapshot()
        .recording
        .as_ref()
        .map_or((0, 0), |r| (r.episodes, r.frames))
}

#[test]
fn teleop_and_record_on_emulated_buses_then_the_estop_stops_the_goals() {
    let dir = tempfile::tempdir().unwrap();
    let (leader, follower, lcal, fcal) = arms::calibrated_pair(dir.path());
    let ds = dir.path().join("ds");
    let settings = Settings {
        source: SourceKind::Hardware,
        hardware: HardwareSettings {
            camera: "pattern:64x48@60".into(),
            follower_port: follower.port(),
            follower_calibration: fcal.display().to_string(),
            leader_port: leader.port(),
            leader_calibration: lcal.display().to_string(),
            episode_time_s: 60.0,
            reset_time_s: 0.0,
            ..HardwareSettings::default()
        },
        record: RecordSettings {
            dir: ds.display().to_string(),
            ..RecordSettings::default()
        },
        policy: "leader".into(),
        hz: 60.0,
        ..Settings::default()
    };
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_eframe(move |_cc| PfpApp::new(settings));
    h.get_by_label("Start").click();
    h.run_ok();
    assert_eq!(h.state().error(), None);
    step_until(&mut h, "frames of episode 1", |a| recording(a).1 >= 30);
    // The status line shows the connection.
    h.get_by_label_contains("Arm: follower");
    h.get_by_label_contains("Camera: test pattern");

    // → ends (and saves) episode 1.
    h.key_press(egui::Key::ArrowRight);
    h.run_ok();
    step_until(&mut h, "episode 1 saved", |a| recording(a).0 == 1);
    step_until(&mut h, "frames of episode 2", |a| recording(a).1 >= 20);
    // Re-record throws episode 2 away and starts it again.
    h.get_by_label(RERECORD_LABEL).click();
    h.run_ok();
    step_until(&mut h, "episode 2 thrown away", |a| discarded(a) == 1);
    assert_eq!(recording(h.state()).0, 1, "a re-recorded episode was saved");
    step_until(&mut h, "frames of episode 2", |a| recording(a).1 >= 25);
    // Stop saves what was recorded.
    h.get_by_label("Stop").click();
    h.run_ok();
    step_until(&mut h, "episode 2 saved", |a| recording(a).0 == 2);
    assert_eq!(dataset::videos_match_rows(&ds), 2);

    // Teleop again, then the emergency stop: not one more goal reaches the follower's bus.
    h.get_by_label("Start").click();
    h.run_ok();
    step_until(&mut h, "frames of episode 3", |a| recording(a).1 >= 10);
    h.get_by_label(ESTOP_LABEL).click();
    h.run_ok();
    step_until(&mut h, "the emergency stop", |a| {
        a.snapshot().state == RunState::EmergencyStopped
    });
    let goals = follower.goals().count;
    let tick = h.state().snapshot().tick;
    step_until(&mut h, "30 more control ticks", |a| {
        a.snapshot().tick >= tick + 30
    });
    assert_eq!(
        follower.goals().count,
        goals,
        "a goal was written after the e-stop"
    );
    // What was recorded before the stop is kept.
    step_until(&mut h, "episode 3 saved", |a| recording(a).0 == 3);
    assert_eq!(dataset::videos_match_rows(&ds), 3);
    assert_eq!(follower.goals().outside_limits, 0);
}
