//! What the control thread shares with its handle and with the safety thread: the latest
//! snapshot, the emergency-stop and quit flags and the loop's heartbeat; and the safety
//! thread, which halts the arm through the source's [`Halter`] without the control thread.
//!
//! The safety thread (`pfp-safety`) wakes every 5 ms and at once on an emergency stop. It
//! halts the arm itself when the e-stop is pressed (whatever the control thread is doing)
//! and, as the watchdog, when an armed loop's tick is later than its deadline by more than
//! the configured limit (a control thread that blocks), or when no read of the arm has
//! succeeded for as long (a servo that stopped answering: each failed read only holds its
//! cycle). One slow cycle within the limit trips neither.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use super::snapshot::Snapshot;
use super::source::Halter;

/// State shared between the loop, its handle and the safety thread.
pub(crate) struct Shared {
    pub latest: Mutex<Arc<Snapshot>>,
    pub estop: AtomicBool,
    pub quit: AtomicBool,
    /// The loop may move the arm (running): the watchdog watches only then.
    pub armed: AtomicBool,
    /// Microseconds from `epoch` to the start of the loop's latest tick, and to its latest
    /// tick that read the arm.
    heartbeat_us: AtomicU64,
    good_read_us: AtomicU64,
    epoch: Instant,
    /// The watchdog halted the arm (the loop turns it into an emergency stop).
    pub watchdog_tripped: AtomicBool,
    pub watchdog_trips: AtomicU64,
    /// The last trip was for reads that kept failing, not for a stalled tick.
    pub watchdog_unread: AtomicBool,
    /// When the safety thread's last e-stop halt reached the bus, µs from `epoch` (0: none).
    pub estop_halted_us: AtomicU64,
}

impl Default for Shared {
    fn default() -> Self {
        Self {
            latest: Mutex::default(),
            estop: AtomicBool::new(false),
            quit: AtomicBool::new(false),
            armed: AtomicBool::new(false),
            heartbeat_us: AtomicU64::new(0),
            good_read_us: AtomicU64::new(0),
            epoch: Instant::now(),
            watchdog_tripped: AtomicBool::new(false),
            watchdog_trips: AtomicU64::new(0),
            watchdog_unread: AtomicBool::new(false),
            estop_halted_us: AtomicU64::new(0),
        }
    }
}

impl Shared {
    pub fn latest(&self) -> Arc<Snapshot> {
        self.latest
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    fn us_since_epoch(&self, t: Instant) -> u64 {
        t.saturating_duration_since(self.epoch).as_micros() as u64
    }

    /// The loop started a tick now.
    pub fn beat(&self) {
        self.heartbeat_us
            .store(self.us_since_epoch(Instant::now()), Ordering::Release);
    }

    /// The loop read the arm now.
    pub fn good_read(&self) {
        self.good_read_us
            .store(self.us_since_epoch(Instant::now()), Ordering::Release);
    }

    fn since(&self, mark: &AtomicU64, now: Instant) -> Duration {
        let at = mark.load(Ordering::Acquire);
        Duration::from_micros(self.us_since_epoch(now).saturating_sub(at))
    }

    /// When the safety thread's e-stop halt was sent, if it was.
    pub fn estop_halted_at(&self) -> Option<Instant> {
        let us = self.estop_halted_us.load(Ordering::Acquire);
        (us > 0).then(|| self.epoch + Duration::from_micros(us))
    }
}

/// The safety thread's loop: returns when `quit` is set.
pub(crate) fn safety_thread(
    shared: &Shared,
    halter: Option<Arc<dyn Halter>>,
    wake: &Receiver<()>,
    period: Duration,
    limit: Duration,
) {
    let mut estop_served = false;
    let mut tripped = false;
    while !shared.quit.load(Ordering::Acquire) {
        match wake.recv_timeout(Duration::from_millis(5)) {
            Ok(()) | Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => std::thread::sleep(Duration::from_millis(5)),
        }
        // A panic in any thread halts the arm as the e-stop does (the hook set the flag).
        let estop = shared.estop.load(Ordering::Acquire) || super::exit::panicked();
        if estop && !estop_served {
            estop_served = true;
            if let Some(h) = &halter {
                match h.halt() {
                    Ok(()) => shared.estop_halted_us.store(
                        shared.us_since_epoch(Instant::now()).max(1),
                        Ordering::Release,
                    ),
                    Err(e) => tracing::error!("e-stop halt from the safety thread failed: {e:#}"),
                }
            }
        } else if !estop {
            estop_served = false;
        }
        // Without a halter (the simulator) nothing moves unless the loop steps it.
        let now = Instant::now();
        let late = shared.since(&shared.heartbeat_us, now);
        let unread = shared.since(&shared.good_read_us, now);
        let stalled = halter.is_some()
            && shared.armed.load(Ordering::Acquire)
            && (late > period + limit || unread > period + limit);
        if stalled && !tripped {
            tripped = true;
            shared.watchdog_trips.fetch_add(1, Ordering::AcqRel);
            shared
                .watchdog_unread
                .store(late <= period + limit, Ordering::Release);
            if late > period + limit {
                tracing::error!(
                    late_ms = late.as_secs_f64() * 1e3,
                    "watchdog: the control loop stalled; halting the arm"
                );
            } else {
                tracing::error!(
                    unread_ms = unread.as_secs_f64() * 1e3,
                    "watchdog: no read of the arm succeeded (a servo not answering?); halting \
                     the arm"
                );
            }
            // Tripped before the halt: the loop must not turn torque on again in between.
            shared.watchdog_tripped.store(true, Ordering::Release);
            if let Some(h) = &halter
                && let Err(e) = h.halt()
            {
                tracing::error!("watchdog halt failed: {e:#}");
            }
        } else if !stalled {
            tripped = false;
        }
    }
}
