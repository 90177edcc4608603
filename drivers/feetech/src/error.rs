//! The driver's error type.

use crate::protocol::StatusErrors;

/// Everything the bus, the arm and the calibration can fail with.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    #[error("cannot open serial port {port}: {source}")]
    Open {
        port: String,
        source: serialport::Error,
    },
    #[error("serial port {port} failed (unplugged?): {source}")]
    Io {
        port: String,
        source: std::io::Error,
    },
    #[error(
        "no reply from servo {id} to {instruction} within {timeout_ms:.1} ms ({received} bytes received)"
    )]
    Timeout {
        id: u8,
        instruction: &'static str,
        timeout_ms: f64,
        received: usize,
    },
    #[error(
        "servo {id} answered after it had fallen silent: the reply cannot be matched to its request"
    )]
    Unmatched { id: u8 },
    #[error("the bus could not be brought back in step with servo {id}: late replies kept coming")]
    OutOfStep { id: u8 },
    #[error("corrupted reply from servo {id}: {reason}")]
    Corrupt { id: u8, reason: String },
    #[error("expected a reply from servo {expected}, got one from {got}")]
    WrongId { expected: u8, got: u8 },
    #[error("servo {id} sent {got} data bytes, expected {expected}")]
    WrongLength { id: u8, expected: usize, got: usize },
    #[error("servo {id} reports: {errors}")]
    Servo { id: u8, errors: StatusErrors },
    #[error("{register} = {value} does not fit (|value| <= {max})")]
    OutOfRange {
        register: &'static str,
        value: i64,
        max: u32,
    },
    #[error("servo {id} has model number {got}, expected {expected} (STS3215)")]
    WrongModel { id: u8, expected: u16, got: u16 },
    #[error(
        "no servo answered on {port} at {baud} baud: is it a servo bus, powered, at that speed?"
    )]
    NoServos { port: String, baud: u32 },
    #[error("motors missing on {port}: {missing}; found ids {found:?} (run `pfp setup-motors`)")]
    MissingMotors {
        port: String,
        missing: String,
        found: Vec<u8>,
    },
    #[error("calibration file {path}: {reason}")]
    Calibration { path: String, reason: String },
    #[error("calibration does not match the arm: {reason}")]
    CalibrationMismatch { reason: String },
    #[error(
        "the servos on {port} hold other offsets or limits than the {role} calibration file \
         ({motors}): if this is the other arm (USB ports can swap), check with `pfp check-arm`; \
         to write the file to these servos, confirm, or pass --yes"
    )]
    CalibrationDiffers {
        port: String,
        role: &'static str,
        motors: String,
    },
    #[error("the arm has no calibration: run `pfp calibrate` first")]
    NotCalibrated,
    #[error("{0}")]
    Setup(String),
    #[error(
        "{joint} rests at {position} ticks, outside its calibrated range {min}..{max}: the servo \
         would jump to the range end at torque on; move it into range by hand (torque is off), \
         or calibrate again"
    )]
    JointOutOfRange {
        joint: &'static str,
        position: i32,
        min: i32,
        max: i32,
    },
    #[error(
        "{joint}'s goal read back {got} after setting it to the present position {wanted} \
         ({attempts} attempts): torque stays off so the arm cannot jump"
    )]
    GoalNotSet {
        joint: &'static str,
        wanted: i32,
        got: i32,
        attempts: usize,
    },
    #[error("the arm was halted ({reason}): reset before it moves again")]
    Latched { reason: String },
    #[error(
        "watchdog: a cycle ran {late_ms:.0} ms late (more than the period plus the limit); the \
         loop stopped and the follower's torque went off"
    )]
    Watchdog { late_ms: f64 },
    #[error(
        "watchdog: no read of the arm succeeded for {unread_ms:.0} ms (more than the period plus \
         the limit: a servo not answering, a loose cable?); the loop stopped and the follower's \
         torque went off"
    )]
    ReadsFailing { unread_ms: f64 },
    #[error("the transaction on {port} was aborted so that the arm could be halted")]
    Aborted { port: String },
    #[error("motor protection halted the arm: {reason} (check the arm, then reset)")]
    Protection { reason: String },
    #[error(
        "the leader and the follower disagree by {degrees:.1}° at {joint} (more than {limit:.1}°): \
         check both calibrations, or start without --strict to move the follower there slowly"
    )]
    LeaderMismatch {
        joint: &'static str,
        degrees: f64,
        limit: f64,
    },
}

impl Error {
    /// Whether trying the same transaction again may succeed (lost or damaged bytes).
    pub fn is_retryable(&self) -> bool {
        matches!(
            self,
            Error::Timeout { .. }
                | Error::Corrupt { .. }
                | Error::WrongId { .. }
                | Error::WrongLength { .. }
                | Error::Unmatched { .. }
                | Error::OutOfStep { .. }
        )
    }

    /// Whether the bus itself is gone (unplugged, closed): nothing more will work on it.
    pub fn is_fatal(&self) -> bool {
        matches!(self, Error::Io { .. } | Error::Open { .. })
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
