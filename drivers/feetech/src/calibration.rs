//! LeRobot-compatible calibration files and the normalization of positions.
//!
//! File: `{ "<motor>": { "id", "drive_mode", "homing_offset", "range_min", "range_max" } }`.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::registers::MAX_POSITION;
use crate::so101::{MOTORS, Motor, NormMode};

/// The smallest calibrated range a joint may have, ticks (8.8°): a joint the user forgot to
/// move during calibration records a range of a few ticks, and every goal would be pinned.
pub const MIN_SPAN_TICKS: i32 = 100;

/// One motor's entry, exactly LeRobot's fields.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorCalibration {
    pub id: u8,
    /// 0 normal, 1 inverted direction.
    pub drive_mode: u8,
    pub homing_offset: i32,
    pub range_min: i32,
    pub range_max: i32,
}

/// A whole arm's calibration, by motor name.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Calibration {
    pub motors: BTreeMap<String, MotorCalibration>,
}

impl Calibration {
    /// Reads and checks a file: it must be valid JSON in LeRobot's format for the SO-101.
    pub fn load(path: &Path) -> Result<Self> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| Error::Calibration {
            path: shown.clone(),
            reason: e.to_string(),
        })?;
        let calibration: Calibration =
            serde_json::from_str(&text).map_err(|e| Error::Calibration {
                path: shown.clone(),
                reason: format!("not a LeRobot calibration: {e}"),
            })?;
        calibration.validate().map_err(|e| match e {
            Error::CalibrationMismatch { reason } => Error::Calibration {
                path: shown,
                reason,
            },
            other => other,
        })?;
        Ok(calibration)
    }

    /// Writes the file (pretty JSON, LeRobot's layout), creating parent folders. The file is
    /// written whole under a temporary name, synced and renamed into place, so a crash leaves
    /// the old file or the new one; an existing file that differs is kept beside it as
    /// `<name>.bak` first.
    pub fn save(&self, path: &Path) -> Result<()> {
        let shown = path.display().to_string();
        let io = |e: std::io::Error| Error::Calibration {
            path: shown.clone(),
            reason: e.to_string(),
        };
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(io)?;
        }
        let text = serde_json::to_string_pretty(self).map_err(|e| Error::Calibration {
            path: shown.clone(),
            reason: e.to_string(),
        })?;
        let text = text + "\n";
        if let Ok(old) = std::fs::read_to_string(path)
            && old != text
        {
            std::fs::copy(path, backup_path(path)).map_err(io)?;
        }
        let tmp = path.with_extension("json.tmp");
        {
            use std::io::Write as _;
            let mut f = std::fs::File::create(&tmp).map_err(io)?;
            f.write_all(text.as_bytes()).map_err(io)?;
            f.sync_all().map_err(io)?;
        }
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// Checks that the calibration is for the six SO-101 motors and its numbers make sense.
    pub fn validate(&self) -> Result<()> {
        let mismatch = |reason: String| Err(Error::CalibrationMismatch { reason });
        for name in self.motors.keys() {
            if !MOTORS.iter().any(|m| m.name == name) {
                return mismatch(format!(
                    "unknown motor `{name}` (an SO-101 has {})",
                    motor_names()
                ));
            }
        }
        for motor in MOTORS {
            let Some(c) = self.motors.get(motor.name) else {
                return mismatch(format!("motor `{}` is missing", motor.name));
            };
            if c.id != motor.id {
                return mismatch(format!(
                    "`{}` has id {}, the SO-101 uses {}",
                    motor.name, c.id, motor.id
                ));
            }
            if c.drive_mode > 1 {
                return mismatch(format!(
                    "`{}` has drive_mode {} (0 or 1)",
                    motor.name, c.drive_mode
                ));
            }
            if c.homing_offset.abs() > 2047 {
                return mismatch(format!(
                    "`{}` homing_offset {} exceeds ±2047",
                    motor.name, c.homing_offset
                ));
            }
            if !(0..=MAX_POSITION).contains(&c.range_min)
                || !(0..=MAX_POSITION).contains(&c.range_max)
                || c.range_min >= c.range_max
            {
                return mismatch(format!(
                    "`{}` range {}..{} is not within 0..4095 with min < max",
                    motor.name, c.range_min, c.range_max
                ));
            }
            if c.range_max - c.range_min < MIN_SPAN_TICKS {
                return mismatch(format!(
                    "`{}` range {}..{} spans {} ticks, less than {MIN_SPAN_TICKS} ({:.0}°): was \
                     the joint moved through its whole range during calibration?",
                    motor.name,
                    c.range_min,
                    c.range_max,
                    c.range_max - c.range_min,
                    f64::from(MIN_SPAN_TICKS) * 360.0 / 4096.0
                ));
            }
        }
        Ok(())
    }

    /// The entry of `motor`. Valid calibrations have every SO-101 motor.
    pub fn motor(&self, motor: &Motor) -> Result<&MotorCalibration> {
        self.motors
            .get(motor.name)
            .ok_or_else(|| Error::CalibrationMismatch {
                reason: format!("motor `{}` is missing", motor.name),
            })
    }
}

/// Where [`Calibration::save`] keeps the file it replaces.
pub fn backup_path(path: &Path) -> std::path::PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".bak");
    path.with_file_name(name)
}

fn motor_names() -> String {
    MOTORS.iter().map(|m| m.name).collect::<Vec<_>>().join(", ")
}

impl MotorCalibration {
    fn span(&self) -> f64 {
        f64::from((self.range_max - self.range_min).max(1))
    }

    fn mid(&self) -> f64 {
        f64::from(self.range_min + self.range_max) / 2.0
    }

    /// Raw position ticks to LeRobot's normalized value in `mode`.
    pub fn normalize(&self, raw: i32, mode: NormMode) -> f64 {
        let inverted = self.drive_mode == 1;
        let bounded =
            f64::from(raw.clamp(self.range_min, self.range_max)) - f64::from(self.range_min);
        match mode {
            NormMode::RangeM100To100 => {
                let v = bounded / self.span() * 200.0 - 100.0;
                if inverted { -v } else { v }
            }
            NormMode::Range0To100 => {
                let v = bounded / self.span() * 100.0;
                if inverted { 100.0 - v } else { v }
            }
            NormMode::Degrees => {
                let v = (f64::from(raw) - self.mid()) * 360.0 / 4095.0;
                if inverted { -v } else { v }
            }
        }
    }

    /// A normalized value back to raw ticks, always inside the calibrated range.
    pub fn unnormalize(&self, value: f64, mode: NormMode) -> i32 {
        let inverted = self.drive_mode == 1;
        let raw = match mode {
            NormMode::RangeM100To100 => {
                let v = if inverted { -value } else { value }.clamp(-100.0, 100.0);
                (v + 100.0) / 200.0 * self.span() + f64::from(self.range_min)
            }
            NormMode::Range0To100 => {
                let v = if inverted { 100.0 - value } else { value }.clamp(0.0, 100.0);
                v / 100.0 * self.span() + f64::from(self.range_min)
            }
            NormMode::Degrees => {
                let v = if inverted { -value } else { value };
                v * 4095.0 / 360.0 + self.mid()
            }
        };
        if !raw.is_finite() {
            return self.mid().round() as i32;
        }
        (raw.round() as i32).clamp(self.range_min, self.range_max)
    }
}

#[cfg(test)]
#[path = "calibration_tests.rs"]
mod tests;
