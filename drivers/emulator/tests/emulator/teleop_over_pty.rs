//! Teleoperation leader → follower over two ptys, clean, with faults, and unplugged.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use crate::common::*;
use pfp_feetech::Error;
use pfp_feetech::teleop::{CycleSample, TeleopConfig, teleoperate};
use pfp_servo_emulator::{ArmKind, Faults};

fn config(seconds: f64) -> TeleopConfig {
    TeleopConfig {
        duration: Some(Duration::from_secs_f64(seconds)),
        ..TeleopConfig::default()
    }
}

#[test]
fn the_follower_tracks_the_leader() {
    let (_leader_emu, follower_emu, mut leader, mut follower) = calibrated_pair();
    let mut errors = Vec::new();
    let report = teleoperate(
        &mut leader,
        &mut follower,
        config(3.0),
        &AtomicBool::new(false),
        |s: &CycleSample| {
            if let (true, Some(f)) = (s.t > Duration::from_secs(1), s.follower) {
                errors.push((0..6).map(|i| (f[i] - s.leader[i]).abs()).sum::<f64>() / 6.0);
            }
        },
    );
    assert!(report.error.is_none(), "{:?}", report.error);
    // Cycles of a loop that ran all along; its rate is a benchmark's to measure.
    assert!(report.cycles > 30, "{report:?}");
    assert_eq!(report.failed_cycles, 0);
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    // The leader sweeps ±100 units; a follower that stood still would be off by ~60.
    assert!(
        mean < 15.0,
        "mean tracking error {mean:.1} normalized units"
    );
    assert!(
        !follower_emu.bus().servos.iter().any(|s| s.torque_on()),
        "torque off at the end"
    );
}

#[test]
fn faults_are_counted_and_no_goal_leaves_the_range() {
    let (leader_emu, follower_emu, mut leader, mut follower) = calibrated_pair();
    let faults = Faults {
        drop: 0.05,
        corrupt: 0.01,
        seed: 42,
        ..Faults::default()
    };
    leader_emu.set_faults(faults.clone());
    follower_emu.set_faults(Faults { seed: 7, ..faults });
    let report = teleoperate(
        &mut leader,
        &mut follower,
        config(3.0),
        &AtomicBool::new(false),
        |_| {},
    );
    assert!(report.error.is_none(), "teleop stopped: {:?}", report.error);
    assert!(report.cycles > 60, "{report:?}");
    let injected: u64 = [&leader_emu, &follower_emu]
        .iter()
        .map(|e| e.stats().dropped + e.stats().corrupted)
        .sum();
    let failed = report.leader_bus.failed_attempts() + report.follower_bus.failed_attempts();
    assert!(
        injected > 0 && failed > 0,
        "injected {injected}, failed {failed}"
    );
    // Each failed attempt was caused by at least one injected fault.
    assert!(failed <= injected, "failed {failed} > injected {injected}");
    assert_eq!(report.leader_read_errors, report.leader_bus.failures);
    let goals = follower_emu.goals();
    assert!(goals.count > 0);
    assert_eq!(goals.outside_limits, 0);
    let cal = calibration_for(ArmKind::Follower);
    for (i, m) in pfp_feetech::MOTORS.iter().enumerate() {
        let c = cal.motors[m.name];
        assert!(
            goals.min[i].unwrap() >= c.range_min && goals.max[i].unwrap() <= c.range_max,
            "{}",
            m.name
        );
    }
}

#[test]
fn unplugging_the_leader_stops_the_loop_with_a_clear_error() {
    let (leader_emu, follower_emu, mut leader, mut follower) = calibrated_pair();
    let stop = AtomicBool::new(false);
    let (report, unplugged_at, start) = std::thread::scope(|s| {
        let run = s.spawn(|| {
            let start = Instant::now();
            (
                teleoperate(&mut leader, &mut follower, config(10.0), &stop, |_| {}),
                start,
            )
        });
        std::thread::sleep(Duration::from_millis(800));
        let at = Instant::now();
        leader_emu.unplug();
        let (report, start) = run.join().unwrap();
        (report, at, start)
    });
    let err = report.error.expect("the loop must stop with an error");
    assert!(matches!(err, Error::Io { .. }), "{err}");
    assert!(err.to_string().contains("unplugged"), "{err}");
    let stopped_after = (start + report.elapsed).saturating_duration_since(unplugged_at);
    assert!(
        stopped_after < Duration::from_millis(100),
        "stopped {stopped_after:?} after the unplug"
    );
    assert!(
        !follower_emu.bus().servos.iter().any(|s| s.torque_on()),
        "follower torque off"
    );
}

#[test]
fn a_servo_that_stops_answering_stops_the_loop() {
    let (leader_emu, _follower_emu, mut leader, mut follower) = calibrated_pair();
    // It dies once teleoperation runs (the start-of-teleop check reads it first).
    let dead_after = leader_emu.bus().elapsed() + Duration::from_millis(300);
    leader_emu.set_faults(Faults {
        dead: Some(3),
        dead_after,
        ..Faults::default()
    });
    let report = teleoperate(
        &mut leader,
        &mut follower,
        config(10.0),
        &AtomicBool::new(false),
        |_| {},
    );
    let err = report.error.expect("must stop");
    assert!(err.to_string().contains("servo 3"), "{err}");
    assert_eq!(
        report.failed_cycles,
        u64::from(TeleopConfig::default().max_consecutive_failures)
    );
}
