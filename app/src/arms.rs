//! Opening an SO-101 arm on its serial port with its calibration (the teleop command and the
//! hardware deployment source share this).

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context as _;
use pfp_feetech::{ArmRole, Bus, BusConfig, Calibration, SerialTransport, So101Arm};

/// LeRobot's place for a calibration file: `kind` is e.g. `robots/so101_follower`.
pub fn default_calibration(kind: &str, id: &str) -> anyhow::Result<PathBuf> {
    let home = std::env::var_os("HOME").context("HOME is not set: pass the calibration file")?;
    Ok(Path::new(&home)
        .join(".cache/huggingface/lerobot/calibration")
        .join(kind)
        .join(format!("{id}.json")))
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
