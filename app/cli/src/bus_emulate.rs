//! `pfp bus emulate`: a virtual SO-101 on a pseudo-terminal, linked at `--link`.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::{Args, ValueEnum};
use pfp_servo_emulator::{ArmKind, Emulator, EmulatorConfig, Faults};

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum EmulatedArm {
    Follower,
    Leader,
    /// One factory-new servo (id 1), for `pfp setup-motors`.
    Factory,
}

#[derive(Debug, Args)]
pub struct EmulateArgs {
    /// Path of the symlink to create to the pseudo-terminal (open this as the port).
    #[arg(long)]
    pub link: PathBuf,
    /// Which arm to emulate.
    #[arg(long, value_enum, default_value = "follower")]
    pub arm: EmulatedArm,
    /// Faults, e.g. `drop=0.05,corrupt=0.01,late=0.01,dead=3,unplug_after=2.5,seed=1`, or a
    /// preset: `typical` (what a user's bus shows: latency_ms=4, drop=0.01, corrupt=0.005,
    /// lose=0.005, miss_sync=0.005) or `harsh` (those rates times four), followed by changes
    /// (`typical,seed=3`).
    #[arg(long, default_value = "")]
    pub faults: Faults,
    /// Move the joints by a scripted "hand" while torque is off (always on for a leader).
    #[arg(long)]
    pub hand_motion: bool,
}

pub fn run(args: EmulateArgs) -> anyhow::Result<()> {
    let arm = match args.arm {
        EmulatedArm::Follower => ArmKind::Follower,
        EmulatedArm::Leader => ArmKind::Leader,
        EmulatedArm::Factory => ArmKind::FactoryServo,
    };
    let mut config = EmulatorConfig::new(arm);
    config.hand_motion |= args.hand_motion;
    config.faults = args.faults;
    let mut emulator = Emulator::start(config).context("starting the emulator")?;
    emulator.link(&args.link)?;
    eprintln!(
        "virtual SO-101 ({:?}) on {} -> {}",
        args.arm,
        args.link.display(),
        emulator.path().display()
    );
    emulator.wait();
    anyhow::bail!("the virtual bus was unplugged (unplug_after fault)")
}
