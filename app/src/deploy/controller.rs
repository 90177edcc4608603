//! What decides the actions: the simulator's privileged oracle, a learned policy, or the
//! operator through the leader arm.

use anyhow::Context as _;
use pfp_api::{Action, SceneState};

use super::source::{Sample, Source};
use crate::rollout::{AnyPolicy, PolicyChoice, load_policy};

/// What decides the actions: the simulator's privileged oracle or a learned policy.
pub(crate) enum Controller {
    Oracle,
    Learned(Box<dyn AnyPolicy>),
    /// The source's leader arm sets the follower's goals.
    Teleop,
}

impl Controller {
    pub fn load(choice: &PolicyChoice) -> anyhow::Result<Self> {
        if let Some(path) = choice.model_file() {
            anyhow::ensure!(
                path.is_file(),
                "model file {} not found: train and export one (`pfp train`, `pfp export`), \
                 give another file, or use the oracle (simulator only)",
                path.display()
            );
        }
        match choice {
            PolicyChoice::Leader => return Ok(Self::Teleop),
            PolicyChoice::Nominal => anyhow::bail!(
                "`nominal` is the blind probe of `pfp eval`; the deployment loop runs the \
                 oracle, a policy file or the leader arm"
            ),
            _ => {}
        }
        Ok(match load_policy(choice)? {
            None => Self::Oracle,
            Some(p) => Self::Learned(p),
        })
    }

    pub fn act(
        &mut self,
        sample: &Sample,
        source: &dyn Source,
    ) -> anyhow::Result<(Action, Option<SceneState>)> {
        match self {
            Self::Oracle => source
                .privileged_action()
                .map(|(a, s)| (a, Some(s)))
                .context("the oracle needs the simulator's full state: choose a policy file"),
            Self::Learned(p) => p.act(&sample.observation),
            Self::Teleop => anyhow::bail!("teleoperation sends goals, not actions"),
        }
    }

    pub fn reset(&mut self) {
        if let Self::Learned(p) = self {
            p.reset();
        }
    }
}
