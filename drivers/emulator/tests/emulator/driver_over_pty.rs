//! The real driver over a real pseudo-terminal against the emulator.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common;

use std::time::Duration;

use crate::common::*;
use pfp_feetech::registers as reg;
use pfp_feetech::setup::{SetupOutcome, setup_motor};
use pfp_feetech::{ArmRole, Bus, Error, calibrate, so101};
use pfp_servo_emulator::{ArmKind, Emulator, EmulatorConfig, Faults};

#[test]
fn scan_finds_six_sts3215() {
    let emu = emulator(ArmKind::Follower);
    let mut bus = Bus::open(&emu.port(), 1_000_000).unwrap();
    assert_eq!(bus.broadcast_ping().unwrap(), vec![1, 2, 3, 4, 5, 6]);
    for id in 1..=6 {
        assert_eq!(bus.read_register(id, reg::MODEL_NUMBER).unwrap(), 777);
    }
    assert_eq!(bus.stats().failed_attempts(), 0);
}

#[test]
fn connect_writes_lerobots_configuration() {
    let emu = emulator(ArmKind::Follower);
    let arm = connect(&emu, ArmRole::Follower);
    drop(arm);
    let bus = emu.bus();
    for s in &bus.servos {
        assert_eq!(s.get(reg::RETURN_DELAY_TIME), 0);
        assert_eq!(s.get(reg::ACCELERATION), 254);
        assert_eq!(s.get(reg::MAXIMUM_ACCELERATION), 254);
        assert_eq!(s.get(reg::PHASE) & 0x10, 0);
        assert_eq!(
            (
                s.get(reg::P_COEFFICIENT),
                s.get(reg::I_COEFFICIENT),
                s.get(reg::D_COEFFICIENT)
            ),
            (16, 0, 32)
        );
    }
    assert_eq!(bus.servos[5].get(reg::MAX_TORQUE_LIMIT), 500);
    assert_eq!(bus.servos[5].get(reg::PROTECTION_CURRENT), 250);
    assert_eq!(bus.servos[5].get(reg::OVERLOAD_TORQUE), 25);
}

#[test]
fn calibration_procedure_records_offsets_and_ranges() {
    let mut config = EmulatorConfig::new(ArmKind::Leader);
    config.hand_motion = true;
    let emu = Emulator::start(config).unwrap();
    let mut arm = connect(&emu, ArmRole::Leader);
    let offsets = calibrate::begin(&mut arm).unwrap();
    let start = std::time::Instant::now();
    let mut ranges = calibrate::RangeRecorder::default();
    while start.elapsed() < Duration::from_millis(2300) {
        ranges.update(&arm.read_state().unwrap().position);
    }
    let cal = calibrate::finish(&mut arm, offsets, &ranges).unwrap();
    cal.validate().unwrap();
    let pan = cal.motors["shoulder_pan"];
    // The hand swings ±900 ticks around the pose held at `begin` (within a few ticks).
    assert!(
        (1700..=1900).contains(&(pan.range_max - pan.range_min)),
        "{pan:?}"
    );
    assert_eq!(
        (
            cal.motors["wrist_roll"].range_min,
            cal.motors["wrist_roll"].range_max
        ),
        (0, 4095)
    );
    let bus = emu.bus();
    assert_eq!(bus.servos[0].get(reg::HOMING_OFFSET), pan.homing_offset);
    assert_eq!(bus.servos[0].get(reg::MIN_POSITION_LIMIT), pan.range_min);
    assert_eq!(bus.servos[0].get(reg::LOCK), 1);
}

#[test]
fn a_joint_that_never_moved_fails_calibration() {
    let emu = emulator(ArmKind::Follower);
    let mut arm = connect(&emu, ArmRole::Follower);
    let offsets = calibrate::begin(&mut arm).unwrap();
    let mut ranges = calibrate::RangeRecorder::default();
    ranges.update(&arm.read_state().unwrap().position);
    let err = calibrate::finish(&mut arm, offsets, &ranges).unwrap_err();
    assert!(
        err.to_string().contains("shoulder_pan did not move"),
        "{err}"
    );
}

#[test]
fn torque_on_holds_and_goes_off_on_stop_and_on_drop() {
    let emu = emulator(ArmKind::Follower);
    let mut arm = calibrated(&emu, ArmRole::Follower, ArmKind::Follower);
    arm.torque_on().unwrap();
    assert!(
        emu.bus()
            .servos
            .iter()
            .all(|s| s.torque_on() && s.get(reg::LOCK) == 1)
    );
    arm.stop().unwrap();
    assert!(
        emu.bus()
            .servos
            .iter()
            .all(|s| !s.torque_on() && s.get(reg::LOCK) == 0)
    );
    arm.torque_on().unwrap();
    drop(arm);
    assert!(emu.bus().servos.iter().all(|s| !s.torque_on()));
}

#[test]
fn sync_write_moves_the_arm_within_range_and_step() {
    let emu = emulator(ArmKind::Follower);
    let mut arm = calibrated(&emu, ArmRole::Follower, ArmKind::Follower);
    arm.torque_on().unwrap();
    // Far outside the range: each write is clamped to the range and to the speed limit
    // (180 °/s: about 41 ticks per 20 ms), so the goals reach the range end within ~50
    // writes (the wrist roll's 2048 ticks).
    let mut written = [0; 6];
    for _ in 0..70 {
        written = arm.write_goals([4095; 6]).unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    let cal = common::calibration_for(ArmKind::Follower);
    for (i, m) in pfp_feetech::MOTORS.iter().enumerate() {
        assert_eq!(written[i], cal.motors[m.name].range_max, "{}", m.name);
    }
    std::thread::sleep(Duration::from_millis(300));
    let state = arm.read_state().unwrap();
    assert_eq!(state.position, written);
    let goals = emu.goals();
    assert_eq!(goals.outside_limits, 0);
    let pan = goals.goals_of(1);
    assert_eq!(
        pan[0].what, 2047,
        "torque on first makes the goal the present position"
    );
    // The first goal is one speed-limited step from the present position: at most what
    // 100 ms at 180 °/s gives (204 ticks), however long ago torque went on.
    assert!(
        (2048..=2047 + 204).contains(&pan[1].what),
        "the first goal is one step from the present position: {}",
        pan[1].what
    );
}

#[test]
fn goals_need_a_calibration() {
    let emu = emulator(ArmKind::Follower);
    let mut arm = connect(&emu, ArmRole::Follower);
    assert!(matches!(
        arm.write_goals([2047; 6]),
        Err(Error::NotCalibrated)
    ));
}

#[test]
fn a_port_where_nothing_answers_is_not_a_servo_bus() {
    let mut config = EmulatorConfig::new(ArmKind::Follower);
    config.faults = Faults {
        drop: 1.0,
        ..Faults::default()
    };
    let emu = Emulator::start(config).unwrap();
    let bus = Bus::open(&emu.port(), 1_000_000).unwrap();
    let err = pfp_feetech::So101Arm::connect(bus, ArmRole::Follower).unwrap_err();
    assert!(matches!(err, Error::NoServos { .. }), "{err}");
}

#[test]
fn a_missing_motor_is_named() {
    let emu = emulator(ArmKind::Follower);
    emu.set_faults(Faults {
        dead: Some(4),
        ..Faults::default()
    });
    let bus = Bus::open(&emu.port(), 1_000_000).unwrap();
    let err = pfp_feetech::So101Arm::connect(bus, ArmRole::Follower).unwrap_err();
    assert!(err.to_string().contains("wrist_flex (id 4)"), "{err}");
}

#[test]
fn setup_assigns_the_id_and_can_be_resumed() {
    let emu = emulator(ArmKind::FactoryServo);
    let gripper = so101::motor_by_name("gripper").unwrap();
    let port = emu.port();
    assert_eq!(
        setup_motor(&port, gripper).unwrap(),
        SetupOutcome::Assigned {
            from_id: 1,
            from_baud: 1_000_000
        }
    );
    assert_eq!(emu.bus().servos[0].id(), 6);
    assert_eq!(emu.bus().servos[0].get(reg::LOCK), 1);
    assert_eq!(
        setup_motor(&port, gripper).unwrap(),
        SetupOutcome::AlreadySet
    );
}
