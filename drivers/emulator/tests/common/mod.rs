//! Shared set-up: emulated arms on ptys and calibrations that match them.
#![allow(clippy::unwrap_used, clippy::expect_used)]
#![allow(dead_code)]

use std::collections::BTreeMap;

use pfp_feetech::{ArmRole, Bus, Calibration, MOTORS, MotorCalibration, So101Arm};
use pfp_servo_emulator::{ArmKind, Emulator, EmulatorConfig, hand_script};

pub fn emulator(arm: ArmKind) -> Emulator {
    Emulator::start(EmulatorConfig::new(arm)).unwrap()
}

pub fn connect(emu: &Emulator, role: ArmRole) -> So101Arm {
    let bus = Bus::open(&emu.port(), 1_000_000).unwrap();
    So101Arm::connect(bus, role).unwrap()
}

/// The calibration a user would record on this emulated arm: mid-range reads 2047 and the
/// range is the hand script's swing.
pub fn calibration_for(arm: ArmKind) -> Calibration {
    let script = hand_script(arm);
    let mut motors = BTreeMap::new();
    for (i, m) in MOTORS.iter().enumerate() {
        let swing = script[i].amplitude as i32;
        let (range_min, range_max) = if m.name == "wrist_roll" {
            (0, 4095)
        } else {
            (2047 - swing, 2047 + swing)
        };
        let homing_offset = script[i].center as i32 - 2047;
        motors.insert(
            m.name.to_owned(),
            MotorCalibration {
                id: m.id,
                drive_mode: 0,
                homing_offset,
                range_min,
                range_max,
            },
        );
    }
    Calibration { motors }
}

pub fn calibrated(emu: &Emulator, role: ArmRole, arm: ArmKind) -> So101Arm {
    let mut a = connect(emu, role);
    a.set_calibration(calibration_for(arm)).unwrap();
    a
}
