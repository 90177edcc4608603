//! `pfp bus scan`: the motors that answer on a bus, one per line or as JSON.

use clap::Args;
use pfp_feetech::registers::{self as reg, STS3215_MODEL};
use pfp_feetech::{Bus, Error, MOTORS};

#[derive(Debug, Args)]
pub struct ScanArgs {
    /// Serial port of the bus.
    #[arg(long)]
    pub port: String,
    /// Line speed.
    #[arg(long, default_value_t = reg::DEFAULT_BAUD)]
    pub baud: u32,
    /// Print a JSON array of `{id, model, name}` instead of lines.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, serde::Serialize)]
struct Found {
    id: u8,
    model: u16,
    name: Option<&'static str>,
}

pub fn run(args: ScanArgs) -> anyhow::Result<()> {
    let mut bus = Bus::open(&args.port, args.baud)?;
    let ids = bus.broadcast_ping()?;
    if ids.is_empty() {
        return Err(Error::NoServos {
            port: args.port,
            baud: args.baud,
        }
        .into());
    }
    let mut found = Vec::new();
    for id in ids {
        let model = bus.read_register(id, reg::MODEL_NUMBER)? as u16;
        let name = (model == STS3215_MODEL)
            .then(|| MOTORS.iter().find(|m| m.id == id).map(|m| m.name))
            .flatten();
        found.push(Found { id, model, name });
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&found)?);
    } else {
        for f in &found {
            let model = if f.model == STS3215_MODEL {
                "STS3215".to_owned()
            } else {
                format!("model {}", f.model)
            };
            println!("{:>3}  {model:<9} {}", f.id, f.name.unwrap_or("-"));
        }
    }
    Ok(())
}
