//! Recording oracle-labelled episodes for training: the oracle's demonstrations (optionally
//! with noise injected into the executed actions) and, for DAgger, the student's own
//! rollouts relabelled by the oracle.

use pfp_api::{Action, MAX_ARM_DELTA_RAD, Observation};
use pfp_dataset::{Episode, Step};
use pfp_sim::{Env, EpisodeStatus, Oracle};
use rand::{Rng as _, SeedableRng as _};

/// Runs one episode from `seed`, recording at every step the observation, the privileged
/// state and the oracle's action, while `drive(observation, oracle_action)` picks the action
/// actually executed. Returns the episode and its final status.
pub fn record_episode(
    env: &mut Env,
    domain: &str,
    seed: u64,
    drive: &mut dyn FnMut(&Observation, &Action) -> anyhow::Result<Action>,
) -> anyhow::Result<(Episode, EpisodeStatus)> {
    let mut status = env.reset(seed, domain)?;
    let mut episode = Episode::default();
    while !status.done {
        let obs = env.observation()?;
        let (label, state, _) = Oracle.act(env);
        let action = drive(&obs, &label)?;
        episode.push(Step {
            image: obs.image,
            proprio: obs.proprio,
            action: label.to_vec6(),
            state: state.0,
        })?;
        episode.goals.push(env.goal_rad().map(|g| g as f32));
        status = env.step(action);
    }
    Ok((episode, status))
}

/// Noise injection for demonstrations: Gaussian noise of `scale × MAX_ARM_DELTA_RAD` on each
/// executed arm delta, drawn from a generator seeded by the episode seed. Labels stay clean,
/// so the data show the oracle recovering from the deviations.
pub fn noisy_oracle(
    seed: u64,
    scale: f32,
) -> impl FnMut(&Observation, &Action) -> anyhow::Result<Action> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x6e6f_6973_6500_0000);
    let sigma = (scale * MAX_ARM_DELTA_RAD).max(0.0);
    move |_obs, label| {
        let mut a = *label;
        for d in &mut a.arm_delta_rad {
            // Box-Muller.
            let (u1, u2): (f32, f32) = (rng.random_range(f32::EPSILON..1.0), rng.random());
            *d += sigma * (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos();
        }
        Ok(a.clipped())
    }
}
