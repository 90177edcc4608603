//! Scripted runs of the window: start, wait for a number of applied actions, pause, save a
//! screenshot of the whole window, close. Used by `pfp gui --screenshot`.

use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};

use eframe::egui;

use super::PfpApp;
use crate::deploy::Command;

/// The result of a scripted run, filled in before the window closes.
pub type Outcome = Arc<Mutex<Option<Result<(), String>>>>;

#[derive(Debug)]
pub struct Automation {
    pub screenshot: PathBuf,
    pub after_steps: u64,
    pub outcome: Outcome,
    requested: bool,
}

impl Automation {
    pub fn new(screenshot: PathBuf, after_steps: u64) -> Self {
        Self {
            screenshot,
            after_steps,
            outcome: Arc::default(),
            requested: false,
        }
    }

    fn finish(&self, result: Result<(), String>) {
        let mut o = self.outcome.lock().unwrap_or_else(PoisonError::into_inner);
        o.get_or_insert(result);
    }

    /// One GUI frame of the script.
    pub(super) fn step(&mut self, ctx: &egui::Context, app: &PfpApp) {
        let done = self
            .outcome
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .is_some();
        if done {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        if let Some(e) = app.error() {
            self.finish(Err(e.to_string()));
            ctx.request_repaint();
            return;
        }
        if self.requested || app.snapshot().actions_applied < self.after_steps {
            return;
        }
        self.requested = true;
        app.send(Command::Pause);
        let (path, outcome, repaint) = (self.screenshot.clone(), self.outcome.clone(), ctx.clone());
        ctx.request_screenshot(move |image| {
            let result = save(&path, &image).map_err(|e| format!("{e:#}"));
            outcome
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .get_or_insert(result);
            repaint.request_repaint();
        });
    }
}

fn save(path: &std::path::Path, image: &egui::ColorImage) -> anyhow::Result<()> {
    let [w, h] = image.size;
    let rgb: Vec<u8> = image
        .pixels
        .iter()
        .flat_map(|c| [c.r(), c.g(), c.b()])
        .collect();
    crate::image::write_png(path, u32::try_from(w)?, u32::try_from(h)?, &rgb)
}
