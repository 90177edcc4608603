//! A watchdog for the driver's own loops (teleoperation, replay): a named thread that watches
//! the loop's heartbeat and, when a cycle is later than its period plus the limit, aborts the
//! follower's bus ([`crate::AbortHandle`]). The loop's next transaction then fails at once, and
//! the loop ends with torque off, instead of pushing on with goals computed before the stall.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::bus::AbortHandle;

/// How often the watchdog looks at the heartbeat.
const POLL: Duration = Duration::from_millis(5);

#[derive(Debug, Default)]
struct State {
    beat_us: AtomicU64,
    tripped_late_us: AtomicU64,
    quit: AtomicBool,
}

/// A running watchdog; dropping it stops the thread.
#[derive(Debug)]
pub struct LoopWatchdog {
    state: Arc<State>,
    epoch: Instant,
    thread: Option<JoinHandle<()>>,
}

impl LoopWatchdog {
    /// Watches a loop of `period` with `limit` of slack; on a trip, aborts every bus of
    /// `aborts`.
    pub fn start(
        aborts: Vec<AbortHandle>,
        period: Duration,
        limit: Duration,
    ) -> std::io::Result<Self> {
        let state = Arc::new(State::default());
        let epoch = Instant::now();
        let s = Arc::clone(&state);
        let thread = std::thread::Builder::new()
            .name("pfp-loop-watchdog".into())
            .spawn(move || {
                let allowed = (period + limit).as_micros() as u64;
                while !s.quit.load(Ordering::Acquire) {
                    std::thread::sleep(POLL);
                    let now = epoch.elapsed().as_micros() as u64;
                    let late = now.saturating_sub(s.beat_us.load(Ordering::Acquire));
                    if late > allowed && s.tripped_late_us.load(Ordering::Acquire) == 0 {
                        s.tripped_late_us.store(late.max(1), Ordering::Release);
                        for a in &aborts {
                            a.abort();
                        }
                        tracing::error!(
                            late_ms = late as f64 / 1e3,
                            "watchdog: the loop stalled; its bus is aborted"
                        );
                    }
                }
            })?;
        Ok(Self {
            state,
            epoch,
            thread: Some(thread),
        })
    }

    /// The loop started a cycle now.
    pub fn beat(&self) {
        self.state
            .beat_us
            .store(self.epoch.elapsed().as_micros() as u64, Ordering::Release);
    }

    /// How late the loop was when the watchdog tripped, if it did.
    pub fn tripped(&self) -> Option<Duration> {
        match self.state.tripped_late_us.load(Ordering::Acquire) {
            0 => None,
            us => Some(Duration::from_micros(us)),
        }
    }
}

impl Drop for LoopWatchdog {
    fn drop(&mut self) {
        self.state.quit.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn a_beating_loop_is_left_alone_and_a_stalled_one_aborts_its_bus() {
        let abort = AbortHandle::default();
        let dog = LoopWatchdog::start(
            vec![abort.clone()],
            Duration::from_millis(10),
            Duration::from_millis(40),
        )
        .unwrap();
        for _ in 0..20 {
            dog.beat();
            std::thread::sleep(Duration::from_millis(10));
        }
        assert!(dog.tripped().is_none());
        assert!(!abort.is_aborted());
        std::thread::sleep(Duration::from_millis(150));
        assert!(dog.tripped().unwrap() >= Duration::from_millis(50));
        assert!(abort.is_aborted());
    }
}
