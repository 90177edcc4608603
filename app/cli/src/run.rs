//! `pfp run`: the deployment loop, headless. Prints each episode as it ends, then the achieved
//! rate, the inference time and the missed deadlines.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::Context as _;

use super::run_report::{print_recorded, print_telemetry};
use super::source_args::{HardwareArgs, RecordArgs};
use pfp_deploy::act_options::ActArgs;
use pfp_deploy::policy::PolicyChoice;
use pfp_deploy::takeover::{StandInRule, TakeoverConfig};
use pfp_deploy::{LoopConfig, LoopHandle, RunReport, RunState, SimConfig, SourceChoice};

static STOP: AtomicBool = AtomicBool::new(false);

#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Run on the simulator (or give --follower for the real arm).
    #[arg(long, conflicts_with = "follower")]
    sim: bool,
    /// `oracle` (simulator only), `leader` (teleoperation, needs --leader), a policy file
    /// (.onnx or .safetensors; `native:FILE.onnx` runs a quantized ONNX file on the native
    /// int8 engine) or a LeRobot ACT checkpoint folder.
    #[arg(long)]
    policy: String,
    /// Domain name from assets/domains.toml (`train` or `target`), or a domain file (`.toml`).
    #[arg(long, default_value = "train")]
    domain: String,
    /// Seed of the first episode; episode i uses seed + i.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Number of episodes (default: 1 in the simulator; on hardware, until Ctrl-C).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    episodes: Option<u64>,
    /// Control rate, Hz.
    #[arg(long, default_value_t = pfp_sim::CONTROL_HZ)]
    hz: f64,
    /// Also write the run report as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Side of the square simulator frame that is shown, recorded and given to an ACT
    /// checkpoint, pixels (default: the side a square ACT checkpoint's camera takes, else 96,
    /// the policy's own image, which costs no extra render).
    #[arg(long, value_parser = clap::value_parser!(u32).range(16..=1024))]
    frame_side: Option<u32>,
    /// Let the operator take over from the policy: `key` (Enter takes over and Enter hands
    /// back; on the arm the follower approaches the leader's pose slowly, then follows it; in
    /// the simulator the oracle drives), or `oracle` (simulator: the stand-in operator takes
    /// over by its rule, see the app's README). Recordings then carry `intervention`.
    #[arg(long, value_enum)]
    takeover: Option<TakeoverMode>,
    /// Stream the loop live to a Rerun viewer: `rerun` (the local viewer), `rerun=ADDR` (a
    /// viewer's gRPC address, `rerun+http://HOST:9876/proxy`) or `rerun-save=FILE.rrd` (a file; `rerun=FILE.rrd` for short).
    #[arg(long, value_parser = pfp_rerun::Target::parse)]
    display: Option<pfp_rerun::Target>,
    #[command(flatten)]
    act: ActArgs,
    #[command(flatten)]
    engine: pfp_deploy::engine::EngineArgs,
    #[command(flatten)]
    record: RecordArgs,
    #[command(flatten)]
    hardware: HardwareArgs,
}

/// Who may take over, and how.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum TakeoverMode {
    Key,
    Oracle,
}

pub fn run(args: RunArgs) -> anyhow::Result<()> {
    let policy = PolicyChoice::parse(&args.policy)?.with_act_options(args.act.options());
    let (policy, chosen) = pfp_deploy::engine::choose(policy, args.engine.engine)?;
    if let Some(c) = &chosen {
        println!("engine: {}", c.why);
    }
    let mut record = args.record.config(args.hz)?;
    let mut config = LoopConfig {
        hz: args.hz,
        autostart: true,
        ..LoopConfig::default()
    };
    let source = if args.sim {
        anyhow::ensure!(
            policy != PolicyChoice::Leader,
            "--policy leader teleoperates the real arm: give --follower and --leader"
        );
        let mut sim = SimConfig::new(&args.domain, args.seed);
        let act_side = match &policy {
            PolicyChoice::Act(a) => pfp_lab::act_eval::frame_side(a).ok(),
            _ => None,
        };
        sim.frame_side = args
            .frame_side
            .or(act_side)
            .unwrap_or(pfp_api::IMAGE_SIDE as u32);
        if let Some(r) = record.as_mut() {
            r.camera = pfp_deploy::OVERVIEW_CAMERA.into();
        }
        config.episodes = Some(args.episodes.unwrap_or(1));
        config.takeover = args.takeover.map(|mode| TakeoverConfig {
            stand_in: (mode == TakeoverMode::Oracle).then(StandInRule::default),
        });
        SourceChoice::Sim(sim)
    } else {
        anyhow::ensure!(
            args.hardware.follower.is_some(),
            "choose a source: --sim, or --follower PORT (with --camera) for the real arm"
        );
        config.episodes = args.episodes;
        config.watchdog = args.hardware.protection.watchdog()?;
        config.episode_time = Some(args.hardware.episode_time()?);
        config.reset_time = args.hardware.reset_time()?;
        let hw = args.hardware.config()?;
        anyhow::ensure!(
            policy != PolicyChoice::Leader || hw.leader.is_some(),
            "--policy leader needs --leader PORT (the leader arm's serial port)"
        );
        anyhow::ensure!(
            policy != PolicyChoice::Oracle,
            "the oracle needs the simulator's full state: give a policy file or `leader`"
        );
        if let Some(mode) = args.takeover {
            anyhow::ensure!(
                mode == TakeoverMode::Key,
                "--takeover oracle is the simulator's stand-in operator: on the arm, take over \
                 with --takeover key and the leader arm"
            );
            anyhow::ensure!(
                hw.leader.is_some() && policy != PolicyChoice::Leader,
                "--takeover key takes over from a policy with the leader arm: give --leader \
                 PORT and a policy file"
            );
            config.takeover = Some(TakeoverConfig::default());
        }
        SourceChoice::Hardware(Box::new(hw))
    };
    config.record = record;
    // On the arm, the operator starts it: the source opens (torque off) and the policy loads
    // first, so every error comes before the prompt.
    let ask = matches!(source, SourceChoice::Hardware(_)) && !args.hardware.confirm.yes;
    if ask {
        config.autostart = false;
    }
    let stop_on_signals = || {
        ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed))
            .context("installing the Ctrl-C handler")
    };
    if !ask {
        stop_on_signals()?;
    }
    let handle = LoopHandle::spawn(source, policy, config)?;
    if ask {
        // Until the answer, Ctrl-C ends the program as usual: nothing has moved.
        let question = format!(
            "The follower is connected with torque off; it will move under {}. Ctrl-C or \
             SIGTERM halts it (torque off) at any time. Start?",
            args.policy
        );
        anyhow::ensure!(
            pfp_deploy::arms::confirm(&question)?,
            "not started: answer y at the prompt, or pass --yes to start without it"
        );
        stop_on_signals()?;
        handle.send(pfp_deploy::Command::Start);
    }
    let view = args
        .display
        .as_ref()
        .map(|t| pfp_rerun::LiveView::spawn(t, args.hz, handle.snapshots()))
        .transpose()?;
    let keys = match args.takeover {
        Some(TakeoverMode::Key) => {
            println!("Press Enter to take over with the leader arm, and Enter again to hand back.");
            Some(super::run_keys::key_presses()?)
        }
        _ => None,
    };
    let holding = !args.sim && args.hardware.protection.halt_mode()? == pfp_deploy::HaltMode::Hold;
    let mut printed = 0;
    let mut warned: Option<String> = None;
    loop {
        std::thread::sleep(Duration::from_millis(20));
        let snap = handle.snapshot();
        if let Some(k) = &keys {
            super::run_keys::poll_keys(k, &handle, &snap);
        }
        if let Some(w) = snap.telemetry.as_ref().and_then(|t| t.warning.clone())
            && warned.as_ref() != Some(&w)
        {
            println!("motor warning: {w}");
            warned = Some(w);
        }
        if let Some(e) = snap.last_episode.as_ref().filter(|e| e.index >= printed) {
            let outcome = match e.success {
                Some(true) => "success",
                Some(false) => "failure",
                None => "ended",
            };
            let skew = match (e.skew_mean_ms, e.skew_max_ms) {
                (Some(mean), Some(max)) => {
                    format!("; frame/joint skew mean {mean:.1} ms, max {max:.1} ms")
                }
                _ => String::new(),
            };
            let operator = if snap.takeover {
                format!(
                    "; {} takeovers, {} steps driven by the operator",
                    e.takeovers, e.operator_steps
                )
            } else {
                String::new()
            };
            println!(
                "episode {}: {outcome} after {} steps ({}{skew}{operator})",
                e.index + 1,
                e.steps,
                e.source
            );
            printed = e.index + 1;
        }
        if let Some(error) = &snap.error {
            let error = error.clone();
            let protection = snap.telemetry.as_ref().and_then(|t| t.protection.clone());
            if let Some(reason) = protection.filter(|_| holding) {
                // With --halt hold the other motors hold where they are: they keep holding
                // until the operator ends the program, rather than falling as it exits.
                eprintln!(
                    "motor protection: {reason}. The other motors hold; Ctrl-C or SIGTERM \
                     turns their torque off and exits (support the arm first)."
                );
                while !STOP.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(50));
                }
            }
            // Shut down here (halt, last commit) so that a failed halt is said, not lost.
            if handle.shutdown().is_ok_and(|r| r.halt_failed) {
                pfp_deploy::exit::torque_may_be_on("the arm could not be halted");
            }
            anyhow::bail!("the loop stopped: {error}");
        }
        if snap.state == RunState::Finished || STOP.load(Ordering::Relaxed) || !handle.is_alive() {
            break;
        }
    }
    let telemetry = handle.snapshot().telemetry.clone();
    let report = handle.shutdown()?;
    if let Some(v) = view {
        let s = v.finish();
        println!(
            "Rerun view: {} ticks logged, {} skipped, {} failed",
            s.logged, s.skipped, s.failed
        );
    }
    if report.halt_failed {
        pfp_deploy::exit::torque_may_be_on("the arm could not be halted");
    }
    print_summary(&args.policy, &report);
    if let Some(t) = telemetry {
        print_telemetry(&t);
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report)?;
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

fn print_summary(policy: &str, r: &RunReport) {
    let successes = r
        .episodes
        .iter()
        .filter(|e| e.success == Some(true))
        .count();
    let ms = |p: Option<pfp_deploy::Percentiles>| {
        p.map_or("-".to_string(), |p| {
            format!("median {:.2} ms, p99 {:.2} ms", p.median, p.p99)
        })
    };
    println!(
        "{policy}: {successes}/{} episodes succeeded; {:.1} Hz achieved (nominal {:.1} Hz), \
         period jitter {}; inference {}; {} missed deadlines, {} stale frames, {} actions, \
         {} watchdog halts, {} ticks held for commits",
        r.episodes.len(),
        r.achieved_hz,
        r.nominal_hz,
        ms(r.jitter_ms),
        ms(r.inference_ms),
        r.missed_deadlines,
        r.stale_frames,
        r.actions_applied,
        r.watchdog_trips,
        r.held_ticks
    );
    println!(
        "ticks: {} run, {} skipped (more than a period late), {} cycles held on a failed read",
        r.ticks, r.skipped_ticks, r.missed_cycles
    );
    if let Some(b) = &r.bus {
        let f = &b.follower;
        println!(
            "follower bus: {} transactions, {} retries ({} timeouts, {} corrupt, {} out of \
             order), {} resyncs, {} late replies dropped, {} failed after their retries; \
             leader reads missed: {}",
            f.transactions,
            f.retries,
            f.timeouts,
            f.corrupt,
            f.wrong_id + f.wrong_length,
            f.resyncs,
            f.stale_replies,
            f.failures,
            b.missed_leader_reads
        );
    }
    if let Some(a) = &r.act {
        println!(
            "ACT: {} chunks, {:.1} ms each on average, on the {}; {} steps held waiting for a \
             chunk",
            a.chunks,
            a.chunk_ms_mean,
            if a.on_worker {
                "pfp-act worker thread"
            } else {
                "control thread"
            },
            a.held_steps
        );
    }
    for h in &r.handovers {
        let why = h
            .why
            .as_deref()
            .map_or(String::new(), |w| format!(" ({w})"));
        println!(
            "handover to the {} in episode {} at step {}{why}: largest goal step {:.2}° \
             (arm joints {:.2}°) over the next {} ticks",
            h.to.label(),
            h.episode + 1,
            h.step,
            h.largest_step_deg,
            h.largest_arm_step_deg,
            pfp_deploy::takeover::HANDOVER_TICKS
        );
    }
    print_recorded(r);
}
