//! `pfp calibrate`: homing offsets and joint ranges, saved as a LeRobot calibration file.

use std::io::BufRead as _;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use clap::{Args, ValueEnum};
use pfp_feetech::{ArmRole, Bus, So101Arm, calibrate};

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Role {
    Follower,
    Leader,
}

impl From<Role> for ArmRole {
    fn from(r: Role) -> Self {
        match r {
            Role::Follower => ArmRole::Follower,
            Role::Leader => ArmRole::Leader,
        }
    }
}

#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Serial port of the arm's bus.
    #[arg(long)]
    pub port: String,
    #[arg(long, value_enum)]
    pub arm: Role,
    /// Calibration file to write (LeRobot's JSON format).
    #[arg(long)]
    pub out: PathBuf,
    /// Non-interactive: take the present pose as mid-range, then record ranges this long.
    #[arg(long)]
    pub seconds: Option<f64>,
}

fn wait_for_enter(prompt: &str) -> anyhow::Result<()> {
    eprintln!("{prompt}");
    let mut line = String::new();
    let n = std::io::stdin().lock().read_line(&mut line)?;
    anyhow::ensure!(
        n > 0,
        "standard input closed (use --seconds N to run without prompts)"
    );
    Ok(())
}

pub fn run(args: CalibrateArgs) -> anyhow::Result<()> {
    let bus = Bus::open(&args.port, pfp_feetech::registers::DEFAULT_BAUD)?;
    let mut arm = So101Arm::connect(bus, args.arm.into())?;
    if args.seconds.is_none() {
        wait_for_enter(&format!(
            "This writes new homing offsets and limits into the motors on {} (the {} arm; \
             Ctrl-C to cancel). Move the arm to the middle of its range of motion, then press \
             Enter.",
            args.port,
            ArmRole::from(args.arm).as_str()
        ))?;
    }
    let offsets = calibrate::begin(&mut arm)?;
    let done = Arc::new(AtomicBool::new(false));
    let deadline = match args.seconds {
        Some(s) => Some(
            Instant::now()
                + Duration::try_from_secs_f64(s).context("--seconds must be positive")?,
        ),
        None => {
            eprintln!(
                "Move every joint but wrist_roll through its whole range; press Enter to stop."
            );
            let flag = done.clone();
            std::thread::Builder::new()
                .name("calibrate-stdin".into())
                .spawn(move || {
                    let mut line = String::new();
                    let _ = std::io::stdin().lock().read_line(&mut line);
                    flag.store(true, Ordering::SeqCst);
                })?;
            None
        }
    };
    let mut ranges = calibrate::RangeRecorder::default();
    while !done.load(Ordering::SeqCst) && deadline.is_none_or(|d| Instant::now() < d) {
        ranges.update(&arm.read_state()?.position);
        std::thread::sleep(Duration::from_millis(5));
    }
    let calibration = calibrate::finish(&mut arm, offsets, &ranges)?;
    calibration.save(&args.out)?;
    for (name, c) in &calibration.motors {
        eprintln!(
            "{name:<14} id {}  offset {:>5}  range {:>4}..{:<4}",
            c.id, c.homing_offset, c.range_min, c.range_max
        );
    }
    println!(
        "calibration written to {} ({} samples)",
        args.out.display(),
        ranges.samples
    );
    Ok(())
}
