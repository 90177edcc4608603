//! What an evaluation counts: each episode's outcome and perception error, and where the
//! time of its steps went.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use pfp_api::SceneState;
use pfp_sim::Env;

/// Outcome of one episode.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeResult {
    pub seed: u64,
    pub success: bool,
    pub steps: u32,
    /// Mean distance between the predicted and true cube position over the episode (learned
    /// policies only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cube_error_mm: Option<f64>,
    /// The same for the target position.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_error_mm: Option<f64>,
}

/// An episode's perception error so far (the steps where the policy predicted the state).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Tally {
    cube_mm: f64,
    target_mm: f64,
    predicted_steps: u32,
}

impl Tally {
    /// A step's prediction against the scene before the step.
    pub(crate) fn add(&mut self, env: &Env, predicted: Option<SceneState>) {
        if let Some(s) = predicted {
            let truth = env.scene_state();
            self.cube_mm += distance_mm(s.cube_pos(), truth.cube_pos());
            self.target_mm += distance_mm(s.target_pos(), truth.target_pos());
            self.predicted_steps += 1;
        }
    }

    /// The episode's result; only a policy that predicts the state has a perception error.
    pub(crate) fn result(&self, seed: u64, status: &pfp_sim::EpisodeStatus) -> EpisodeResult {
        let n = f64::from(self.predicted_steps);
        let predicted = self.predicted_steps > 0;
        EpisodeResult {
            seed,
            success: status.success,
            steps: status.steps,
            cube_error_mm: predicted.then_some(self.cube_mm / n),
            target_error_mm: predicted.then_some(self.target_mm / n),
        }
    }
}

fn distance_mm(a: [f32; 3], b: [f32; 3]) -> f64 {
    let d2: f32 = (0..3).map(|i| (a[i] - b[i]).powi(2)).sum();
    f64::from(d2.sqrt()) * 1000.0
}

/// Where an evaluation's time goes, summed over every worker's steps: rendering the
/// observation, the policy (inference, or the scripted driver) and the simulator's step.
#[derive(Debug, Default)]
pub struct StepTimes {
    render_ns: AtomicU64,
    policy_ns: AtomicU64,
    physics_ns: AtomicU64,
    steps: AtomicU64,
}

/// [`StepTimes`] per step, in milliseconds of one worker's time.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct StepTimesMs {
    pub render: f64,
    pub policy: f64,
    pub physics: f64,
}

impl StepTimes {
    /// Adds `steps` steps that spent these times.
    pub(crate) fn add(&self, render: Duration, policy: Duration, physics: Duration, steps: u64) {
        let ns = |d: Duration| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX);
        self.render_ns.fetch_add(ns(render), Ordering::Relaxed);
        self.policy_ns.fetch_add(ns(policy), Ordering::Relaxed);
        self.physics_ns.fetch_add(ns(physics), Ordering::Relaxed);
        self.steps.fetch_add(steps, Ordering::Relaxed);
    }

    /// The mean times per step.
    pub fn per_step_ms(&self) -> StepTimesMs {
        let steps = self.steps.load(Ordering::Relaxed).max(1) as f64;
        let ms = |a: &AtomicU64| a.load(Ordering::Relaxed) as f64 / 1e6 / steps;
        StepTimesMs {
            render: ms(&self.render_ns),
            policy: ms(&self.policy_ns),
            physics: ms(&self.physics_ns),
        }
    }
}

/// An evaluation's results in episode order, its wall time and where the time went.
#[derive(Debug)]
pub struct Evaluation {
    pub results: Vec<EpisodeResult>,
    pub wall_s: f64,
    pub per_step_ms: StepTimesMs,
}
