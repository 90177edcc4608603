//! The loop's episodes and its ways out of running: recording each tick and committing each
//! episode, an episode's end and the next one's start, the operator's commands, the
//! configured halt, the emergency stop and failures.

use std::sync::atomic::Ordering;
use std::time::Instant;

use super::ControlLoop;
use crate::commands::{Effect, transition};
use crate::snapshot::RunState;
use crate::source::{Sample, SourceStatus};
use crate::takeover::Driver;

impl ControlLoop {
    /// Records the tick just acted on.
    pub(super) fn record(&mut self, sample: &Sample) {
        self.book.recorded(sample);
        let goals = self.source.joints().goals_deg();
        let operator = self.driver() == Driver::Operator;
        if let Some(r) = self.recording.as_mut()
            && let Err(e) = r.push(sample, goals, operator)
        {
            self.fail(e.context("recording the frame failed"));
        }
    }

    /// Hands the recorded episode in progress to the writer thread (a no-op without
    /// recording or frames).
    pub(super) fn commit_recording(&mut self) {
        if let Some(r) = self.recording.as_mut()
            && let Err(e) = r.finish()
        {
            self.fail(e);
        }
    }

    /// Takes the result of a finished commit.
    pub(super) fn poll_recording(&mut self) {
        if let Some(r) = self.recording.as_mut()
            && let Err(e) = r.poll()
        {
            self.fail(e);
        }
    }

    pub(super) fn end_episode(&mut self, status: SourceStatus) {
        self.commit_recording();
        if !self.config.reset_time.is_zero() {
            self.book.resetting_until = Some(Instant::now() + self.config.reset_time);
        }
        let report = self
            .book
            .finish(self.snap.episodes_done, self.snap.source.clone(), status);
        tracing::info!(?report, "episode finished");
        self.snap.episodes_done += 1;
        self.snap.successes += u64::from(status.success == Some(true));
        self.snap.last_episode = Some(report);
        if self
            .config
            .episodes
            .is_some_and(|n| self.snap.episodes_done >= n)
        {
            self.snap.state = RunState::Finished;
            self.halt_source("the requested episodes are done");
        } else {
            self.new_episode();
        }
    }

    pub(super) fn new_episode(&mut self) {
        if let Err(e) = self.source.new_episode() {
            return self.fail(e.context("starting a new episode failed"));
        }
        self.controller.reset();
        self.book.restart();
        self.restart_takeover();
        self.snap.predicted = None;
        self.snap.action = None;
        self.snap.source = self.source.describe();
    }

    pub(super) fn handle_commands(&mut self) {
        while let Ok(command) = self.commands.try_recv() {
            tracing::debug!(?command, "command");
            let t = transition(self.snap.state, command, self.book.dirty);
            self.snap.state = t.state;
            for effect in t.effects {
                self.carry_out(effect);
            }
        }
    }

    pub(super) fn carry_out(&mut self, effect: Effect) {
        match effect {
            Effect::SetEstop => self.shared.estop.store(true, Ordering::Release),
            Effect::ClearEstop => {
                self.source.release_halt();
                self.shared.estop.store(false, Ordering::Release);
                self.shared.watchdog_tripped.store(false, Ordering::Release);
                self.snap.estop_actions = None;
            }
            Effect::CommitRecording => self.commit_recording(),
            Effect::DiscardRecording => {
                if let Some(r) = self.recording.as_mut() {
                    r.discard();
                }
            }
            Effect::EndEpisode => {
                let status = SourceStatus {
                    episode_done: true,
                    success: None,
                    ..self.source.status()
                };
                self.end_episode(status);
            }
            Effect::NewEpisode => self.new_episode(),
            Effect::Halt => self.halt_source("stopped"),
            Effect::ClearProtection => self.source.clear_protection(),
            Effect::ClearError => self.snap.error = None,
            Effect::Error(message) => self.snap.error = Some(message),
            Effect::Drive(driver) => self.set_driver(driver, None),
        }
    }

    /// The configured halt (torque off or hold); a failure to halt is logged and kept for
    /// the report.
    pub(super) fn halt_source(&mut self, why: &str) {
        tracing::info!("halting the arm: {why}");
        match self.source.halt() {
            Ok(()) => self.halt_failed = false,
            Err(e) => {
                tracing::error!("halting the source failed: {e:#}");
                self.halt_failed = true;
            }
        }
    }

    pub(super) fn engage_estop(&mut self) {
        if self.snap.state == RunState::EmergencyStopped {
            return;
        }
        self.halt_source("emergency stop");
        self.snap.state = RunState::EmergencyStopped;
        self.snap.estop_actions = Some(self.source.status().actions_applied);
        if self.shared.watchdog_tripped.load(Ordering::Acquire) {
            let limit = self.config.watchdog.as_millis();
            self.snap.error = Some(if self.shared.watchdog_unread.load(Ordering::Acquire) {
                format!(
                    "watchdog: no read of the arm succeeded for more than {limit} ms past a \
                     period (a servo not answering, a loose cable?) and the arm was halted; \
                     press Reset to clear it"
                )
            } else {
                format!(
                    "watchdog: the control loop missed its deadline by more than {limit} ms and \
                     the arm was halted; press Reset to clear it"
                )
            });
        }
        tracing::warn!(actions = ?self.snap.estop_actions, "emergency stop");
        // What was recorded up to the stop is kept.
        self.commit_recording();
    }

    /// An error: halt the arm, keep what was recorded, and stop (an emergency stop stays).
    pub(super) fn fail(&mut self, error: anyhow::Error) {
        tracing::error!("{error:#}");
        // After an emergency stop or a watchdog halt its reason stays the message: what
        // fails after it (a transaction the halt aborted) follows from it.
        if self.snap.state != RunState::EmergencyStopped || self.snap.error.is_none() {
            self.snap.error = Some(format!("{error:#}"));
        }
        if self.snap.state != RunState::EmergencyStopped {
            self.halt_source("an error");
            self.snap.state = RunState::Stopped;
        }
        if let Some(r) = self.recording.as_mut()
            && let Err(e) = r.finish()
        {
            tracing::error!("committing after the error failed: {e:#}");
        }
    }
}
