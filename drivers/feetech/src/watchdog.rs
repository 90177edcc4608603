//! A watchdog for the driver's own loops (teleoperation, replay): a named thread that watches
//! the loop's heartbeat and, when a cycle is later than its period plus the limit, aborts the
//! follower's bus ([`crate::AbortHandle`]). The loop's next transaction then fails at once, and
//! the loop ends with torque off, instead of pushing on with goals computed before the stall.
//! A loop that reports its good reads ([`LoopWatchdog::read_ok`]) is also stopped when none
//! came for as long: each failed read only costs its cycle, so a servo that stopped answering
//! shows as time without a good read, not as one late cycle.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::bus::AbortHandle;

/// How often the watchdog looks at the heartbeat.
const POLL: Duration = Duration::from_millis(5);

/// `good_read_us` before the loop reports its first good read: reads are not watched.
const UNWATCHED: u64 = u64::MAX;

#[derive(Debug)]
struct State {
    beat_us: AtomicU64,
    good_read_us: AtomicU64,
    tripped_late_us: AtomicU64,
    /// The trip was for time without a good read.
    tripped_unread: AtomicBool,
    quit: AtomicBool,
}

impl Default for State {
    fn default() -> Self {
        Self {
            beat_us: AtomicU64::new(0),
            good_read_us: AtomicU64::new(UNWATCHED),
            tripped_late_us: AtomicU64::new(0),
            tripped_unread: AtomicBool::new(false),
            quit: AtomicBool::new(false),
        }
    }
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
                    let read = s.good_read_us.load(Ordering::Acquire);
                    let unread = match read {
                        UNWATCHED => 0,
                        at => now.saturating_sub(at),
                    };
                    let trip = late.max(unread);
                    if trip > allowed && s.tripped_late_us.load(Ordering::Acquire) == 0 {
                        s.tripped_unread.store(late <= allowed, Ordering::Release);
                        s.tripped_late_us.store(trip.max(1), Ordering::Release);
                        for a in &aborts {
                            a.abort();
                        }
                        tracing::error!(
                            late_ms = late as f64 / 1e3,
                            unread_ms = unread as f64 / 1e3,
                            "watchdog: the loop stalled or its reads kept failing; its bus is \
                             aborted"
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

    /// A read of the arm succeeded now (from the first call on, reads are watched).
    pub fn read_ok(&self) {
        self.state
            .good_read_us
            .store(self.epoch.elapsed().as_micros() as u64, Ordering::Release);
    }

    /// How late the loop was, or how long it had gone without a good read, when the watchdog
    /// tripped, if it did.
    pub fn tripped(&self) -> Option<Duration> {
        match self.state.tripped_late_us.load(Ordering::Acquire) {
            0 => None,
            us => Some(Duration::from_micros(us)),
        }
    }

    /// Why it tripped, as the loop's error.
    pub fn trip_error(&self) -> Option<crate::Error> {
        let ms = self.tripped()?.as_secs_f64() * 1e3;
        Some(if self.state.tripped_unread.load(Ordering::Acquire) {
            crate::Error::ReadsFailing { unread_ms: ms }
        } else {
            crate::Error::Watchdog { late_ms: ms }
        })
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

/// The next cycle's deadline on the wall clock's grid: after a late cycle the wait is
/// shorter; cycles whose time passed altogether are skipped and counted, never queued.
pub fn keep_time(next: &mut Instant, period: Duration, skipped: &mut u64) {
    *next += period;
    let now = Instant::now();
    if *next > now {
        std::thread::sleep(*next - now);
        return;
    }
    let behind = now - *next;
    if behind >= period {
        let n = (behind.as_nanos() / period.as_nanos().max(1)) as u32;
        *next += period * n;
        *skipped += u64::from(n);
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// A watchdog of a 10 ms loop with 40 ms of slack, and the bus abort it trips.
    fn dog_of_a_10_ms_loop() -> (AbortHandle, LoopWatchdog) {
        let abort = AbortHandle::default();
        let dog = LoopWatchdog::start(
            vec![abort.clone()],
            Duration::from_millis(10),
            Duration::from_millis(40),
        )
        .unwrap();
        (abort, dog)
    }

    #[test]
    fn a_beating_loop_is_left_alone_and_a_stalled_one_aborts_its_bus() {
        let (abort, dog) = dog_of_a_10_ms_loop();
        for _ in 0..20 {
            dog.beat();
            std::thread::sleep(Duration::from_millis(10));
        }
        assert!(dog.tripped().is_none());
        assert!(!abort.is_aborted());
        std::thread::sleep(Duration::from_millis(150));
        assert!(dog.tripped().unwrap() >= Duration::from_millis(50));
        assert!(abort.is_aborted());
        assert!(matches!(
            dog.trip_error(),
            Some(crate::Error::Watchdog { .. })
        ));
    }

    #[test]
    fn a_loop_that_beats_but_reads_nothing_is_stopped() {
        let (abort, dog) = dog_of_a_10_ms_loop();
        let start = Instant::now();
        dog.read_ok();
        // Every cycle on time, its read failing: one slow cycle would not count, time without
        // a good read does.
        while dog.tripped().is_none() && start.elapsed() < Duration::from_secs(2) {
            dog.beat();
            std::thread::sleep(Duration::from_millis(10));
        }
        assert!(abort.is_aborted());
        assert!(
            start.elapsed() < Duration::from_millis(500),
            "{:?}",
            start.elapsed()
        );
        assert!(matches!(
            dog.trip_error(),
            Some(crate::Error::ReadsFailing { .. })
        ));
    }
}
