//! Hardware-free types at the bottom of the dependency graph: what a policy sees
//! ([`Observation`]), what it does ([`Action`]) and what it believes about the scene
//! ([`SceneState`]). The simulator, the drivers, the policies and the app all speak these.

mod action;
mod joints;
mod observation;
mod scene_state;

pub use action::{
    ARM_JOINTS, Action, GRIPPER_CLOSED_RAD, GRIPPER_OPEN_RAD, MAX_ARM_DELTA_RAD, MAX_GOAL_LEAD_RAD,
    gripper_goal_closes,
};
pub use joints::MODEL_RANGES_RAD;
pub use observation::{IMAGE_SIDE, Observation, PROPRIO_DIM, proprio};
pub use scene_state::{SCENE_STATE_DIM, SCENE_STATE_NAMES, SceneState};

/// Anything that maps an observation to an action plus its predicted scene state.
///
/// The state is `None` for policies that have no scene-state bottleneck.
pub trait Policy {
    /// Error type of this policy's inference.
    type Error: std::error::Error + Send + Sync + 'static;

    /// One control step.
    fn act(
        &mut self,
        observation: &Observation,
    ) -> Result<(Action, Option<SceneState>), Self::Error>;

    /// Clears any per-episode memory (called at every reset).
    fn reset(&mut self) {}

    /// Whether the policy keeps no memory between calls, so that observations of different
    /// episodes may share one [`Policy::act_batch`] call.
    fn is_stateless(&self) -> bool {
        false
    }

    /// One control step for several observations at once (of different episodes, for a
    /// stateless policy); the results are those of [`Policy::act`] on each, in order.
    #[allow(clippy::type_complexity)]
    fn act_batch(
        &mut self,
        observations: &[Observation],
    ) -> Result<Vec<(Action, Option<SceneState>)>, Self::Error> {
        observations.iter().map(|o| self.act(o)).collect()
    }
}
