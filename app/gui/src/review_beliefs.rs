//! What a model sees in a recording: in the review window, a PFP-family model (the policy, or
//! the model an adaptation just made) runs over the episode being played, on a worker thread,
//! and the belief map shows its predicted cube, target and gripper at the frame shown. So an
//! operator can check that an adapted model sees their desk before it drives the arm.

use std::path::PathBuf;
use std::sync::mpsc::{Receiver, TryRecvError};

use eframe::egui;
use pfp_api::SceneState;

use crate::belief::belief_ui;
use crate::overlay::OverlayToggles;

/// The label of the model field.
pub const SEE_THROUGH_LABEL: &str = "Model whose beliefs to show";

type Result = anyhow::Result<Vec<Option<SceneState>>>;

/// The model and what it predicted for the episode loaded.
#[derive(Default)]
pub struct Beliefs {
    /// A model file (`.onnx`, `.safetensors`); empty: none.
    pub model: String,
    /// The episode (its place in the list) and model the predictions are of.
    pub shown: Option<(usize, String, Vec<Option<SceneState>>)>,
    running: Option<(usize, String, Receiver<Result>)>,
    pub error: Option<String>,
}

impl Beliefs {
    /// Whether predictions are being computed.
    pub fn is_busy(&self) -> bool {
        self.running.is_some()
    }

    /// Starts predicting episode `k` of the set at `root` unless that is done or running.
    fn want(&mut self, root: &std::path::Path, k: usize) {
        let model = self.model.trim().to_string();
        let is = |e: usize, m: &str| e == k && m == model;
        if model.is_empty()
            || self.shown.as_ref().is_some_and(|(e, m, _)| is(*e, m))
            || self.running.as_ref().is_some_and(|(e, m, _)| is(*e, m))
            || self.error.is_some()
        {
            return;
        }
        let (tx, rx) = std::sync::mpsc::channel();
        let (root, m): (PathBuf, String) = (root.to_path_buf(), model.clone());
        std::thread::spawn(move || {
            tx.send(pfp_lab::review::episode_beliefs(&m, &root, k)).ok();
        });
        self.running = Some((k, model, rx));
    }

    fn poll(&mut self) {
        let Some((k, model, rx)) = &self.running else {
            return;
        };
        match rx.try_recv() {
            Ok(Ok(states)) => {
                self.shown = Some((*k, model.clone(), states));
                self.running = None;
            }
            Ok(Err(e)) => {
                self.error = Some(format!("{e:#}"));
                self.running = None;
            }
            Err(TryRecvError::Disconnected) => self.running = None,
            Err(TryRecvError::Empty) => {}
        }
    }

    /// The model field and, for episode `k` of the set at `root`, the belief map at `frame`.
    pub fn ui(&mut self, ui: &mut egui::Ui, root: &std::path::Path, k: usize, frame: usize) {
        self.poll();
        ui.horizontal(|ui| {
            let label = ui.label(SEE_THROUGH_LABEL);
            if ui
                .text_edit_singleline(&mut self.model)
                .labelled_by(label.id)
                .changed()
            {
                self.error = None;
            }
        });
        self.want(root, k);
        if let Some(e) = &self.error {
            ui.colored_label(egui::Color32::LIGHT_RED, e);
        } else if self.running.is_some() {
            ui.label("the model is looking at the episode…");
            ui.ctx().request_repaint();
        }
        if let Some((e, _, states)) = &self.shown
            && *e == k
        {
            let predicted = states.get(frame).copied().flatten();
            belief_ui(ui, 220.0, predicted, None, &OverlayToggles::default());
        }
    }
}
