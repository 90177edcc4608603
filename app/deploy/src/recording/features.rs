//! What a recording's rows hold beside the joints: the motors' telemetry as four vector
//! features, and the units check before a data set is resumed.

use anyhow::Context as _;

use crate::source::Sample;

/// The telemetry features: key and the quantity in each entry's name.
pub(super) const TELEMETRY_FEATURES: [(&str, &str); 4] = [
    ("observation.temperature", "temperature"),
    ("observation.effort", "load"),
    ("observation.current", "current"),
    ("observation.voltage", "voltage"),
];

/// This app records degrees (arm and gripper); appending to a set in other units would leave
/// one set whose rows mean two things. A set without this app's marker is LeRobot's (whose
/// gripper is in percent, whatever its arm joints are in) or its units cannot be told.
pub(super) fn refuse_other_units(root: &std::path::Path) -> anyhow::Result<()> {
    use crate::joint_units::{ArmUnits, UnitsFlag, dataset_units};
    let units = dataset_units(UnitsFlag::Auto, root)
        .with_context(|| format!("resuming {}: its joints' units", root.display()))?;
    anyhow::ensure!(
        units.arm == ArmUnits::Degrees && !units.gripper_percent,
        "cannot resume {}: it holds the arm in {} and the gripper in {}, and this app records \
         both in degrees; record into a new folder instead",
        root.display(),
        units.arm.name(),
        if units.gripper_percent {
            "percent"
        } else {
            "degrees"
        },
    );
    Ok(())
}

/// Temperature (°C), load (%), current (mA) and voltage (V) per motor, from the latest
/// telemetry samples (the hardware source reads every motor once when it opens).
pub(super) fn telemetry_columns(sample: &Sample) -> [[f32; 6]; 4] {
    let mut out = [[0.0f32; 6]; 4];
    if let Some(motors) = &sample.telemetry {
        for (i, t) in motors.iter().enumerate() {
            if let Some(t) = t {
                out[0][i] = t.temperature_c as f32;
                out[1][i] = t.load_pct as f32;
                out[2][i] = t.current_ma as f32;
                out[3][i] = t.voltage_v as f32;
            }
        }
    }
    out
}
