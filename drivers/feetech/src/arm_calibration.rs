//! The calibration an [`So101Arm`] uses: compared with the offsets and limits its motors
//! hold, then taken as it is, refused where the motors differ, or written to them.

use super::So101Arm;
use crate::calibration::Calibration;
use crate::error::{Error, Result};
use crate::joints::JointMap;
use crate::registers as reg;
use crate::so101::{self, MOTORS};

impl So101Arm {
    /// The motors whose stored offsets or limits differ from `calibration`'s.
    pub fn differing_motors(&mut self, calibration: &Calibration) -> Result<Vec<&'static str>> {
        calibration.validate()?;
        let mut differ = Vec::new();
        for motor in MOTORS {
            let c = calibration.motor(&motor)?;
            let held = [
                self.bus.read_register(motor.id, reg::HOMING_OFFSET)?,
                self.bus.read_register(motor.id, reg::MIN_POSITION_LIMIT)?,
                self.bus.read_register(motor.id, reg::MAX_POSITION_LIMIT)?,
            ];
            if held != [c.homing_offset, c.range_min, c.range_max] {
                differ.push(motor.name);
            }
        }
        Ok(differ)
    }

    /// Uses `calibration` where the motors hold its offsets and limits already; where they
    /// hold others nothing is written and [`Error::CalibrationDiffers`] names the motors (a
    /// swapped port would otherwise overwrite the other arm's calibration).
    pub fn use_calibration(&mut self, calibration: Calibration) -> Result<()> {
        let differ = self.differing_motors(&calibration)?;
        if !differ.is_empty() {
            return Err(Error::CalibrationDiffers {
                port: self.bus.port().to_owned(),
                role: self.role.as_str(),
                motors: differ.join(", "),
            });
        }
        self.joints = Some(JointMap::new(&calibration)?);
        self.calibration = Some(calibration);
        Ok(())
    }

    /// Uses `calibration`; where the motors hold other offsets or limits, writes the file's
    /// values to them (so a file is never silently ignored). Callers confirm first
    /// ([`So101Arm::use_calibration`] refuses instead).
    pub fn set_calibration(&mut self, calibration: Calibration) -> Result<()> {
        let differs = !self.differing_motors(&calibration)?.is_empty();
        if differs {
            tracing::info!(
                port = self.bus.port(),
                "writing the calibration file to the motors"
            );
            self.torque_off()?;
            so101::torque_off_unlocked(&mut self.bus)?;
            for motor in MOTORS {
                let c = calibration.motor(&motor)?;
                self.bus
                    .write_register(motor.id, reg::HOMING_OFFSET, c.homing_offset)?;
                self.bus
                    .write_register(motor.id, reg::MIN_POSITION_LIMIT, c.range_min)?;
                self.bus
                    .write_register(motor.id, reg::MAX_POSITION_LIMIT, c.range_max)?;
                self.bus.write_register(motor.id, reg::LOCK, 1)?;
            }
        }
        self.joints = Some(JointMap::new(&calibration)?);
        self.calibration = Some(calibration);
        Ok(())
    }
}
