//! `pfp setup-motors`: ids 1..6 and 1 Mbaud, one motor at a time (gripper first), resumable.

use std::io::BufRead as _;

use anyhow::Context as _;
use clap::Args;
use pfp_feetech::registers::DEFAULT_BAUD;
use pfp_feetech::setup::{SetupOutcome, find_single_motor, setup_motor};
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
    /// Write without asking, for scripts (with `--motor`; the step-by-step set-up asks at each
    /// motor's Enter).
    #[arg(long)]
    pub yes: bool,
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

/// With `--motor` and without `--yes`: says what would be written into the connected motor's
/// EEPROM and asks first. Nothing is asked when the motor is already set up.
fn confirm_one(port: &str, m: so101::Motor) -> anyhow::Result<bool> {
    let (id, baud) = find_single_motor(port)?;
    if id == m.id && baud == DEFAULT_BAUD {
        return Ok(true);
    }
    pfp_deploy::arms::confirm(&format!(
        "Write id {} and 1 Mbaud into the motor found at id {id}, {baud} baud, on {port} \
         (its EEPROM; use --yes in scripts)?",
        m.id
    ))
}

pub fn run(args: SetupMotorsArgs) -> anyhow::Result<()> {
    if let Some(name) = &args.motor {
        let m = motor(name)?;
        if !args.yes && !confirm_one(&args.port, m)? {
            anyhow::bail!("nothing written to {} (answer y, or pass --yes)", m.name);
        }
        return set_one(&args.port, m);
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
            "Connect the controller board to the `{}` motor only, then press Enter to write \
             id {} and 1 Mbaud into it (Ctrl-C to cancel).",
            m.name, m.id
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
