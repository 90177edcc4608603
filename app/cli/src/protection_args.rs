//! What a halt does and when motor protection acts, the same flags on every command that
//! drives the follower (`run`, `teleop`, `replay`).

use clap::Args;
use pfp_feetech::{HaltMode, Thresholds};

use pfp_deploy::arms::EepromWrites;

#[derive(Debug, Clone, Args)]
pub struct ProtectionArgs {
    /// What every halt does (emergency stop, Stop, errors, the watchdog, the end):
    /// `torque-off` (limp) or `hold` (stop where it is). A motor that motor protection halts
    /// gets torque off either way.
    #[arg(long, default_value = "torque-off")]
    pub halt: String,
    /// The watchdog halts the arm when a control tick is this late past its period, or no
    /// read of the arm has succeeded for this long past a period, ms.
    #[arg(long, default_value_t = 150)]
    pub watchdog_ms: u64,
    /// Do not read motor telemetry (no overheat/overload protection).
    #[arg(long)]
    pub no_telemetry: bool,
    /// Motor temperature that warns, °C.
    #[arg(long, default_value_t = Thresholds::default().warn_temperature_c)]
    pub warn_temp_c: f64,
    /// Motor temperature that halts the arm, °C.
    #[arg(long, default_value_t = Thresholds::default().halt_temperature_c)]
    pub halt_temp_c: f64,
    /// Gripper load (percent of full torque) that, sustained, limits the grip.
    #[arg(long, default_value_t = Thresholds::default().grip_load_pct)]
    pub grip_load_pct: f64,
    /// The follower's rated supply, volts (12 for 12 V motors; 5 for 7.4 V motors on a 5 V
    /// supply): motor protection then halts below 65 % of it. Without it the protection
    /// watches for a sag from the first reading, which cannot tell a wrong supply.
    #[arg(long)]
    pub supply_v: Option<f64>,
}

impl ProtectionArgs {
    pub fn halt_mode(&self) -> anyhow::Result<HaltMode> {
        match self.halt.as_str() {
            "torque-off" => Ok(HaltMode::TorqueOff),
            "hold" => Ok(HaltMode::Hold),
            other => anyhow::bail!("--halt {other}: use torque-off or hold"),
        }
    }

    pub fn thresholds(&self) -> anyhow::Result<Thresholds> {
        anyhow::ensure!(
            self.warn_temp_c < self.halt_temp_c,
            "--warn-temp-c must be below --halt-temp-c"
        );
        if let Some(v) = self.supply_v {
            anyhow::ensure!(
                v > 0.0 && v <= 24.0,
                "--supply-v {v}: give the arm's rated supply in volts"
            );
        }
        Ok(Thresholds {
            warn_temperature_c: self.warn_temp_c,
            halt_temperature_c: self.halt_temp_c,
            grip_load_pct: self.grip_load_pct,
            rated_supply_v: self.supply_v,
            ..Thresholds::default()
        })
    }

    pub fn watchdog(&self) -> anyhow::Result<std::time::Duration> {
        anyhow::ensure!(self.watchdog_ms > 0, "--watchdog-ms must be positive");
        Ok(std::time::Duration::from_millis(self.watchdog_ms))
    }
}

/// The confirmations of the commands that drive the follower (`run`, `teleop`, `replay`).
#[derive(Debug, Clone, Args)]
pub struct ConfirmArgs {
    /// Answer yes to every confirmation, for scripts: write a calibration file to servos that
    /// hold other offsets or limits, and (`pfp run`) start on the arm without asking.
    #[arg(long)]
    pub yes: bool,
}

impl ConfirmArgs {
    /// Whether a differing calibration file is written: asked on the terminal, or `--yes`.
    pub fn eeprom_writes(&self) -> EepromWrites {
        if self.yes {
            EepromWrites::Allow
        } else {
            EepromWrites::Ask
        }
    }
}
