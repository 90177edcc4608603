//! `pfp gui`: the desktop app. With `--screenshot` it runs the simulator with the policy for
//! `--after-steps` control steps, saves a screenshot of the whole window and exits.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context as _;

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
    /// Start at once, run this many seconds with the window open, write the loop's report to
    /// --json, then exit (the jitter benchmark).
    #[arg(
        long,
        requires = "sim",
        requires = "json",
        conflicts_with = "screenshot"
    )]
    seconds: Option<f64>,
    /// Where --seconds writes the run report.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Side of the simulator frame shown (and recorded), pixels.
    #[arg(long, default_value_t = 2 * pfp_api::IMAGE_SIDE as u32)]
    frame_side: u32,
    /// Record into this LeRobot v3.0 data set folder.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Append to the data set in --record.
    #[arg(long, requires = "record")]
    resume: bool,
}

pub fn run(args: GuiArgs) -> anyhow::Result<()> {
    let mut settings = Settings {
        domain: args.domain,
        seed: args.seed,
        hz: args.hz,
        frame_side: args.frame_side,
        ..Settings::default()
    };
    if let Some(p) = args.policy {
        settings.policy = p;
    }
    if let Some(dir) = &args.record {
        settings.record.dir = dir.display().to_string();
        settings.record.resume = args.resume;
    }
    let timed = match (args.seconds, &args.json) {
        (Some(s), Some(json)) => Some(Automation::timed(
            Duration::try_from_secs_f64(s).context("--seconds must be positive")?,
            json.clone(),
        )),
        _ => None,
    };
    let automation = args
        .screenshot
        .map(|path| Automation::new(path, args.after_steps))
        .or(timed);
    let shot = automation.as_ref().and_then(|a| a.screenshot.clone());
    crate::gui::run(settings, automation)?;
    if let Some(path) = shot {
        println!("wrote {}", path.display());
    }
    Ok(())
}
