//! What decides the actions: the simulator's privileged oracle, a learned policy, or the
//! operator through the leader arm.

use std::time::Duration;

use anyhow::Context as _;
use pfp_api::{Action, SceneState};

use super::act::ActController;
use super::source::{Sample, Source};
use crate::policy::{AnyPolicy, PolicyChoice, load_policy};

/// What decides the actions: the simulator's privileged oracle or a learned policy.
pub(crate) enum Controller {
    Oracle,
    Learned(Box<dyn AnyPolicy>),
    /// A LeRobot ACT checkpoint, bound to the source's camera and joints.
    Act(Box<ActController>),
    /// The source's leader arm sets the follower's goals.
    Teleop,
}

impl Controller {
    /// Loads the policy for `source` (an ACT checkpoint is checked against one observation of
    /// it, and timed, before anything moves); `period` is the control period.
    pub fn load(
        choice: &PolicyChoice,
        source: &mut dyn Source,
        period: Duration,
    ) -> anyhow::Result<Self> {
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
            PolicyChoice::Act(a) => {
                return Ok(Self::Act(Box::new(ActController::load(a, source, period)?)));
            }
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
            Self::Act(a) => Ok((a.act(sample)?, None)),
            Self::Teleop => anyhow::bail!("teleoperation sends goals, not actions"),
        }
    }

    /// An ACT checkpoint's inference so far.
    pub fn act_stats(&self) -> Option<super::snapshot::ActStats> {
        match self {
            Self::Act(a) => Some(a.stats()),
            _ => None,
        }
    }

    pub fn reset(&mut self) {
        match self {
            Self::Learned(p) => p.reset(),
            Self::Act(a) => a.reset(),
            Self::Oracle | Self::Teleop => {}
        }
    }
}
