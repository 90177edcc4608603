//! "Adapt the policy to these demonstrations": after a recording session, `pfp adapt --demos
//! DIR --out DIR-adapted` runs in the background (the app's own binary, so every step resumes
//! as on the command line), its progress read from its output lines, and the model it writes
//! offered as the policy.

use std::io::{BufRead as _, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex, PoisonError};

use eframe::egui;

use super::PfpApp;

/// The button that starts an adaptation.
pub const ADAPT_LABEL: &str = "Adapt the policy to these demonstrations";
/// The button that makes the adapted model the policy.
pub const USE_ADAPTED_LABEL: &str = "Use the adapted model as the policy";
/// The button that stops a running adaptation (rerun it to resume).
pub const CANCEL_ADAPT_LABEL: &str = "Stop adapting";

/// Steps of `pfp adapt --demos` with the default recipe: collect, train, export, quantize.
const STEPS: usize = 4;

/// Where an adaptation stands.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JobState {
    pub steps_done: usize,
    /// The step running now (`pfp collect …`).
    pub current: String,
    /// The adapted model, or what went wrong, once it ended.
    pub outcome: Option<Result<PathBuf, String>>,
}

/// One adaptation running in the background.
#[derive(Debug)]
pub struct AdaptJob {
    pub demos: PathBuf,
    pub out: PathBuf,
    state: Arc<Mutex<JobState>>,
    child: Arc<Mutex<Option<Child>>>,
}

/// Reads what `pfp adapt` prints into `state` (`[adapt] pfp …` starts a step, `[adapt]   done
/// in …` ends it, `adapted model: PATH (…` is the result).
fn follow(line: &str, state: &mut JobState) {
    if let Some(cmd) = line.strip_prefix("[adapt] pfp ") {
        state.current = format!("pfp {cmd}");
    } else if line.starts_with("[adapt]   done") {
        state.steps_done += 1;
    } else if let Some(rest) = line.strip_prefix("adapted model: ")
        && let Some((path, _)) = rest.split_once(" (")
    {
        state.outcome = Some(Ok(PathBuf::from(path)));
    }
}

impl AdaptJob {
    /// Starts `pfp adapt --demos demos --out <demos>-adapted [flags]` with the binary `pfp`.
    pub fn start(pfp: &Path, demos: &Path, flags: &[String]) -> anyhow::Result<Self> {
        let name = demos
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("demos");
        let out = demos.with_file_name(format!("{name}-adapted"));
        let mut child = Command::new(pfp)
            .arg("adapt")
            .arg("--demos")
            .arg(demos)
            .arg("--out")
            .arg(&out)
            .args(flags)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| anyhow::anyhow!("starting {} adapt: {e}", pfp.display()))?;
        let state = Arc::new(Mutex::new(JobState::default()));
        let stdout = child.stdout.take();
        let stderr = child.stderr.take();
        let child = Arc::new(Mutex::new(Some(child)));
        // Standard error on its own thread, so that neither pipe can fill while the other is
        // read; its last line is the error message of a failed run.
        let last_error = std::thread::Builder::new()
            .name("pfp-adapt-err".into())
            .spawn(move || {
                let mut last = String::new();
                if let Some(err) = stderr {
                    for line in BufReader::new(err).lines().map_while(Result::ok) {
                        last = line;
                    }
                }
                last
            })?;
        let (s, c) = (Arc::clone(&state), Arc::clone(&child));
        std::thread::Builder::new()
            .name("pfp-adapt".into())
            .spawn(move || {
                if let Some(out) = stdout {
                    for line in BufReader::new(out).lines().map_while(Result::ok) {
                        follow(&line, &mut s.lock().unwrap_or_else(PoisonError::into_inner));
                    }
                }
                let errors = last_error.join().unwrap_or_default();
                let status = c
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .take()
                    .map(|mut ch| ch.wait());
                let mut st = s.lock().unwrap_or_else(PoisonError::into_inner);
                let ok = matches!(status, Some(Ok(s)) if s.success());
                if !ok || st.outcome.is_none() {
                    st.outcome = Some(Err(if errors.is_empty() {
                        "the adaptation stopped".into()
                    } else {
                        errors
                    }));
                }
            })?;
        Ok(Self {
            demos: demos.to_path_buf(),
            out,
            state,
            child,
        })
    }

    pub fn state(&self) -> JobState {
        self.state
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// Stops the adaptation (its finished steps stay: starting it again resumes).
    pub fn cancel(&self) {
        if let Some(child) = self
            .child
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .as_mut()
        {
            let _ = child.kill();
        }
    }
}

/// The adaptation controls under the recording settings.
pub fn adapt_ui(ui: &mut egui::Ui, app: &mut PfpApp) {
    let demos = PathBuf::from(app.settings.record.dir.trim());
    match app.adapt.as_ref().map(AdaptJob::state) {
        None => {
            let ready =
                app.settings.pfp_binary.is_some() && pfp_lab::import::is_lerobot_set(&demos);
            let button = ui
                .add_enabled(ready, egui::Button::new(ADAPT_LABEL))
                .on_hover_text(
                    "Fits the PFP's perception to this data set's camera through its frozen \
                     controller (pfp adapt --demos), into <folder>-adapted/model_int8.onnx",
                )
                .on_disabled_hover_text("Record a data set first (the folder above)");
            if button.clicked()
                && let Some(pfp) = app.settings.pfp_binary.clone()
            {
                match AdaptJob::start(&pfp, &demos, &app.settings.adapt_flags) {
                    Ok(job) => app.adapt = Some(job),
                    Err(e) => tracing::error!("{e:#}"),
                }
            }
        }
        Some(JobState {
            outcome: None,
            steps_done,
            current,
        }) => {
            ui.add(
                egui::ProgressBar::new(steps_done as f32 / STEPS as f32)
                    .text(format!("adapting: step {} of {STEPS}", steps_done + 1)),
            );
            ui.label(egui::RichText::new(current).small());
            if ui.button(CANCEL_ADAPT_LABEL).clicked()
                && let Some(job) = &app.adapt
            {
                job.cancel();
            }
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(200));
        }
        Some(JobState {
            outcome: Some(Ok(model)),
            ..
        }) => {
            ui.label(format!("Adapted model: {}", model.display()));
            if ui.button(USE_ADAPTED_LABEL).clicked() {
                app.settings.policy = model.display().to_string();
                // The review window shows what the new model believes about the recording.
                if let Some(review) = app.review.as_mut() {
                    review.beliefs.model = app.settings.policy.clone();
                    review.beliefs.error = None;
                }
                app.adapt = None;
            }
        }
        Some(JobState {
            outcome: Some(Err(e)),
            ..
        }) => {
            ui.colored_label(egui::Color32::LIGHT_RED, format!("Adaptation failed: {e}"));
            if ui.button("Dismiss").clicked() {
                app.adapt = None;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_output_lines_give_the_steps_and_the_model() {
        let mut s = JobState::default();
        for line in [
            "[adapt] pfp collect --domain train --episodes 50",
            "[adapt]   done in 40 s",
            "[adapt] pfp train --data demos",
        ] {
            follow(line, &mut s);
        }
        assert_eq!(
            (s.steps_done, s.current.as_str()),
            (1, "pfp train --data demos")
        );
        follow(
            "adapted model: runs/x/model_int8.onnx (3 s this run, …)",
            &mut s,
        );
        assert_eq!(s.outcome, Some(Ok(PathBuf::from("runs/x/model_int8.onnx"))));
    }
}
