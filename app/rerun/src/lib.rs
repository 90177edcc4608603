//! The live Rerun view of the deployment loop (`--display rerun[=ADDR|=FILE.rrd]`).
//!
//! A viewer thread, `pfp-rerun`, polls the loop's latest [`Snapshot`] (the same one the app
//! draws) a few times per control period and logs each new tick to a Rerun recording stream:
//! to a Rerun viewer over gRPC, or into an `.rrd` file. The control loop never waits for it:
//! the thread only ever takes the latest snapshot, so a slow viewer skips ticks (counted in
//! [`ViewStats::skipped`]) and never delays an action.
//!
//! What each tick logs (the time line `tick`, the loop's control ticks):
//! * `camera`: the frame (RGB), and under it the predicted cube and target projected into it
//!   where the camera is known (`camera/predicted`);
//! * `table/predicted` and `table/truth`: the cube and target as 3-D points in the table frame,
//!   metres (the truth in the simulator only);
//! * `joints/<joint>/position` and `/goal`: degrees, arm joints then the gripper;
//! * `action/<joint>`: the policy's arm steps, degrees, and `action/close_gripper` (0 or 1);
//! * `telemetry/<motor>/temperature`, `/load`: °C and percent, where the arm has telemetry;
//! * `loop/rate_hz`, `loop/inference_ms`, `loop/operator` (1 while the operator drives).
//!
//! `pfp teleop` and `pfp replay`, whose loops are the driver's own, have their own view
//! ([`CycleView`]).

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::Context as _;
use pfp_deploy::Snapshot;
use pfp_deploy::takeover::Driver;

mod cycles;
mod log;

pub use cycles::{Cycle, CycleView};

/// How long the end of a run waits for the view to be written or sent.
const FLUSH_TIMEOUT: Duration = Duration::from_secs(3);

/// Where the view goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// A Rerun viewer's gRPC address (`None`: the default local viewer,
    /// `rerun+http://127.0.0.1:9876/proxy`).
    Connect(Option<String>),
    /// An `.rrd` file, for opening later (`rerun FILE.rrd`).
    Save(PathBuf),
}

impl Target {
    /// `rerun`, `rerun=ADDR` (a viewer's address), `rerun-save=FILE` (LeRobot-style: a
    /// recording to open later) or its shorthand `rerun=FILE.rrd`.
    pub fn parse(text: &str) -> anyhow::Result<Self> {
        const FORMS: &str = "give rerun, rerun=ADDR, rerun-save=FILE.rrd or rerun=FILE.rrd";
        let rest = text
            .strip_prefix("rerun")
            .with_context(|| format!("unknown display `{text}`: {FORMS}"))?;
        if let Some(file) = rest.strip_prefix("-save=") {
            anyhow::ensure!(!file.is_empty(), "`rerun-save=` needs a file name");
            return Ok(Self::Save(PathBuf::from(file)));
        }
        match rest.strip_prefix('=') {
            None if rest.is_empty() => Ok(Self::Connect(None)),
            None => anyhow::bail!("unknown display `{text}`: {FORMS}"),
            Some(value) if value.ends_with(".rrd") => Ok(Self::Save(PathBuf::from(value))),
            Some(value) if !value.is_empty() => Ok(Self::Connect(Some(value.to_string()))),
            Some(_) => anyhow::bail!("`rerun=` needs an address or a file ending in .rrd"),
        }
    }

    fn open(&self) -> anyhow::Result<rerun::RecordingStream> {
        let builder = rerun::RecordingStreamBuilder::new("pfp_studio");
        Ok(match self {
            Self::Save(path) => builder
                .save(path)
                .with_context(|| format!("opening {} for the Rerun view", path.display()))?,
            Self::Connect(None) => builder
                .connect_grpc()
                .context("connecting to a Rerun viewer")?,
            Self::Connect(Some(addr)) => builder
                .connect_grpc_opts(addr.clone())
                .with_context(|| format!("connecting to the Rerun viewer at {addr}"))?,
        })
    }
}

/// What the view logged.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ViewStats {
    /// Ticks logged.
    pub logged: u64,
    /// Ticks the viewer thread never saw (it was behind, or the tick was shorter than its
    /// polling).
    pub skipped: u64,
    /// Ticks whose logging failed (the first failure is also traced).
    pub failed: u64,
}

/// The running view; [`LiveView::finish`] flushes it.
pub struct LiveView {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<ViewStats>>,
}

impl LiveView {
    /// Starts the viewer thread on `latest` (the loop's latest snapshot), polling it four times
    /// per control period at `hz`.
    pub fn spawn(
        target: &Target,
        hz: f64,
        latest: impl Fn() -> Arc<Snapshot> + Send + 'static,
    ) -> anyhow::Result<Self> {
        let rec = target.open()?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let poll = Duration::from_secs_f64(1.0 / (4.0 * hz.max(1.0)));
        let thread = std::thread::Builder::new()
            .name("pfp-rerun".into())
            .spawn(move || run(&rec, &flag, poll, &latest))
            .context("starting the Rerun view thread")?;
        Ok(Self {
            stop,
            thread: Some(thread),
        })
    }

    /// Logs the last tick, flushes the stream and returns what was logged.
    pub fn finish(mut self) -> ViewStats {
        self.stop.store(true, Ordering::Release);
        self.thread
            .take()
            .and_then(|t| t.join().ok())
            .unwrap_or_default()
    }
}

impl Drop for LiveView {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn run(
    rec: &rerun::RecordingStream,
    stop: &AtomicBool,
    poll: Duration,
    latest: &dyn Fn() -> Arc<Snapshot>,
) -> ViewStats {
    let mut stats = ViewStats::default();
    let mut last: Option<u64> = None;
    loop {
        let stopping = stop.load(Ordering::Acquire);
        let snap = latest();
        if snap.tick > 0 && last != Some(snap.tick) {
            if let Some(l) = last {
                stats.skipped += snap.tick.saturating_sub(l + 1);
            }
            last = Some(snap.tick);
            match log::tick(rec, &snap) {
                Ok(()) => stats.logged += 1,
                Err(e) => {
                    if stats.failed == 0 {
                        tracing::warn!("the Rerun view could not log a tick: {e:#}");
                    }
                    stats.failed += 1;
                }
            }
        }
        if stopping {
            break;
        }
        std::thread::sleep(poll);
    }
    // A viewer that went away must not hold the program at its end.
    if let Err(e) = rec.flush_with_timeout(FLUSH_TIMEOUT) {
        tracing::warn!("the Rerun view was not flushed: {e}");
    }
    stats
}

/// Whether the operator drives in `snap` (1) or the policy (0), for the `loop/operator` line.
fn operator(snap: &Snapshot) -> f64 {
    if snap.driver == Driver::Operator {
        1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests;
