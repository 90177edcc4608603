//! `pfp gui`: the desktop app. With `--screenshot` it runs the simulator (or the real arm,
//! with `--follower`) with the policy for `--after-steps` control steps, saves a screenshot of
//! the whole window and exits.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context as _;

use pfp_gui::{Automation, Settings, SourceKind};

#[derive(Debug, clap::Args)]
pub struct GuiArgs {
    /// Start on the simulator.
    #[arg(long, conflicts_with = "follower")]
    sim: bool,
    /// Start on the real arm: the follower's serial port (fills in the hardware settings).
    #[arg(long)]
    follower: Option<String>,
    /// Follower calibration (LeRobot JSON).
    #[arg(long, requires = "follower")]
    calibration: Option<PathBuf>,
    /// Leader arm's serial port (teleoperation with `--policy leader`).
    #[arg(long, requires = "follower")]
    leader: Option<String>,
    /// Leader calibration (LeRobot JSON).
    #[arg(long, requires = "leader")]
    leader_calibration: Option<PathBuf>,
    /// Camera of the real arm: `usb:N[:WxH][@FPS]`, `pattern[:WxH][@FPS]` or `images:DIR[@FPS]`.
    #[arg(long, requires = "follower")]
    camera: Option<String>,
    /// `oracle`, a policy file (default: assets/models/pfp_int8.onnx) or a LeRobot ACT
    /// checkpoint folder.
    #[arg(long)]
    policy: Option<String>,
    #[command(flatten)]
    act: pfp_deploy::act_options::ActArgs,
    #[command(flatten)]
    engine: pfp_deploy::engine::EngineArgs,
    /// Domain name from assets/domains.toml (`train` or `target`), or a domain file (`.toml`).
    #[arg(long, default_value = "train")]
    domain: String,
    /// Seed of the first episode.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Control rate, Hz.
    #[arg(long, default_value_t = pfp_sim::CONTROL_HZ)]
    hz: f64,
    /// Start at once, save a PNG screenshot of the window after `--after-steps`, then exit.
    #[arg(long)]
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
    /// Let the operator take over from the policy (T or the Take over button): with the
    /// leader arm (--leader), or in the simulator with the oracle driving.
    #[arg(long)]
    takeover: bool,
    /// Stream the loop live to a Rerun viewer (`rerun`, `rerun=ADDR`) or file
    /// (`rerun-save=FILE.rrd`, or `rerun=FILE.rrd`), as `pfp run --display`.
    #[arg(long, value_parser = pfp_rerun::Target::parse)]
    display: Option<pfp_rerun::Target>,
    /// Simulator: the stand-in operator (the oracle) takes over by its rule.
    #[arg(long, requires = "takeover", requires = "sim")]
    stand_in: bool,
}

pub fn run(args: GuiArgs) -> anyhow::Result<()> {
    let mut settings = Settings {
        domain: args.domain,
        seed: args.seed,
        hz: args.hz,
        frame_side: args.frame_side,
        act: args.act.options(),
        engine: args.engine.engine,
        pfp_binary: std::env::current_exe().ok(),
        takeover: args.takeover,
        stand_in: args.stand_in,
        display: args.display,
        ..Settings::default()
    };
    if let Some(p) = args.policy {
        settings.policy = p;
    }
    if let Some(port) = &args.follower {
        let path = |p: &Option<PathBuf>| p.as_ref().map(|p| p.display().to_string());
        settings.source = SourceKind::Hardware;
        let h = &mut settings.hardware;
        h.follower_port = port.clone();
        h.follower_calibration = path(&args.calibration).unwrap_or_default();
        h.leader_port = args.leader.clone().unwrap_or_default();
        h.leader_calibration = path(&args.leader_calibration).unwrap_or_default();
        if let Some(c) = &args.camera {
            h.camera = c.clone();
        }
    } else {
        anyhow::ensure!(
            args.screenshot.is_none() || args.sim,
            "--screenshot needs a source to start: --sim or --follower PORT"
        );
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
    // Ctrl-C and SIGTERM close the app the way its window does: arm halted, episodes kept.
    ctrlc::set_handler(pfp_gui::request_quit).context("installing the signal handler")?;
    pfp_gui::run(settings, automation)?;
    if let Some(path) = shot {
        println!("wrote {}", path.display());
    }
    Ok(())
}
