//! The network as a [`pfp_api::Policy`], evaluated in Rust (the training-time forward pass).

use pfp_api::{ARM_JOINTS, Action, Observation, Policy, SceneState};

use crate::forward::{Activations, Inputs, decode, forward};
use crate::model::Model;

/// A trained [`Model`] run by this crate's own forward pass (one sample per call).
#[derive(Debug, Clone)]
pub struct NetPolicy {
    model: Model,
    act: Activations,
}

/// Errors of [`NetPolicy::act`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum InferenceError {
    #[error("observation image has {found} bytes, expected {expected}")]
    ImageSize { found: usize, expected: usize },
}

impl NetPolicy {
    pub fn new(model: Model) -> Self {
        Self {
            act: Activations::new(model.arch(), 1),
            model,
        }
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Raw outputs in world units: `(action[6], state[15])` (no state without a head), see
    /// [`decode`].
    pub fn infer(
        &mut self,
        observation: &Observation,
    ) -> Result<([f32; 6], Option<[f32; 15]>), InferenceError> {
        let expected = crate::forward::IMAGE_BYTES;
        if observation.image.len() != expected {
            return Err(InferenceError::ImageSize {
                found: observation.image.len(),
                expected,
            });
        }
        let inputs = Inputs {
            images: &observation.image,
            augs: None,
            proprio: &observation.proprio,
        };
        forward(&self.model.params, &self.model.norm, &inputs, &mut self.act);
        Ok(decode(
            &self.model.norm,
            self.act.state_raw(),
            self.act.action_raw(),
        ))
    }
}

/// The action a policy output means: the arm deltas (clipped to the action limit) and a
/// closed gripper when its probability is above one half.
pub fn action_from_output(out: &[f32; 6]) -> Action {
    let mut arm = [0.0f32; ARM_JOINTS];
    arm.copy_from_slice(&out[..ARM_JOINTS]);
    Action {
        arm_delta_rad: arm,
        close_gripper: out[ARM_JOINTS] > 0.5,
    }
    .clipped()
}

impl Policy for NetPolicy {
    type Error = InferenceError;

    fn act(
        &mut self,
        observation: &Observation,
    ) -> Result<(Action, Option<SceneState>), Self::Error> {
        let (a, s) = self.infer(observation)?;
        Ok((action_from_output(&a), s.map(SceneState)))
    }

    fn is_stateless(&self) -> bool {
        true
    }
}

impl Policy for crate::int8::QuantNet {
    type Error = InferenceError;

    fn act(
        &mut self,
        observation: &Observation,
    ) -> Result<(Action, Option<SceneState>), Self::Error> {
        let expected = crate::forward::IMAGE_BYTES;
        if observation.image.len() != expected {
            return Err(InferenceError::ImageSize {
                found: observation.image.len(),
                expected,
            });
        }
        let (a, s) = self.infer(&observation.image, &observation.proprio);
        Ok((action_from_output(&a), s.map(SceneState)))
    }

    fn is_stateless(&self) -> bool {
        true
    }
}
