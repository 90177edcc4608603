//! Input and target normalisation, computed from the training data and folded into the
//! exported graph.

use pfp_api::PROPRIO_DIM;

use crate::spec::{ACTION_CONT, STATE_CONT};

/// Smallest standard deviation used, so constant columns do not blow up.
pub const MIN_STD: f32 = 1e-3;

/// `x_n = (x − mean) / std` for each input and continuous target; images are first scaled to
/// [0, 1] and normalised per channel.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Normalizer {
    pub image_mean: [f32; 3],
    pub image_std: [f32; 3],
    pub proprio_mean: [f32; PROPRIO_DIM],
    pub proprio_std: [f32; PROPRIO_DIM],
    /// The 14 continuous scene-state entries (the grasp flag is a logit, not normalised).
    pub state_mean: [f32; STATE_CONT],
    pub state_std: [f32; STATE_CONT],
    /// The 5 arm deltas (the gripper is a logit, not normalised).
    pub action_mean: [f32; ACTION_CONT],
    pub action_std: [f32; ACTION_CONT],
    /// The learned-blind control: every image is replaced by an all-zero (black) image before
    /// the encoder, in training and at inference (absent in older files: false).
    #[serde(default)]
    pub blind: bool,
}

impl Normalizer {
    /// The identity normalisation (images still scaled to [0, 1]).
    pub fn identity() -> Self {
        Self {
            image_mean: [0.0; 3],
            image_std: [1.0; 3],
            proprio_mean: [0.0; PROPRIO_DIM],
            proprio_std: [1.0; PROPRIO_DIM],
            state_mean: [0.0; STATE_CONT],
            state_std: [1.0; STATE_CONT],
            action_mean: [0.0; ACTION_CONT],
            action_std: [1.0; ACTION_CONT],
            blind: false,
        }
    }

    pub fn proprio(&self, q: &[f32]) -> [f32; PROPRIO_DIM] {
        std::array::from_fn(|i| (q[i] - self.proprio_mean[i]) / self.proprio_std[i])
    }

    /// Per channel, the normalised value of every byte (a 3 × 256 lookup table).
    pub fn image_lut(&self) -> [[f32; 256]; 3] {
        std::array::from_fn(|c| {
            std::array::from_fn(|v| (v as f32 / 255.0 - self.image_mean[c]) / self.image_std[c])
        })
    }
}

/// Running mean and variance (Welford), one per column.
#[derive(Debug, Clone)]
pub struct ColumnStats {
    n: u64,
    mean: Vec<f64>,
    m2: Vec<f64>,
}

impl ColumnStats {
    pub fn new(columns: usize) -> Self {
        Self {
            n: 0,
            mean: vec![0.0; columns],
            m2: vec![0.0; columns],
        }
    }

    pub fn push(&mut self, row: &[f32]) {
        self.n += 1;
        let n = self.n as f64;
        for (i, &x) in row.iter().enumerate() {
            let x = f64::from(x);
            let d = x - self.mean[i];
            self.mean[i] += d / n;
            self.m2[i] += d * (x - self.mean[i]);
        }
    }

    /// Rows pushed.
    pub fn count(&self) -> u64 {
        self.n
    }

    pub fn mean(&self) -> Vec<f32> {
        self.mean.iter().map(|&m| m as f32).collect()
    }

    /// Population standard deviation, at least [`MIN_STD`].
    pub fn std(&self) -> Vec<f32> {
        let n = self.n.max(1) as f64;
        self.m2
            .iter()
            .map(|&m2| ((m2 / n).sqrt() as f32).max(MIN_STD))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_stats_match_the_closed_form() {
        let mut s = ColumnStats::new(2);
        for x in [1.0f32, 2.0, 3.0, 4.0] {
            s.push(&[x, 5.0]);
        }
        assert_eq!(s.mean(), vec![2.5, 5.0]);
        assert!((s.std()[0] - 1.118_034).abs() < 1e-5);
        assert_eq!(s.std()[1], MIN_STD);
    }
}
