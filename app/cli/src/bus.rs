//! `pfp bus …`: servo-bus tools (a virtual arm to test against, a scan of a real bus).

use clap::{Args, Subcommand};

#[derive(Debug, Args)]
pub struct BusArgs {
    #[command(subcommand)]
    pub command: BusCommand,
}

#[derive(Debug, Subcommand)]
pub enum BusCommand {
    /// Serves a virtual SO-101 (six STS3215) on a pseudo-terminal until killed.
    Emulate(super::bus_emulate::EmulateArgs),
    /// Lists the motors that answer on a servo bus.
    Scan(super::bus_scan::ScanArgs),
}

pub fn run(args: BusArgs) -> anyhow::Result<()> {
    match args.command {
        BusCommand::Emulate(a) => super::bus_emulate::run(a),
        BusCommand::Scan(a) => super::bus_scan::run(a),
    }
}
