//! Scripted runs of the window: start, wait for a number of applied actions, pause, save a
//! screenshot of the whole window, close (`pfp gui --screenshot`); or start, run for a time
//! with the window open, stop the loop, write its report as JSON, close (`pfp gui --seconds`,
//! the jitter benchmark).

use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use eframe::egui;

use super::PfpApp;
use pfp_deploy::Command;

/// The result of a scripted run, filled in before the window closes.
pub type Outcome = Arc<Mutex<Option<Result<(), String>>>>;

#[derive(Debug)]
pub struct Automation {
    pub screenshot: Option<PathBuf>,
    pub after_steps: u64,
    /// Run this long, then write the loop's report to the path.
    pub timed: Option<(Duration, PathBuf)>,
    pub outcome: Outcome,
    requested: bool,
    started: Instant,
}

impl Automation {
    pub fn new(screenshot: PathBuf, after_steps: u64) -> Self {
        Self {
            screenshot: Some(screenshot),
            after_steps,
            timed: None,
            outcome: Arc::default(),
            requested: false,
            started: Instant::now(),
        }
    }

    /// Runs for `duration`, then writes the run report to `json`.
    pub fn timed(duration: Duration, json: PathBuf) -> Self {
        Self {
            screenshot: None,
            after_steps: 0,
            timed: Some((duration, json)),
            outcome: Arc::default(),
            requested: false,
            started: Instant::now(),
        }
    }

    fn finish(&self, result: Result<(), String>) {
        let mut o = self.outcome.lock().unwrap_or_else(PoisonError::into_inner);
        o.get_or_insert(result);
    }

    /// One GUI frame of the script.
    pub(super) fn step(&mut self, ctx: &egui::Context, app: &mut PfpApp) {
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
        if let Some((duration, json)) = &self.timed {
            if self.started.elapsed() < *duration {
                return;
            }
            let result = match app.shutdown() {
                Some(Ok(report)) => write_report(json, &report).map_err(|e| format!("{e:#}")),
                Some(Err(e)) => Err(format!("{e:#}")),
                None => Err("the loop was not running".into()),
            };
            self.finish(result);
            ctx.request_repaint();
            return;
        }
        let Some(path) = self.screenshot.clone() else {
            return;
        };
        if self.requested || app.snapshot().actions_applied < self.after_steps {
            return;
        }
        self.requested = true;
        app.send(Command::Pause);
        let (outcome, repaint) = (self.outcome.clone(), ctx.clone());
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

fn write_report(path: &std::path::Path, report: &pfp_deploy::RunReport) -> anyhow::Result<()> {
    std::fs::write(path, serde_json::to_string_pretty(report)?)?;
    Ok(())
}

fn save(path: &std::path::Path, image: &egui::ColorImage) -> anyhow::Result<()> {
    let [w, h] = image.size;
    let rgb: Vec<u8> = image
        .pixels
        .iter()
        .flat_map(|c| [c.r(), c.g(), c.b()])
        .collect();
    pfp_lab::image::write_png(path, u32::try_from(w)?, u32::try_from(h)?, &rgb)
}
