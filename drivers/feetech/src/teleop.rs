//! Leader → follower teleoperation through both calibrations, at a fixed rate.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::arm::So101Arm;
use crate::bus::BusStats;
use crate::error::Error;

/// Loop settings.
#[derive(Debug, Clone, Copy)]
pub struct TeleopConfig {
    /// Target loop rate (default 60).
    pub fps: f64,
    /// Stop after this long; `None` runs until `stop` is set.
    pub duration: Option<Duration>,
    /// Stop with an error after this many failed cycles in a row (default 10).
    pub max_consecutive_failures: u32,
}

impl Default for TeleopConfig {
    fn default() -> Self {
        Self {
            fps: 60.0,
            duration: None,
            max_consecutive_failures: 10,
        }
    }
}

/// One cycle, for callers that record or check tracking.
#[derive(Debug, Clone, Copy)]
pub struct CycleSample {
    pub t: Duration,
    /// Leader positions, normalized.
    pub leader: [f64; 6],
    /// Follower positions read this cycle (before the new goals), normalized.
    pub follower: Option<[f64; 6]>,
    /// Goals written, raw ticks.
    pub goals: [i32; 6],
}

/// What a run did. `error` is why it stopped early, if it did.
#[derive(Debug, Default)]
pub struct TeleopReport {
    pub cycles: u64,
    pub failed_cycles: u64,
    pub elapsed: Duration,
    pub leader_read_errors: u64,
    pub follower_read_errors: u64,
    pub follower_write_errors: u64,
    pub leader_bus: BusStats,
    pub follower_bus: BusStats,
    pub error: Option<Error>,
}

impl TeleopReport {
    /// Achieved loop rate, cycles per second.
    pub fn rate_hz(&self) -> f64 {
        self.cycles as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }
}

/// Runs leader → follower until `duration`, `stop`, a fatal bus error or too many failed
/// cycles in a row. Torque goes on at the start and off at the end. Both arms need their
/// calibration.
pub fn teleoperate(
    leader: &mut So101Arm,
    follower: &mut So101Arm,
    config: TeleopConfig,
    stop: &AtomicBool,
    mut on_cycle: impl FnMut(&CycleSample),
) -> TeleopReport {
    let mut report = TeleopReport::default();
    if let Err(e) = follower.torque_on() {
        report.error = Some(e);
        return report;
    }
    let period = Duration::from_secs_f64(1.0 / config.fps.clamp(0.1, 1000.0));
    let start = Instant::now();
    let mut next = start;
    let mut in_a_row = 0u32;
    while !stop.load(Ordering::Relaxed) && config.duration.is_none_or(|d| start.elapsed() < d) {
        match cycle(leader, follower, &mut report, start) {
            Ok(sample) => {
                in_a_row = 0;
                on_cycle(&sample);
            }
            Err(e) => {
                report.failed_cycles += 1;
                in_a_row += 1;
                tracing::debug!("teleop cycle failed: {e}");
                if e.is_fatal() || in_a_row >= config.max_consecutive_failures {
                    report.error = Some(e);
                    break;
                }
            }
        }
        report.cycles += 1;
        next += period;
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        } else {
            next = now;
        }
    }
    report.elapsed = start.elapsed();
    if let Err(e) = follower.stop() {
        tracing::warn!("torque off at the end of teleop failed: {e}");
    }
    report.leader_bus = leader.bus().stats();
    report.follower_bus = follower.bus().stats();
    report
}

fn cycle(
    leader: &mut So101Arm,
    follower: &mut So101Arm,
    report: &mut TeleopReport,
    start: Instant,
) -> Result<CycleSample, Error> {
    let leader_pos = leader
        .read_normalized()
        .inspect_err(|_| report.leader_read_errors += 1)?;
    let follower_pos = match follower.read_normalized() {
        Ok(p) => Some(p),
        Err(e) if e.is_fatal() => {
            report.follower_read_errors += 1;
            return Err(e);
        }
        Err(e) => {
            report.follower_read_errors += 1;
            tracing::debug!("follower read failed: {e}");
            None
        }
    };
    let goals = follower
        .write_normalized(leader_pos)
        .inspect_err(|_| report.follower_write_errors += 1)?;
    let sample = CycleSample {
        t: start.elapsed(),
        leader: leader_pos,
        follower: follower_pos,
        goals,
    };
    tracing::trace!(?sample.goals, "teleop cycle");
    Ok(sample)
}
