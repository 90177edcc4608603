//! The desktop app (egui/eframe). [`PfpApp`] lives in the library so tests can drive it
//! headless with `egui_kittest`; [`run`] opens it in a window.

mod app;
pub mod automation;
mod controls;
pub mod overlay;
mod plots;
mod view;

use std::path::PathBuf;
use std::sync::PoisonError;

pub use app::PfpApp;
pub use automation::Automation;
pub use controls::{ESTOP_LABEL, POLICY_LABEL};

/// What the next Start uses.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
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
}

impl Default for Settings {
    /// Domain `train`, seed 0, the int8 model under `assets/models/`, 30 Hz, 192-pixel frames.
    fn default() -> Self {
        Self {
            domain: "train".into(),
            seed: 0,
            policy: default_model().display().to_string(),
            hz: pfp_sim::CONTROL_HZ,
            frame_side: 2 * pfp_api::IMAGE_SIDE as u32,
        }
    }
}

/// `assets/models/pfp_int8.onnx` under the repository root.
pub fn default_model() -> PathBuf {
    crate::paths::repo_root().join("assets/models/pfp_int8.onnx")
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
        Box::new(move |_cc| {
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
        None => Ok(()),
        Some(o) => match o.lock().unwrap_or_else(PoisonError::into_inner).take() {
            Some(Ok(())) => Ok(()),
            Some(Err(e)) => anyhow::bail!("{e}"),
            None => anyhow::bail!("the window closed before the screenshot was taken"),
        },
    }
}
