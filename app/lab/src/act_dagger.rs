//! `pfp dagger --model DIR` with an ACT checkpoint folder as the student: the rollouts run
//! through the deployment loop's own simulator source and ACT controller (as `pfp eval
//! --policy DIR` does), the oracle labels every visited state and the goal the arm held is
//! recorded with it, the same filter cuts the episodes, and each round fine-tunes the ACT
//! on all aggregated data from the last round's weights and statistics.

use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

use anyhow::Context as _;
use pfp_act_train::{ActData, ActTrainConfig, RunFile, Start};
use pfp_dataset::{Episode, Step, file_name};
use pfp_sim::Oracle;

use crate::dagger::{DaggerFilter, FilterCounts};
use pfp_deploy::act_options::{ActChoice, ActInference};
use pfp_deploy::{ActController, SimConfig, SimSource, Source};

/// What one round does.
pub struct ActDaggerRound<'a> {
    pub domain: &'a str,
    pub episodes: usize,
    pub seed: u64,
    pub workers: usize,
    pub data_dir: &'a std::path::Path,
    pub filter: &'a DaggerFilter,
    pub stop: &'a AtomicBool,
    pub progress: &'a (dyn Fn() + Sync),
}

/// Rolls out the ACT folder `student` for a round: `(successes, rollouts, filter counts)`.
/// Episodes already written (a resumed round) are kept.
pub fn rollouts(
    student: &ActChoice,
    r: &ActDaggerRound<'_>,
) -> anyhow::Result<(usize, usize, FilterCounts)> {
    let mut choice = student.clone();
    choice.options.inference = ActInference::ControlThread;
    let side = crate::act_eval::frame_side(&choice)?;
    let next = AtomicUsize::new(0);
    let done: Mutex<Vec<(bool, FilterCounts)>> = Mutex::new(Vec::new());
    crate::parallel::on_workers(r.workers.clamp(1, r.episodes.max(1)), &|_| {
        let mut source = SimSource::new(SimConfig {
            frame_side: side,
            ..SimConfig::new(r.domain, r.seed)
        })?;
        let mut act = ActController::load(&choice, &mut source, Duration::from_secs(1))?;
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= r.episodes || r.stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            let seed = r.seed.wrapping_add(i as u64);
            let (mut episode, success) = record(&mut source, &mut act, seed)?;
            let counts = r
                .filter
                .apply(source.env_mut().task(), &mut episode, success);
            if !episode.steps.is_empty() && !r.data_dir.join(file_name(i)).exists() {
                episode.write(r.data_dir, i, success, true, seed, r.domain)?;
            }
            (r.progress)();
            done.lock()
                .map_err(|_| anyhow::anyhow!("a worker panicked"))?
                .push((success, counts));
        }
    })?;
    let done = done
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a worker panicked"))?;
    let mut counts = FilterCounts::default();
    done.iter().for_each(|(_, c)| counts.add(c));
    let successes = done.iter().filter(|(s, _)| *s).count();
    Ok((successes, done.len(), counts))
}

/// One episode driven by ACT, each step recorded with the oracle's label and the held goal.
fn record(
    source: &mut SimSource,
    act: &mut ActController,
    seed: u64,
) -> anyhow::Result<(Episode, bool)> {
    source.start_episode(seed)?;
    act.reset();
    let mut episode = Episode::default();
    let mut status = source.status();
    while !status.episode_done {
        let sample = source.observe()?;
        let env = source.env_mut();
        let (label, state, _) = Oracle.act(env);
        episode.push(Step {
            image: sample.observation.image.clone(),
            proprio: sample.observation.proprio,
            action: label.to_vec6(),
            state: state.0,
        })?;
        episode.goals.push(env.goal_rad().map(|g| g as f32));
        let action = act.act(&sample)?;
        status = source.apply(action)?;
    }
    Ok((episode, status.success == Some(true)))
}

/// Fine-tunes the ACT folder `from` on `data` into `out` for `steps` steps at `lr`, with
/// the sizes and statistics `from` was trained with.
pub fn fine_tune(
    from: &std::path::Path,
    data: &[PathBuf],
    out: &std::path::Path,
    steps: usize,
    lr: f32,
    seed: u64,
    stop: &AtomicBool,
) -> anyhow::Result<pfp_act_train::ActTrainReport> {
    let run_path = from.join("act_run.json");
    let run: RunFile = serde_json::from_slice(&std::fs::read(&run_path).with_context(|| {
        format!(
            "{}: DAgger fine-tunes folders `pfp train --arch act` wrote",
            run_path.display()
        )
    })?)
    .with_context(|| format!("reading {}", run_path.display()))?;
    let cfg = ActTrainConfig {
        steps,
        lr,
        seed,
        ..run.config
    };
    let ds = pfp_dataset::Dataset::open(data)?;
    let layout = pfp_act_train::StateLayout::from_dim(run.spec.state_dim).with_context(|| {
        format!(
            "{}: a state of {} entries is neither ACT layout (6 or 11)",
            run_path.display(),
            run.spec.state_dim
        )
    })?;
    let act = ActData::new(ds, &pfp_api::MODEL_RANGES_RAD, layout);
    let bar = crate::progress::bar(steps as u64, "steps");
    bar.set_prefix("ACT fine-tuning");
    struct Bar(indicatif::ProgressBar);
    impl pfp_act_train::ActProgress for Bar {
        fn step(&self, step: usize, _: usize, loss: f64) {
            self.0.set_position(step as u64);
            self.0.set_message(format!("loss {loss:.4}"));
        }
    }
    let progress = Bar(bar);
    let report = pfp_act_train::train(
        &act,
        out,
        &run.spec,
        &cfg,
        Start::From(from),
        stop,
        &progress,
    )?;
    progress.0.finish_and_clear();
    anyhow::ensure!(
        !report.stopped_early,
        "interrupted; run the same command again to resume"
    );
    Ok(report)
}
