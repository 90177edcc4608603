//! Shared set-up: emulated arms on ptys and calibrations that match them.
#![allow(clippy::unwrap_used, clippy::expect_used)]
#![allow(dead_code)]

use pfp_feetech::{ArmRole, Bus, Calibration, So101Arm};
use pfp_servo_emulator::{ArmKind, Emulator, EmulatorConfig, matching_calibration};

pub fn emulator(arm: ArmKind) -> Emulator {
    Emulator::start(EmulatorConfig::new(arm)).unwrap()
}

pub fn connect(emu: &Emulator, role: ArmRole) -> So101Arm {
    let bus = Bus::open(&emu.port(), 1_000_000).unwrap();
    So101Arm::connect(bus, role).unwrap()
}

/// The calibration a user would record on this emulated arm.
pub fn calibration_for(arm: ArmKind) -> Calibration {
    matching_calibration(arm)
}

pub fn calibrated(emu: &Emulator, role: ArmRole, arm: ArmKind) -> So101Arm {
    let mut a = connect(emu, role);
    a.set_calibration(calibration_for(arm)).unwrap();
    a
}

/// Opens the gripper (the other joints at `goals`) until its limited grip is released: the
/// goal opens at the speed limit, and past half open the limit goes.
pub fn open_until_released(arm: &mut So101Arm, mut goals: [i32; 6]) {
    goals[5] = 2500;
    let start = std::time::Instant::now();
    while arm.is_grip_limited() && start.elapsed() < std::time::Duration::from_secs(2) {
        arm.write_goals(goals).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert!(!arm.is_grip_limited(), "the grip was never released");
}

/// An emulated leader and follower, each connected and calibrated (the emulators first: they
/// must outlive the arms).
pub fn calibrated_pair() -> (Emulator, Emulator, So101Arm, So101Arm) {
    let (leader_emu, follower_emu) = (emulator(ArmKind::Leader), emulator(ArmKind::Follower));
    let leader = calibrated(&leader_emu, ArmRole::Leader, ArmKind::Leader);
    let follower = calibrated(&follower_emu, ArmRole::Follower, ArmKind::Follower);
    (leader_emu, follower_emu, leader, follower)
}
