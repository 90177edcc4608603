//! How a LeRobot ACT checkpoint is run in the deployment loop: the folder, which of the
//! source's cameras each of its cameras is, where inference runs, and the gripper's units.

use std::path::PathBuf;

/// Where ACT's chunks are predicted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ActInference {
    /// On the control thread when a chunk takes at most half a period, else on a worker.
    #[default]
    Auto,
    /// Always on the control thread (each step waits for its chunk, as LeRobot does).
    ControlThread,
    /// Always on the `pfp-act` worker thread (chunks are placed at their observation's step).
    Worker,
}

/// What computes ACT's chunks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ActEngine {
    /// This project's own pass (pfp-act).
    #[default]
    Native,
    /// The checkpoint exported to ONNX at load and run by ONNX Runtime (one thread); its
    /// convolutions are faster on large camera images.
    Onnx,
}

/// The units of the gripper entry of ACT's state and action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum GripperUnits {
    /// LeRobot's SO-101 convention: 0 closed to 100 open, over the calibrated range
    /// (data sets recorded by LeRobot).
    #[default]
    Percent,
    /// The model's gripper angle in degrees (data sets recorded by this app).
    Degrees,
}

/// How to run an ACT checkpoint (the flags `--camera-map`, `--act-inference`,
/// `--act-gripper`, `--act-engine`, `--act-temporal-ensemble`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ActOptions {
    /// `(checkpoint camera key, source camera name)`; empty: a checkpoint with one camera
    /// takes the source's camera.
    pub camera_map: Vec<(String, String)>,
    pub inference: ActInference,
    pub gripper: GripperUnits,
    /// The arm joints' units in the checkpoint (LeRobot's degrees or range units).
    pub units: crate::joint_units::UnitsFlag,
    pub engine: ActEngine,
    /// Temporal ensembling at this coefficient whatever the checkpoint's `config.json` says
    /// (`None`: as it says).
    pub temporal_ensemble: Option<f64>,
}

/// A LeRobot ACT checkpoint folder and how to run it.
#[derive(Debug, Clone, PartialEq)]
pub struct ActChoice {
    pub dir: PathBuf,
    pub options: ActOptions,
}

impl ActChoice {
    pub fn new(dir: PathBuf) -> Self {
        Self {
            dir,
            options: ActOptions::default(),
        }
    }
}

/// The ACT flags of `pfp run` and `pfp gui`.
#[derive(Debug, Clone, clap::Args)]
pub struct ActArgs {
    /// ACT: which camera of the source each camera of the checkpoint is, `KEY=CAMERA`
    /// (`observation.images.front=usb:0`; the simulator's camera is `overview`). Repeat per
    /// camera; a checkpoint with one camera takes the source's camera without it.
    #[arg(long = "camera-map", value_parser = parse_camera_map)]
    pub camera_map: Vec<(String, String)>,
    /// ACT: where chunks are predicted (`auto`: off the control thread when a chunk takes
    /// more than half a period).
    #[arg(long, value_enum, default_value = "auto")]
    pub act_inference: ActInference,
    /// ACT: the gripper's units in the checkpoint's state and action: `percent` (LeRobot's
    /// SO-101 recordings) or `degrees` (data sets recorded by this app).
    #[arg(long, value_enum, default_value = "percent")]
    pub act_gripper: GripperUnits,
    /// ACT: the arm joints' units in the checkpoint: `degrees` (LeRobot's `use_degrees=True`,
    /// its default from 0.4) or `range_m100_100` (`use_degrees=False`, the default before);
    /// `auto` reads them from the checkpoint and refuses where it cannot tell.
    #[arg(long, value_enum, default_value = "auto")]
    pub units: crate::joint_units::UnitsFlag,
    /// ACT: what computes the chunks: `native` (this project's pass) or `onnx` (exported at
    /// load and run by ONNX Runtime).
    #[arg(long, value_enum, default_value = "native")]
    pub act_engine: ActEngine,
    /// ACT: run with temporal ensembling at this coefficient (a chunk every step, each step
    /// the mean of every chunk's prediction for it, weight exp(−COEFF·i), oldest first; the
    /// ACT paper's 0.01), whatever the checkpoint's `config.json` says.
    #[arg(long, value_name = "COEFF", allow_negative_numbers = true)]
    pub act_temporal_ensemble: Option<f64>,
}

impl ActArgs {
    pub fn options(&self) -> ActOptions {
        ActOptions {
            camera_map: self.camera_map.clone(),
            inference: self.act_inference,
            gripper: self.act_gripper,
            units: self.units,
            engine: self.act_engine,
            temporal_ensemble: self.act_temporal_ensemble,
        }
    }
}

/// Parses one `--camera-map KEY=CAMERA` (`observation.images.front=usb:0`).
pub fn parse_camera_map(text: &str) -> Result<(String, String), String> {
    match text.split_once('=') {
        Some((key, camera)) if !key.trim().is_empty() && !camera.trim().is_empty() => {
            Ok((key.trim().to_string(), camera.trim().to_string()))
        }
        _ => Err(format!(
            "`{text}` is not KEY=CAMERA (e.g. observation.images.front=usb:0)"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_maps_parse_or_say_why_not() {
        assert_eq!(
            parse_camera_map("observation.images.front=usb:0"),
            Ok(("observation.images.front".into(), "usb:0".into()))
        );
        for bad in ["front", "=usb:0", "front=", ""] {
            assert!(parse_camera_map(bad).is_err(), "{bad}");
        }
    }
}
