//! What the hardware source opens: the camera, the follower and optionally the leader (each
//! arm's port and calibration file), and the safety settings every goal goes through.

use std::path::PathBuf;

use pfp_camera::CameraSpec;
use pfp_feetech::teleop::LeaderCheck;
use pfp_feetech::{HaltMode, SpeedLimits, Thresholds};

use super::PinholeCamera;
use crate::arms::EepromWrites;

/// One arm: its port and calibration file.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmConfig {
    pub port: String,
    pub calibration: PathBuf,
    /// The reply window's slack, ms (the USB adapter's latency); `None`: measured at connect.
    pub latency_ms: Option<u64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct HardwareConfig {
    pub camera: CameraSpec,
    pub follower: ArmConfig,
    /// Leader arm for teleoperation.
    pub leader: Option<ArmConfig>,
    /// What every halt does (e-stop, Stop, failures, watchdog, shutdown).
    pub halt: HaltMode,
    /// Speed, lead and per-write step limits of every goal.
    pub limits: SpeedLimits,
    /// Motor protection thresholds.
    pub thresholds: Thresholds,
    /// Read telemetry (one motor per tick, round-robin).
    pub telemetry: bool,
    /// The leader/follower check at the start of teleoperation.
    pub leader_check: LeaderCheck,
    /// The calibrated camera, for the overlay.
    pub camera_model: Option<PinholeCamera>,
    /// Whether a calibration file that differs from what the servos hold is written to them.
    pub eeprom_writes: EepromWrites,
}

impl HardwareConfig {
    /// Defaults for everything but the camera and the follower.
    pub fn new(camera: CameraSpec, follower: ArmConfig) -> Self {
        Self {
            camera,
            follower,
            leader: None,
            halt: HaltMode::default(),
            limits: SpeedLimits::default(),
            thresholds: Thresholds::default(),
            telemetry: true,
            leader_check: LeaderCheck::default(),
            camera_model: None,
            eeprom_writes: EepromWrites::default(),
        }
    }
}
