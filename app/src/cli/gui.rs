//! `pfp gui`: the desktop app. With `--screenshot` it runs the simulator with the policy for
//! `--after-steps` control steps, saves a screenshot of the whole window and exits.

use std::path::PathBuf;

use crate::gui::{Automation, Settings};

#[derive(Debug, clap::Args)]
pub struct GuiArgs {
    /// Start on the simulator (the only source in this version).
    #[arg(long)]
    sim: bool,
    /// `oracle` or a policy file (default: assets/models/pfp_int8.onnx).
    #[arg(long)]
    policy: Option<String>,
    /// Domain name from assets/domains.toml (`train` or `target`).
    #[arg(long, default_value = "train")]
    domain: String,
    /// Seed of the first episode.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Control rate, Hz.
    #[arg(long, default_value_t = pfp_sim::CONTROL_HZ)]
    hz: f64,
    /// Start at once, save a PNG screenshot of the window after `--after-steps`, then exit.
    #[arg(long, requires = "sim")]
    screenshot: Option<PathBuf>,
    /// Control steps to run before the screenshot.
    #[arg(long, default_value_t = 60, requires = "screenshot")]
    after_steps: u64,
}

pub fn run(args: GuiArgs) -> anyhow::Result<()> {
    let mut settings = Settings {
        domain: args.domain,
        seed: args.seed,
        hz: args.hz,
        ..Settings::default()
    };
    if let Some(p) = args.policy {
        settings.policy = p;
    }
    let automation = args
        .screenshot
        .map(|path| Automation::new(path, args.after_steps));
    let shot = automation.as_ref().map(|a| a.screenshot.clone());
    crate::gui::run(settings, automation)?;
    if let Some(path) = shot {
        println!("wrote {}", path.display());
    }
    Ok(())
}
