//! `pfp check-arm`: a new arm's first look, with torque off throughout and nothing written.
//! Per joint: the position in ticks and degrees against the calibrated range, the offsets and
//! limits its servo holds against the file, supply voltage (against the kit's rating: 12 V
//! follower, 5 V leader) and temperature. It flags a joint outside its range (torque on
//! would be refused: the servo would jump to the range end) and servos that hold another
//! calibration, naming the other arm's file where they hold that one (swapped ports).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Args;
use pfp_feetech::{ArmRole, Calibration};

use pfp_deploy::arm_check::ArmChecker;
use pfp_deploy::arms::calibration_file;

#[derive(Debug, Args)]
pub struct CheckArmArgs {
    /// Serial port of the arm.
    #[arg(long)]
    pub port: String,
    /// Which arm the port should be: `follower` or `leader`.
    #[arg(long, default_value = "follower")]
    pub arm: String,
    /// The arm's calibration (LeRobot JSON). Default: LeRobot's place for the role.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// The other arm's calibration, to recognise swapped ports. Default: LeRobot's place for
    /// the other role, where it exists.
    #[arg(long)]
    pub other_calibration: Option<PathBuf>,
    /// The arm's rated supply, volts (default: 12 for a follower, 5 for a leader; 5 for a
    /// follower built with 7.4 V motors).
    #[arg(long)]
    pub supply_v: Option<f64>,
    /// Keep reading for this many seconds (move the joints by hand and watch them).
    #[arg(long, default_value_t = 0.0)]
    pub seconds: f64,
    /// The reply window's slack over wire time, ms (the USB adapter's latency; LeRobot
    /// uses 50); by default measured at connect from ping round trips.
    #[arg(long)]
    pub latency_ms: Option<u64>,
}

pub fn run(args: CheckArmArgs) -> anyhow::Result<()> {
    let role = match args.arm.as_str() {
        "follower" => ArmRole::Follower,
        "leader" => ArmRole::Leader,
        other => anyhow::bail!("--arm {other}: use follower or leader"),
    };
    let other_role = match role {
        ArmRole::Follower => ArmRole::Leader,
        ArmRole::Leader => ArmRole::Follower,
    };
    let path = calibration_file(args.calibration.as_deref(), role)?;
    let other = match &args.other_calibration {
        Some(p) => Some(Calibration::load(p)?),
        None => calibration_file(None, other_role)
            .ok()
            .filter(|p| p.exists())
            .and_then(|p| Calibration::load(&p).ok()),
    };
    let mut checker = ArmChecker::open(
        &args.port,
        role,
        &path,
        other,
        args.supply_v,
        args.latency_ms,
    )?;
    let start = Instant::now();
    let check = loop {
        let check = checker.read()?;
        for line in check.lines(&checker.calibration) {
            println!("{line}");
        }
        if start.elapsed().as_secs_f64() >= args.seconds {
            break check;
        }
        std::thread::sleep(Duration::from_millis(250));
    };
    if check.problems.is_empty() {
        println!(
            "{} on {}: every joint within its range, the servos hold {}, supply as rated; \
             torque was off and nothing was written",
            role.as_str(),
            args.port,
            path.display()
        );
        return Ok(());
    }
    for p in &check.problems {
        println!("problem: {p}");
    }
    anyhow::bail!(
        "{} problem(s) on {} (torque was off and nothing was written)",
        check.problems.len(),
        args.port
    )
}
