//! Riding through a real bus's packet errors: a lost request costs less than one period of a
//! 30 Hz loop, a lost goal packet is made good by the next, and teleoperation at four times
//! the fault rates users see never stops, while a servo that stops answering still stops it
//! and an unplugged bus fails the next read.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use crate::common::*;
use pfp_feetech::protocol;
use pfp_feetech::registers as reg;
use pfp_feetech::teleop::{TeleopConfig, teleoperate};
use pfp_feetech::{ArmRole, Error, So101Arm};
use pfp_servo_emulator::{ArmKind, Emulator, EmulatorConfig, Faults, HARSH};

/// One period of the deployment loop (30 Hz).
const PERIOD: Duration = Duration::from_micros(33_333);

fn emulator_with(faults: Faults) -> Emulator {
    Emulator::start(EmulatorConfig {
        faults,
        ..EmulatorConfig::new(ArmKind::Follower)
    })
    .unwrap()
}

/// An emulated arm whose adapter adds `latency_ms` to every reply, connected (its reply window
/// measured) and calibrated. The emulator first: it must outlive the arm.
fn calibrated_through(latency_ms: u64, kind: ArmKind, role: ArmRole) -> (Emulator, So101Arm) {
    let emu = Emulator::start(EmulatorConfig {
        faults: Faults {
            latency_ms,
            ..Faults::default()
        },
        ..EmulatorConfig::new(kind)
    })
    .unwrap();
    let arm = calibrated(&emu, role, kind);
    (emu, arm)
}

#[test]
fn a_lost_sync_read_request_costs_less_than_one_period() {
    for latency_ms in [0u64, 4] {
        let (emu, mut arm) = calibrated_through(latency_ms, ArmKind::Follower, ArmRole::Follower);
        let mut costs = Vec::new();
        for _ in 0..7 {
            let before = arm.bus().stats();
            emu.bus().lose_next(Some(protocol::SYNC_READ), 1);
            let t0 = Instant::now();
            arm.read_state().unwrap();
            costs.push(t0.elapsed());
            let after = arm.bus().stats();
            // The lost request cost a timeout and a retry (a busy machine may add one).
            assert!(
                after.timeouts > before.timeouts,
                "{latency_ms} ms: {after:?}"
            );
            assert_eq!(after.failures, before.failures);
        }
        costs.sort_unstable();
        // The least of seven: a busy machine's scheduling only adds to what the bus costs.
        // LeRobot's fixed 50 ms slack made each cost more than 50 ms.
        let least = costs[0];
        assert!(
            least < PERIOD,
            "{latency_ms} ms adapter: a lost request cost {least:?} ({costs:?})"
        );
    }
}

#[test]
fn a_lost_goal_packet_is_made_good_by_the_next_goal() {
    let emu = emulator_with(Faults::default());
    let mut arm = calibrated(&emu, ArmRole::Follower, ArmKind::Follower);
    arm.torque_on().unwrap();
    let start = arm.read_state().unwrap().position;
    let mut first = start;
    first[0] += 40;
    emu.bus().lose_next(Some(protocol::SYNC_WRITE), 1);
    let written = arm.write_goals(first).unwrap();
    // A read after it: the emulator has handled the lost packet (it answers in order).
    arm.read_state().unwrap();
    assert_eq!(emu.stats().lost_requests, 1);
    assert_ne!(emu.bus().servos[0].get(reg::GOAL_POSITION), written[0]);
    let mut next = first;
    next[0] += 40;
    let written = arm.write_goals(next).unwrap();
    arm.read_state().unwrap();
    for (i, s) in emu.bus().servos.iter().enumerate() {
        assert_eq!(s.get(reg::GOAL_POSITION), written[i], "servo {}", s.id());
    }
    arm.stop().unwrap();
}

#[test]
fn teleoperation_at_four_times_the_typical_fault_rates_never_stops() {
    let (leader_emu, follower_emu, mut leader, mut follower) = calibrated_pair();
    let harsh: Faults = HARSH.parse().unwrap();
    leader_emu.set_faults(Faults {
        seed: 11,
        ..harsh.clone()
    });
    follower_emu.set_faults(Faults { seed: 12, ..harsh });
    let config = TeleopConfig {
        fps: 30.0,
        duration: Some(Duration::from_secs(4)),
        ..TeleopConfig::default()
    };
    let report = teleoperate(
        &mut leader,
        &mut follower,
        config,
        &AtomicBool::new(false),
        |_| {},
    );
    assert!(report.error.is_none(), "teleop stopped: {:?}", report.error);
    let lost = leader_emu.stats().lost_requests + follower_emu.stats().lost_requests;
    assert!(lost > 0, "no request was lost: {report:?}");
    assert!(report.cycles > 60, "{report:?}");
}

#[test]
fn a_servo_that_stops_answering_still_stops_teleoperation_within_300_ms() {
    for latency_ms in [16u64, 50] {
        let (_leader_emu, mut leader) =
            calibrated_through(latency_ms, ArmKind::Leader, ArmRole::Leader);
        let (follower_emu, mut follower) =
            calibrated_through(latency_ms, ArmKind::Follower, ArmRole::Follower);
        let (mut cycles, mut died) = (0u32, None);
        let config = TeleopConfig {
            fps: 30.0,
            duration: Some(Duration::from_secs(5)),
            telemetry: false,
            ..TeleopConfig::default()
        };
        let report = teleoperate(
            &mut leader,
            &mut follower,
            config,
            &AtomicBool::new(false),
            |_| {
                // Servo 2 dies once teleoperation has run ten cycles.
                cycles += 1;
                if cycles == 10 {
                    died = Some(Instant::now());
                    follower_emu.set_faults(Faults {
                        latency_ms,
                        dead: Some(2),
                        ..Faults::default()
                    });
                }
            },
        );
        let err = report.error.expect("teleoperation went on");
        assert!(
            matches!(err, Error::ReadsFailing { .. } | Error::Watchdog { .. }),
            "{latency_ms} ms: {err}"
        );
        let start = died.expect("teleoperation ran ten cycles");
        let log = follower_emu.goals();
        let off = log
            .torque
            .iter()
            .find(|t| t.at >= start && t.what.id == 1 && !t.what.on)
            .expect("servo 1 never went off");
        let after = off.at - start;
        assert!(
            after < Duration::from_millis(300),
            "{latency_ms} ms adapter: torque off {after:?} after the servo died"
        );
    }
}

#[test]
fn an_unplugged_bus_fails_the_next_read_within_300_ms_through_a_usb_adapters_latency() {
    for latency_ms in [16u64, 50] {
        let (emu, mut arm) = calibrated_through(latency_ms, ArmKind::Follower, ArmRole::Follower);
        let (failed, gone) = std::thread::scope(|s| {
            let reader = s.spawn(|| {
                loop {
                    if let Err(e) = arm.read_state() {
                        break (e, Instant::now());
                    }
                }
            });
            std::thread::sleep(Duration::from_millis(300));
            emu.unplug();
            while !emu.is_unplugged() {
                std::thread::sleep(Duration::from_millis(1));
            }
            let gone = Instant::now();
            (reader.join().unwrap(), gone)
        });
        let (err, at) = failed;
        assert!(err.is_fatal(), "{latency_ms} ms: {err}");
        let after = at.saturating_duration_since(gone);
        assert!(
            after < Duration::from_millis(300),
            "{latency_ms} ms adapter: the read failed {after:?} after the unplug"
        );
    }
}
