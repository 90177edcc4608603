//! Fitting the reply window to the bus: ping round trips at connect give the USB adapter's
//! latency (an FTDI-type adapter buffers up to its latency timer, 16 ms by default; a
//! pseudo-terminal a fraction of a millisecond), and the window's slack is that latency with a
//! margin, instead of a fixed 50 ms for every adapter. A reply that still comes after its
//! window (a host that falls behind) widens the slack, at most to twice the fitted one, and
//! the slack comes back to the fitted one over the next successful transactions.

use std::time::{Duration, Instant};

use super::Bus;
use crate::error::Result;
use crate::protocol::{self, OVERHEAD};

/// Where the reply window's slack comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Latency {
    /// Fitted to ping round trips when the arm connects ([`Bus::fit_latency`]); until then
    /// LeRobot's fixed 50 ms.
    Measured,
    /// This slack, whatever the bus measures (`--latency-ms`).
    Fixed(Duration),
}

impl Latency {
    /// `--latency-ms`: a fixed slack where given, else measured.
    pub fn from_ms(ms: Option<u64>) -> Self {
        ms.map_or(Self::Measured, |ms| Self::Fixed(Duration::from_millis(ms)))
    }

    /// The slack in use before any measurement.
    pub fn initial_slack(self) -> Duration {
        match self {
            Self::Measured => UNMEASURED_SLACK,
            Self::Fixed(d) => d,
        }
    }
}

/// The slack used until the bus is measured: LeRobot's fixed figure.
pub const UNMEASURED_SLACK: Duration = Duration::from_millis(50);
/// The most return delay a servo can be set to (Return_Delay_Time 255 × 2 µs): what the
/// reply window allows for until the arm's connect-time settings set it to 0.
pub const MAX_RETURN_DELAY: Duration = Duration::from_micros(510);

/// Pings per servo.
const ROUNDS: usize = 2;
/// The slack is the worst latency seen times this, plus [`MARGIN`]: a latency timer's worst
/// case is not always among a few pings, and the host's scheduling adds its own.
const SPREAD: f64 = 1.5;
const MARGIN: Duration = Duration::from_millis(2);
/// The pings' own slack: any adapter answers within it.
const PING_SLACK: Duration = Duration::from_millis(100);
/// Bounds of the fitted slack.
const MIN_SLACK: Duration = Duration::from_millis(2);
const MAX_SLACK: Duration = Duration::from_millis(200);
/// A late reply widens the slack to its round trip times this, at most to [`MAX_WIDENING`]
/// times the fitted slack; each successful transaction takes back this share of the widening.
const LATE_SPREAD: f64 = 1.25;
const MAX_WIDENING: u32 = 2;
const SETTLE_SHARE: u32 = 32;

/// What the connect-time measurement found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatencyFit {
    /// Pings that answered, of those sent.
    pub answered: usize,
    pub sent: usize,
    /// Round trip less the wire time and return delay: the median and the worst.
    pub median: Duration,
    pub worst: Duration,
    /// The slack the reply window uses from now on.
    pub slack: Duration,
}

impl std::fmt::Display for LatencyFit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "adapter latency {:.1} ms (worst {:.1} ms, {} of {} pings): reply windows of wire \
             time + {:.1} ms",
            self.median.as_secs_f64() * 1e3,
            self.worst.as_secs_f64() * 1e3,
            self.answered,
            self.sent,
            self.slack.as_secs_f64() * 1e3
        )
    }
}

/// The slack for a worst measured latency.
pub(crate) fn slack_for(worst: Duration) -> Duration {
    (worst.mul_f64(SPREAD) + MARGIN).clamp(MIN_SLACK, MAX_SLACK)
}

impl Bus {
    /// Where the configuration asks for it ([`Latency::Measured`]), pings each of `ids` a few
    /// times, one attempt each, in a long window, and fits the reply window's slack to the
    /// worst round trip less its wire time. Pings that fail, and those that had to bring the
    /// bus in step first, are left out; where none answers, the slack stays as it was. Only an
    /// I/O error (a port that is gone) is an error.
    pub fn fit_latency(&mut self, ids: &[u8]) -> Result<Option<LatencyFit>> {
        if self.config.latency != Latency::Measured || ids.is_empty() {
            return Ok(None);
        }
        // The pings get a long window, so that any adapter answers in time.
        self.slack = PING_SLACK;
        let ping_bytes = OVERHEAD + 6;
        // A servo's return delay counts as latency here (it may be the factory 500 µs): the
        // slack then covers it too.
        let wire = self.byte_time() * (2 * ping_bytes) as u32;
        let mut seen = Vec::with_capacity(ROUNDS * ids.len());
        let mut sent = 0;
        // Servos that do not answer the first round are left out of the next (the arm's own
        // checks say which are missing); where none answers, the fit ends there.
        let mut answering = ids.to_vec();
        for _ in 0..ROUNDS {
            let mut answered = Vec::with_capacity(answering.len());
            for &id in &answering {
                sent += 1;
                let resyncs_first = self.unsettled;
                let t0 = Instant::now();
                match self.transact(id, protocol::PING, &[], &[(id, 0)]) {
                    Ok(_) => {
                        if !resyncs_first {
                            seen.push(t0.elapsed().saturating_sub(wire));
                        }
                        answered.push(id);
                    }
                    Err(e) if e.is_fatal() => {
                        self.slack = self.fitted_slack;
                        return Err(e);
                    }
                    Err(e) => tracing::debug!(port = self.port(), "latency ping: {e}"),
                }
            }
            answering = answered;
        }
        self.slack = self.fitted_slack;
        if seen.is_empty() {
            tracing::warn!(
                port = self.port(),
                "no ping answered: the reply window keeps its {} ms slack",
                self.slack.as_millis()
            );
            return Ok(None);
        }
        seen.sort_unstable();
        let worst = seen[seen.len() - 1];
        let fit = LatencyFit {
            answered: seen.len(),
            sent,
            median: seen[seen.len() / 2],
            worst,
            slack: slack_for(worst),
        };
        (self.slack, self.fitted_slack) = (fit.slack, fit.slack);
        self.fit = Some(fit);
        tracing::info!(port = self.port(), "{fit}");
        Ok(Some(fit))
    }

    /// A reply came after its window (dropped on the way to a resync): where the slack is
    /// measured, it widens to cover that reply's round trip, within its bound.
    pub(super) fn late_reply_seen(&mut self) {
        let Some(sent) = self.timed_out_at.take() else {
            return;
        };
        if self.config.latency != Latency::Measured {
            return;
        }
        let widest = (self.fitted_slack * MAX_WIDENING).min(MAX_SLACK);
        let wanted = sent.elapsed().mul_f64(LATE_SPREAD).min(widest);
        if wanted > self.slack {
            tracing::debug!(
                port = self.port(),
                slack_ms = wanted.as_secs_f64() * 1e3,
                "a reply came late: the reply window widens"
            );
            self.slack = wanted;
        }
    }

    /// A transaction succeeded: a widened slack comes back a step towards the fitted one.
    pub(super) fn settle_slack(&mut self) {
        if self.slack > self.fitted_slack {
            self.slack -= (self.slack - self.fitted_slack) / SETTLE_SHARE;
        }
    }
}
