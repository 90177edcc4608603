//! A virtual SO-101 arm: six emulated STS3215 servos served on a pseudo-terminal, so the real
//! driver opens it like a USB serial port.
//!
//! - Control tables as on the servo: EEPROM (below address 40) is written only with
//!   `Lock` = 0, model number 777, `Present_Position = actual − Homing_Offset`, goals clamped
//!   to the position limits.
//! - With torque on a shaft moves toward its goal at ~3400 ticks/s; with torque off it stays
//!   put, or follows a scripted hand motion (a leader arm being moved).
//! - The wire is modelled: a reply is sent when its last byte would have arrived, counting the
//!   request's bytes, each reply's bytes at the servo's baud rate and its return delay.
//! - Telemetry: load from the position error, temperature rising with load and falling at
//!   rest, the servo's own overheat and overload cut-outs (status bits, torque off), current,
//!   and the supply voltage sagging with the total load (see `servo.rs`).
//! - Torque on keeps the goal a servo last held, as real servos do.
//! - Faults ([`Faults`]): dropped, corrupted and late replies, a servo that stops answering,
//!   the whole bus unplugged, a stalled shaft, a motor running hot.
//! - [`GoalLog`] keeps every goal and torque change with its arrival time, for tests.
//!
//! The line speed the client opens the port with is not checked: the servos answer at any.

mod bus;
mod faults;
mod pty;
mod server;
mod servo;

pub use bus::{EmulatorStats, GoalLog, LOG_RECENT, Reply, Timed, TorqueChange, VirtualBus};
pub use faults::{Dice, Faults, FaultsError, HARSH, TYPICAL};
pub use server::{
    ArmKind, Emulator, EmulatorConfig, EmulatorError, arm_servos, hand_script, matching_calibration,
};
pub use servo::{HandMotion, MAX_SPEED_TICKS_PER_S, ReceivedGoal, Servo};
