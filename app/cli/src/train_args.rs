//! `pfp train`'s arguments, for the PFP family and for ACT (`--arch act`), and the flag that
//! Ctrl-C raises to end training at the next step.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use clap::Args;
use pfp_act_train::{ActSpec, StateLayout};
use pfp_api::IMAGE_SIDE;
use pfp_train::TrainConfig;

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Data set folder(s), repeatable and mixed: written by `pfp collect` or `pfp dagger`, or
    /// LeRobot v3.0 sets recorded by `pfp run --record`, the app or LeRobot (read through
    /// `observation.state`, `action` and one camera's video, imported once into
    /// `OUT/imported/`; they carry no scene-state labels, so the PFP family learns their
    /// actions only).
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    #[command(flatten)]
    pub recorded: RecordedArgs,
    /// Output folder: checkpoints, history and the final model.safetensors. Running the same
    /// command again resumes from its last checkpoint.
    #[arg(long)]
    pub out: PathBuf,
    /// λ_priv, the weight of the privileged-state loss [default: 1] (the PFP family).
    #[arg(long)]
    pub lambda_priv: Option<f32>,
    /// The weight of the recorded sets' action terms, against 1 for simulator episodes
    /// [default: 1] (the PFP family). 0: the recordings teach only through their state labels
    /// (`--hindsight-labels`), not through their actions.
    #[arg(long, value_name = "W")]
    pub recorded_action_weight: Option<f32>,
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
    /// Which layers learn: `all`, or `perception` (the PFP's image encoder, proprioception MLP
    /// and state head; the controller keeps the `--init` model's weights) [default: all].
    #[arg(long, value_enum)]
    pub train_only: Option<TrainOnlyArg>,
    #[command(flatten)]
    pub act: ActArgs,
}

/// How recorded LeRobot sets among `--data` are read.
#[derive(Debug, Clone, Args)]
pub struct RecordedArgs {
    /// The arm joints' units in recorded sets: read from each set (this app marks its own),
    /// else told from its statistics; an ambiguous set is an error that asks for this flag.
    #[arg(long, value_enum, default_value_t)]
    pub units: pfp_deploy::joint_units::UnitsFlag,
    /// For sets in LeRobot's range units: the follower's calibration (LeRobot JSON) that they
    /// are relative to [default: the simulator model's ranges, as `pfp replay --sim` reads
    /// them].
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// The camera to learn from, where a recorded set has several (`front` or
    /// `observation.images.front`).
    #[arg(long)]
    pub camera: Option<String>,
    /// Label recorded frames with the scene state that each episode's grasp and release show
    /// through the arm's forward kinematics: the cube where the gripper closed on it, the
    /// target where it opened (from the recorded joints only; see `app/README.md`).
    #[arg(long)]
    pub hindsight_labels: bool,
}

/// `--train-only`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TrainOnlyArg {
    All,
    Perception,
}

impl TrainOnlyArg {
    pub fn get(self) -> pfp_train::TrainOnly {
        match self {
            Self::All => pfp_train::TrainOnly::All,
            Self::Perception => pfp_train::TrainOnly::Perception,
        }
    }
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

pub static STOP: AtomicBool = AtomicBool::new(false);

/// ACT's sizes and schedule (`--arch act` only).
#[derive(Debug, Clone, Args)]
pub struct ActArgs {
    /// ACT's size: `small` (dim 256, 8 heads, feed-forward 1024, 4 + 1 layers, chunks of 20;
    /// 18.7 M parameters with the ResNet-18) or `default` (LeRobot's: dim 512, feed-forward
    /// 3200, chunks of 100; 51.6 M).
    #[arg(long, value_parser = ["small", "default"])]
    pub act_size: Option<String>,
    /// Actions per chunk [default: the size's].
    #[arg(long)]
    pub chunk_size: Option<usize>,
    /// ACT: optimizer steps in all (may be raised when resuming) [default: 20000].
    #[arg(long)]
    pub steps: Option<usize>,
    /// ACT: the weight β of the KL term [default: 10].
    #[arg(long)]
    pub kl_weight: Option<f32>,
    /// ACT: what `observation.state` holds: `joints` (the six joint positions, LeRobot's
    /// SO-101 layout) or `proprio` (those and the arm's five joint velocities, the 11-D
    /// proprioception the PFP family sees) [default: joints; from `--init`, the folder's].
    #[arg(long, value_enum)]
    pub act_state: Option<ActState>,
}

/// `--act-state`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ActState {
    Joints,
    Proprio,
}

impl ActState {
    pub fn layout(self) -> StateLayout {
        match self {
            Self::Joints => StateLayout::Joints,
            Self::Proprio => StateLayout::Proprio,
        }
    }
}

impl ActArgs {
    /// The first ACT flag given, for the PFP family to refuse.
    pub fn given(&self) -> Option<&'static str> {
        [
            (self.act_size.is_some(), "--act-size"),
            (self.chunk_size.is_some(), "--chunk-size"),
            (self.steps.is_some(), "--steps"),
            (self.kl_weight.is_some(), "--kl-weight"),
            (self.act_state.is_some(), "--act-state"),
        ]
        .into_iter()
        .find_map(|(given, flag)| given.then_some(flag))
    }

    /// The network to train, its state in `layout`.
    pub fn spec(&self, layout: StateLayout) -> ActSpec {
        let mut s = ActSpec::lerobot_default([IMAGE_SIDE, IMAGE_SIDE], layout.dim(), 6, 100);
        if self.act_size.as_deref() != Some("default") {
            s.chunk_size = 20;
            s.dim_model = 256;
            s.dim_feedforward = 1024;
        }
        if let Some(k) = self.chunk_size {
            s.chunk_size = k;
        }
        if let Some(beta) = self.kl_weight {
            s.kl_weight = beta;
        }
        s
    }
}
