//! The SO-101 arm's motors and the configuration LeRobot writes when it connects.

use crate::bus::Bus;
use crate::error::Result;
use crate::registers as reg;

/// LeRobot's normalization modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NormMode {
    /// `(v − min) / (max − min) × 200 − 100`, clamped to the range.
    RangeM100To100,
    /// `(v − min) / (max − min) × 100`, clamped (the gripper).
    Range0To100,
    /// `(v − mid) × 360 / 4095`, not clamped.
    Degrees,
}

/// One motor of the arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Motor {
    pub id: u8,
    pub name: &'static str,
    /// LeRobot's default mode for this joint.
    pub mode: NormMode,
}

/// The six motors, in id order.
pub const MOTORS: [Motor; 6] = [
    Motor {
        id: 1,
        name: "shoulder_pan",
        mode: NormMode::RangeM100To100,
    },
    Motor {
        id: 2,
        name: "shoulder_lift",
        mode: NormMode::RangeM100To100,
    },
    Motor {
        id: 3,
        name: "elbow_flex",
        mode: NormMode::RangeM100To100,
    },
    Motor {
        id: 4,
        name: "wrist_flex",
        mode: NormMode::RangeM100To100,
    },
    Motor {
        id: 5,
        name: "wrist_roll",
        mode: NormMode::RangeM100To100,
    },
    Motor {
        id: 6,
        name: "gripper",
        mode: NormMode::Range0To100,
    },
];

/// Ids in order, for sync reads and writes.
pub const IDS: [u8; 6] = [1, 2, 3, 4, 5, 6];

/// The joint that turns fully; calibration fixes its range to 0..4095.
pub const FULL_TURN_MOTOR: &str = "wrist_roll";

/// The motor called `name`.
pub fn motor_by_name(name: &str) -> Option<Motor> {
    MOTORS.iter().copied().find(|m| m.name == name)
}

/// Which arm: the follower is driven, the leader is moved by hand.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmRole {
    Follower,
    Leader,
}

impl ArmRole {
    pub fn as_str(self) -> &'static str {
        match self {
            ArmRole::Follower => "follower",
            ArmRole::Leader => "leader",
        }
    }
}

/// Writes an EEPROM register of `id` (the caller has set `Lock` = 0).
fn eeprom(bus: &mut Bus, id: u8, register: reg::Register, value: i32) -> Result<()> {
    bus.write_register(id, register, value)
}

/// Torque off and `Lock` = 0 on every motor: EEPROM becomes writable.
pub fn torque_off_unlocked(bus: &mut Bus) -> Result<()> {
    for id in IDS {
        bus.write_register(id, reg::TORQUE_ENABLE, 0)?;
        bus.write_register(id, reg::LOCK, 0)?;
    }
    Ok(())
}

/// What LeRobot writes at connect, with torque off: return delay 0, maximum acceleration and
/// acceleration 254, Phase bit 0x10 cleared; for a follower position mode, P 16 / I 0 / D 32
/// and the gripper's torque and current protection (its torque limit at 500 now, not only
/// after the next power cycle).
pub fn configure(bus: &mut Bus, role: ArmRole) -> Result<()> {
    torque_off_unlocked(bus)?;
    for motor in MOTORS {
        let id = motor.id;
        eeprom(bus, id, reg::RETURN_DELAY_TIME, 0)?;
        bus.write_register(id, reg::MAXIMUM_ACCELERATION, 254)?;
        bus.write_register(id, reg::ACCELERATION, 254)?;
        let phase = bus.read_register(id, reg::PHASE)?;
        if phase & 0x10 != 0 {
            eeprom(bus, id, reg::PHASE, phase & !0x10)?;
        }
        if role == ArmRole::Follower {
            eeprom(bus, id, reg::OPERATING_MODE, i32::from(reg::MODE_POSITION))?;
            eeprom(bus, id, reg::P_COEFFICIENT, 16)?;
            eeprom(bus, id, reg::I_COEFFICIENT, 0)?;
            eeprom(bus, id, reg::D_COEFFICIENT, 32)?;
            if motor.name == "gripper" {
                eeprom(bus, id, reg::MAX_TORQUE_LIMIT, 500)?;
                // The torque limit in force (SRAM) starts from the EEPROM's only at power on.
                bus.write_register(id, reg::TORQUE_LIMIT, 500)?;
                eeprom(bus, id, reg::PROTECTION_CURRENT, 250)?;
                eeprom(bus, id, reg::OVERLOAD_TORQUE, 25)?;
            }
        }
    }
    tracing::debug!(port = bus.port(), role = role.as_str(), "configured");
    Ok(())
}
