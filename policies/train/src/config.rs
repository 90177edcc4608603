//! Training hyper-parameters; every field has a documented default.

/// What a training run does. Stored in the output folder; a resumed run must match it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Passes over the training split (default 20).
    pub epochs: usize,
    /// Samples per optimizer step (default 64).
    pub batch: usize,
    /// Shards (worker threads) per batch; fixed so results do not depend on the machine
    /// (default 2).
    pub shards: usize,
    /// Peak learning rate after warm-up (default 3e-4), cosine-decayed to 5 % of it.
    pub lr: f32,
    /// Linear warm-up steps (default 300).
    pub warmup_steps: usize,
    /// AdamW decoupled weight decay on weights (default 1e-4).
    pub weight_decay: f32,
    /// λ_priv, the weight of the privileged-state terms (default 1).
    pub lambda_priv: f32,
    /// The weight of the action terms of samples from recorded sets (LeRobot recordings
    /// imported for training), against 1 for simulator samples (default 1). 0: a recording
    /// teaches only through its state labels (`--hindsight-labels`).
    pub recorded_action_weight: f32,
    /// Seed of initialisation, shuffling, augmentation and the validation split (default 0).
    pub seed: u64,
    /// Fraction of episodes held out for validation (default 0.05).
    pub val_fraction: f32,
    /// Largest random image shift, pixels (default 2). Labels are world positions, so a shift
    /// must be undone from the scene itself (the robot base): small shifts buy robustness to
    /// camera moves at some cost in precision.
    pub shift_px: f32,
    /// Largest random zoom, as a fraction (default 0: off).
    pub zoom: f32,
    /// Photometric jitter: brightness in 1 ± this, per-channel gain in 1 ± this / 2 and offset
    /// in ± this / 2 (default 0.2).
    pub color_jitter: f32,
    /// Cross-channel colour mixing: each off-diagonal weight in ± this (default 0: off).
    pub hue_mix: f32,
    /// Minutes between mid-epoch checkpoints (default 5).
    pub checkpoint_minutes: f32,
    /// The learned-blind control: the RGB input is zeroed in training and at inference, and
    /// the flag is stored in the model (default false).
    pub blind: bool,
    /// The network: `pfp` (default), `bypass` or `concat` (stored in the model file).
    pub arch: pfp_net::Arch,
    /// Which layers learn (default: all); the others keep their initial weights.
    pub train_only: TrainOnly,
}

/// Which layers of the network a run trains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrainOnly {
    /// Every layer.
    #[default]
    All,
    /// The PFP's perception g (the image encoder, the proprioception MLP and the state head):
    /// the controller h, which acts only on the predicted state and the proprioception, stays
    /// as it was learned from the privileged teacher.
    Perception,
}

impl TrainOnly {
    /// Whether layer `l` (of `pfp_net::spec`) learns.
    pub fn trains(self, l: usize) -> bool {
        match self {
            Self::All => true,
            Self::Perception => l < pfp_net::spec::L_CTRL1,
        }
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            epochs: 20,
            batch: 64,
            shards: 2,
            lr: 3e-4,
            warmup_steps: 300,
            weight_decay: 1e-4,
            lambda_priv: 1.0,
            recorded_action_weight: 1.0,
            seed: 0,
            val_fraction: 0.05,
            shift_px: 2.0,
            zoom: 0.0,
            color_jitter: 0.2,
            hue_mix: 0.0,
            checkpoint_minutes: 5.0,
            blind: false,
            arch: pfp_net::Arch::Pfp,
            train_only: TrainOnly::All,
        }
    }
}

impl TrainConfig {
    pub fn validate(&self) -> Result<(), String> {
        if self.epochs == 0 || self.batch == 0 || self.shards == 0 {
            return Err("epochs, batch and shards must be at least 1".into());
        }
        if self.batch < self.shards {
            return Err(format!(
                "batch {} is smaller than shards {}",
                self.batch, self.shards
            ));
        }
        if !(self.lr > 0.0 && self.lr.is_finite()) {
            return Err(format!("learning rate {} must be positive", self.lr));
        }
        if !(self.lambda_priv >= 0.0 && self.lambda_priv.is_finite()) {
            return Err(format!("lambda_priv {} must be ≥ 0", self.lambda_priv));
        }
        if !(self.recorded_action_weight >= 0.0 && self.recorded_action_weight.is_finite()) {
            return Err(format!(
                "recorded_action_weight {} must be ≥ 0",
                self.recorded_action_weight
            ));
        }
        if self.train_only == TrainOnly::Perception && self.arch != pfp_net::Arch::Pfp {
            return Err(format!(
                "training only the perception needs the state bottleneck (`pfp`), not `{}`",
                self.arch.name()
            ));
        }
        if !(0.0..0.9).contains(&self.val_fraction) {
            return Err(format!(
                "val_fraction {} must be in [0, 0.9)",
                self.val_fraction
            ));
        }
        if !(0.0..=16.0).contains(&self.shift_px)
            || !(0.0..=0.3).contains(&self.zoom)
            || !(0.0..=0.5).contains(&self.color_jitter)
            || !(0.0..=0.5).contains(&self.hue_mix)
        {
            return Err(
                "shift_px must be in [0, 16], zoom in [0, 0.3], color_jitter and hue_mix in [0, 0.5]"
                    .into(),
            );
        }
        Ok(())
    }

    pub(crate) fn aug_strength(&self) -> crate::augment::AugStrength {
        crate::augment::AugStrength {
            shift_px: self.shift_px,
            zoom: self.zoom,
            jitter: self.color_jitter,
            hue_mix: self.hue_mix,
        }
    }

    /// Learning rate at optimizer step `step` of `total`.
    pub fn lr_at(&self, step: usize, total: usize) -> f32 {
        if step < self.warmup_steps {
            return self.lr * (step + 1) as f32 / self.warmup_steps as f32;
        }
        let span = total.saturating_sub(self.warmup_steps).max(1) as f32;
        let t = ((step - self.warmup_steps) as f32 / span).min(1.0);
        let floor = 0.05 * self.lr;
        floor + (self.lr - floor) * 0.5 * (1.0 + (std::f32::consts::PI * t).cos())
    }
}
