//! The desktop app (egui/eframe). [`PfpApp`] lives in the library so tests can drive it
//! headless with `egui_kittest`; [`run`] opens it in a window.

pub mod adapt_job;
mod app;
pub mod arm_check;
pub mod automation;
pub mod belief;
pub mod calibration;
mod controls;
pub mod overlay;
mod plots;
pub mod review;
pub mod review_beliefs;
mod review_frame;
mod review_worker;
pub mod takeover_ui;
pub mod telemetry;
pub mod view;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{OnceLock, PoisonError};

pub use app::PfpApp;
pub use automation::Automation;
pub use controls::{END_EPISODE_LABEL, ESTOP_LABEL, POLICY_LABEL, RERECORD_LABEL};

/// Where observations come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SourceKind {
    #[default]
    Simulator,
    /// A camera and the follower arm (optionally the leader) on their serial ports.
    Hardware,
}

/// The hardware source's settings (used when the source is [`SourceKind::Hardware`]).
#[derive(Debug, Clone, PartialEq)]
pub struct HardwareSettings {
    /// Camera spec: `pattern[:WxH][@FPS]` or `images:DIR[@FPS]`.
    pub camera: String,
    pub follower_port: String,
    /// Empty: LeRobot's default place.
    pub follower_calibration: String,
    /// Empty: no leader arm.
    pub leader_port: String,
    pub leader_calibration: String,
    /// Camera pose file (the calibration tool writes it); empty: no overlay on the camera.
    pub camera_pose: String,
    /// Every halt (emergency stop, Stop, errors, the watchdog) holds position instead of
    /// turning torque off.
    pub hold_on_estop: bool,
    /// Write the calibration files to servos that hold other offsets or limits (else such
    /// an arm is refused: it may be the other arm, on a swapped port).
    pub write_calibration: bool,
    /// Seconds per episode.
    pub episode_time_s: f64,
    /// Seconds between episodes (not recorded).
    pub reset_time_s: f64,
}

impl Default for HardwareSettings {
    fn default() -> Self {
        Self {
            camera: "pattern".into(),
            follower_port: String::new(),
            follower_calibration: String::new(),
            leader_port: String::new(),
            leader_calibration: String::new(),
            camera_pose: String::new(),
            hold_on_estop: false,
            write_calibration: false,
            episode_time_s: 60.0,
            reset_time_s: 10.0,
        }
    }
}

/// Recording settings: an empty folder means no recording.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordSettings {
    pub dir: String,
    pub task: String,
    pub resume: bool,
    /// Episodes to run before the loop finishes (0: no limit).
    pub episodes: u64,
}

impl Default for RecordSettings {
    fn default() -> Self {
        Self {
            dir: String::new(),
            task: "pick the cube and place it on the target".into(),
            resume: false,
            episodes: 0,
        }
    }
}

/// What the next Start uses.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    pub source: SourceKind,
    pub hardware: HardwareSettings,
    pub record: RecordSettings,
    /// Simulator domain (`train` or `target`).
    pub domain: String,
    /// Seed of the first episode.
    pub seed: u64,
    /// `oracle` or a model file.
    pub policy: String,
    /// Control rate, Hz.
    pub hz: f64,
    /// Side of the simulator's display frame, pixels. 96 (the policy's own image) costs no
    /// extra render; a larger frame is a second render per step (the simulator keeps its
    /// renderer), so keep it small enough for the control rate on a software renderer.
    pub frame_side: u32,
    /// How an ACT checkpoint folder given as the policy runs.
    pub act: pfp_deploy::act_options::ActOptions,
    /// Which engine runs an ONNX model file (`auto`: the fastest here, timed at start).
    pub engine: pfp_deploy::engine::Engine,
    /// The `pfp` binary, for the jobs the app runs in the background (adapting the policy to a
    /// recorded set); none: those are not offered.
    pub pfp_binary: Option<PathBuf>,
    /// Extra `pfp adapt` flags of the adaptation the app offers after a recording (e.g.
    /// `--recipe bc`, `--epochs 20`).
    pub adapt_flags: Vec<String>,
    /// The operator may take over from the policy (a leader arm on hardware; the oracle in
    /// the simulator), and whether the simulator's stand-in operator takes over by its rule.
    pub takeover: bool,
    pub stand_in: bool,
    /// Stream the running loop to a Rerun viewer or file (`pfp gui --display rerun`).
    pub display: Option<pfp_rerun::Target>,
}

impl Default for Settings {
    /// Domain `train`, seed 0, the int8 model under `assets/models/`, 30 Hz, 192-pixel frames.
    fn default() -> Self {
        Self {
            source: SourceKind::Simulator,
            hardware: HardwareSettings::default(),
            record: RecordSettings::default(),
            domain: "train".into(),
            seed: 0,
            policy: default_model().display().to_string(),
            hz: pfp_sim::CONTROL_HZ,
            frame_side: 2 * pfp_api::IMAGE_SIDE as u32,
            act: pfp_deploy::act_options::ActOptions::default(),
            engine: pfp_deploy::engine::Engine::Auto,
            pfp_binary: None,
            adapt_flags: Vec::new(),
            takeover: false,
            stand_in: false,
            display: None,
        }
    }
}

/// `assets/models/pfp_int8.onnx` under the repository root.
pub fn default_model() -> PathBuf {
    pfp_deploy::paths::repo_root().join("assets/models/pfp_int8.onnx")
}

/// Set by SIGINT or SIGTERM: the app halts the arm, commits what was recorded and closes.
static QUIT: AtomicBool = AtomicBool::new(false);
/// The window's context, so that a signal wakes an idle window.
static CONTEXT: OnceLock<eframe::egui::Context> = OnceLock::new();

/// Asks the app to shut down as its window's close button would, from any thread (the
/// SIGINT/SIGTERM handler): the control loop halts the arm and commits the episode in
/// progress before the window goes.
pub fn request_quit() {
    QUIT.store(true, Ordering::Release);
    if let Some(ctx) = CONTEXT.get() {
        ctx.request_repaint();
    }
}

/// Whether [`request_quit`] was called.
pub fn quit_requested() -> bool {
    QUIT.load(Ordering::Acquire)
}

/// Opens the window and runs until it is closed (or, with an automation, until the screenshot
/// is saved).
pub fn run(settings: Settings, automation: Option<Automation>) -> anyhow::Result<()> {
    let outcome = automation.as_ref().map(|a| a.outcome.clone());
    let options = eframe::NativeOptions {
        viewport: eframe::egui::ViewportBuilder::default()
            .with_title("PFP Studio")
            .with_inner_size([1280.0, 800.0]),
        ..Default::default()
    };
    eframe::run_native(
        "PFP Studio",
        options,
        Box::new(move |cc| {
            let _ = CONTEXT.set(cc.egui_ctx.clone());
            let app = PfpApp::new(settings);
            Ok(Box::new(match automation {
                Some(a) => app.with_automation(a),
                None => app,
            }))
        }),
    )
    .map_err(|e| {
        anyhow::anyhow!("the window could not be opened: {e} (no display? run under xvfb-run)")
    })?;
    match outcome {
        // Closed by a signal: the loop was shut down as by the window's close button.
        _ if quit_requested() => Ok(()),
        None => Ok(()),
        Some(o) => match o.lock().unwrap_or_else(PoisonError::into_inner).take() {
            Some(Ok(())) => Ok(()),
            Some(Err(e)) => anyhow::bail!("{e}"),
            None => anyhow::bail!("the window closed before the screenshot was taken"),
        },
    }
}
