//! `pfp train`: trains a policy on recorded episodes, resuming from the last checkpoint in
//! the output folder: the PFP family here, ACT in [`super::train_act`]; the arguments are in
//! [`super::train_args`].

use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use indicatif::ProgressBar;
use pfp_train::{EpochReport, Progress, TrainConfig};

use super::train_args::{STOP, TrainArch, TrainArgs};

/// A progress bar per epoch and one printed line per finished epoch.
pub struct BarProgress {
    bar: std::sync::Mutex<Option<ProgressBar>>,
    /// Raise `stop` once this many steps are done.
    stop_after: Option<(usize, &'static AtomicBool)>,
}

impl BarProgress {
    pub fn new() -> Self {
        Self {
            bar: std::sync::Mutex::new(None),
            stop_after: None,
        }
    }
}

impl Progress for BarProgress {
    fn epoch_started(&self, epoch: usize, epochs: usize, steps: usize) {
        let bar = pfp_lab::progress::bar(steps as u64, "steps");
        bar.set_prefix(format!("epoch {}/{epochs}", epoch + 1));
        if let Ok(mut b) = self.bar.lock() {
            *b = Some(bar);
        }
    }
    fn step(&self, global_step: usize, done: usize, loss: f64) {
        if let Some((n, stop)) = self.stop_after
            && global_step >= n
        {
            stop.store(true, Ordering::Relaxed);
        }
        if let Ok(b) = self.bar.lock()
            && let Some(bar) = b.as_ref()
        {
            bar.set_position(done as u64);
            bar.set_message(format!("loss {loss:.4}"));
        }
    }
    fn epoch_finished(&self, r: &EpochReport) {
        if let Ok(mut b) = self.bar.lock()
            && let Some(bar) = b.take()
        {
            bar.finish_and_clear();
        }
        println!(
            "epoch {:>3}: train loss {:.4} | val loss {:.4} (action {:.4}, gripper {:.4}, state {:.4}, grasp {:.4}) | cube {:.1} mm, target {:.1} mm | {:.0} samples/s, {:.0} s",
            r.epoch,
            r.train_loss,
            r.val_loss,
            r.val_action_mse,
            r.val_gripper_bce,
            r.val_state_mse,
            r.val_grasp_bce,
            r.val_cube_error_mm,
            r.val_target_error_mm,
            r.samples_per_s,
            r.seconds
        );
    }
}

pub fn config_from(args: &TrainArgs, arch: pfp_net::Arch) -> TrainConfig {
    let d = TrainConfig::default();
    args.aug.apply(TrainConfig {
        epochs: args.epochs.unwrap_or(d.epochs),
        lambda_priv: args.lambda_priv.unwrap_or(d.lambda_priv),
        recorded_action_weight: args
            .recorded_action_weight
            .unwrap_or(d.recorded_action_weight),
        warmup_steps: args.warmup_steps.unwrap_or(d.warmup_steps),
        seed: args.seed,
        lr: args.lr.unwrap_or(d.lr),
        batch: args.batch.unwrap_or(d.batch),
        blind: args.blind,
        arch,
        train_only: args.train_only.map_or(d.train_only, |t| t.get()),
        ..d
    })
}

pub fn run(args: TrainArgs) -> anyhow::Result<()> {
    let arch = match args.arch {
        TrainArch::Act => return super::train_act::run(&args),
        TrainArch::Net(a) => a,
    };
    if let Some(flag) = args.act.given() {
        anyhow::bail!("{flag} is for --arch act");
    }
    let cfg = config_from(&args, arch);
    anyhow::ensure!(
        cfg.train_only == pfp_train::TrainOnly::All || args.init.is_some(),
        "--train-only perception keeps the controller of the --init model: give --init"
    );
    let init = args
        .init
        .as_deref()
        .map(pfp_deploy::policy::load_model)
        .transpose()?;
    let data = super::train_data::episode_dirs(&args, true)?;
    ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let report = pfp_train::train(
        &data,
        &args.out,
        &cfg,
        init.as_ref(),
        &STOP,
        &BarProgress {
            stop_after: args.stop_after_steps.map(|n| (n, &STOP)),
            ..BarProgress::new()
        },
    )?;
    let history = serde_json::to_string_pretty(&report.history)?;
    std::fs::write(args.out.join("history.json"), history)
        .with_context(|| format!("writing {}", args.out.join("history.json").display()))?;
    match &report.model {
        Some(path) => println!(
            "trained on {} samples from {} episodes ({} held out); model: {}",
            report.train_samples,
            report.episodes,
            report.val_samples,
            path.display()
        ),
        None => anyhow::bail!(
            "interrupted; checkpoint saved in {}: run the same command again to resume",
            args.out.display()
        ),
    }
    Ok(())
}
