//! `pfp eval --policy DIR` for a LeRobot ACT checkpoint: the benchmark's episodes run through
//! the deployment loop's own pieces, the simulator source and the ACT controller (camera map,
//! resize, goals to deltas), without the loop's clock. Inference stays on the calling thread,
//! so results are deterministic and do not depend on the number of workers.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context as _;

use crate::tally::{EpisodeResult, Evaluation, StepTimes};
use pfp_deploy::act_options::{ActChoice, ActInference};
use pfp_deploy::{ActController, SimConfig, SimSource, Source};

/// The side of the square simulator frame the checkpoint's camera takes (its height; the
/// simulator's frames are square).
pub fn frame_side(choice: &ActChoice) -> anyhow::Result<u32> {
    // The configuration alone: the controller opens and checks the whole checkpoint later.
    let config = pfp_act::ActConfig::load(&choice.dir.join("config.json"))
        .with_context(|| format!("opening the ACT checkpoint {}", choice.dir.display()))?;
    let camera = config.images.first().with_context(|| {
        format!(
            "{}: this ACT takes no camera, so it cannot see the benchmark's scene",
            choice.dir.display()
        )
    })?;
    let (h, w) = (camera.shape[1], camera.shape[2]);
    anyhow::ensure!(
        h == w,
        "{}: the simulator's frames are square; `{}` takes {w}×{h}",
        choice.dir.display(),
        camera.key
    );
    u32::try_from(h).context("image size")
}

/// Runs an episode of `domain` for each of `seeds` on `workers` threads; `progress` is called
/// with each finished episode's result (an error stops the evaluation).
pub fn run_act_episodes(
    choice: &ActChoice,
    domain: &str,
    seeds: &[u64],
    workers: usize,
    progress: &(dyn Fn(&EpisodeResult) -> anyhow::Result<()> + Sync),
) -> anyhow::Result<Evaluation> {
    let start = Instant::now();
    let mut choice = choice.clone();
    choice.options.inference = ActInference::ControlThread;
    let side = frame_side(&choice)?;
    let times = StepTimes::default();
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<EpisodeResult>>> = Mutex::new(vec![None; seeds.len()]);
    crate::parallel::on_workers(workers.clamp(1, seeds.len().max(1)), &|_| {
        let mut source = SimSource::new(SimConfig {
            frame_side: side,
            ..SimConfig::new(domain, seeds.first().copied().unwrap_or(0))
        })?;
        let mut act = ActController::load(&choice, &mut source, Duration::from_secs(1))?;
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            let Some(&seed) = seeds.get(i) else {
                return Ok(());
            };
            let r = run_one(&mut source, &mut act, seed, &times)?;
            progress(&r)?;
            results
                .lock()
                .map_err(|_| anyhow::anyhow!("a worker panicked"))?[i] = Some(r);
        }
    })?;
    let results = results
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a worker panicked"))?
        .into_iter()
        .collect::<Option<Vec<_>>>()
        .context("an episode did not finish")?;
    Ok(Evaluation {
        results,
        wall_s: start.elapsed().as_secs_f64(),
        per_step_ms: times.per_step_ms(),
    })
}

fn run_one(
    source: &mut SimSource,
    act: &mut ActController,
    seed: u64,
    times: &StepTimes,
) -> anyhow::Result<EpisodeResult> {
    source.start_episode(seed)?;
    act.reset();
    let (mut render, mut policy, mut physics) = (Duration::ZERO, Duration::ZERO, Duration::ZERO);
    let mut status = source.status();
    while !status.episode_done {
        let t0 = Instant::now();
        let sample = source.observe()?;
        let t1 = Instant::now();
        let action = act.act(&sample)?;
        let t2 = Instant::now();
        status = source.apply(action)?;
        physics += t2.elapsed();
        render += t1 - t0;
        policy += t2 - t1;
    }
    times.add(render, policy, physics, u64::from(status.episode_steps));
    Ok(EpisodeResult {
        seed,
        success: status.success == Some(true),
        steps: status.episode_steps,
        cube_error_mm: None,
        target_error_mm: None,
    })
}
