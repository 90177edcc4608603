//! Assembling one shard of a batch: images read from disk, augmentation, normalised targets.

use pfp_dataset::Dataset;
use pfp_net::loss::Targets;
use pfp_net::spec::{ACTION_CONT, STATE_CONT};
use pfp_net::{IMAGE_BYTES, ImageAug, Inputs, Normalizer};

use crate::augment::{AugStrength, random_aug};
use crate::error::TrainError;

/// Inputs and targets of up to `capacity` samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Shard {
    pub len: usize,
    images: Vec<u8>,
    augs: Vec<ImageAug>,
    proprio: Vec<f32>,
    state: Vec<f32>,
    grasp: Vec<f32>,
    action: Vec<f32>,
    gripper: Vec<f32>,
    action_weight: Vec<f32>,
    /// The weight of a recorded sample's action terms (a simulator sample's is 1).
    recorded_action_weight: f32,
}

impl Shard {
    /// Room for `capacity` samples; a sample from a recorded set (one with recorded joint
    /// targets) has its action terms weighted by `recorded_action_weight`.
    pub fn new(capacity: usize, recorded_action_weight: f32) -> Self {
        Self {
            len: 0,
            images: vec![0; capacity * IMAGE_BYTES],
            augs: vec![ImageAug::NONE; capacity],
            proprio: vec![0.0; capacity * 11],
            state: vec![0.0; capacity * STATE_CONT],
            grasp: vec![0.0; capacity],
            action: vec![0.0; capacity * ACTION_CONT],
            gripper: vec![0.0; capacity],
            action_weight: vec![1.0; capacity],
            recorded_action_weight,
        }
    }

    /// Loads samples `indices`; augments them when `aug` gives the generator and strengths.
    pub fn fill(
        &mut self,
        ds: &Dataset,
        norm: &Normalizer,
        indices: &[usize],
        aug: Option<(&mut rand_chacha::ChaCha8Rng, &AugStrength)>,
    ) -> Result<(), TrainError> {
        self.len = indices.len();
        for (k, &i) in indices.iter().enumerate() {
            ds.read_image(i, &mut self.images[k * IMAGE_BYTES..(k + 1) * IMAGE_BYTES])?;
            self.proprio[k * 11..(k + 1) * 11].copy_from_slice(ds.proprio(i));
            let s = ds.state(i);
            for j in 0..STATE_CONT {
                self.state[k * STATE_CONT + j] = (s[j] - norm.state_mean[j]) / norm.state_std[j];
            }
            self.grasp[k] = s[STATE_CONT];
            let a = ds.action(i);
            for j in 0..ACTION_CONT {
                self.action[k * ACTION_CONT + j] =
                    (a[j] - norm.action_mean[j]) / norm.action_std[j];
            }
            self.gripper[k] = a[ACTION_CONT];
            self.action_weight[k] = if ds.target(i).is_some() {
                self.recorded_action_weight
            } else {
                1.0
            };
        }
        match aug {
            Some((rng, strength)) => {
                for a in &mut self.augs[..self.len] {
                    *a = random_aug(rng, strength);
                }
            }
            None => self.augs[..self.len].fill(ImageAug::NONE),
        }
        Ok(())
    }

    pub fn inputs(&self) -> Inputs<'_> {
        Inputs {
            images: &self.images[..self.len * IMAGE_BYTES],
            augs: Some(&self.augs[..self.len]),
            proprio: &self.proprio[..self.len * 11],
        }
    }

    pub fn targets(&self) -> Targets<'_> {
        Targets {
            state: &self.state[..self.len * STATE_CONT],
            grasp: &self.grasp[..self.len],
            action: &self.action[..self.len * ACTION_CONT],
            gripper: &self.gripper[..self.len],
            action_weight: Some(&self.action_weight[..self.len]),
        }
    }

    /// Un-normalised continuous state labels of sample `k`.
    pub fn state_label(&self, k: usize, norm: &Normalizer) -> [f32; STATE_CONT] {
        std::array::from_fn(|j| {
            self.state[k * STATE_CONT + j] * norm.state_std[j] + norm.state_mean[j]
        })
    }
}
