//! How an ACT run trains; every field has a documented default. Stored in the output folder
//! beside the network's sizes; a resumed run must match both.

/// Optimisation and augmentation settings.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActTrainConfig {
    /// Optimizer steps in all (default 20 000).
    pub steps: usize,
    /// Samples per step (default 8, LeRobot's).
    pub batch: usize,
    /// Shards (worker threads) per batch; fixed so results do not depend on the machine
    /// (default 2).
    pub shards: usize,
    /// Learning rate, constant as in LeRobot (default 1e-4; LeRobot's 1e-5 assumes an
    /// ImageNet-trained backbone, and this one starts from scratch).
    pub lr: f32,
    /// AdamW weight decay (default 1e-4, LeRobot's).
    pub weight_decay: f32,
    /// Gradients are scaled down to this global norm (default 10, LeRobot's).
    pub grad_clip_norm: f32,
    /// Seed of initialisation, sampling, dropout, the CVAE's draws and augmentation.
    pub seed: u64,
    /// Augmentation as `pfp train`'s (default here: off, as in LeRobot; `pfp train --arch
    /// act` passes its augmentation flags, whose defaults are the PFP's).
    pub shift_px: f32,
    pub zoom: f32,
    pub color_jitter: f32,
    pub hue_mix: f32,
    /// Minutes between checkpoints (default 5).
    pub checkpoint_minutes: f32,
}

impl Default for ActTrainConfig {
    fn default() -> Self {
        Self {
            steps: 20_000,
            batch: 8,
            shards: 2,
            lr: 1e-4,
            weight_decay: 1e-4,
            grad_clip_norm: 10.0,
            seed: 0,
            shift_px: 0.0,
            zoom: 0.0,
            color_jitter: 0.0,
            hue_mix: 0.0,
            checkpoint_minutes: 5.0,
        }
    }
}

impl ActTrainConfig {
    pub(crate) fn augments(&self) -> bool {
        self.shift_px > 0.0 || self.zoom > 0.0 || self.color_jitter > 0.0 || self.hue_mix > 0.0
    }
}
