//! The one joint convention between a calibrated real SO-101 and the simulator's model
//! (`so101_new_calib.xml`), for all six joints and in both directions.
//!
//! * Arm joints (shoulder_pan .. wrist_roll): model radians are LeRobot's degrees mode in
//!   radians: zero at the middle of the calibrated range, `2π / 4095` per tick (LeRobot's
//!   resolution), the sign flipped where `drive_mode` = 1. A goal is clamped to the model's
//!   joint range first, then (by the driver) to the calibrated range.
//! * Gripper: range-based. The closed end of the calibrated range (`range_min`, LeRobot's
//!   0 %) is the model's lower limit (−10°), the open end (`range_max`, 100 %) its upper
//!   limit (100°), linear in between (`drive_mode` = 1 swaps the ends).
//! * Velocities use the same scale and sign as positions.
//!
//! The model's joint ranges are the model's: [`pfp_api::MODEL_RANGES_RAD`].

use pfp_api::MODEL_RANGES_RAD;

use crate::calibration::{Calibration, MotorCalibration};
use crate::error::Result;
use crate::so101::{MOTORS, NormMode};

/// Index of the gripper in motor order.
pub const GRIPPER: usize = 5;

/// Radians per tick of the arm joints: LeRobot's degrees mode, 360° per 4095 ticks.
pub const ARM_RAD_PER_TICK: f64 = std::f64::consts::TAU / 4095.0;

/// The mapping of one arm's calibration onto the model's joints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointMap {
    motors: [MotorCalibration; 6],
}

impl JointMap {
    /// The map of a (validated) calibration.
    pub fn new(calibration: &Calibration) -> Result<Self> {
        let mut motors = [MotorCalibration {
            id: 0,
            drive_mode: 0,
            homing_offset: 0,
            range_min: 0,
            range_max: 1,
        }; 6];
        for (m, motor) in motors.iter_mut().zip(MOTORS.iter()) {
            *m = *calibration.motor(motor)?;
        }
        Ok(Self { motors })
    }

    fn sign(&self, joint: usize) -> f64 {
        if self.motors[joint].drive_mode == 1 {
            -1.0
        } else {
            1.0
        }
    }

    /// Model radians per tick of `joint` (positive; the sign comes from the drive mode).
    pub fn rad_per_tick(&self, joint: usize) -> f64 {
        if joint == GRIPPER {
            let c = &self.motors[joint];
            let [lo, hi] = MODEL_RANGES_RAD[joint];
            (hi - lo) / f64::from((c.range_max - c.range_min).max(1))
        } else {
            ARM_RAD_PER_TICK
        }
    }

    /// Present position ticks of `joint` to the model's joint angle, radians.
    pub fn to_model_rad(&self, joint: usize, ticks: i32) -> f64 {
        let c = &self.motors[joint];
        if joint == GRIPPER {
            let fraction = c.normalize(ticks, NormMode::Range0To100) / 100.0;
            let [lo, hi] = MODEL_RANGES_RAD[joint];
            lo + fraction * (hi - lo)
        } else {
            c.normalize(ticks, NormMode::Degrees).to_radians()
        }
    }

    /// A model joint angle to goal ticks: clamped to the model's range, then to the calibrated
    /// range.
    pub fn from_model_rad(&self, joint: usize, rad: f64) -> i32 {
        let c = &self.motors[joint];
        let [lo, hi] = MODEL_RANGES_RAD[joint];
        let rad = if rad.is_nan() { 0.5 * (lo + hi) } else { rad };
        let rad = rad.clamp(lo, hi);
        if joint == GRIPPER {
            c.unnormalize((rad - lo) / (hi - lo) * 100.0, NormMode::Range0To100)
        } else {
            c.unnormalize(rad.to_degrees(), NormMode::Degrees)
        }
    }

    /// Present velocity, ticks/s, to the model's joint velocity, rad/s.
    pub fn velocity_rad_s(&self, joint: usize, ticks_per_s: i32) -> f64 {
        self.sign(joint) * f64::from(ticks_per_s) * self.rad_per_tick(joint)
    }

    /// All six positions.
    pub fn positions_rad(&self, ticks: [i32; 6]) -> [f64; 6] {
        std::array::from_fn(|j| self.to_model_rad(j, ticks[j]))
    }

    /// All six velocities.
    pub fn velocities_rad_s(&self, ticks_per_s: [i32; 6]) -> [f64; 6] {
        std::array::from_fn(|j| self.velocity_rad_s(j, ticks_per_s[j]))
    }

    /// All six goals.
    pub fn goal_ticks(&self, rad: [f64; 6]) -> [i32; 6] {
        std::array::from_fn(|j| self.from_model_rad(j, rad[j]))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn map(drive_mode: u8) -> JointMap {
        let mut motors = std::collections::BTreeMap::new();
        for m in MOTORS {
            let (min, max) = if m.name == "wrist_roll" {
                (0, 4095)
            } else {
                (900, 3200)
            };
            motors.insert(
                m.name.to_string(),
                MotorCalibration {
                    id: m.id,
                    drive_mode,
                    homing_offset: 0,
                    range_min: min,
                    range_max: max,
                },
            );
        }
        JointMap::new(&Calibration { motors }).unwrap()
    }

    #[test]
    fn the_gripper_maps_its_calibrated_ends_onto_the_models_range() {
        let m = map(0);
        let [lo, hi] = MODEL_RANGES_RAD[GRIPPER];
        assert!((m.to_model_rad(GRIPPER, 900) - lo).abs() < 1e-12);
        assert!((m.to_model_rad(GRIPPER, 3200) - hi).abs() < 1e-12);
        assert_eq!(m.from_model_rad(GRIPPER, lo), 900);
        assert_eq!(m.from_model_rad(GRIPPER, hi), 3200);
        assert_eq!(m.from_model_rad(GRIPPER, 10.0), 3200);
        let inverted = map(1);
        assert!((inverted.to_model_rad(GRIPPER, 900) - hi).abs() < 1e-12);
        assert_eq!(inverted.from_model_rad(GRIPPER, lo), 3200);
    }

    #[test]
    fn arm_joints_are_zero_mid_range_and_round_trip_within_a_tick() {
        for mode in [0, 1] {
            let m = map(mode);
            for j in 0..GRIPPER {
                assert_eq!(m.from_model_rad(j, 0.0), if j == 4 { 2048 } else { 2050 });
                for ticks in [1000, 1500, 2050, 3100] {
                    let back = m.from_model_rad(j, m.to_model_rad(j, ticks));
                    assert!((back - ticks).abs() <= 1, "joint {j} {ticks} -> {back}");
                }
                let v = m.velocity_rad_s(j, 4095);
                let expect = if mode == 1 { -1.0 } else { 1.0 } * std::f64::consts::TAU;
                assert!((v - expect).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn goals_outside_the_model_range_are_clamped_to_it() {
        let m = map(0);
        let [_, hi] = MODEL_RANGES_RAD[0];
        assert_eq!(m.from_model_rad(0, 3.0), m.from_model_rad(0, hi));
        assert_eq!(m.from_model_rad(0, f64::NAN), m.from_model_rad(0, 0.0));
    }
}
