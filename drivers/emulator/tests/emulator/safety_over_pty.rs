//! The driver's safety over a pty: goal = present before torque on, halts, telemetry and the
//! motor protection (a sustained grip limited, a hot motor warned about then halted), and the
//! leader/follower check at the start of teleoperation.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use crate::common::*;
use pfp_feetech::registers as reg;
use pfp_feetech::teleop::{LeaderCheck, TeleopConfig, teleoperate};
use pfp_feetech::{ArmRole, Error, HaltMode, Safety, So101Arm, Verdict};
use pfp_servo_emulator::{ArmKind, Emulator, EmulatorConfig, Faults};

fn with_faults(arm: ArmKind, faults: Faults) -> Emulator {
    Emulator::start(EmulatorConfig {
        faults,
        ..EmulatorConfig::new(arm)
    })
    .unwrap()
}

/// Polls telemetry every 20 ms until `want` says yes (or 8 s pass); returns every verdict.
fn poll_until(arm: &mut So101Arm, want: impl Fn(&Verdict) -> bool) -> Vec<Verdict> {
    let start = Instant::now();
    let mut seen = Vec::new();
    while start.elapsed() < Duration::from_secs(8) {
        let poll = arm.poll_telemetry().unwrap();
        let hit = want(&poll.verdict);
        seen.push(poll.verdict);
        if hit {
            return seen;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("timed out; verdicts: {seen:?}");
}

#[test]
fn a_stale_goal_in_the_servos_never_moves_the_arm_at_torque_on() {
    let emu = emulator(ArmKind::Follower);
    let mut arm = calibrated(&emu, ArmRole::Follower, ArmKind::Follower);
    let before = arm.read_state().unwrap().position;
    for s in &mut emu.bus().servos {
        // What an earlier run left behind: a goal far from where the arm is now.
        s.write(reg::GOAL_POSITION.addr, &2600u16.to_le_bytes());
    }
    arm.torque_on().unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let after = arm.read_state().unwrap().position;
    for i in 0..6 {
        assert!(
            (after[i] - before[i]).abs() <= 2,
            "motor {i}: {before:?} -> {after:?}"
        );
    }
    assert!(emu.bus().servos.iter().all(|s| s.torque_on()));
}

#[test]
fn hold_keeps_torque_with_the_goal_at_the_present_position() {
    let emu = emulator(ArmKind::Follower);
    let mut arm = calibrated(&emu, ArmRole::Follower, ArmKind::Follower);
    arm.set_safety(Safety {
        halt: HaltMode::Hold,
        ..Safety::default()
    });
    arm.torque_on().unwrap();
    for _ in 0..4 {
        arm.write_goals([2400; 6]).unwrap();
    }
    arm.halt().unwrap();
    std::thread::sleep(Duration::from_millis(200));
    let mut bus = emu.bus();
    bus.advance(Instant::now());
    assert!(
        bus.servos.iter().all(|s| s.torque_on()),
        "hold keeps torque"
    );
    for s in &bus.servos {
        let (goal, present) = (s.get(reg::GOAL_POSITION), s.get(reg::PRESENT_POSITION));
        assert!(
            (goal - present).abs() <= 2,
            "servo {}: goal {goal}, present {present}",
            s.id()
        );
    }
}

#[test]
fn telemetry_reads_every_motor_round_robin() {
    let emu = emulator(ArmKind::Follower);
    let mut arm = calibrated(&emu, ArmRole::Follower, ArmKind::Follower);
    let motors: Vec<usize> = (0..7)
        .map(|_| arm.poll_telemetry().unwrap().motor)
        .collect();
    assert_eq!(motors, vec![0, 1, 2, 3, 4, 5, 0]);
    for t in arm.telemetry() {
        let t = t.expect("every motor was read");
        assert!((t.temperature_c - 30.0).abs() < 1.5, "{t:?}");
        assert!((t.voltage_v - 12.0).abs() < 0.2, "{t:?}");
        assert_eq!(t.status, 0);
    }
}

#[test]
fn a_sustained_grip_is_limited_before_the_servo_overloads_and_released_on_open() {
    let emu = with_faults(
        ArmKind::Follower,
        Faults {
            stall: Some(6),
            ..Faults::default()
        },
    );
    let mut arm = calibrated(&emu, ArmRole::Follower, ArmKind::Follower);
    arm.torque_on().unwrap();
    let mut goals = arm.read_state().unwrap().position;
    goals[5] = 1547; // the gripper's closed end: it closes on an object and stalls
    let start = Instant::now();
    let mut limited = false;
    while start.elapsed() < Duration::from_secs(6) && !limited {
        arm.write_goals(goals).unwrap();
        let poll = arm.poll_telemetry().unwrap();
        limited = matches!(poll.verdict, Verdict::LimitGrip(_));
        assert!(!matches!(poll.verdict, Verdict::Halt(_)), "{poll:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(limited, "the grip was never limited");
    assert!(arm.is_grip_limited());
    std::thread::sleep(Duration::from_millis(2500));
    arm.write_goals(goals).unwrap();
    {
        // The emulator moves its servos when a request arrives: bring it up to now.
        let mut bus = emu.bus();
        bus.advance(Instant::now());
        let gripper = &bus.servos[5];
        assert_eq!(gripper.get(reg::TORQUE_LIMIT), 150);
        assert!(gripper.load().abs() <= 0.151, "load {}", gripper.load());
        assert_eq!(
            gripper.status(),
            0,
            "the servo's own overload cut-out never tripped"
        );
        assert!(gripper.torque_on());
    }
    open_until_released(&mut arm, goals);
    // The limit from before the grip (the gripper's 500), never the servo's full 1000.
    assert_eq!(emu.bus().servos[5].get(reg::TORQUE_LIMIT), 500);
}

#[test]
fn a_hot_motor_warns_then_halts_and_goals_are_refused_until_cleared() {
    let emu = with_faults(
        ArmKind::Follower,
        Faults {
            hot: Some(3),
            hot_rate: 20.0,
            ..Faults::default()
        },
    );
    let mut arm = calibrated(&emu, ArmRole::Follower, ArmKind::Follower);
    arm.torque_on().unwrap();
    let seen = poll_until(&mut arm, |v| matches!(v, Verdict::Halt(_)));
    assert!(
        seen.iter()
            .any(|v| matches!(v, Verdict::Warn(w) if w.contains("elbow_flex"))),
        "a warning came first: {seen:?}"
    );
    assert!(arm.protection().unwrap().contains("elbow_flex"));
    assert!(
        emu.bus().servos.iter().all(|s| !s.torque_on()),
        "halted: torque off"
    );
    assert!(matches!(
        arm.write_goals([2047; 6]),
        Err(Error::Protection { .. })
    ));
    assert!(matches!(arm.torque_on(), Err(Error::Protection { .. })));
    let t = emu.bus().servos[2].temperature_c();
    assert!(t < 70.0, "halted before the servo's own cut-out: {t:.1} °C");
    arm.clear_protection();
    arm.torque_on().unwrap();
}

#[test]
fn a_leader_that_disagrees_is_refused_with_strict_and_approached_slowly_without() {
    // A leader standing still: its elbow stays 400 ticks from the follower's, so the approach
    // (10 ticks a cycle) has not caught up within the run (a leader swept by hand could pass
    // the follower's pose early, after which the elbow follows at the speed limit).
    let leader_emu = Emulator::start(EmulatorConfig {
        hand_motion: false,
        ..EmulatorConfig::new(ArmKind::Leader)
    })
    .unwrap();
    let follower_emu = emulator(ArmKind::Follower);
    let mut leader = calibrated(&leader_emu, ArmRole::Leader, ArmKind::Leader);
    // The follower's calibration puts the elbow 400 ticks (35°) away from the leader's.
    let mut cal = calibration_for(ArmKind::Follower);
    cal.motors.get_mut("elbow_flex").unwrap().homing_offset += 400;
    let mut follower = connect(&follower_emu, ArmRole::Follower);
    follower.set_calibration(cal).unwrap();
    let strict = TeleopConfig {
        duration: Some(Duration::from_millis(500)),
        check: LeaderCheck {
            strict: true,
            ..LeaderCheck::default()
        },
        ..TeleopConfig::default()
    };
    let stop = AtomicBool::new(false);
    let report = teleoperate(&mut leader, &mut follower, strict, &stop, |_| {});
    assert!(
        matches!(
            report.error,
            Some(Error::LeaderMismatch {
                joint: "elbow_flex",
                ..
            })
        ),
        "{:?}",
        report.error
    );
    assert_eq!(report.cycles, 0);
    assert_eq!(follower_emu.goals().count, 0, "no goal was sent");
    // 300 ms at 60 Hz: 18 cycles, 180 ticks of the 286 to within the 10° limit.
    let slow = TeleopConfig {
        duration: Some(Duration::from_millis(300)),
        ..strict
    };
    let slow = TeleopConfig {
        check: LeaderCheck::default(),
        ..slow
    };
    let mut steps = Vec::new();
    let report = teleoperate(&mut leader, &mut follower, slow, &stop, |s| {
        steps.push(s.goals[2]);
    });
    assert!(report.error.is_none(), "{:?}", report.error);
    assert!(report.approached);
    let largest = steps.windows(2).map(|w| (w[1] - w[0]).abs()).max().unwrap();
    assert!(
        largest <= 10,
        "the elbow approached slowly: largest step {largest}"
    );
}
