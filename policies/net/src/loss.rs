//! The seed's loss: MSE on the continuous action + BCE on the gripper, plus
//! λ_priv × (MSE on the continuous state + BCE on the grasp flag), on normalised targets.
//! A sample without state labels (its grasp flag NaN: recorded on a desk, not in the
//! simulator) has no state terms: its state gradients are zero. Each sample's action terms
//! may carry a weight (`Targets::action_weight`), so that a recorded demonstration can teach
//! through its state labels alone.

use crate::forward::{Activations, sigmoid};
use crate::spec::{ACTION, ACTION_CONT, STATE, STATE_CONT};

/// Normalised targets of one batch.
#[derive(Debug, Clone, Copy)]
pub struct Targets<'a> {
    /// `batch × 14` normalised continuous state.
    pub state: &'a [f32],
    /// `batch` grasp flags (0 or 1; NaN where the sample has no state labels).
    pub grasp: &'a [f32],
    /// `batch × 5` normalised arm deltas.
    pub action: &'a [f32],
    /// `batch` gripper commands (1 closes).
    pub gripper: &'a [f32],
    /// `batch` weights of each sample's action terms (none: 1 for every sample).
    pub action_weight: Option<&'a [f32]>,
}

/// Loss terms summed over the samples of a batch (divide by the sample count for means).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LossSums {
    pub action_mse: f64,
    pub gripper_bce: f64,
    pub state_mse: f64,
    pub grasp_bce: f64,
    pub samples: usize,
    /// Samples with state labels (the state terms' count).
    pub labelled: usize,
}

impl LossSums {
    pub fn add(&mut self, o: &LossSums) {
        self.action_mse += o.action_mse;
        self.gripper_bce += o.gripper_bce;
        self.state_mse += o.state_mse;
        self.grasp_bce += o.grasp_bce;
        self.samples += o.samples;
        self.labelled += o.labelled;
    }

    /// The mean state MSE and grasp BCE over the labelled samples (0 without any).
    pub fn state_means(&self) -> (f64, f64) {
        let n = self.labelled.max(1) as f64;
        (self.state_mse / n, self.grasp_bce / n)
    }

    /// The mean total loss with weight `lambda` on the state terms.
    pub fn total(&self, lambda: f32) -> f64 {
        let n = self.samples.max(1) as f64;
        (self.action_mse + self.gripper_bce + f64::from(lambda) * (self.state_mse + self.grasp_bce))
            / n
    }
}

/// Binary cross-entropy of logit `x` against `y`, computed stably.
pub fn bce_logit(x: f32, y: f32) -> f32 {
    x.max(0.0) - x * y + (-x.abs()).exp().ln_1p()
}

/// Loss terms of the batch in `act` and their gradients with respect to the raw outputs
/// (`d_state`, `d_action`), scaled for a mean over `total_batch` samples (the whole batch
/// when it is split across workers).
pub fn loss_and_grads(
    act: &Activations,
    t: &Targets<'_>,
    lambda: f32,
    total_batch: usize,
    d_state: &mut [f32],
    d_action: &mut [f32],
) -> LossSums {
    let b = act.batch();
    let n = total_batch.max(1) as f32;
    let mut sums = LossSums {
        samples: b,
        ..LossSums::default()
    };
    let (s, a) = (act.state_raw(), act.action_raw());
    for i in 0..b {
        let (ai, ds_i) = (
            &a[i * ACTION..(i + 1) * ACTION],
            &mut d_action[i * ACTION..(i + 1) * ACTION],
        );
        let w = t.action_weight.map_or(1.0, |w| w[i]);
        let mut mse = 0.0;
        for j in 0..ACTION_CONT {
            let e = ai[j] - t.action[i * ACTION_CONT + j];
            mse += e * e;
            ds_i[j] = w * 2.0 * e / (ACTION_CONT as f32 * n);
        }
        sums.action_mse += f64::from(w * mse / ACTION_CONT as f32);
        let (x, y) = (ai[ACTION_CONT], t.gripper[i]);
        sums.gripper_bce += f64::from(w * bce_logit(x, y));
        ds_i[ACTION_CONT] = w * (sigmoid(x) - y) / n;

        // Without a state head there is no state loss.
        let Some(s) = s else {
            continue;
        };
        let (si, dsi) = (
            &s[i * STATE..(i + 1) * STATE],
            &mut d_state[i * STATE..(i + 1) * STATE],
        );
        if t.grasp[i].is_nan() {
            dsi.fill(0.0);
            continue;
        }
        sums.labelled += 1;
        let mut mse = 0.0;
        for j in 0..STATE_CONT {
            let e = si[j] - t.state[i * STATE_CONT + j];
            mse += e * e;
            dsi[j] = lambda * 2.0 * e / (STATE_CONT as f32 * n);
        }
        sums.state_mse += f64::from(mse / STATE_CONT as f32);
        let (x, y) = (si[STATE_CONT], t.grasp[i]);
        sums.grasp_bce += f64::from(bce_logit(x, y));
        dsi[STATE_CONT] = lambda * (sigmoid(x) - y) / n;
    }
    sums
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unlabelled_samples_have_no_state_terms() {
        use crate::{Arch, Inputs, Normalizer, Params, forward::forward};
        let params = Params::init(Arch::Pfp, 3);
        let norm = Normalizer::identity();
        let images = vec![90u8; 2 * crate::IMAGE_BYTES];
        let proprio = vec![0.1f32; 22];
        let mut act = Activations::new(Arch::Pfp, 2);
        forward(
            &params,
            &norm,
            &Inputs {
                images: &images,
                augs: None,
                proprio: &proprio,
            },
            &mut act,
        );
        let mut state = vec![0.5f32; 2 * STATE_CONT];
        state[STATE_CONT..].fill(f32::NAN);
        let t = Targets {
            state: &state,
            grasp: &[1.0, f32::NAN],
            action: &[0.2; 2 * ACTION_CONT],
            gripper: &[1.0, 0.0],
            action_weight: None,
        };
        let (mut d_state, mut d_action) = (vec![9.0; 2 * STATE], vec![0.0; 2 * ACTION]);
        let sums = loss_and_grads(&act, &t, 1.0, 2, &mut d_state, &mut d_action);
        assert_eq!((sums.samples, sums.labelled), (2, 1));
        assert!(sums.state_mse.is_finite() && sums.state_mse > 0.0);
        assert!(
            d_state[STATE..].iter().all(|&g| g == 0.0),
            "no gradient from no label"
        );
        assert!(d_state[..STATE].iter().any(|&g| g != 0.0));
        assert!(
            d_action[ACTION..].iter().any(|&g| g != 0.0),
            "the action still learns"
        );
    }

    #[test]
    fn an_action_weight_scales_that_samples_action_terms_only() {
        use crate::{Arch, Inputs, Normalizer, Params, forward::forward};
        let params = Params::init(Arch::Pfp, 5);
        let images = vec![120u8; 2 * crate::IMAGE_BYTES];
        let proprio = vec![0.2f32; 22];
        let mut act = Activations::new(Arch::Pfp, 2);
        let inputs = Inputs {
            images: &images,
            augs: None,
            proprio: &proprio,
        };
        forward(&params, &Normalizer::identity(), &inputs, &mut act);
        let state = vec![0.5f32; 2 * STATE_CONT];
        let run = |w: Option<&[f32]>| {
            let t = Targets {
                state: &state,
                grasp: &[1.0, 0.0],
                action: &[0.3; 2 * ACTION_CONT],
                gripper: &[1.0, 0.0],
                action_weight: w,
            };
            let (mut d_state, mut d_action) = (vec![0.0; 2 * STATE], vec![0.0; 2 * ACTION]);
            let sums = loss_and_grads(&act, &t, 1.0, 2, &mut d_state, &mut d_action);
            (sums, d_state, d_action)
        };
        let (full, s1, a1) = run(None);
        let (part, s2, a2) = run(Some(&[0.0, 0.5]));
        assert!(
            a2[..ACTION].iter().all(|&g| g == 0.0),
            "weight 0: no action gradient"
        );
        for (x, y) in a1[ACTION..].iter().zip(&a2[ACTION..]) {
            assert!((0.5 * x - y).abs() <= 1e-6 * x.abs().max(1e-6), "{x} {y}");
        }
        assert_eq!(s1, s2, "the state terms do not depend on the action weight");
        assert_eq!(
            (full.state_mse, full.grasp_bce),
            (part.state_mse, part.grasp_bce)
        );
        assert!(part.action_mse < full.action_mse && part.action_mse > 0.0);
    }

    #[test]
    fn bce_matches_the_textbook_formula() {
        for (x, y) in [(0.3f32, 1.0f32), (-2.0, 0.0), (4.0, 0.0), (-30.0, 1.0)] {
            let p = sigmoid(x) as f64;
            let want = -(f64::from(y) * p.ln() + f64::from(1.0 - y) * (1.0 - p).ln());
            assert!(
                (f64::from(bce_logit(x, y)) - want).abs() < 1e-4 * want.max(1.0),
                "{x} {y}"
            );
        }
    }
}
