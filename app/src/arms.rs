//! Opening an SO-101 arm on its serial port with its calibration (the teleop command and the
//! hardware deployment source share this).

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context as _;
use pfp_feetech::{ArmRole, Bus, BusConfig, Calibration, SerialTransport, So101Arm};

/// The calibration file given, or LeRobot's place for the role's default one
/// (`robots/so101_follower/follower.json`, `teleoperators/so101_leader/leader.json`).
pub fn calibration_file(given: Option<&Path>, role: ArmRole) -> anyhow::Result<PathBuf> {
    if let Some(path) = given {
        return Ok(path.to_path_buf());
    }
    let kind = match role {
        ArmRole::Follower => "robots/so101_follower",
        ArmRole::Leader => "teleoperators/so101_leader",
    };
    let home = std::env::var_os("HOME").context("HOME is not set: pass the calibration file")?;
    Ok(Path::new(&home)
        .join(".cache/huggingface/lerobot/calibration")
        .join(kind)
        .join(format!("{}.json", role.as_str())))
}

/// Opens the port, checks the six motors and applies the calibration.
pub fn open_arm(
    port: &str,
    role: ArmRole,
    calibration: &Path,
    latency_ms: u64,
) -> anyhow::Result<So101Arm> {
    let calibration = Calibration::load(calibration)?;
    let transport = SerialTransport::open(port, pfp_feetech::registers::DEFAULT_BAUD)?;
    let config = BusConfig {
        latency: Duration::from_millis(latency_ms),
        ..BusConfig::default()
    };
    let mut arm = So101Arm::connect(Bus::new(Box::new(transport), config), role)
        .with_context(|| format!("{} arm on {port}", role.as_str()))?;
    arm.set_calibration(calibration)
        .with_context(|| format!("{} arm on {port}", role.as_str()))?;
    Ok(arm)
}
