//! Reading an arm without writing to it, for a first run's checks (`pfp check-arm`): every
//! joint's position against a calibration, the offsets and limits its servos hold, its
//! supply voltage, temperature and torque state.

use crate::bus::{Bus, decode_value};
use crate::calibration::{Calibration, MotorCalibration};
use crate::error::Result;
use crate::registers as reg;
use crate::so101::{ArmRole, MOTORS};
use crate::telemetry::{self, MotorTelemetry};

/// The offsets and limits one servo holds in its EEPROM.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StoredLimits {
    pub homing_offset: i32,
    pub range_min: i32,
    pub range_max: i32,
}

impl StoredLimits {
    /// Whether a calibration entry would leave the servo as it is.
    pub fn matches(&self, c: &MotorCalibration) -> bool {
        (self.homing_offset, self.range_min, self.range_max)
            == (c.homing_offset, c.range_min, c.range_max)
    }
}

/// One joint, read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointReading {
    pub name: &'static str,
    /// Present position, ticks.
    pub position: i32,
    pub stored: StoredLimits,
    pub telemetry: Option<MotorTelemetry>,
    pub torque_on: bool,
}

/// The nominal supply of each arm of an SO-101 kit, volts: a 12 V follower, a 5 V leader.
pub fn nominal_supply_v(role: ArmRole) -> f64 {
    match role {
        ArmRole::Follower => 12.0,
        ArmRole::Leader => 5.0,
    }
}

/// Reads every joint (ids 1..6): position, EEPROM offsets and limits, telemetry, torque.
/// Nothing is written.
pub fn read_arm(bus: &mut Bus) -> Result<[JointReading; 6]> {
    let mut out = Vec::with_capacity(MOTORS.len());
    for motor in MOTORS {
        let id = motor.id;
        let stored = StoredLimits {
            homing_offset: bus.read_register(id, reg::HOMING_OFFSET)?,
            range_min: bus.read_register(id, reg::MIN_POSITION_LIMIT)?,
            range_max: bus.read_register(id, reg::MAX_POSITION_LIMIT)?,
        };
        let block = bus.read_bytes(id, telemetry::BLOCK_ADDR, telemetry::BLOCK_LEN)?;
        let position = decode_value(reg::PRESENT_POSITION, &block[..2]);
        out.push(JointReading {
            name: motor.name,
            position,
            stored,
            telemetry: MotorTelemetry::decode(&block, std::time::Instant::now()),
            torque_on: bus.read_register(id, reg::TORQUE_ENABLE)? != 0,
        });
    }
    out.try_into()
        .map_err(|_| crate::error::Error::Setup("an SO-101 has six motors".into()))
}

/// Whether every servo holds `calibration`'s offsets and limits.
pub fn holds(readings: &[JointReading; 6], calibration: &Calibration) -> bool {
    readings.iter().all(|r| {
        calibration
            .motors
            .get(r.name)
            .is_some_and(|c| r.stored.matches(c))
    })
}

/// The joints resting outside `calibration`'s range, with their position and range.
pub fn out_of_range(
    readings: &[JointReading; 6],
    calibration: &Calibration,
    slack_ticks: i32,
) -> Vec<(&'static str, i32, i32, i32)> {
    readings
        .iter()
        .filter_map(|r| {
            let c = calibration.motors.get(r.name)?;
            let outside =
                r.position < c.range_min - slack_ticks || r.position > c.range_max + slack_ticks;
            outside.then_some((r.name, r.position, c.range_min, c.range_max))
        })
        .collect()
}
