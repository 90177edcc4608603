//! `pfp teleop`: the leader arm drives the follower through both calibrations.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::Context as _;
use clap::Args;
use pfp_feetech::teleop::{LeaderCheck, TeleopConfig, teleoperate};
use pfp_feetech::{ArmRole, Safety};

#[derive(Debug, Args)]
pub struct TeleopArgs {
    /// Serial port of the leader arm.
    #[arg(long)]
    pub leader: String,
    /// Stream each cycle's leader and follower positions and goals to a Rerun viewer
    /// (`rerun`, `rerun=ADDR`) or file (`rerun-save=FILE.rrd`, or `rerun=FILE.rrd`).
    #[arg(long, value_parser = pfp_rerun::Target::parse)]
    pub display: Option<pfp_rerun::Target>,
    /// Serial port of the follower arm.
    #[arg(long)]
    pub follower: String,
    /// Leader calibration (LeRobot JSON). Default: LeRobot's place for `so101_leader/leader`.
    #[arg(long)]
    pub leader_calibration: Option<PathBuf>,
    /// Follower calibration (LeRobot JSON). Default: LeRobot's place for `so101_follower/follower`.
    #[arg(long)]
    pub follower_calibration: Option<PathBuf>,
    /// Loop rate.
    #[arg(long, default_value_t = 60.0)]
    pub fps: f64,
    /// Stop after this many seconds (default: run until killed).
    #[arg(long)]
    pub seconds: Option<f64>,
    #[command(flatten)]
    pub confirm: super::protection_args::ConfirmArgs,
    #[command(flatten)]
    pub speed: super::speed_args::SpeedArgs,
    #[command(flatten)]
    pub protection: super::protection_args::ProtectionArgs,
    /// The reply window's slack over wire time, ms (the USB adapter's latency; LeRobot
    /// uses 50); by default measured at connect from ping round trips.
    #[arg(long)]
    pub latency_ms: Option<u64>,
    /// Refuse to start when leader and follower disagree by more than --max-mismatch-deg
    /// (instead of moving the follower there slowly).
    #[arg(long)]
    pub strict: bool,
    /// The largest leader/follower difference at the start, degrees.
    #[arg(long, default_value_t = LeaderCheck::default().max_mismatch_deg)]
    pub max_mismatch_deg: f64,
}

/// Set by Ctrl-C or SIGTERM: the loop ends and the follower's torque goes off, as on `--seconds`.
static STOP: AtomicBool = AtomicBool::new(false);

use pfp_deploy::arms::{calibration_file, open_arm as open};

pub fn run(args: TeleopArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.fps > 0.0 && args.fps <= 1000.0,
        "--fps must be in (0, 1000]"
    );
    let leader_cal = calibration_file(args.leader_calibration.as_deref(), ArmRole::Leader)?;
    let follower_cal = calibration_file(args.follower_calibration.as_deref(), ArmRole::Follower)?;
    let writes = args.confirm.eeprom_writes();
    let mut leader = open(
        &args.leader,
        ArmRole::Leader,
        &leader_cal,
        args.latency_ms,
        writes,
    )?;
    let mut follower = open(
        &args.follower,
        ArmRole::Follower,
        &follower_cal,
        args.latency_ms,
        writes,
    )?;
    for (name, arm) in [("leader", &leader), ("follower", &follower)] {
        if let Some(fit) = arm.bus().latency_fit() {
            println!("{name} bus: {fit}");
        }
    }
    follower.set_safety(Safety {
        limits: args.speed.limits()?,
        halt: args.protection.halt_mode()?,
        thresholds: args.protection.thresholds()?,
    });
    let duration = args
        .seconds
        .map(Duration::try_from_secs_f64)
        .transpose()
        .context("--seconds must be positive")?;
    ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let config = TeleopConfig {
        fps: args.fps,
        duration,
        check: LeaderCheck {
            max_mismatch_deg: args.max_mismatch_deg,
            strict: args.strict,
            ..LeaderCheck::default()
        },
        telemetry: !args.protection.no_telemetry,
        watchdog: Some(args.protection.watchdog()?),
        ..TeleopConfig::default()
    };
    let mut view = args
        .display
        .as_ref()
        .map(|t| pfp_rerun::CycleView::spawn(t, "teleop"))
        .transpose()?;
    let report = teleoperate(&mut leader, &mut follower, config, &STOP, |c| {
        if let Some(v) = view.as_mut() {
            v.cycle(pfp_rerun::Cycle {
                series: [
                    ("leader", Some(c.leader)),
                    ("follower", c.follower),
                    ("goal", Some(c.goals.map(f64::from))),
                ],
            });
        }
    });
    if let Some(v) = view {
        let s = v.finish();
        println!(
            "Rerun view: {} cycles logged, {} dropped, {} failed",
            s.logged, s.skipped, s.failed
        );
    }
    println!(
        "teleop: {} cycles in {:.2} s = {:.1} Hz (target {}), {} skipped; failed cycles {} (leader reads {}, follower reads {}, follower writes {})",
        report.cycles,
        report.elapsed.as_secs_f64(),
        report.rate_hz(),
        args.fps,
        report.skipped_cycles,
        report.failed_cycles,
        report.leader_read_errors,
        report.follower_read_errors,
        report.follower_write_errors
    );
    for (name, s) in [
        ("leader", report.leader_bus),
        ("follower", report.follower_bus),
    ] {
        println!(
            "{name} bus: {} transactions, {} retries, {} timeouts, {} corrupt, {} wrong id, {} resyncs, {} failed",
            s.transactions, s.retries, s.timeouts, s.corrupt, s.wrong_id, s.resyncs, s.failures
        );
    }
    print!("follower motors:");
    for (motor, t) in pfp_feetech::MOTORS.iter().zip(&report.telemetry) {
        if let Some(t) = t {
            print!(
                " {} {:.0} °C {:.0} % {:.1} V;",
                motor.name, t.temperature_c, t.load_pct, t.voltage_v
            );
        }
    }
    println!(" {} telemetry warnings", report.warnings);
    if report.approached {
        println!("the follower started away from the leader and approached it slowly");
    }
    match report.error {
        Some(e) => Err(anyhow::Error::new(e).context("teleop stopped")),
        None => Ok(()),
    }
}
