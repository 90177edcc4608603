//! The units of the arm joints in a LeRobot checkpoint or data set, read from it, never
//! guessed.
//!
//! LeRobot's SO-101 follower and leader normalise each arm joint with `MotorNormMode`:
//! `DEGREES` (`use_degrees=True`, the default from 0.4) or `RANGE_M100_100` (the default up to
//! 0.3.x, still available): `(clamp(v, min, max) − min) / (max − min) × 200 − 100` over the
//! calibrated range. The feature names (`shoulder_pan.pos`, …) are the same in both, so a
//! checkpoint's names cannot tell them apart; its statistics can, where they are clear:
//!
//! - a file this project wrote says so (`pfp_units.json` beside the checkpoint's files, or in
//!   a data set's `meta/`);
//! - an arm joint beyond ±100 cannot be in range units: degrees;
//! - range units are clamped at ±100, so a set whose arm joints all stay within ±100 and where
//!   three or more reach ±100 (to within 1) is in range units;
//! - anything else is ambiguous, and an error that names `--units`.
//!
//! Between the two, on a calibrated arm whose model angle is zero at mid-range (the driver's
//! `JointMap`): `norm = angle / half_span × 100`, `half_span` being half the calibrated range
//! as a model angle. That is exactly LeRobot's `_normalize` / `_unnormalize`.

use std::path::Path;

use anyhow::Context as _;
use pfp_api::ARM_JOINTS;

/// The marker file this project writes beside what it trains or records.
pub const MARKER_FILE: &str = pfp_act::UNITS_FILE;

/// What the user asked (`--units`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum UnitsFlag {
    /// Read them from the checkpoint or data set; ambiguous is an error.
    #[default]
    Auto,
    /// LeRobot's `DEGREES` (`use_degrees=True`).
    Degrees,
    /// LeRobot's `RANGE_M100_100` (`use_degrees=False`, the default before 0.4).
    #[value(name = "range_m100_100")]
    RangeM100,
}

/// The arm joints' units, resolved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmUnits {
    Degrees,
    RangeM100,
}

impl ArmUnits {
    pub fn name(self) -> &'static str {
        match self {
            ArmUnits::Degrees => "degrees",
            ArmUnits::RangeM100 => "range_m100_100",
        }
    }

    /// A model angle (radians, zero at mid-range) in these units, given half the joint's
    /// calibrated range as a model angle.
    pub fn from_rad(self, rad: f64, half_span_rad: f64) -> f64 {
        match self {
            ArmUnits::Degrees => rad.to_degrees(),
            ArmUnits::RangeM100 => (rad / half_span_rad * 100.0).clamp(-100.0, 100.0),
        }
    }

    /// A value in these units back to a model angle, radians.
    pub fn to_rad(self, value: f64, half_span_rad: f64) -> f64 {
        match self {
            ArmUnits::Degrees => value.to_radians(),
            ArmUnits::RangeM100 => value.clamp(-100.0, 100.0) / 100.0 * half_span_rad,
        }
    }
}

/// The smallest and largest value of each arm joint, over a checkpoint's or data set's
/// statistics (`min` and `max` of its action and state).
pub type JointBounds = [(f64, f64); ARM_JOINTS];

/// What the statistics say on their own.
fn from_bounds(bounds: &JointBounds) -> Option<ArmUnits> {
    if bounds.iter().any(|(lo, hi)| *lo < -100.5 || *hi > 100.5) {
        return Some(ArmUnits::Degrees);
    }
    let at_the_ends = bounds
        .iter()
        .filter(|(lo, hi)| *lo <= -99.0 || *hi >= 99.0)
        .count();
    (at_the_ends >= 3).then_some(ArmUnits::RangeM100)
}

fn bounds_text(bounds: &JointBounds) -> String {
    bounds
        .iter()
        .map(|(lo, hi)| format!("{lo:.1}..{hi:.1}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Resolves the units of `what` (a checkpoint or data set, for the messages) from the flag,
/// the marker file in `marker_dir` and the arm joints' statistics.
pub fn resolve(
    flag: UnitsFlag,
    marker_dir: &Path,
    bounds: Option<&JointBounds>,
    what: &str,
) -> anyhow::Result<ArmUnits> {
    let marker = read_marker(marker_dir)?.map(|m| m.arm);
    let evidence = bounds.and_then(from_bounds);
    let shown = bounds.map_or("no statistics".to_owned(), |b| {
        format!("arm joints {}", bounds_text(b))
    });
    match flag {
        UnitsFlag::Degrees if evidence == Some(ArmUnits::RangeM100) => anyhow::bail!(
            "{what} looks like LeRobot's range units, not degrees ({shown}: clamped at ±100): \
             sent as degrees it would drive the arm to the wrong poses; use --units \
             range_m100_100"
        ),
        UnitsFlag::RangeM100 if evidence == Some(ArmUnits::Degrees) => anyhow::bail!(
            "{what} cannot be in range units ({shown}: beyond ±100); use --units degrees"
        ),
        UnitsFlag::Degrees => Ok(ArmUnits::Degrees),
        UnitsFlag::RangeM100 => Ok(ArmUnits::RangeM100),
        UnitsFlag::Auto => {
            if let Some(m) = marker {
                if evidence.is_some_and(|e| e != m) {
                    anyhow::bail!(
                        "{what} says its arm joints are in {} ({MARKER_FILE}) but its \
                         statistics say otherwise ({shown}); give --units",
                        m.name()
                    );
                }
                return Ok(m);
            }
            evidence.with_context(|| {
                format!(
                    "{what}: cannot tell its arm joints' units ({shown}): LeRobot records \
                     degrees (use_degrees=True, the default from 0.4) or range units \
                     (use_degrees=False, the default before 0.4) under the same names; give \
                     --units degrees or --units range_m100_100"
                )
            })
        }
    }
}

/// What a marker file says.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Marker {
    pub arm: ArmUnits,
    /// `percent` (LeRobot's 0..100) or `degrees` (the model's gripper angle).
    pub gripper: String,
}

/// The units a marker file in `dir` names, if there is one.
pub fn read_marker(dir: &Path) -> anyhow::Result<Option<Marker>> {
    let path = dir.join(MARKER_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
    };
    let value: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))?;
    let arm = match value["arm"].as_str() {
        Some("degrees") => ArmUnits::Degrees,
        Some("range_m100_100") => ArmUnits::RangeM100,
        other => anyhow::bail!(
            "{}: `arm` is {other:?}, not \"degrees\" or \"range_m100_100\"",
            path.display()
        ),
    };
    let gripper = value["gripper"].as_str().unwrap_or("percent").to_owned();
    anyhow::ensure!(
        gripper == "percent" || gripper == "degrees",
        "{}: `gripper` is {gripper:?}, not \"percent\" or \"degrees\"",
        path.display()
    );
    Ok(Some(Marker { arm, gripper }))
}

/// Half of each arm joint's range in the simulator's model, radians: what range units are
/// relative to where there is no calibration (the simulator).
pub fn model_half_spans_rad() -> [f64; ARM_JOINTS] {
    std::array::from_fn(|j| {
        let [lo, hi] = pfp_api::MODEL_RANGES_RAD[j];
        (hi - lo) / 2.0
    })
}

/// Half of each arm joint's calibrated range as a model angle, radians (the driver's
/// `JointMap`: zero at mid-range, `2π / 4095` per tick).
pub fn calibrated_half_spans_rad(
    calibration: &pfp_feetech::Calibration,
) -> anyhow::Result<[f64; ARM_JOINTS]> {
    let mut out = [0.0; ARM_JOINTS];
    for (j, motor) in pfp_feetech::MOTORS.iter().take(ARM_JOINTS).enumerate() {
        let c = calibration.motor(motor)?;
        out[j] = f64::from(c.range_max - c.range_min) / 2.0 * pfp_feetech::joints::ARM_RAD_PER_TICK;
    }
    Ok(out)
}

/// The gripper's model range, radians (what LeRobot's 0..100 spans).
pub fn gripper_range_rad() -> (f64, f64) {
    let [lo, hi] = pfp_api::MODEL_RANGES_RAD[5];
    (lo, hi)
}

/// The units of a recorded data set's joint vectors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DatasetUnits {
    pub arm: ArmUnits,
    /// The gripper in LeRobot's percent (0 closed, 100 open over the calibrated range), as
    /// LeRobot always records it; `false`: the model's gripper angle in degrees (this app).
    pub gripper_percent: bool,
}

/// The units of the data set at `root` (LeRobot v3.0): from `flag`, its `meta/` marker and its
/// `meta/stats.json` (`action` and `observation.state`).
pub fn dataset_units(flag: UnitsFlag, root: &Path) -> anyhow::Result<DatasetUnits> {
    let meta = root.join("meta");
    let bounds = dataset_bounds(&meta.join("stats.json"));
    let what = format!("the data set {}", root.display());
    let arm = resolve(flag, &meta, bounds.as_ref(), &what)?;
    let gripper_percent = read_marker(&meta)?.is_none_or(|m| m.gripper == "percent");
    Ok(DatasetUnits {
        arm,
        gripper_percent,
    })
}

/// The arm joints' smallest and largest values over a `stats.json`'s `action` and
/// `observation.state`, where it has them.
fn dataset_bounds(path: &Path) -> Option<JointBounds> {
    let stats: serde_json::Value = serde_json::from_slice(&std::fs::read(path).ok()?).ok()?;
    let mut bounds: Option<JointBounds> = None;
    for key in ["action", "observation.state"] {
        let (Some(lo), Some(hi)) = (stats[key]["min"].as_array(), stats[key]["max"].as_array())
        else {
            continue;
        };
        if lo.len() < ARM_JOINTS || hi.len() < ARM_JOINTS {
            continue;
        }
        let b = bounds.get_or_insert([(f64::INFINITY, f64::NEG_INFINITY); ARM_JOINTS]);
        for j in 0..ARM_JOINTS {
            b[j].0 = b[j].0.min(lo[j].as_f64().unwrap_or(f64::INFINITY));
            b[j].1 = b[j].1.max(hi[j].as_f64().unwrap_or(f64::NEG_INFINITY));
        }
    }
    bounds
}

impl DatasetUnits {
    /// One recorded row (five arm joints, then the gripper) as model joint angles, radians,
    /// given half of each arm joint's calibrated range as a model angle and the gripper's
    /// model range.
    pub fn to_model_rad(
        &self,
        row: &[f32],
        half_spans_rad: &[f64; ARM_JOINTS],
        gripper_range_rad: (f64, f64),
    ) -> [f64; 6] {
        std::array::from_fn(|j| {
            let v = f64::from(row[j]);
            if j < ARM_JOINTS {
                self.arm.to_rad(v, half_spans_rad[j])
            } else if self.gripper_percent {
                let (lo, hi) = gripper_range_rad;
                lo + v.clamp(0.0, 100.0) / 100.0 * (hi - lo)
            } else {
                v.to_radians()
            }
        })
    }
}

/// Writes the marker file into `dir`: the arm joints in `units`, the gripper in `gripper`
/// (`percent` or `degrees`).
pub fn write_marker(dir: &Path, units: ArmUnits, gripper: &str) -> anyhow::Result<()> {
    let text = serde_json::json!({ "arm": units.name(), "gripper": gripper }).to_string();
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    crate::files::write_whole(&dir.join(MARKER_FILE), text.as_bytes())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    const DEGREES: JointBounds = [
        (-60.0, 60.0),
        (-110.0, 20.0),
        (-20.0, 95.0),
        (-40.0, 70.0),
        (-90.0, 90.0),
    ];
    const RANGE: JointBounds = [
        (-100.0, 100.0),
        (-100.0, 64.0),
        (-35.0, 100.0),
        (-80.0, 99.6),
        (-100.0, 100.0),
    ];
    const UNCLEAR: JointBounds = [
        (-40.0, 40.0),
        (-60.0, 20.0),
        (-20.0, 80.0),
        (-40.0, 70.0),
        (-50.0, 50.0),
    ];

    #[test]
    fn the_statistics_decide_where_they_are_clear_and_nothing_is_guessed() {
        let dir = tempfile::tempdir().unwrap();
        let r = |flag, b: &JointBounds| resolve(flag, dir.path(), Some(b), "the checkpoint");
        assert_eq!(r(UnitsFlag::Auto, &DEGREES).unwrap(), ArmUnits::Degrees);
        assert_eq!(r(UnitsFlag::Auto, &RANGE).unwrap(), ArmUnits::RangeM100);
        let err = r(UnitsFlag::Auto, &UNCLEAR).unwrap_err().to_string();
        assert!(err.contains("--units"), "{err}");
        assert_eq!(r(UnitsFlag::Degrees, &UNCLEAR).unwrap(), ArmUnits::Degrees);
        assert_eq!(
            r(UnitsFlag::RangeM100, &UNCLEAR).unwrap(),
            ArmUnits::RangeM100
        );
    }

    #[test]
    fn a_minus_100_to_100_set_sent_as_degrees_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let err = resolve(UnitsFlag::Degrees, dir.path(), Some(&RANGE), "the data set")
            .unwrap_err()
            .to_string();
        assert!(err.contains("range_m100_100"), "{err}");
        let err = resolve(
            UnitsFlag::RangeM100,
            dir.path(),
            Some(&DEGREES),
            "the data set",
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("--units degrees"), "{err}");
    }

    #[test]
    fn the_marker_file_names_the_units_and_must_agree_with_the_statistics() {
        let dir = tempfile::tempdir().unwrap();
        write_marker(dir.path(), ArmUnits::Degrees, "percent").unwrap();
        let r = |b: &JointBounds| resolve(UnitsFlag::Auto, dir.path(), Some(b), "it");
        assert_eq!(r(&UNCLEAR).unwrap(), ArmUnits::Degrees);
        assert!(r(&RANGE).is_err());
    }

    #[test]
    fn range_units_convert_as_lerobot_normalises_over_the_calibrated_range() {
        // A joint calibrated over 1000..3000 ticks: half its range is 1000 ticks.
        let half = 1000.0 * std::f64::consts::TAU / 4095.0;
        // LeRobot: tick 2500 is (2500 − 1000) / 2000 × 200 − 100 = 50.
        let rad = 500.0 * std::f64::consts::TAU / 4095.0;
        assert!((ArmUnits::RangeM100.from_rad(rad, half) - 50.0).abs() < 1e-9);
        assert!((ArmUnits::RangeM100.to_rad(50.0, half) - rad).abs() < 1e-12);
        assert_eq!(
            ArmUnits::RangeM100.from_rad(10.0, half),
            100.0,
            "clamped as LeRobot does"
        );
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod dataset_tests {
    use super::*;

    fn stats(dir: &Path, lo: [f64; 6], hi: [f64; 6]) {
        std::fs::create_dir_all(dir.join("meta")).unwrap();
        let v = serde_json::json!({ "action": { "min": lo, "max": hi } });
        std::fs::write(dir.join("meta/stats.json"), v.to_string()).unwrap();
    }

    #[test]
    fn a_lerobot_range_unit_set_reads_over_the_calibration_and_its_gripper_in_percent() {
        let dir = tempfile::tempdir().unwrap();
        stats(
            dir.path(),
            [-100.0, -100.0, -40.0, -100.0, -90.0, 0.0],
            [100.0, 60.0, 100.0, 80.0, 90.0, 100.0],
        );
        let units = dataset_units(UnitsFlag::Auto, dir.path()).unwrap();
        assert_eq!(units.arm, ArmUnits::RangeM100);
        assert!(
            units.gripper_percent,
            "LeRobot records the gripper in 0..100"
        );
        let rad = units.to_model_rad(&[50.0, 0.0, 0.0, 0.0, 0.0, 100.0], &[1.0; 5], (-0.2, 1.7));
        assert!(
            (rad[0] - 0.5).abs() < 1e-9 && (rad[5] - 1.7).abs() < 1e-9,
            "{rad:?}"
        );
        // Sent as degrees, the same set is refused.
        assert!(dataset_units(UnitsFlag::Degrees, dir.path()).is_err());
    }

    #[test]
    fn a_set_this_app_recorded_says_degrees_for_the_arm_and_the_gripper() {
        let dir = tempfile::tempdir().unwrap();
        stats(dir.path(), [-30.0; 6], [30.0; 6]);
        assert!(
            dataset_units(UnitsFlag::Auto, dir.path()).is_err(),
            "ambiguous"
        );
        write_marker(&dir.path().join("meta"), ArmUnits::Degrees, "degrees").unwrap();
        let units = dataset_units(UnitsFlag::Auto, dir.path()).unwrap();
        assert_eq!(units.arm, ArmUnits::Degrees);
        assert!(!units.gripper_percent);
        let rad = units.to_model_rad(&[30.0, 0.0, 0.0, 0.0, 0.0, 10.0], &[1.0; 5], (-0.2, 1.7));
        assert!((rad[0] - 30f64.to_radians()).abs() < 1e-9);
        assert!((rad[5] - 10f64.to_radians()).abs() < 1e-9);
    }
}
