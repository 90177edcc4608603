//! The STS3215 control table as plain constants.
//!
//! Addresses below [`EEPROM_END`] live in EEPROM: they survive a power cycle and are only
//! written while `Lock` is 0. Everything from `Torque_Enable` on is SRAM.

/// One register of the control table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Register {
    /// Name as in the Feetech manual and LeRobot.
    pub name: &'static str,
    /// Byte address.
    pub addr: u8,
    /// Size in bytes (1 or 2, little-endian).
    pub len: u8,
    /// Sign bit of a sign-magnitude register, `None` for unsigned registers.
    pub sign_bit: Option<u8>,
}

impl Register {
    const fn unsigned(name: &'static str, addr: u8, len: u8) -> Self {
        Self {
            name,
            addr,
            len,
            sign_bit: None,
        }
    }

    const fn signed(name: &'static str, addr: u8, len: u8, sign_bit: u8) -> Self {
        Self {
            name,
            addr,
            len,
            sign_bit: Some(sign_bit),
        }
    }

    /// Whether the register lives in EEPROM (written only with `Lock` = 0).
    pub const fn is_eeprom(&self) -> bool {
        self.addr < EEPROM_END
    }

    /// The largest magnitude the register holds.
    pub const fn max_magnitude(&self) -> u32 {
        match self.sign_bit {
            Some(bit) => (1u32 << bit) - 1,
            None => (1u32 << (8 * self.len as u32)) - 1,
        }
    }
}

/// First SRAM address; lower addresses are EEPROM.
pub const EEPROM_END: u8 = 40;
/// Size of the control table the emulator models (addresses 0..TABLE_SIZE).
pub const TABLE_SIZE: usize = 86;

/// Model number of the STS3215.
pub const STS3215_MODEL: u16 = 777;
/// Position ticks per turn.
pub const TICKS_PER_TURN: u32 = 4096;
/// Largest position value.
pub const MAX_POSITION: i32 = 4095;

// EEPROM
pub const FIRMWARE_MAJOR: Register = Register::unsigned("Firmware_Major_Version", 0, 1);
pub const FIRMWARE_MINOR: Register = Register::unsigned("Firmware_Minor_Version", 1, 1);
pub const MODEL_NUMBER: Register = Register::unsigned("Model_Number", 3, 2);
pub const ID: Register = Register::unsigned("ID", 5, 1);
pub const BAUD_RATE: Register = Register::unsigned("Baud_Rate", 6, 1);
pub const RETURN_DELAY_TIME: Register = Register::unsigned("Return_Delay_Time", 7, 1);
pub const RESPONSE_STATUS_LEVEL: Register = Register::unsigned("Response_Status_Level", 8, 1);
pub const MIN_POSITION_LIMIT: Register = Register::unsigned("Min_Position_Limit", 9, 2);
pub const MAX_POSITION_LIMIT: Register = Register::unsigned("Max_Position_Limit", 11, 2);
pub const MAX_TEMPERATURE_LIMIT: Register = Register::unsigned("Max_Temperature_Limit", 13, 1);
pub const MAX_VOLTAGE_LIMIT: Register = Register::unsigned("Max_Voltage_Limit", 14, 1);
pub const MIN_VOLTAGE_LIMIT: Register = Register::unsigned("Min_Voltage_Limit", 15, 1);
pub const MAX_TORQUE_LIMIT: Register = Register::unsigned("Max_Torque_Limit", 16, 2);
pub const PHASE: Register = Register::unsigned("Phase", 18, 1);
pub const P_COEFFICIENT: Register = Register::unsigned("P_Coefficient", 21, 1);
pub const D_COEFFICIENT: Register = Register::unsigned("D_Coefficient", 22, 1);
pub const I_COEFFICIENT: Register = Register::unsigned("I_Coefficient", 23, 1);
pub const PROTECTION_CURRENT: Register = Register::unsigned("Protection_Current", 28, 2);
pub const HOMING_OFFSET: Register = Register::signed("Homing_Offset", 31, 2, 11);
pub const OPERATING_MODE: Register = Register::unsigned("Operating_Mode", 33, 1);
pub const OVERLOAD_TORQUE: Register = Register::unsigned("Overload_Torque", 36, 1);

// SRAM
pub const TORQUE_ENABLE: Register = Register::unsigned("Torque_Enable", 40, 1);
pub const ACCELERATION: Register = Register::unsigned("Acceleration", 41, 1);
pub const GOAL_POSITION: Register = Register::signed("Goal_Position", 42, 2, 15);
pub const GOAL_TIME: Register = Register::unsigned("Goal_Time", 44, 2);
pub const GOAL_VELOCITY: Register = Register::signed("Goal_Velocity", 46, 2, 15);
pub const TORQUE_LIMIT: Register = Register::unsigned("Torque_Limit", 48, 2);
pub const LOCK: Register = Register::unsigned("Lock", 55, 1);
pub const PRESENT_POSITION: Register = Register::signed("Present_Position", 56, 2, 15);
pub const PRESENT_VELOCITY: Register = Register::signed("Present_Velocity", 58, 2, 15);
pub const PRESENT_LOAD: Register = Register::signed("Present_Load", 60, 2, 10);
pub const PRESENT_VOLTAGE: Register = Register::unsigned("Present_Voltage", 62, 1);
pub const PRESENT_TEMPERATURE: Register = Register::unsigned("Present_Temperature", 63, 1);
pub const STATUS: Register = Register::unsigned("Status", 65, 1);
pub const MOVING: Register = Register::unsigned("Moving", 66, 1);
/// Signed like the positions: Feetech's SDK reads bit 15 as the sign (a current flowing back
/// while the motor is driven by its load).
pub const PRESENT_CURRENT: Register = Register::signed("Present_Current", 69, 2, 15);

// Factory
pub const MAXIMUM_ACCELERATION: Register = Register::unsigned("Maximum_Acceleration", 85, 1);

/// Operating_Mode value for position control.
pub const MODE_POSITION: u8 = 0;

/// Baud rates and their `Baud_Rate` register codes, as the servo's firmware reads them
/// (Feetech's STS memory table and SDK: 5 = 76 800, 6 = 57 600, 7 = 38 400). LeRobot's own
/// table gives 57 600, 38 400 and 19 200 for those codes; this driver follows the servo.
pub const BAUD_RATES: [(u32, u8); 8] = [
    (1_000_000, 0),
    (500_000, 1),
    (250_000, 2),
    (128_000, 3),
    (115_200, 4),
    (76_800, 5),
    (57_600, 6),
    (38_400, 7),
];

/// The default (and SO-101) bus speed.
pub const DEFAULT_BAUD: u32 = 1_000_000;

/// The baud rate of a `Baud_Rate` code.
pub fn baud_from_code(code: u8) -> Option<u32> {
    BAUD_RATES.iter().find(|(_, c)| *c == code).map(|(b, _)| *b)
}

/// The `Baud_Rate` code of a baud rate.
pub fn code_from_baud(baud: u32) -> Option<u8> {
    BAUD_RATES.iter().find(|(b, _)| *b == baud).map(|(_, c)| *c)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn eeprom_and_sram_split_at_torque_enable() {
        assert!(HOMING_OFFSET.is_eeprom());
        assert!(ID.is_eeprom());
        assert!(!TORQUE_ENABLE.is_eeprom());
        assert!(!LOCK.is_eeprom());
    }

    #[test]
    fn magnitudes_follow_the_sign_bit() {
        assert_eq!(HOMING_OFFSET.max_magnitude(), 2047);
        assert_eq!(GOAL_POSITION.max_magnitude(), 32767);
        assert_eq!(PRESENT_LOAD.max_magnitude(), 1023);
        assert_eq!(ID.max_magnitude(), 255);
        assert_eq!(MIN_POSITION_LIMIT.max_magnitude(), 65535);
    }

    #[test]
    fn baud_codes_round_trip() {
        for (baud, code) in BAUD_RATES {
            assert_eq!(baud_from_code(code), Some(baud));
            assert_eq!(code_from_baud(baud), Some(code));
        }
        assert_eq!(code_from_baud(9600), None);
        // Feetech's codes, not LeRobot's (which read 5 as 57 600).
        assert_eq!(baud_from_code(5), Some(76_800));
        assert_eq!(baud_from_code(6), Some(57_600));
        assert_eq!(baud_from_code(7), Some(38_400));
        assert_eq!(code_from_baud(19_200), None);
    }
}
