//! Feetech STS3215 servo bus driver and the SO-101 arm built on it.
//!
//! # Packets (protocol 0, little-endian)
//! ```text
//! instruction: FF FF ID LEN INST P1..Pn CHK      LEN = n + 2
//! status:      FF FF ID LEN ERR  P1..Pn CHK      CHK = !(ID + LEN + INST|ERR + ΣP) & 0xFF
//! ```
//! Broadcast id `0xFE`. Instructions: PING 0x01, READ 0x02 (addr, len), WRITE 0x03 (addr,
//! data), REG_WRITE 0x04, ACTION 0x05 (no reply), SYNC_READ 0x82 (addr, len, ids; one status
//! per id), SYNC_WRITE 0x83 (addr, len, [id, data]…; no reply), RESET 0x0A. Status error bits:
//! 1 input voltage, 2 angle, 4 overheat, 8 over-current, 32 overload.
//!
//! # Registers (address, bytes) — see [`registers`]
//! | EEPROM (needs `Lock` = 0) | | SRAM | |
//! |---|---|---|---|
//! | Model_Number | 3, 2 (777) | Torque_Enable | 40, 1 |
//! | ID | 5, 1 | Acceleration | 41, 1 |
//! | Baud_Rate | 6, 1 (0 = 1 Mbaud) | Goal_Position | 42, 2 (sign bit 15) |
//! | Return_Delay_Time | 7, 1 (×2 µs) | Lock | 55, 1 |
//! | Min/Max_Position_Limit | 9, 2 / 11, 2 | Present_Position | 56, 2 (sign bit 15) |
//! | P/D/I_Coefficient | 21 / 22 / 23 | Present_Velocity | 58, 2 (sign bit 15) |
//! | Homing_Offset | 31, 2 (sign bit 11) | Present_Load | 60, 2 (sign bit 10) |
//! | Operating_Mode | 33, 1 (0 position) | Maximum_Acceleration | 85, 1 |
//!
//! # Units
//! Positions in ticks, 4096 per turn (0..4095), `Present_Position = actual − Homing_Offset`;
//! velocities in ticks/s. Normalized values follow LeRobot: −100..100 over the calibrated
//! range, 0..100 for the gripper, degrees from the middle of the range. The simulator model's
//! joint angles ([`So101Arm::read_model_rad`], [`joints::JointMap`]) are the one convention
//! between the real arm and the simulator: arm joints zero at mid-range, the gripper mapped
//! range end to range end.
//! Timeouts: `byte_time × (request + reply bytes + 3) + return delay × replies + slack`,
//! byte_time = 10 bits / baud, the slack fitted to the adapter at connect ([`Bus::fit_latency`]).
//!
//! # Torque safety
//! The driver, not the caller, enforces it: goals are clamped to the calibrated range, to a
//! speed limit in degrees per second from the previous goal (the first goal from the present
//! position) and to a lead over the present position ([`limits`], [`Safety::limits`]);
//! every goal is set to the present position and read back before torque goes on, and torque
//! on is refused while a joint rests outside its range; no goal is written without a
//! calibration; [`So101Arm::halt`] turns torque off or holds, as
//! configured; torque goes off on [`So101Arm::stop`] and when the arm is dropped; telemetry
//! ([`So101Arm::poll_telemetry`]) warns, limits a sustained grip and halts on heat, load,
//! supply sag or the servo's own error bits; a read that still fails after its retries is
//! returned as an error and counted in [`BusStats`], never ignored.

pub mod arm;
pub mod bus;
pub mod calibrate;
pub mod calibration;
pub mod error;
pub mod inspect;
pub mod joints;
pub mod limits;
pub mod protocol;
pub mod registers;
pub mod replay;
pub mod setup;
pub mod so101;
pub mod telemetry;
pub mod teleop;
pub mod transport;
pub mod watchdog;

pub use arm::{HaltMode, JointState, Safety, So101Arm, TelemetryPoll};
pub use bus::{AbortHandle, Bus, BusConfig, BusStats, Latency, LatencyFit};
pub use calibration::{Calibration, MotorCalibration};
pub use error::{Error, Result};
pub use joints::JointMap;
pub use limits::SpeedLimits;
pub use so101::{ArmRole, MOTORS, Motor, NormMode};
pub use telemetry::{MotorTelemetry, Thresholds, Verdict};
pub use transport::{SerialTransport, Transport};
