//! Opening an SO-101 arm on its serial port with its calibration (the teleop command and the
//! hardware deployment source share this).

use std::io::{BufRead as _, IsTerminal as _};
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use pfp_feetech::{ArmRole, Bus, BusConfig, Calibration, Latency, SerialTransport, So101Arm};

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

/// What to do when an arm's servos hold another calibration than the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EepromWrites {
    /// Never write: an error that says why (the app, which has no terminal to ask on).
    Refuse,
    /// Ask on the terminal; refuse where there is none.
    #[default]
    Ask,
    /// Write the file's values (`--yes`).
    Allow,
}

/// Asks `question` on the terminal; `false` where standard input is not one.
pub fn confirm(question: &str) -> anyhow::Result<bool> {
    if !std::io::stdin().is_terminal() {
        return Ok(false);
    }
    eprint!("{question} [y/N] ");
    let mut line = String::new();
    std::io::stdin().lock().read_line(&mut line)?;
    Ok(matches!(line.trim(), "y" | "Y" | "yes"))
}

/// Opens the port, checks the six motors and applies the calibration. Where the servos hold
/// other offsets or limits than the file, writing the file to them is `writes`' to decide:
/// an arm on a swapped port would otherwise get the other arm's calibration.
pub fn open_arm(
    port: &str,
    role: ArmRole,
    calibration_path: &Path,
    latency_ms: Option<u64>,
    writes: EepromWrites,
) -> anyhow::Result<So101Arm> {
    let calibration = Calibration::load(calibration_path)?;
    let transport = SerialTransport::open(port, pfp_feetech::registers::DEFAULT_BAUD)?;
    let config = BusConfig {
        latency: Latency::from_ms(latency_ms),
        ..BusConfig::default()
    };
    let mut arm = So101Arm::connect(Bus::new(Box::new(transport), config), role)
        .with_context(|| format!("{} arm on {port}", role.as_str()))?;
    let context = || format!("{} arm on {port}", role.as_str());
    let differ = arm.differing_motors(&calibration).with_context(context)?;
    let write = !differ.is_empty()
        && match writes {
            EepromWrites::Allow => true,
            EepromWrites::Refuse => false,
            EepromWrites::Ask => confirm(&format!(
                "The servos on {port} hold other offsets or limits than {} ({}). If this is \
                 the {} arm, write the file to them?",
                calibration_path.display(),
                differ.join(", "),
                role.as_str()
            ))?,
        };
    if write {
        arm.set_calibration(calibration).with_context(context)?;
    } else {
        arm.use_calibration(calibration).with_context(context)?;
    }
    Ok(arm)
}
