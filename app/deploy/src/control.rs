//! The control loop itself, run on its own thread by [`super::LoopHandle`]: observe, check the
//! frame's age, infer, apply, publish, sleep to the next deadline. It never waits for a reader
//! or for the disk (episodes are committed on the writer thread; the loop holds meanwhile).
//!
//! The deadlines keep to the wall clock: tick *k* is due at start + *k* periods. A late tick
//! is followed by a shorter wait; a tick more than a period late skips the ticks whose time
//! has passed (counted, never queued), and a recording repeats its last frame for each, so
//! that frame *i* stays at *i* / fps. A cycle whose arm read failed after its retries holds
//! the last goals and counts as missed; it is not an error.
//!
//! Every way out of running ends in the source's configured halt (torque off or hold): Stop, a
//! failure (source, policy, bus, recording), a stale camera, the emergency stop, the watchdog
//! and shutdown.

use std::sync::atomic::Ordering;
use std::sync::mpsc::Receiver;
use std::sync::{Arc, PoisonError};
use std::time::Instant;

use super::config::LoopConfig;
use super::controller::Controller;
use super::episodes::EpisodeBook;
use super::recording::Recording;
use super::shared::Shared;
use super::snapshot::{BusReport, Command, RunReport, RunState, Snapshot};
use super::source::{Sample, Source, SourceStatus};
use super::stats::LoopStats;
use crate::takeover::Driver;

mod lifecycle;
mod phase;
mod takeover;

use takeover::LoopTakeover;

pub(crate) struct ControlLoop {
    source: Box<dyn Source>,
    controller: Controller,
    config: LoopConfig,
    shared: Arc<Shared>,
    commands: Receiver<Command>,
    snap: Snapshot,
    book: EpisodeBook,
    stats: LoopStats,
    recording: Option<Recording>,
    /// Since when every frame has been too old (a stale camera halts after a while).
    stale_since: Option<Instant>,
    /// The last halt failed (torque may be on).
    halt_failed: bool,
    /// Who drives, where the operator may take over.
    takeover: Option<LoopTakeover>,
    /// The last tick's frame capture time, and the period of the free-running camera that
    /// took it (the ticks are placed between its frames).
    phase_sample: Option<(Instant, std::time::Duration)>,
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
            takeover: config.takeover.is_some(),
            state: if config.autostart {
                RunState::Running
            } else {
                RunState::Stopped
            },
            ..Snapshot::default()
        };
        let takeover = config.takeover.map(LoopTakeover::new);
        Self {
            source,
            controller,
            stats: LoopStats::new(config.hz),
            config,
            shared,
            commands,
            snap,
            book: EpisodeBook::default(),
            recording,
            stale_since: None,
            halt_failed: false,
            takeover,
            phase_sample: None,
        }
    }

    /// Ticks at the configured rate until the handle asks to quit, then halts the arm and
    /// waits for the last commit.
    pub fn run(mut self) -> RunReport {
        let period = self.config.period();
        let start = Instant::now();
        let mut deadline = start;
        let mut phase = phase::PhaseLock::new(period);
        if let Some(shift) = self.acquire_phase(&mut phase) {
            let by = std::time::Duration::from_secs_f64(shift.abs());
            deadline = if shift >= 0.0 { start + by } else { start - by };
            std::thread::sleep(deadline.saturating_duration_since(Instant::now()));
        }
        while !self.shared.quit.load(Ordering::Acquire) {
            let now = Instant::now();
            self.shared.beat();
            self.stats.tick(now);
            self.tick();
            let running = self.snap.state == RunState::Running;
            // Starting read the arm (torque on reads it): the watchdog's time without a good
            // read counts from there.
            if running && !self.shared.armed.load(Ordering::Acquire) {
                self.shared.good_read();
            }
            self.shared.armed.store(running, Ordering::Release);
            deadline += period;
            if let Some((captured_at, camera)) = self.phase_sample.take() {
                let nudge = phase.nudge(now, captured_at, camera);
                let by = std::time::Duration::from_secs_f64(nudge.abs());
                deadline = if nudge >= 0.0 {
                    deadline + by
                } else {
                    deadline - by
                };
            }
            let done = Instant::now();
            if done > deadline {
                self.stats.missed_deadlines += 1;
                let behind = done - deadline;
                tracing::trace!(late_ms = behind.as_secs_f64() * 1e3, "missed deadline");
                if behind >= period {
                    let skipped = (behind.as_nanos() / period.as_nanos().max(1)) as u32;
                    deadline += period * skipped;
                    self.skipped(u64::from(skipped));
                }
            } else {
                std::thread::sleep(deadline - done);
            }
        }
        self.shared.armed.store(false, Ordering::Release);
        self.halt_source("shutting down");
        self.commit_recording();
        if let Some(r) = self.recording.as_mut()
            && let Err(e) = r.wait()
        {
            tracing::error!("{e:#}");
            self.snap.error = Some(format!("{e:#}"));
        }
        self.report(start.elapsed().as_secs_f64())
    }

    fn stop_requested(&self) -> bool {
        self.shared.estop.load(Ordering::Acquire)
            || self.shared.watchdog_tripped.load(Ordering::Acquire)
    }

    fn tick(&mut self) {
        self.handle_commands();
        self.poll_recording();
        if self.stop_requested() {
            self.engage_estop();
        }
        match self.source.observe() {
            Ok(sample) => {
                if !sample.held {
                    self.shared.good_read();
                }
                self.phase_sample = self
                    .source
                    .camera_period()
                    .map(|p| (sample.frame.captured_at, p));
                if self.snap.state == RunState::Running {
                    if self.recording.as_ref().is_some_and(Recording::committing) {
                        self.snap.held_ticks += 1;
                    } else {
                        self.act(&sample);
                    }
                }
                self.snap.skew_ms = Some(sample.skew_ms());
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

    /// Whether the frame is fresh enough to act on; a camera stale for too long halts.
    fn fresh(&mut self, sample: &Sample) -> bool {
        let age = sample.frame.captured_at.elapsed();
        if age <= self.config.max_frame_age {
            self.stale_since = None;
            return true;
        }
        self.snap.stale_frames += 1;
        tracing::trace!("stale frame skipped");
        let since = *self.stale_since.get_or_insert_with(Instant::now);
        if since.elapsed() >= self.config.stale_halt {
            self.stale_since = None;
            self.fail(anyhow::anyhow!(
                "the camera gave no fresh frame for {} ms (frames {} ms old): halted",
                self.config.stale_halt.as_millis(),
                age.as_millis()
            ));
        }
        false
    }

    fn act(&mut self, sample: &Sample) {
        if !self.fresh(sample) {
            // Not fed to the policy; an episode in progress still records the tick (the frame
            // with its own capture time, the goals held), so that the frames after it keep
            // their timestamps.
            if self.snap.state == RunState::Running && !self.book.resetting() {
                self.hold(sample);
            }
            return;
        }
        if self.book.resetting() {
            return self.reset_window(sample);
        }
        if sample.held {
            self.snap.missed_cycles += 1;
            return self.hold(sample);
        }
        if matches!(self.controller, Controller::Teleop) {
            return self.teleop(sample);
        }
        self.stand_in(sample);
        if self.driver() == Driver::Operator {
            return self.operator_act(sample);
        }
        let t0 = Instant::now();
        let result = self.controller.act(sample, &*self.source);
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        self.snap.inference_ms = Some(ms);
        self.stats.inference(ms);
        let (action, predicted) = match result {
            Ok(r) => r,
            Err(e) => return self.fail(e.context("the policy failed")),
        };
        self.snap.predicted = predicted;
        // The e-stop may have been pressed (or the watchdog tripped) during inference.
        if self.stop_requested() {
            return self.engage_estop();
        }
        match self.source.apply(action) {
            Ok(status) => {
                self.snap.action = Some(action);
                self.book.acted(sample, predicted);
                self.applied(sample, status);
            }
            Err(e) => self.fail(e.context("sending the action failed")),
        }
    }

    /// A cycle that acts on nothing (its arm read failed after its retries, or its frame is
    /// too old): the last goals stay in force, and an episode in progress records the tick
    /// with them.
    fn hold(&mut self, sample: &Sample) {
        if self.book.started.is_some() {
            self.applied(sample, self.source.status());
        }
    }

    /// Ticks whose time passed while the loop ran late: counted, and repeated in a recording
    /// whose episode is in progress.
    fn skipped(&mut self, ticks: u64) {
        self.snap.skipped_ticks += ticks;
        let recording = self.snap.state == RunState::Running
            && !self.book.resetting()
            && self.book.started.is_some();
        if recording
            && let Some(r) = self.recording.as_mut()
            && let Err(e) = r.repeat_last(ticks)
        {
            self.fail(e.context("recording the skipped ticks failed"));
        }
    }

    /// While the scene is being reset a person's hands are in the workspace: no policy output
    /// reaches the arm. It follows the leader where one is connected (as LeRobot's record
    /// runs only the teleoperator then), and otherwise holds its last goals. Nothing is
    /// recorded.
    fn reset_window(&mut self, sample: &Sample) {
        self.snap.reset_ticks += 1;
        let goals = match self.source.leader_goals() {
            None => return,
            Some(Ok(g)) => g,
            Some(Err(e)) => return self.fail(e),
        };
        if self.stop_requested() {
            return self.engage_estop();
        }
        if let Err(e) = self.source.apply_normalized(goals) {
            return self.fail(e.context("sending the leader's goals during the reset failed"));
        }
        self.snap.joints = sample.joints;
    }

    /// Teleoperation: the leader's positions become the follower's goals.
    fn teleop(&mut self, sample: &Sample) {
        let goals = match self.source.leader_goals() {
            Some(Ok(g)) => g,
            Some(Err(e)) => return self.fail(e),
            None => return self.fail(anyhow::anyhow!("teleoperation needs a leader arm")),
        };
        if self.stop_requested() {
            return self.engage_estop();
        }
        match self.source.apply_normalized(goals) {
            Ok(status) => {
                self.book.acted(sample, None);
                self.applied(sample, status);
            }
            Err(e) => self.fail(e.context("sending the goals failed")),
        }
    }

    /// After goals went out: record the tick, end the episode when it is done or its time is up.
    fn applied(&mut self, sample: &Sample, status: SourceStatus) {
        self.after_goals();
        let started = *self.book.started.get_or_insert_with(Instant::now);
        self.record(sample);
        let timed_out = self
            .config
            .episode_time
            .is_some_and(|limit| started.elapsed() >= limit);
        if status.episode_done || timed_out {
            self.end_episode(status);
        }
    }

    fn publish(&mut self) {
        self.snap.inference_window_ms = self.stats.inference_window();
        self.snap.achieved_hz = self.stats.achieved_hz_window();
        self.snap.jitter_p99_ms = self.stats.jitter_p99_window();
        self.snap.missed_deadlines = self.stats.missed_deadlines;
        self.snap.recording = self.recording.as_ref().map(Recording::status);
        self.snap.connection = self.source.connection();
        self.snap.telemetry = self.source.telemetry();
        self.snap.watchdog_trips = self.shared.watchdog_trips.load(Ordering::Acquire);
        self.snap.resetting = self
            .book
            .resetting_until
            .is_some_and(|t| Instant::now() < t);
        let snap = Arc::new(self.snap.clone());
        *self
            .shared
            .latest
            .lock()
            .unwrap_or_else(PoisonError::into_inner) = snap;
    }

    fn report(mut self, wall_s: f64) -> RunReport {
        let handovers = self.handovers();
        let (achieved_hz, period_ms, jitter_ms, inference_ms) = self.stats.summary();
        RunReport {
            episodes: self.book.reports,
            ticks: self.snap.tick,
            actions_applied: self.source.status().actions_applied,
            wall_s,
            nominal_hz: self.config.hz,
            achieved_hz,
            period_ms,
            jitter_ms,
            inference_ms,
            missed_deadlines: self.stats.missed_deadlines,
            skipped_ticks: self.snap.skipped_ticks,
            missed_cycles: self.snap.missed_cycles,
            repeated_frames: self.recording.as_ref().map_or(0, |r| r.repeated),
            bus: self.source.connection().as_ref().map(BusReport::of),
            stale_frames: self.snap.stale_frames,
            watchdog_trips: self.shared.watchdog_trips.load(Ordering::Acquire),
            held_ticks: self.snap.held_ticks,
            dropped_frames: self.recording.as_ref().map_or(0, |r| r.dropped),
            recorded: self.recording.map(|r| r.summaries).unwrap_or_default(),
            error: self.snap.error,
            halt_failed: self.halt_failed,
            act: self.controller.act_stats(),
            handovers,
        }
    }
}
