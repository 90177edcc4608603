//! Headless evaluation rollouts of the oracle or a learned policy. Episode `i` always uses
//! seed `seed + i`, so results do not depend on the number of workers.

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use pfp_deploy::policy::{AnyPolicy, PolicyChoice, load_policy};
use pfp_sim::{Env, NominalProbe, Oracle, SimPaths};

use crate::parallel::for_each_episode;
use crate::tally::{EpisodeResult, Evaluation, StepTimes, Tally};

/// Runs `episodes` episodes of `domain` from `seed` on `workers` threads; `progress` is called
/// once per finished episode. A stateless learned policy steps `batch` episodes per worker in
/// lockstep with one batched inference per step ([`crate::batched`]); `batch` 1, the scripted
/// drivers and policies with memory run one episode at a time.
#[allow(clippy::too_many_arguments)]
pub fn run_episodes(
    paths: &SimPaths,
    policy: &PolicyChoice,
    domain: &str,
    seeds: &[u64],
    workers: usize,
    batch: usize,
    progress: &(dyn Fn(&EpisodeResult) -> anyhow::Result<()> + Sync),
) -> anyhow::Result<Evaluation> {
    let start = Instant::now();
    let times = StepTimes::default();
    let learned = policy.model_file().is_some();
    let stateless = learned && batch > 1 && load_policy(policy)?.is_some_and(|p| p.is_stateless());
    if stateless {
        let load = || -> anyhow::Result<Box<dyn AnyPolicy>> {
            load_policy(policy)?.ok_or_else(|| anyhow::anyhow!("not a learned policy"))
        };
        let results = crate::batched::Batch {
            paths,
            domain,
            seeds,
            batch,
            progress,
            times: &times,
        }
        .run(workers, &load)?;
        let results = results
            .into_iter()
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| anyhow::anyhow!("an episode did not finish"))?;
        return Ok(Evaluation {
            results,
            wall_s: start.elapsed().as_secs_f64(),
            per_step_ms: times.per_step_ms(),
        });
    }
    let never = AtomicBool::new(false);
    let results = for_each_episode(
        paths,
        seeds.len(),
        workers,
        &never,
        &|| load_policy(policy),
        &|p, env, i| {
            let driver = match (policy, p.as_deref_mut()) {
                (_, Some(learned)) => Driver::Learned(learned),
                (PolicyChoice::Nominal, None) => Driver::Nominal,
                (_, None) => Driver::Oracle,
            };
            let r = run_one(env, driver, domain, seeds[i], &times)?;
            progress(&r)?;
            Ok(r)
        },
        &|_| (),
    )?;
    let wall_s = start.elapsed().as_secs_f64();
    let results = results
        .into_iter()
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| anyhow::anyhow!("an episode did not finish"))?;
    Ok(Evaluation {
        results,
        wall_s,
        per_step_ms: times.per_step_ms(),
    })
}

/// What drives an evaluation episode.
pub enum Driver<'a> {
    /// The privileged oracle.
    Oracle,
    /// The blind probe on the nominal scene.
    Nominal,
    /// A learned policy.
    Learned(&'a mut (dyn AnyPolicy + 'static)),
}

/// One episode driven by `driver`; its step times are added to `times`.
pub fn run_one(
    env: &mut Env,
    mut driver: Driver<'_>,
    domain: &str,
    seed: u64,
    times: &StepTimes,
) -> anyhow::Result<EpisodeResult> {
    let mut status = env.reset(seed, domain)?;
    let mut tally = Tally::default();
    if let Driver::Learned(p) = &mut driver {
        p.reset();
    }
    let (mut render, mut policy, mut physics) = (Duration::ZERO, Duration::ZERO, Duration::ZERO);
    while !status.done {
        let t = Instant::now();
        let action = match &mut driver {
            Driver::Oracle => Oracle.act(env).0,
            Driver::Nominal => NominalProbe.act(env).0,
            Driver::Learned(p) => {
                let obs = env.observation()?;
                let rendered = Instant::now();
                render += rendered - t;
                let (action, predicted) = p.act(&obs)?;
                tally.add(env, predicted);
                policy += rendered.elapsed();
                action
            }
        };
        if !matches!(driver, Driver::Learned(_)) {
            policy += t.elapsed();
        }
        let t = Instant::now();
        status = env.step(action);
        physics += t.elapsed();
    }
    times.add(render, policy, physics, u64::from(status.steps));
    Ok(tally.result(seed, &status))
}
