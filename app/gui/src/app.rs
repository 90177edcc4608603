//! The desktop app: source and policy on the left, the camera with its overlay in the middle,
//! the status line on top, plots at the bottom. The control loop runs on its own thread; the
//! GUI only reads its latest snapshot and sends commands.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use eframe::egui::{self, Key, Modifiers, Panel};

use super::automation::Automation;
use super::calibration::CalibrationTool;
use super::overlay::{self, Mark, OverlayToggles};
use super::plots::History;
use super::review::ReviewWindow;
use super::{Settings, controls, telemetry, view};
use anyhow::Context as _;
use pfp_camera::CameraSpec;
use pfp_feetech::ArmRole;

use super::{HardwareSettings, SourceKind};
use pfp_deploy::policy::PolicyChoice;
use pfp_deploy::{
    ArmConfig, CameraPoseFile, Command, HaltMode, HardwareConfig, LoopConfig, LoopHandle,
    RecordConfig, RunReport, RunState, SimConfig, Snapshot, SourceChoice,
};

/// PFP Studio's window.
pub struct PfpApp {
    /// What the next start uses (edited in the left panel).
    pub settings: Settings,
    pub overlay: OverlayToggles,
    /// The settings of the running loop.
    running: Option<Settings>,
    handle: Option<LoopHandle>,
    snapshot: Arc<Snapshot>,
    pub(super) texture: Option<(egui::TextureHandle, u64)>,
    history: History,
    /// An error of the app itself (the loop could not start), with what to do.
    error: Option<String>,
    automation: Option<Automation>,
    /// The camera calibration tool, while open.
    pub calibration: Option<CalibrationTool>,
    /// The data set review window, while open.
    pub review: Option<ReviewWindow>,
    /// The Check arm window, while open.
    pub arm_check: Option<super::arm_check::ArmCheckWindow>,
    /// The adaptation to the recorded set, while it runs or until its result is taken.
    pub adapt: Option<super::adapt_job::AdaptJob>,
    /// The live Rerun view of the running loop (`Settings::display`).
    view: Option<pfp_rerun::LiveView>,
}

impl std::fmt::Debug for PfpApp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PfpApp")
            .field("settings", &self.settings)
            .finish_non_exhaustive()
    }
}

impl PfpApp {
    pub fn new(settings: Settings) -> Self {
        Self {
            settings,
            overlay: OverlayToggles::default(),
            running: None,
            handle: None,
            snapshot: Arc::new(Snapshot::default()),
            texture: None,
            history: History::default(),
            error: None,
            automation: None,
            calibration: None,
            review: None,
            arm_check: None,
            adapt: None,
            view: None,
        }
    }

    /// Starts at once, takes a screenshot after the given number of applied actions, closes.
    pub fn with_automation(mut self, automation: Automation) -> Self {
        self.automation = Some(automation);
        self.start();
        self
    }

    /// Shuts the loop down now (a signal or the window closing): the arm gets its halt, the
    /// episode in progress is committed, and the outcome is said on the terminal, plainly
    /// where torque off could not be confirmed.
    pub fn quit(&mut self) {
        self.view = None;
        let Some(handle) = self.handle.take() else {
            return;
        };
        match handle.shutdown() {
            Ok(report) => {
                let kept = report.recorded.len();
                if report.halt_failed {
                    pfp_deploy::exit::torque_may_be_on("the arm could not be halted");
                }
                eprintln!("stopped; {kept} recorded episode(s) kept");
            }
            Err(e) => pfp_deploy::exit::torque_may_be_on(&format!("{e:#}")),
        }
    }

    /// Starts the policy: (re)opens the loop if the settings changed, then sends Start.
    /// An engaged emergency stop is only cleared by Reset, even if the settings changed.
    pub fn start(&mut self) {
        let estopped = self.snapshot.state == RunState::EmergencyStopped;
        if self.handle.is_some() && (estopped || self.running.as_ref() == Some(&self.settings)) {
            self.send(Command::Start);
            return;
        }
        self.view = None;
        self.handle = None;
        self.history.clear();
        self.error = None;
        match self.open() {
            Ok(handle) => {
                if let Some(target) = &self.settings.display {
                    match pfp_rerun::LiveView::spawn(target, self.settings.hz, handle.snapshots()) {
                        Ok(v) => self.view = Some(v),
                        Err(e) => self.error = Some(format!("the Rerun view: {e:#}")),
                    }
                }
                self.snapshot = handle.snapshot();
                self.handle = Some(handle);
                self.running = Some(self.settings.clone());
            }
            Err(e) => {
                tracing::error!("{e:#}");
                self.error = Some(format!("{e:#}"));
                self.running = None;
            }
        }
    }

    fn open(&self) -> anyhow::Result<LoopHandle> {
        let s = &self.settings;
        let policy = PolicyChoice::parse(s.policy.trim())?.with_act_options(s.act.clone());
        let (policy, chosen) = pfp_deploy::engine::choose(policy, s.engine)?;
        if let Some(c) = chosen {
            tracing::info!("engine: {}", c.why);
        }
        let mut config = LoopConfig {
            hz: s.hz,
            autostart: true,
            episodes: (s.record.episodes > 0).then_some(s.record.episodes),
            ..LoopConfig::default()
        };
        let mut record = (!s.record.dir.trim().is_empty()).then(|| RecordConfig {
            task: s.record.task.clone(),
            resume: s.record.resume,
            ..RecordConfig::new(s.record.dir.trim().into())
        });
        let source = match s.source {
            SourceKind::Simulator => {
                if let Some(r) = record.as_mut() {
                    r.camera = pfp_deploy::OVERVIEW_CAMERA.into();
                }
                SourceChoice::Sim(SimConfig {
                    frame_side: s.frame_side,
                    ..SimConfig::new(&s.domain, s.seed)
                })
            }
            SourceKind::Hardware => {
                let h = &s.hardware;
                config.episode_time = Some(
                    Duration::try_from_secs_f64(h.episode_time_s)
                        .ok()
                        .filter(|d| !d.is_zero())
                        .context("the episode time must be positive")?,
                );
                config.reset_time = Duration::try_from_secs_f64(h.reset_time_s)
                    .context("the reset time must be ≥ 0")?;
                SourceChoice::Hardware(Box::new(hardware_config(h)?))
            }
        };
        if s.takeover {
            let sim = s.source == SourceKind::Simulator;
            anyhow::ensure!(
                sim || !s.hardware.leader_port.trim().is_empty(),
                "taking over needs the leader arm: give its port (or turn \"{}\" off)",
                super::takeover_ui::TAKEOVER_SETTING_LABEL
            );
            anyhow::ensure!(
                policy != PolicyChoice::Leader && (policy != PolicyChoice::Oracle || !sim),
                "taking over is from a policy: choose a model file as the policy"
            );
            config.takeover = Some(pfp_deploy::takeover::TakeoverConfig {
                stand_in: (sim && s.stand_in).then(pfp_deploy::takeover::StandInRule::default),
            });
        }
        config.record = record;
        LoopHandle::spawn(source, policy, config)
    }

    /// Stops the loop and returns its report (used by scripted runs).
    pub fn shutdown(&mut self) -> Option<anyhow::Result<RunReport>> {
        self.running = None;
        self.view = None;
        self.handle.take().map(LoopHandle::shutdown)
    }

    /// Sends a command to the loop, if one is open.
    pub fn send(&self, command: Command) {
        if let Some(h) = &self.handle {
            h.send(command);
        }
    }

    /// Stops sending actions at once.
    pub fn emergency_stop(&self) {
        if let Some(h) = &self.handle {
            h.emergency_stop();
        }
    }

    /// The latest snapshot the GUI has read.
    pub fn snapshot(&self) -> &Snapshot {
        &self.snapshot
    }

    /// Re-reads the loop's latest snapshot (the GUI does this every frame).
    pub fn refresh(&mut self) {
        if let Some(h) = &self.handle {
            self.snapshot = h.snapshot();
            self.history.push(&self.snapshot);
        }
    }

    /// The overlay marks of the latest snapshot, in frame pixels.
    pub fn marks(&self) -> Vec<Mark> {
        overlay::marks(&self.snapshot, &self.overlay)
    }

    /// The error shown in the status line (the app's own, else the loop's).
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref().or(self.snapshot.error.as_deref())
    }
}

impl eframe::App for PfpApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        if super::quit_requested() {
            self.quit();
            ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        // Space is the emergency stop wherever the focus is; taken before any widget sees it.
        if ui.input_mut(|i| i.consume_key(Modifiers::NONE, Key::Space)) {
            self.emergency_stop();
        }
        // Recording keys as in LeRobot's `record`, when no text field has the focus:
        // → or N ends the episode, ← or R re-records it, Esc or Q stops.
        if ui.ctx().memory(|m| m.focused().is_none()) {
            let pressed = |ui: &egui::Ui, keys: [Key; 2]| {
                ui.input_mut(|i| keys.iter().any(|k| i.consume_key(Modifiers::NONE, *k)))
            };
            if pressed(ui, [Key::ArrowRight, Key::N]) {
                self.send(Command::EndEpisode);
            }
            if pressed(ui, [Key::ArrowLeft, Key::R]) {
                self.send(Command::Rerecord);
            }
            if pressed(ui, [Key::Escape, Key::Q]) {
                self.send(Command::Stop);
            }
            if pressed(ui, [Key::T, Key::T]) {
                self.toggle_takeover();
            }
        }
        self.refresh();
        if let Some(mut a) = self.automation.take() {
            a.step(ui.ctx(), self);
            self.automation = Some(a);
        }
        Panel::top("status").show(ui, |ui| view::status_ui(ui, self));
        Panel::left("controls")
            .default_size(260.0)
            .show(ui, |ui| controls::controls_ui(ui, self));
        if let Some(t) = self.snapshot().telemetry.clone() {
            let clear = Panel::right("telemetry")
                .default_size(300.0)
                .show(ui, |ui| telemetry::telemetry_ui(ui, &t))
                .inner;
            if clear {
                self.send(Command::ClearProtection);
            }
        }
        Panel::bottom("plots").show(ui, |ui| {
            ui.columns(2, |cols| {
                self.history.joints_ui(&mut cols[0]);
                self.history.error_ui(&mut cols[1]);
            });
        });
        egui::CentralPanel::default_margins().show(ui, |ui| view::camera_ui(ui, self));
        if let Some(review) = self.review.as_mut() {
            let mut open = true;
            egui::Window::new("Data set review")
                .open(&mut open)
                .default_size([960.0, 680.0])
                .show(ui.ctx(), |ui| review.ui(ui));
            if !open {
                self.review = None;
            }
        }
        if let Some(check) = self.arm_check.as_mut() {
            let mut open = true;
            egui::Window::new(super::arm_check::CHECK_ARM_LABEL)
                .open(&mut open)
                .default_size([720.0, 360.0])
                .show(ui.ctx(), |ui| check.ui(ui));
            if !open {
                self.arm_check = None;
            }
        }
        if self.handle.is_some() {
            ui.ctx().request_repaint_after(Duration::from_millis(30));
        }
    }
}

/// The hardware source's configuration from the GUI's fields.
fn hardware_config(h: &HardwareSettings) -> anyhow::Result<HardwareConfig> {
    let calibration = |path: &str, role| {
        let given = Some(Path::new(path.trim())).filter(|p| !p.as_os_str().is_empty());
        pfp_deploy::arms::calibration_file(given, role)
    };
    anyhow::ensure!(
        !h.follower_port.trim().is_empty(),
        "give the follower arm's serial port (`pfp find-port` finds it)"
    );
    // Measured at connect.
    let latency_ms = None;
    let leader = if h.leader_port.trim().is_empty() {
        None
    } else {
        Some(ArmConfig {
            port: h.leader_port.trim().into(),
            calibration: calibration(&h.leader_calibration, ArmRole::Leader)?,
            latency_ms,
        })
    };
    Ok(HardwareConfig {
        camera: CameraSpec::parse(h.camera.trim())?,
        follower: ArmConfig {
            port: h.follower_port.trim().into(),
            calibration: calibration(&h.follower_calibration, ArmRole::Follower)?,
            latency_ms,
        },
        leader,
        halt: if h.hold_on_estop {
            HaltMode::Hold
        } else {
            HaltMode::TorqueOff
        },
        limits: pfp_feetech::SpeedLimits::default(),
        thresholds: pfp_feetech::Thresholds::default(),
        telemetry: true,
        leader_check: pfp_feetech::teleop::LeaderCheck::default(),
        eeprom_writes: if h.write_calibration {
            pfp_deploy::arms::EepromWrites::Allow
        } else {
            pfp_deploy::arms::EepromWrites::Refuse
        },
        camera_model: if h.camera_pose.trim().is_empty() {
            None
        } else {
            Some(CameraPoseFile::load(Path::new(h.camera_pose.trim()))?.camera())
        },
    })
}
