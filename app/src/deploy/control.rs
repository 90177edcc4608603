//! The control loop itself, run on its own thread by [`super::LoopHandle`]: observe, check the
//! frame's age, infer, apply, publish, sleep to the next deadline. It never waits for a reader.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use super::LoopConfig;
use super::controller::Controller;
use super::recording::Recording;
use super::snapshot::{Command, EpisodeReport, RunReport, RunState, Snapshot, distance_mm};
use super::source::{Sample, Source, SourceStatus};
use super::timing::{Percentiles, Window};

/// Ticks in the rolling windows of the live statistics (about 4 s at 30 Hz).
const WINDOW_TICKS: usize = 120;

/// State shared between the loop and its handle.
#[derive(Default)]
pub(crate) struct Shared {
    pub latest: Mutex<Arc<Snapshot>>,
    pub estop: AtomicBool,
    pub quit: AtomicBool,
}

impl Shared {
    pub fn latest(&self) -> Arc<Snapshot> {
        self.latest
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }
}

pub(crate) struct ControlLoop {
    source: Box<dyn Source>,
    controller: Controller,
    config: LoopConfig,
    shared: Arc<Shared>,
    commands: Receiver<Command>,
    snap: Snapshot,
    /// Steps were taken in the current episode (a start after a stop begins a new one).
    episode_dirty: bool,
    cube_error_sum_mm: f64,
    cube_error_n: u32,
    episodes: Vec<EpisodeReport>,
    inference_all_ms: Vec<f64>,
    periods_all_ms: Vec<f64>,
    inference_window: Window,
    period_window: Window,
    jitter_window: Window,
    last_tick: Option<Instant>,
    recording: Option<Recording>,
    /// This tick committed an episode to disk: its period is not a control period.
    skip_timing: bool,
    /// When the current episode's first action was sent.
    episode_started: Option<Instant>,
    /// Until then the scene is being reset: the loop acts but does not record.
    resetting_until: Option<Instant>,
}

impl ControlLoop {
    pub fn new(
        source: Box<dyn Source>,
        controller: Controller,
        config: LoopConfig,
        shared: Arc<Shared>,
        commands: Receiver<Command>,
        recording: Option<Recording>,
    ) -> Self {
        let snap = Snapshot {
            source: source.describe(),
            state: if config.autostart {
                RunState::Running
            } else {
                RunState::Stopped
            },
            ..Snapshot::default()
        };
        Self {
            source,
            controller,
            config,
            shared,
            commands,
            snap,
            episode_dirty: false,
            cube_error_sum_mm: 0.0,
            cube_error_n: 0,
            episodes: Vec::new(),
            inference_all_ms: Vec::new(),
            periods_all_ms: Vec::new(),
            inference_window: Window::new(WINDOW_TICKS),
            period_window: Window::new(WINDOW_TICKS),
            jitter_window: Window::new(WINDOW_TICKS),
            last_tick: None,
            recording,
            skip_timing: false,
            episode_started: None,
            resetting_until: None,
        }
    }

    /// Ticks at the configured rate until the handle asks to quit.
    pub fn run(mut self) -> RunReport {
        let period = Duration::from_secs_f64(1.0 / self.config.hz);
        let nominal_ms = period.as_secs_f64() * 1e3;
        let start = Instant::now();
        let mut deadline = start;
        while !self.shared.quit.load(Ordering::Acquire) {
            let now = Instant::now();
            if let Some(last) = self.last_tick {
                let ms = (now - last).as_secs_f64() * 1e3;
                self.periods_all_ms.push(ms);
                self.period_window.push(ms);
                self.jitter_window.push((ms - nominal_ms).abs());
            }
            self.last_tick = Some(now);
            self.tick();
            deadline += period;
            let done = Instant::now();
            if std::mem::take(&mut self.skip_timing) {
                // An episode was committed (files synced): restart the clock after it.
                self.last_tick = None;
                deadline = done;
            } else if done > deadline {
                self.snap.missed_deadlines += 1;
                tracing::trace!(
                    late_ms = (done - deadline).as_secs_f64() * 1e3,
                    "missed deadline"
                );
                deadline = done;
            } else {
                std::thread::sleep(deadline - done);
            }
        }
        self.commit_recording();
        self.report(start.elapsed().as_secs_f64())
    }

    fn tick(&mut self) {
        self.handle_commands();
        if self.shared.estop.load(Ordering::Acquire) {
            self.engage_estop();
        }
        match self.source.observe() {
            Ok(sample) => {
                if self.snap.state == RunState::Running {
                    self.act(&sample);
                }
                self.snap.frame = Some(sample.frame);
                self.snap.camera = sample.camera;
                self.snap.truth = sample.truth;
                self.snap.joints = sample.joints;
            }
            Err(e) => self.fail(e.context("reading the source failed")),
        }
        let status = self.source.status();
        self.snap.episode_steps = status.episode_steps;
        self.snap.actions_applied = status.actions_applied;
        self.snap.tick += 1;
        self.publish();
    }

    fn act(&mut self, sample: &Sample) {
        if sample.frame.captured_at.elapsed() > self.config.max_frame_age {
            self.snap.stale_frames += 1;
            tracing::trace!("stale frame skipped");
            return;
        }
        if matches!(self.controller, Controller::Teleop) {
            return self.teleop(sample);
        }
        let t0 = Instant::now();
        let result = self.controller.act(sample, &*self.source);
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        self.snap.inference_ms = Some(ms);
        self.inference_all_ms.push(ms);
        self.inference_window.push(ms);
        let (action, predicted) = match result {
            Ok(r) => r,
            Err(e) => return self.fail(e.context("the policy failed")),
        };
        self.snap.predicted = predicted;
        // The e-stop may have been pressed during inference: send nothing then.
        if self.shared.estop.load(Ordering::Acquire) {
            return self.engage_estop();
        }
        match self.source.apply(action) {
            Ok(status) => {
                self.snap.action = Some(action);
                if let (Some(p), Some(t)) = (predicted, sample.truth) {
                    self.cube_error_sum_mm += distance_mm(p.cube_pos(), t.cube_pos());
                    self.cube_error_n += 1;
                }
                self.applied(sample, status);
            }
            Err(e) => self.fail(e.context("sending the action failed")),
        }
    }

    /// Teleoperation: the leader's positions become the follower's goals.
    fn teleop(&mut self, sample: &Sample) {
        let goals = match self.source.leader_goals() {
            Some(Ok(g)) => g,
            Some(Err(e)) => return self.fail(e),
            None => return self.fail(anyhow::anyhow!("teleoperation needs a leader arm")),
        };
        if self.shared.estop.load(Ordering::Acquire) {
            return self.engage_estop();
        }
        match self.source.apply_normalized(goals) {
            Ok(status) => self.applied(sample, status),
            Err(e) => self.fail(e.context("sending the goals failed")),
        }
    }

    /// After goals went out: record the tick, end the episode when it is done or its time is up.
    /// While the scene is being reset the loop acts, but the tick is not part of an episode.
    fn applied(&mut self, sample: &Sample, status: SourceStatus) {
        self.episode_dirty = true;
        if self.resetting_until.is_some_and(|t| Instant::now() < t) {
            return;
        }
        self.resetting_until = None;
        let started = *self.episode_started.get_or_insert_with(Instant::now);
        self.record(sample);
        let timed_out = self
            .config
            .episode_time
            .is_some_and(|limit| started.elapsed() >= limit);
        if status.episode_done || timed_out {
            self.end_episode(status);
        }
    }

    /// Records the tick just acted on.
    fn record(&mut self, sample: &Sample) {
        let goals = self.source.joints().goals_deg();
        if let Some(r) = self.recording.as_mut()
            && let Err(e) = r.push(sample, goals)
        {
            self.fail(e.context("recording the frame failed"));
        }
    }

    /// Commits the recorded episode in progress (a no-op without recording or frames).
    fn commit_recording(&mut self) {
        let Some(r) = self.recording.as_mut() else {
            return;
        };
        match r.finish() {
            Ok(Some(summary)) => {
                self.skip_timing = true;
                tracing::info!(episode = summary.index, frames = summary.frames, "recorded");
            }
            Ok(None) => {}
            Err(e) => self.fail(e),
        }
    }

    fn end_episode(&mut self, status: SourceStatus) {
        self.commit_recording();
        if !self.config.reset_time.is_zero() {
            self.resetting_until = Some(Instant::now() + self.config.reset_time);
        }
        let report = EpisodeReport {
            index: self.snap.episodes_done,
            source: self.snap.source.clone(),
            success: status.success,
            steps: status.episode_steps,
            cube_error_mm: (self.cube_error_n > 0)
                .then(|| self.cube_error_sum_mm / f64::from(self.cube_error_n)),
        };
        tracing::info!(?report, "episode finished");
        self.snap.episodes_done += 1;
        self.snap.successes += u64::from(status.success == Some(true));
        self.snap.last_episode = Some(report.clone());
        self.episodes.push(report);
        if self
            .config
            .episodes
            .is_some_and(|n| self.snap.episodes_done >= n)
        {
            self.snap.state = RunState::Finished;
        } else {
            self.new_episode();
        }
    }

    fn new_episode(&mut self) {
        if let Err(e) = self.source.new_episode() {
            return self.fail(e.context("starting a new episode failed"));
        }
        self.controller.reset();
        self.episode_dirty = false;
        self.episode_started = None;
        self.cube_error_sum_mm = 0.0;
        self.cube_error_n = 0;
        self.snap.predicted = None;
        self.snap.action = None;
        self.snap.source = self.source.describe();
    }

    fn handle_commands(&mut self) {
        while let Ok(command) = self.commands.try_recv() {
            tracing::debug!(?command, "command");
            let state = self.snap.state;
            match command {
                Command::EmergencyStop => self.shared.estop.store(true, Ordering::Release),
                Command::Start => match state {
                    RunState::Stopped => {
                        if self.episode_dirty {
                            self.new_episode();
                        }
                        self.snap.error = None;
                        self.snap.state = RunState::Running;
                    }
                    RunState::Paused => self.snap.state = RunState::Running,
                    RunState::EmergencyStopped => {
                        self.snap.error =
                            Some("emergency stop engaged: press Reset to clear it".into());
                    }
                    RunState::Running | RunState::Finished => {}
                },
                Command::Pause if state == RunState::Running => {
                    self.snap.state = RunState::Paused;
                }
                Command::Stop if matches!(state, RunState::Running | RunState::Paused) => {
                    self.commit_recording();
                    self.snap.state = RunState::Stopped;
                }
                Command::EndEpisode
                    if matches!(state, RunState::Running | RunState::Paused)
                        && self.episode_dirty =>
                {
                    let status = SourceStatus {
                        episode_done: true,
                        success: None,
                        ..self.source.status()
                    };
                    self.end_episode(status);
                }
                Command::Rerecord if state != RunState::Finished => {
                    if let Some(r) = self.recording.as_mut() {
                        r.discard();
                    }
                    self.new_episode();
                }
                Command::Reset => {
                    self.commit_recording();
                    self.shared.estop.store(false, Ordering::Release);
                    self.new_episode();
                    self.snap.estop_actions = None;
                    self.snap.error = None;
                    self.snap.state = RunState::Stopped;
                }
                Command::Pause | Command::Stop | Command::EndEpisode | Command::Rerecord => {}
            }
        }
    }

    fn engage_estop(&mut self) {
        if self.snap.state == RunState::EmergencyStopped {
            return;
        }
        if let Err(e) = self.source.halt() {
            tracing::error!("halting the source failed: {e:#}");
        }
        self.snap.state = RunState::EmergencyStopped;
        self.snap.estop_actions = Some(self.source.status().actions_applied);
        tracing::warn!(actions = ?self.snap.estop_actions, "emergency stop");
        // What was recorded up to the stop is kept.
        self.commit_recording();
    }

    fn fail(&mut self, error: anyhow::Error) {
        tracing::error!("{error:#}");
        self.snap.error = Some(format!("{error:#}"));
        if self.snap.state != RunState::EmergencyStopped {
            self.snap.state = RunState::Stopped;
        }
    }

    fn publish(&mut self) {
        self.snap.inference_window_ms = self.inference_window.percentiles();
        self.snap.achieved_hz = self.period_window.mean().map(|ms| 1e3 / ms);
        self.snap.jitter_p99_ms = self.jitter_window.percentiles().map(|p| p.p99);
        self.snap.recording = self.recording.as_ref().map(Recording::status);
        self.snap.connection = self.source.connection();
        self.snap.resetting = self.resetting_until.is_some_and(|t| Instant::now() < t);
        let snap = Arc::new(self.snap.clone());
        *self
            .shared
            .latest
            .lock()
            .unwrap_or_else(PoisonError::into_inner) = snap;
    }

    fn report(self, wall_s: f64) -> RunReport {
        let nominal_ms = 1e3 / self.config.hz;
        RunReport {
            episodes: self.episodes,
            ticks: self.snap.tick,
            actions_applied: self.source.status().actions_applied,
            wall_s,
            nominal_hz: self.config.hz,
            achieved_hz: mean(&self.periods_all_ms).map_or(0.0, |ms| 1e3 / ms),
            period_ms: Percentiles::of(self.periods_all_ms.iter().copied()),
            jitter_ms: Percentiles::of(self.periods_all_ms.iter().map(|p| (p - nominal_ms).abs())),
            inference_ms: Percentiles::of(self.inference_all_ms),
            missed_deadlines: self.snap.missed_deadlines,
            stale_frames: self.snap.stale_frames,
            dropped_frames: self.recording.as_ref().map_or(0, |r| r.dropped),
            recorded: self.recording.map(|r| r.summaries).unwrap_or_default(),
            error: self.snap.error,
        }
    }
}

fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}
