//! Headless rollouts across worker threads. Episode `i` always uses seed `seed + i` and its
//! result lands in slot `i`, so results do not depend on the number of workers.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use pfp_sim::{Env, Oracle, SimPaths};

/// Outcome of one episode.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct EpisodeResult {
    pub seed: u64,
    pub success: bool,
    pub steps: u32,
}

/// Which policy drives the rollouts.
#[derive(Debug, Clone, PartialEq)]
pub enum PolicyChoice {
    /// The privileged scripted oracle.
    Oracle,
}

/// Runs `episodes` episodes of `domain` from `seed` on `workers` threads; `progress` is called
/// once per finished episode. Returns the results in episode order and the total wall time.
pub fn run_episodes(
    paths: &SimPaths,
    policy: &PolicyChoice,
    domain: &str,
    episodes: usize,
    seed: u64,
    workers: usize,
    progress: &(dyn Fn() + Sync),
) -> anyhow::Result<(Vec<EpisodeResult>, f64)> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<EpisodeResult>>> = Mutex::new(vec![None; episodes]);
    let start = Instant::now();
    std::thread::scope(|scope| -> anyhow::Result<()> {
        let handles: Vec<_> = (0..workers.clamp(1, episodes.max(1)))
            .map(|w| {
                let (next, results) = (&next, &results);
                std::thread::Builder::new()
                    .name(format!("rollout-{w}"))
                    .spawn_scoped(scope, move || -> anyhow::Result<()> {
                        let mut env = Env::new(paths)?;
                        loop {
                            let i = next.fetch_add(1, Ordering::Relaxed);
                            if i >= episodes {
                                return Ok(());
                            }
                            let r = run_one(&mut env, policy, domain, seed.wrapping_add(i as u64))?;
                            results
                                .lock()
                                .map_err(|_| anyhow::anyhow!("a worker panicked"))?[i] = Some(r);
                            progress();
                        }
                    })
            })
            .collect::<Result<_, _>>()?;
        for h in handles {
            h.join()
                .map_err(|_| anyhow::anyhow!("a rollout worker panicked"))??;
        }
        Ok(())
    })?;
    let wall_s = start.elapsed().as_secs_f64();
    let results = results
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a worker panicked"))?;
    let results = results
        .into_iter()
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| anyhow::anyhow!("an episode did not finish"))?;
    Ok((results, wall_s))
}

fn run_one(
    env: &mut Env,
    policy: &PolicyChoice,
    domain: &str,
    seed: u64,
) -> anyhow::Result<EpisodeResult> {
    let mut status = env.reset(seed, domain)?;
    match policy {
        PolicyChoice::Oracle => {
            let oracle = Oracle;
            while !status.done {
                let (action, _, _) = oracle.act(env);
                status = env.step(action);
            }
        }
    }
    Ok(EpisodeResult {
        seed,
        success: status.success,
        steps: status.steps,
    })
}
