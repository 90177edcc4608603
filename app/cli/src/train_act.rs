//! `pfp train --arch act`: trains ACT on recorded episodes into a LeRobot checkpoint folder
//! (`pfp eval --policy DIR`, `pfp run --policy DIR` and LeRobot load it), resuming from the
//! folder's last checkpoint.

use std::sync::atomic::Ordering;

use anyhow::Context as _;
use pfp_act_train::{ActData, ActProgress, ActTrainConfig, Start, StateLayout};

use super::train_args::{ActState, STOP, TrainArgs};

struct Bar {
    bar: indicatif::ProgressBar,
    stop_after: Option<usize>,
}

impl ActProgress for Bar {
    fn step(&self, step: usize, _steps: usize, loss: f64) {
        self.bar.set_position(step as u64);
        self.bar.set_message(format!("loss {loss:.4}"));
        if self.stop_after.is_some_and(|n| step >= n) {
            STOP.store(true, Ordering::Relaxed);
        }
    }
}

/// The state's layout: `--act-state`, else the `--init` folder's, else the six joints.
fn state_layout(args: &TrainArgs) -> anyhow::Result<StateLayout> {
    let from_init = match &args.init {
        Some(dir) if dir.is_dir() => {
            // Only the configuration: the weights are read once, by the trainer.
            let config = pfp_act::ActConfig::load(&dir.join("config.json"))?;
            let dim = config.state.as_ref().map_or(0, |s| s.channels());
            Some(StateLayout::from_dim(dim).with_context(|| {
                format!(
                    "{}: a state of {dim} entries is neither ACT layout (6 or 11 entries)",
                    dir.display()
                )
            })?)
        }
        _ => None,
    };
    let given = args.act.act_state.map(ActState::layout);
    if let (Some(given), Some(init)) = (given, from_init) {
        anyhow::ensure!(
            given == init,
            "--act-state gives a state of {} entries, but the --init folder's has {}",
            given.dim(),
            init.dim()
        );
    }
    Ok(given.or(from_init).unwrap_or_default())
}

pub fn run(args: &TrainArgs) -> anyhow::Result<()> {
    anyhow::ensure!(!args.blind, "--blind is for the PFP family, not ACT");
    for (given, flag) in [
        (args.epochs.is_some(), "--epochs (ACT counts --steps)"),
        (args.lambda_priv.is_some(), "--lambda-priv"),
        (
            args.recorded_action_weight.is_some(),
            "--recorded-action-weight",
        ),
        (args.warmup_steps.is_some(), "--warmup-steps"),
        (args.train_only.is_some(), "--train-only"),
    ] {
        anyhow::ensure!(!given, "{flag} is for the PFP family, not ACT");
    }
    anyhow::ensure!(
        args.act.chunk_size != Some(0),
        "--chunk-size must be at least 1"
    );
    let layout = state_layout(args)?;
    let spec = args.act.spec(layout);
    let d = ActTrainConfig::default();
    let cfg = ActTrainConfig {
        steps: args.act.steps.unwrap_or(d.steps),
        batch: args.batch.unwrap_or(d.batch),
        lr: args.lr.unwrap_or(d.lr),
        seed: args.seed,
        shift_px: args.aug.shift_px,
        zoom: args.aug.zoom,
        color_jitter: args.aug.color_jitter,
        hue_mix: args.aug.hue_mix,
        ..d
    };
    let start = match &args.init {
        Some(dir) if dir.is_dir() => Start::From(dir),
        Some(path) => anyhow::bail!(
            "--init {}: ACT starts from a checkpoint folder (config.json, model.safetensors, \
             the processors), not a file",
            path.display()
        ),
        None => Start::Scratch,
    };
    let ds = pfp_dataset::Dataset::open(&super::train_data::episode_dirs(args, false)?)?;
    let without = ds.episodes().iter().filter(|e| !e.header.goals).count();
    if without > 0 {
        eprintln!(
            "warning: {without} of {} episodes were recorded without the arm's held goals; \
             their goals are rebuilt from the labels, which is exact only where the labels \
             were executed (no --action-noise, no DAgger rollouts): collect them again for ACT",
            ds.episodes().len()
        );
    }
    // The simulator model's joint ranges: the goals stay within them, and LeRobot's gripper
    // percent spans the gripper's (as the deployment loop converts it).
    let data = ActData::new(ds, &pfp_api::MODEL_RANGES_RAD, layout);
    ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let bar = pfp_lab::progress::bar(cfg.steps as u64, "steps");
    bar.set_prefix("ACT");
    let progress = Bar {
        bar,
        stop_after: args.stop_after_steps,
    };
    let report = pfp_act_train::train(&data, &args.out, &spec, &cfg, start, &STOP, &progress)?;
    progress.bar.finish_and_clear();
    println!(
        "ACT: {} steps ({} this run) on {} samples from {} episodes; loss {:.4} (L1 {:.4}, KL {:.4}); \
         {:.1} samples/s; {:.0} s this run, {:.0} s in all; {:.1} M parameters ({:.1} M trained)",
        report.steps,
        report.steps_this_run,
        data.ds.len(),
        data.ds.episodes().len(),
        report.loss,
        report.l1,
        report.kl,
        report.samples_per_s,
        report.seconds,
        report.total_seconds,
        report.parameters as f64 / 1e6,
        report.trained_parameters as f64 / 1e6,
    );
    if report.stopped_early {
        anyhow::bail!(
            "stopped at step {}; the checkpoint in {} is saved: run the same command again to resume",
            report.steps,
            args.out.display()
        );
    }
    println!(
        "checkpoint folder: {} (pfp eval --policy {0})",
        args.out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train_args::ActArgs;

    /// The latency bench's small fixture is the size `pfp train --arch act` trains.
    #[test]
    fn the_small_size_is_the_fixtures() {
        let args = ActArgs {
            act_size: None,
            chunk_size: None,
            steps: None,
            kl_weight: None,
            act_state: None,
        };
        let (s, f) = (
            args.spec(StateLayout::Joints),
            pfp_act::fixture::Fixture::small(96, 96),
        );
        let z = f.size;
        assert_eq!(
            (s.dim_model, s.n_heads, s.dim_feedforward, s.chunk_size),
            (z.dim_model, z.n_heads, z.dim_feedforward, f.chunk_size)
        );
        assert_eq!(
            (s.n_encoder_layers, s.n_decoder_layers, s.latent_dim),
            (z.n_encoder_layers, z.n_decoder_layers, z.latent_dim)
        );
    }
}
