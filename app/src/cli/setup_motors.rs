//! `pfp setup-motors`: ids 1..6 and 1 Mbaud, one motor at a time (gripper first), resumable.

use std::io::BufRead as _;

use anyhow::Context as _;
use clap::Args;
use pfp_feetech::setup::{SetupOutcome, setup_motor};
use pfp_feetech::{MOTORS, so101};

#[derive(Debug, Args)]
pub struct SetupMotorsArgs {
    /// Serial port of the bus.
    #[arg(long)]
    pub port: String,
    /// Set up only this motor (no prompt), e.g. `gripper`.
    #[arg(long, conflicts_with = "from")]
    pub motor: Option<String>,
    /// Resume at this motor (the order is gripper, wrist_roll, …, shoulder_pan).
    #[arg(long)]
    pub from: Option<String>,
}

fn motor(name: &str) -> anyhow::Result<so101::Motor> {
    let names: Vec<&str> = MOTORS.iter().map(|m| m.name).collect();
    so101::motor_by_name(name)
        .with_context(|| format!("unknown motor `{name}` (one of {})", names.join(", ")))
}

fn set_one(port: &str, m: so101::Motor) -> anyhow::Result<()> {
    match setup_motor(port, m)? {
        SetupOutcome::AlreadySet => println!("{}: already id {} at 1 Mbaud", m.name, m.id),
        SetupOutcome::Assigned { from_id, from_baud } => {
            println!(
                "{}: id {from_id} at {from_baud} baud -> id {} at 1 Mbaud",
                m.name, m.id
            );
        }
    }
    Ok(())
}

pub fn run(args: SetupMotorsArgs) -> anyhow::Result<()> {
    if let Some(name) = &args.motor {
        return set_one(&args.port, motor(name)?);
    }
    let order: Vec<so101::Motor> = MOTORS.iter().rev().copied().collect();
    let start = match &args.from {
        Some(name) => {
            let m = motor(name)?;
            order.iter().position(|o| o.id == m.id).unwrap_or(0)
        }
        None => 0,
    };
    for m in &order[start..] {
        eprintln!(
            "Connect the controller board to the `{}` motor only, then press Enter.",
            m.name
        );
        let mut line = String::new();
        let n = std::io::stdin().lock().read_line(&mut line)?;
        anyhow::ensure!(
            n > 0,
            "standard input closed; resume with `--from {}`",
            m.name
        );
        set_one(&args.port, *m)
            .with_context(|| format!("setting up {} (resume with `--from {}`)", m.name, m.name))?;
    }
    Ok(())
}
