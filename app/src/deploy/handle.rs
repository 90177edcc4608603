//! Starting, commanding, watching and stopping the control loop.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::{SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::Context as _;

use super::control::{ControlLoop, Shared};
use super::controller::Controller;
use super::hardware_source::{HardwareConfig, HardwareSource};
use super::recording::{RecordConfig, Recording};
use super::sim_source::{SimConfig, SimSource};
use super::snapshot::{Command, RunReport, Snapshot};
use super::source::Source;
use crate::rollout::PolicyChoice;

/// How the loop runs. Defaults: 30 Hz, frames up to 100 ms old, no episode limit, stopped.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopConfig {
    /// Control rate, Hz.
    pub hz: f64,
    /// A frame older than this (from its capture time) is never fed to the policy.
    pub max_frame_age: Duration,
    /// Finish after this many episodes (`None`: run until shut down).
    pub episodes: Option<u64>,
    /// Start acting at once instead of waiting for [`Command::Start`].
    pub autostart: bool,
    /// End an episode after this long (sources that cannot tell when a task is done).
    pub episode_time: Option<Duration>,
    /// After each episode, act this long without recording while the scene is reset.
    pub reset_time: Duration,
    /// Record the episodes as a LeRobot data set.
    pub record: Option<RecordConfig>,
}

impl Default for LoopConfig {
    fn default() -> Self {
        Self {
            hz: pfp_sim::CONTROL_HZ,
            max_frame_age: Duration::from_millis(100),
            episodes: None,
            autostart: false,
            episode_time: None,
            reset_time: Duration::ZERO,
            record: None,
        }
    }
}

/// Which source to open on the control thread.
#[derive(Debug, Clone, PartialEq)]
pub enum SourceChoice {
    Sim(SimConfig),
    Hardware(HardwareConfig),
}

impl SourceChoice {
    pub fn open(self) -> anyhow::Result<Box<dyn Source>> {
        Ok(match self {
            Self::Sim(config) => Box::new(SimSource::new(config)?),
            Self::Hardware(config) => Box::new(HardwareSource::open(config)?),
        })
    }
}

/// The running loop. Commands never block; the snapshot is the latest one published. Dropping
/// the handle stops the loop and waits for its thread.
pub struct LoopHandle {
    shared: Arc<Shared>,
    commands: SyncSender<Command>,
    thread: Option<JoinHandle<RunReport>>,
}

impl std::fmt::Debug for LoopHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LoopHandle").finish_non_exhaustive()
    }
}

impl LoopHandle {
    /// Opens the source and loads the policy on a new `pfp-control` thread, and returns once
    /// both are ready (or with the error that stopped them).
    pub fn spawn(
        source: SourceChoice,
        policy: PolicyChoice,
        config: LoopConfig,
    ) -> anyhow::Result<Self> {
        Self::spawn_with(move || source.open(), policy, config)
    }

    /// [`Self::spawn`] with any source, built on the control thread by `open`.
    pub fn spawn_with(
        open: impl FnOnce() -> anyhow::Result<Box<dyn Source>> + Send + 'static,
        policy: PolicyChoice,
        config: LoopConfig,
    ) -> anyhow::Result<Self> {
        anyhow::ensure!(
            config.hz.is_finite() && config.hz > 0.0 && config.hz <= 1000.0,
            "the control rate must be in (0, 1000] Hz, not {}",
            config.hz
        );
        let shared = Arc::new(Shared::default());
        let (commands, receiver) = sync_channel(32);
        let (ready_tx, ready_rx) = sync_channel::<anyhow::Result<()>>(1);
        let thread_shared = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("pfp-control".into())
            .spawn(move || {
                let setup = open().and_then(|mut source| {
                    let controller = Controller::load(&policy)?;
                    let recording = match config.record.clone() {
                        Some(rc) => {
                            let first = source.observe().context("observing the source")?;
                            Some(Recording::open(rc, config.hz, &first)?)
                        }
                        None => None,
                    };
                    Ok((source, controller, recording))
                });
                match setup {
                    Ok((source, controller, recording)) => {
                        let control = ControlLoop::new(
                            source,
                            controller,
                            config,
                            thread_shared,
                            receiver,
                            recording,
                        );
                        let _ = ready_tx.send(Ok(()));
                        control.run()
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        RunReport::default()
                    }
                }
            })
            .context("starting the control thread")?;
        let ready = ready_rx
            .recv()
            .unwrap_or_else(|_| Err(anyhow::anyhow!("the control thread ended during set-up")));
        let mut handle = Self {
            shared,
            commands,
            thread: Some(thread),
        };
        if let Err(e) = ready {
            handle.join();
            return Err(e);
        }
        Ok(handle)
    }

    /// Queues a command (never blocks; a full queue drops it with a warning, except the
    /// emergency stop, which also sets its flag directly).
    pub fn send(&self, command: Command) {
        if command == Command::EmergencyStop {
            self.shared.estop.store(true, Ordering::Release);
        }
        match self.commands.try_send(command) {
            Ok(()) | Err(TrySendError::Disconnected(_)) => {}
            Err(TrySendError::Full(c)) => tracing::warn!(command = ?c, "command queue full"),
        }
    }

    /// Stops sending actions at once: the loop checks this flag before every action.
    pub fn emergency_stop(&self) {
        self.send(Command::EmergencyStop);
    }

    /// The latest published snapshot.
    pub fn snapshot(&self) -> Arc<Snapshot> {
        self.shared.latest()
    }

    /// Whether the control thread is still running.
    pub fn is_alive(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }

    /// Stops the loop and returns its run report.
    pub fn shutdown(mut self) -> anyhow::Result<RunReport> {
        self.join().context("the control thread panicked")
    }

    fn join(&mut self) -> Option<RunReport> {
        self.shared.quit.store(true, Ordering::Release);
        self.thread.take().and_then(|t| t.join().ok())
    }
}

impl Drop for LoopHandle {
    fn drop(&mut self) {
        self.join();
    }
}
