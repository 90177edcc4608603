//! What a training run reports: the per-epoch history, progress callbacks and the result.

use std::path::PathBuf;

/// One line of the training history.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpochReport {
    pub epoch: usize,
    pub train_loss: f64,
    pub train_action_mse: f64,
    pub train_state_mse: f64,
    pub val_loss: f64,
    pub val_action_mse: f64,
    pub val_gripper_bce: f64,
    pub val_state_mse: f64,
    pub val_grasp_bce: f64,
    pub val_cube_error_mm: f64,
    pub val_target_error_mm: f64,
    pub samples_per_s: f64,
    pub seconds: f64,
}

/// What the caller sees while training runs.
pub trait Progress: Sync {
    fn epoch_started(&self, _epoch: usize, _epochs: usize, _steps: usize) {}
    /// After each optimizer step: the run's total step count, the steps done in this epoch
    /// and the epoch's running mean loss.
    fn step(&self, _global_step: usize, _done: usize, _loss: f64) {}
    fn epoch_finished(&self, _report: &EpochReport) {}
}

/// The result of a finished (or interrupted) run.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainReport {
    pub history: Vec<EpochReport>,
    pub train_samples: usize,
    pub val_samples: usize,
    pub episodes: usize,
    /// True when `stop` ended the run early (a checkpoint was written).
    pub interrupted: bool,
    /// The final model (`model.safetensors` in the output folder) when the run completed.
    pub model: Option<PathBuf>,
}
