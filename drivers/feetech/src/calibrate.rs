//! The calibration procedure: homing offsets from a mid-range pose, then live range recording.
//!
//! 1. [`begin`]: torque off, position mode, offsets and limits reset, then
//!    `Homing_Offset = Present_Position − 2047` so the pose the user holds reads 2047.
//! 2. [`RangeRecorder::update`] with every [`So101Arm::read_state`] while the user moves
//!    each joint through its range (wrist_roll is fixed to 0..4095).
//! 3. [`finish`]: limits written to EEPROM, the LeRobot calibration returned.

use std::collections::BTreeMap;

use crate::arm::So101Arm;
use crate::calibration::{Calibration, MotorCalibration};
use crate::error::{Error, Result};
use crate::registers::{self as reg, MAX_POSITION};
use crate::so101::{self, FULL_TURN_MOTOR, IDS, MOTORS};

/// Writes the homing offsets for the pose the arm holds now; returns them in id order.
pub fn begin(arm: &mut So101Arm) -> Result<[i32; 6]> {
    arm.torque_off()?;
    let bus = arm.bus_mut();
    so101::torque_off_unlocked(bus)?;
    for id in IDS {
        bus.write_register(id, reg::OPERATING_MODE, i32::from(reg::MODE_POSITION))?;
        bus.write_register(id, reg::HOMING_OFFSET, 0)?;
        bus.write_register(id, reg::MIN_POSITION_LIMIT, 0)?;
        bus.write_register(id, reg::MAX_POSITION_LIMIT, MAX_POSITION)?;
    }
    let present = arm.read_state()?.position;
    let mut offsets = [0; 6];
    for (i, id) in IDS.iter().enumerate() {
        // Present is 0..4095, so the offset is −2047..2048; 2048 does not fit the 11-bit
        // magnitude and is the same turn position as 2047 within one tick.
        offsets[i] = (present[i] - 2047).clamp(-2047, 2047);
        arm.bus_mut()
            .write_register(*id, reg::HOMING_OFFSET, offsets[i])?;
    }
    Ok(offsets)
}

/// Live minimum and maximum of every joint.
#[derive(Debug, Clone, Copy)]
pub struct RangeRecorder {
    pub min: [i32; 6],
    pub max: [i32; 6],
    pub samples: u64,
}

impl Default for RangeRecorder {
    fn default() -> Self {
        Self {
            min: [i32::MAX; 6],
            max: [i32::MIN; 6],
            samples: 0,
        }
    }
}

impl RangeRecorder {
    pub fn update(&mut self, position: &[i32; 6]) {
        for (i, p) in position.iter().enumerate() {
            self.min[i] = self.min[i].min(*p);
            self.max[i] = self.max[i].max(*p);
        }
        self.samples += 1;
    }
}

/// Writes the recorded ranges as position limits and returns the calibration.
pub fn finish(
    arm: &mut So101Arm,
    offsets: [i32; 6],
    ranges: &RangeRecorder,
) -> Result<Calibration> {
    let mut motors = BTreeMap::new();
    for (i, motor) in MOTORS.iter().enumerate() {
        let (range_min, range_max) = if motor.name == FULL_TURN_MOTOR {
            (0, MAX_POSITION)
        } else {
            (ranges.min[i], ranges.max[i])
        };
        if ranges.samples == 0 || range_min >= range_max {
            return Err(Error::Setup(format!(
                "{} did not move during range recording: move every joint through its whole range",
                motor.name
            )));
        }
        motors.insert(
            motor.name.to_owned(),
            MotorCalibration {
                id: motor.id,
                drive_mode: 0,
                homing_offset: offsets[i],
                range_min,
                range_max,
            },
        );
    }
    let bus = arm.bus_mut();
    for (i, id) in IDS.iter().enumerate() {
        let c = &motors[MOTORS[i].name];
        bus.write_register(*id, reg::MIN_POSITION_LIMIT, c.range_min)?;
        bus.write_register(*id, reg::MAX_POSITION_LIMIT, c.range_max)?;
        bus.write_register(*id, reg::LOCK, 1)?;
    }
    let calibration = Calibration { motors };
    arm.set_calibration(calibration.clone())?;
    Ok(calibration)
}
