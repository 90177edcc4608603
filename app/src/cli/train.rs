//! `pfp train`: trains a policy on recorded episodes, resuming from the last checkpoint in
//! the output folder: the PFP family here, ACT in [`super::train_act`].

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use clap::Args;
use indicatif::ProgressBar;
use pfp_train::{EpochReport, Progress, TrainConfig};

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Data set folder(s) written by `pfp collect` or `pfp dagger` (repeatable).
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// Output folder: checkpoints, history and the final model.safetensors. Running the same
    /// command again resumes from its last checkpoint.
    #[arg(long)]
    pub out: PathBuf,
    /// λ_priv, the weight of the privileged-state loss [default: 1] (the PFP family).
    #[arg(long)]
    pub lambda_priv: Option<f32>,
    /// Passes over the training split (may be raised when resuming) [default: 20] (the PFP
    /// family; ACT counts `--steps`).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Seed of initialisation, shuffling, augmentation and the validation split.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Peak learning rate [default: 3e-4; ACT: 1e-4, constant].
    #[arg(long)]
    pub lr: Option<f32>,
    /// Samples per optimizer step [default: 64; ACT: 8].
    #[arg(long)]
    pub batch: Option<usize>,
    /// Start from this model's weights and normalisation (fine-tuning): a `pfp train`
    /// model.safetensors, or an exported .onnx file such as assets/models/pfp_int8.onnx (its
    /// 8-bit weights dequantized). ACT: a checkpoint folder (`pfp train --arch act` output or
    /// LeRobot's).
    #[arg(long)]
    pub init: Option<PathBuf>,
    #[command(flatten)]
    pub aug: AugArgs,
    /// Learning-rate warm-up, optimizer steps, then cosine decay [default: 300] (the PFP
    /// family).
    #[arg(long)]
    pub warmup_steps: Option<usize>,
    /// Checkpoint and stop once the run has taken this many optimizer steps in all (as on
    /// Ctrl-C; rerun without it to continue).
    #[arg(long)]
    pub stop_after_steps: Option<usize>,
    /// The learned-blind control: zero the RGB input in training and at inference (recorded
    /// in the model file and its ONNX export).
    #[arg(long)]
    pub blind: bool,
    /// The network: `pfp` (the forced state bottleneck), `bypass` (the controller also sees the
    /// image features), `concat` (image and proprioception features to the action, no state
    /// head), all recorded in the model file and its ONNX export; or `act` (Action Chunking
    /// with Transformers, written as a LeRobot checkpoint folder).
    #[arg(long, default_value = "pfp", value_parser = parse_arch)]
    pub arch: TrainArch,
    #[command(flatten)]
    pub act: super::train_act::ActArgs,
}

/// What `--arch` trains.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrainArch {
    Net(pfp_net::Arch),
    Act,
}

fn parse_arch(s: &str) -> Result<TrainArch, String> {
    if s == "act" {
        return Ok(TrainArch::Act);
    }
    pfp_net::Arch::parse(s)
        .map(TrainArch::Net)
        .ok_or_else(|| format!("`{s}`: use pfp, bypass, concat or act"))
}

/// Training-time image augmentation.
#[derive(Debug, Clone, Args)]
pub struct AugArgs {
    /// Largest random image shift, pixels.
    #[arg(long, default_value_t = TrainConfig::default().shift_px)]
    pub shift_px: f32,
    /// Largest random zoom, as a fraction (0.1 = ±10 %).
    #[arg(long, default_value_t = TrainConfig::default().zoom)]
    pub zoom: f32,
    /// Brightness and per-channel colour jitter strength.
    #[arg(long, default_value_t = TrainConfig::default().color_jitter)]
    pub color_jitter: f32,
    /// Cross-channel colour mixing strength (hue changes).
    #[arg(long, default_value_t = TrainConfig::default().hue_mix)]
    pub hue_mix: f32,
}

impl AugArgs {
    /// `cfg` with these augmentation settings.
    pub fn apply(&self, cfg: TrainConfig) -> TrainConfig {
        TrainConfig {
            shift_px: self.shift_px,
            zoom: self.zoom,
            color_jitter: self.color_jitter,
            hue_mix: self.hue_mix,
            ..cfg
        }
    }
}

pub(super) static STOP: AtomicBool = AtomicBool::new(false);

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
        let bar = crate::progress::bar(steps as u64, "steps");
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

/// The strong augmentation of the shipped model's last stage (shift, zoom, colour, hue), as
/// `pfp train` flags.
pub(crate) const STRONG_AUG: [&str; 8] = [
    "--shift-px",
    "6",
    "--zoom",
    "0.15",
    "--color-jitter",
    "0.4",
    "--hue-mix",
    "0.4",
];

pub fn config_from(args: &TrainArgs, arch: pfp_net::Arch) -> TrainConfig {
    let d = TrainConfig::default();
    args.aug.apply(TrainConfig {
        epochs: args.epochs.unwrap_or(d.epochs),
        lambda_priv: args.lambda_priv.unwrap_or(d.lambda_priv),
        warmup_steps: args.warmup_steps.unwrap_or(d.warmup_steps),
        seed: args.seed,
        lr: args.lr.unwrap_or(d.lr),
        batch: args.batch.unwrap_or(d.batch),
        blind: args.blind,
        arch,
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
    let init = args
        .init
        .as_deref()
        .map(crate::rollout::load_model)
        .transpose()?;
    ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let report = pfp_train::train(
        &args.data,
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
