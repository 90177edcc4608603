//! `pfp replay`: sends one recorded episode's `action` column to the follower at the data
//! set's rate, through the driver's safety (as `lerobot-replay` does, plus a slow approach to
//! the first recorded pose and motor protection).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use clap::Args;
use pfp_feetech::replay::{ReplayConfig, replay};
use pfp_feetech::teleop::LeaderCheck;
use pfp_feetech::{ArmRole, Safety};

use pfp_deploy::arms::{calibration_file, open_arm};

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The recorded LeRobot data set folder.
    #[arg(long)]
    pub dataset: PathBuf,
    /// Stream each frame's recorded goal (degrees) and the goal written (ticks; with `--sim`:
    /// the simulator's goals and joints, degrees) to a Rerun viewer (`rerun`, `rerun=ADDR`) or
    /// file (`rerun-save=FILE.rrd`, or `rerun=FILE.rrd`).
    #[arg(long, value_parser = pfp_rerun::Target::parse)]
    pub display: Option<pfp_rerun::Target>,
    /// The episode to replay (numbered from 0).
    #[arg(long)]
    pub episode: u64,
    /// Serial port of the follower arm.
    #[arg(long, required_unless_present = "sim", conflicts_with = "sim")]
    pub follower: Option<String>,
    /// Replay into the simulator instead: the episode's recorded domain and seed (or
    /// `--domain`/`--seed`), the recorded goals stepped at the simulator's own rate; reports
    /// whether the episode succeeds there.
    #[arg(long)]
    pub sim: bool,
    /// With `--sim`: the domain, where the episode was not recorded in the simulator.
    #[arg(long, requires = "sim")]
    pub domain: Option<String>,
    /// With `--sim`: the episode seed, where the episode was not recorded in the simulator.
    #[arg(long, requires = "sim")]
    pub seed: Option<u64>,
    /// Follower calibration (LeRobot JSON). Default: LeRobot's place for `so101_follower/follower`.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Replay rate (default: the data set's fps).
    #[arg(long)]
    pub fps: Option<f64>,
    /// The arm joints' units in the data set: `degrees` (LeRobot's `use_degrees=True`, its
    /// default from 0.4, and this app's recordings) or `range_m100_100` (`use_degrees=False`,
    /// the default before); `auto` reads them from the data set and refuses where it cannot
    /// tell.
    #[arg(long, value_enum, default_value = "auto")]
    pub units: pfp_deploy::joint_units::UnitsFlag,
    #[command(flatten)]
    pub confirm: super::protection_args::ConfirmArgs,
    #[command(flatten)]
    pub speed: super::speed_args::SpeedArgs,
    #[command(flatten)]
    pub protection: super::protection_args::ProtectionArgs,
    /// How far the follower may start from the first recorded pose before it approaches it
    /// slowly, degrees.
    #[arg(long, default_value_t = LeaderCheck::default().max_mismatch_deg)]
    pub max_mismatch_deg: f64,
    /// The reply window's slack over wire time, ms (the USB adapter's latency; LeRobot
    /// uses 50); by default measured at connect from ping round trips.
    #[arg(long)]
    pub latency_ms: Option<u64>,
}

/// Set by Ctrl-C: the replay ends and the follower's torque goes off.
static STOP: AtomicBool = AtomicBool::new(false);

pub fn run(args: ReplayArgs) -> anyhow::Result<()> {
    let actions =
        pfp_lerobot::read_episode_actions(&args.dataset, args.episode).with_context(|| {
            format!(
                "reading episode {} of {}",
                args.episode,
                args.dataset.display()
            )
        })?;
    let units = pfp_deploy::joint_units::dataset_units(args.units, &args.dataset)?;
    let Some(port) = args.follower.as_deref() else {
        let spans = pfp_deploy::joint_units::model_half_spans_rad();
        let goals = pfp_lab::sim_replay::goals_rad(&actions, units, &spans)?;
        let replay = super::replay_sim::SimReplay {
            dataset: &args.dataset,
            episode: args.episode,
            domain: args.domain.as_deref(),
            seed: args.seed,
            display: args.display.as_ref(),
        };
        return super::replay_sim::run(&replay, &goals);
    };
    let fps = args.fps.unwrap_or(actions.fps);
    anyhow::ensure!(fps > 0.0 && fps <= 1000.0, "--fps must be in (0, 1000]");
    let calibration = calibration_file(args.calibration.as_deref(), ArmRole::Follower)?;
    // Range units are relative to this arm's calibrated ranges, as LeRobot reads them.
    let spans = pfp_deploy::joint_units::calibrated_half_spans_rad(
        &pfp_feetech::Calibration::load(&calibration)?,
    )?;
    let goals = pfp_lab::sim_replay::goals_rad(&actions, units, &spans)?;
    let writes = args.confirm.eeprom_writes();
    let mut follower = open_arm(
        port,
        ArmRole::Follower,
        &calibration,
        args.latency_ms,
        writes,
    )?;
    follower.set_safety(Safety {
        limits: args.speed.limits()?,
        halt: args.protection.halt_mode()?,
        thresholds: args.protection.thresholds()?,
    });
    ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let config = ReplayConfig {
        fps,
        approach: LeaderCheck {
            max_mismatch_deg: args.max_mismatch_deg,
            ..LeaderCheck::default()
        },
        telemetry: !args.protection.no_telemetry,
        watchdog: Some(args.protection.watchdog()?),
        ..ReplayConfig::default()
    };
    let mut view = args
        .display
        .as_ref()
        .map(|t| pfp_rerun::CycleView::spawn(t, "replay"))
        .transpose()?;
    let report = replay(&mut follower, &goals, &config, &STOP, |frame, written| {
        if let Some(v) = view.as_mut() {
            let recorded = goals.get(frame).map(|g| g.map(f64::to_degrees));
            v.cycle(pfp_rerun::Cycle {
                series: [
                    ("recorded", recorded),
                    ("goal", Some(written.map(f64::from))),
                    ("", None),
                ],
            });
        }
    });
    if let Some(v) = view {
        let s = v.finish();
        println!(
            "Rerun view: {} frames logged, {} dropped, {} failed",
            s.logged, s.skipped, s.failed
        );
    }
    println!(
        "replayed {} of {} frames of episode {} in {:.2} s at {fps} fps; {} approach cycles, {} \
         frames slowed by the step limit{}",
        report.frames,
        goals.len(),
        args.episode,
        report.elapsed.as_secs_f64(),
        report.approach_cycles,
        report.limited_frames,
        if report.stopped {
            "; stopped by Ctrl-C"
        } else {
            ""
        }
    );
    match report.error {
        Some(e) => {
            Err(anyhow::Error::new(e).context("replay stopped; the follower's torque is off"))
        }
        None => Ok(()),
    }
}
