//! Leader → follower teleoperation through both calibrations, at a fixed rate.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::arm::So101Arm;
use crate::bus::BusStats;
use crate::error::{Error, Result};
use crate::so101::MOTORS;
use crate::telemetry::{MotorTelemetry, Verdict};
use crate::watchdog::{LoopWatchdog, keep_time};

/// Loop settings.
#[derive(Debug, Clone, Copy)]
pub struct TeleopConfig {
    /// Target loop rate (default 60).
    pub fps: f64,
    /// Stop after this long; `None` runs until `stop` is set.
    pub duration: Option<Duration>,
    /// Stop with an error after this many failed cycles in a row (default 10).
    pub max_consecutive_failures: u32,
    /// The leader/follower check at the start.
    pub check: LeaderCheck,
    /// Read the follower's telemetry, one motor per cycle, with its protection.
    pub telemetry: bool,
    /// Telemetry reads failed in a row that stop the loop (no protection without telemetry).
    pub max_telemetry_failures: u32,
    /// Stop with torque off when a cycle is this much later than its period (`None`: no
    /// watchdog).
    pub watchdog: Option<Duration>,
}

impl Default for TeleopConfig {
    fn default() -> Self {
        Self {
            fps: 60.0,
            duration: None,
            max_consecutive_failures: 10,
            check: LeaderCheck::default(),
            telemetry: true,
            max_telemetry_failures: MAX_TELEMETRY_FAILURES,
            watchdog: Some(Duration::from_millis(150)),
        }
    }
}

/// Telemetry reads failed in a row that stop teleoperation and replay, as `pfp run`.
pub const MAX_TELEMETRY_FAILURES: u32 = 10;

/// Starts the loop watchdog on the follower's (and the leader's) bus, where asked.
pub(crate) fn start_watchdog(
    arms: &[&So101Arm],
    period: Duration,
    limit: Option<Duration>,
) -> Result<Option<LoopWatchdog>> {
    let Some(limit) = limit else {
        return Ok(None);
    };
    let aborts = arms.iter().map(|a| a.abort_handle()).collect();
    LoopWatchdog::start(aborts, period, limit)
        .map(Some)
        .map_err(|e| Error::Setup(format!("cannot start the watchdog thread: {e}")))
}

/// After the loop: the watchdog's abort lifted so that torque off reaches the follower.
pub(crate) fn end_watchdog(dog: Option<LoopWatchdog>, arms: &[&So101Arm]) {
    drop(dog);
    for a in arms {
        a.abort_handle().clear();
    }
}

/// At the start of teleoperation the leader's and the follower's joint angles (the model
/// convention, through each arm's calibration) are compared. Where they differ by more than
/// `max_mismatch_deg` the follower approaches slowly (`approach_step_ticks` per cycle) until it
/// has caught up, or, with `strict`, teleoperation is refused. A large difference with both
/// arms in the same pose means their calibrations disagree, which would bake an offset into
/// every recorded episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeaderCheck {
    pub max_mismatch_deg: f64,
    pub strict: bool,
    pub approach_step_ticks: i32,
}

impl Default for LeaderCheck {
    fn default() -> Self {
        Self {
            max_mismatch_deg: 10.0,
            strict: false,
            approach_step_ticks: 10,
        }
    }
}

/// The joint where the leader and the follower differ most, and by how many degrees.
pub fn worst_mismatch(leader: &mut So101Arm, follower: &mut So101Arm) -> Result<(usize, f64)> {
    let l = leader.read_model_rad()?;
    let f = follower.read_model_rad()?;
    Ok((0..6)
        .map(|j| (j, (l[j] - f[j]).abs().to_degrees()))
        .fold((0, 0.0), |best, x| if x.1 > best.1 { x } else { best }))
}

/// Runs the start-of-teleop check: `Ok(true)` when the follower must approach slowly, an
/// error when `strict` refuses.
pub fn check_leader(
    leader: &mut So101Arm,
    follower: &mut So101Arm,
    check: LeaderCheck,
) -> Result<bool> {
    let (joint, degrees) = worst_mismatch(leader, follower)?;
    if degrees <= check.max_mismatch_deg {
        return Ok(false);
    }
    let name = MOTORS[joint].name;
    if check.strict {
        return Err(Error::LeaderMismatch {
            joint: name,
            degrees,
            limit: check.max_mismatch_deg,
        });
    }
    tracing::warn!(
        "the leader and the follower differ by {degrees:.1}° at {name}: the follower moves \
         there slowly ({} ticks per cycle); if both arms are in the same pose, their \
         calibrations disagree",
        check.approach_step_ticks
    );
    Ok(true)
}

/// While the follower catches up with the leader after a mismatch: each joint that is still
/// farther than the mismatch limit from the leader moves at most `approach_step_ticks` per
/// cycle; once within the limit it follows at the normal step limit.
#[derive(Debug)]
pub struct Approach {
    step_ticks: i32,
    limit_ticks: i32,
    caught: [bool; 6],
}

impl Approach {
    pub fn start(check: LeaderCheck) -> Self {
        Self {
            step_ticks: check.approach_step_ticks.max(1),
            limit_ticks: (check.max_mismatch_deg * 4095.0 / 360.0).round().max(1.0) as i32,
            caught: [false; 6],
        }
    }

    /// The goals to request this cycle on the way to `target` from the follower's last goals.
    pub fn limit(&mut self, last: Option<[i32; 6]>, target: [i32; 6]) -> [i32; 6] {
        let Some(last) = last else {
            return target;
        };
        std::array::from_fn(|j| {
            if !self.caught[j] && (target[j] - last[j]).abs() <= self.limit_ticks {
                self.caught[j] = true;
            }
            if self.caught[j] {
                target[j]
            } else {
                target[j].clamp(last[j] - self.step_ticks, last[j] + self.step_ticks)
            }
        })
    }

    /// Every joint has caught up.
    pub fn done(&self) -> bool {
        self.caught.iter().all(|c| *c)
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
    /// The goals asked of the follower (the leader's positions in its ticks, slowed while it
    /// approaches), before the driver's safety limits.
    pub requested: [i32; 6],
}

/// What a run did. `error` is why it stopped early, if it did.
#[derive(Debug, Default)]
pub struct TeleopReport {
    pub cycles: u64,
    pub failed_cycles: u64,
    /// Cycles skipped because their time had passed (the loop ran more than a period late).
    pub skipped_cycles: u64,
    pub elapsed: Duration,
    pub leader_read_errors: u64,
    /// Follower reads that succeeded, and those that failed after their retries (the cycle
    /// went on: the lead limit counts from the last position read).
    pub follower_reads: u64,
    pub follower_read_errors: u64,
    pub follower_write_errors: u64,
    pub leader_bus: BusStats,
    pub follower_bus: BusStats,
    /// The follower started away from the leader and approached slowly.
    pub approached: bool,
    /// The follower's latest telemetry per motor, and the hottest each motor got.
    pub telemetry: [Option<MotorTelemetry>; 6],
    pub max_temperature_c: [Option<f64>; 6],
    /// Telemetry warnings (and grip limits) seen.
    pub warnings: u64,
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
    let mut approach = match check_leader(leader, follower, config.check) {
        Ok(slow) => slow.then(|| Approach::start(config.check)),
        Err(e) => {
            report.error = Some(e);
            return report;
        }
    };
    report.approached = approach.is_some();
    if let Err(e) = follower.torque_on() {
        report.error = Some(e);
        return report;
    }
    let period = Duration::from_secs_f64(1.0 / config.fps.clamp(0.1, 1000.0));
    let dog = match start_watchdog(&[&*leader, &*follower], period, config.watchdog) {
        Ok(d) => d,
        Err(e) => {
            report.error = Some(e);
            stop_follower(follower);
            return report;
        }
    };
    let start = Instant::now();
    let mut next = start;
    let mut in_a_row = 0u32;
    let mut telemetry_failures = 0u32;
    while !stop.load(Ordering::Relaxed) && config.duration.is_none_or(|d| start.elapsed() < d) {
        if let Some(d) = &dog {
            d.beat();
        }
        let reads = report.follower_reads;
        let result = cycle(leader, follower, &mut report, start, approach.as_mut());
        if let Some(d) = dog.as_ref().filter(|_| report.follower_reads > reads) {
            d.read_ok();
        }
        if let Some(e) = dog.as_ref().and_then(LoopWatchdog::trip_error) {
            report.error = Some(e);
            break;
        }
        match result {
            Ok(sample) => {
                in_a_row = 0;
                if approach.as_ref().is_some_and(Approach::done) {
                    tracing::info!("the follower has caught up with the leader");
                    approach = None;
                }
                on_cycle(&sample);
                if config.telemetry
                    && let Err(e) = poll_telemetry(
                        follower,
                        &mut report,
                        &mut telemetry_failures,
                        config.max_telemetry_failures,
                    )
                {
                    report.error = Some(e);
                    break;
                }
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
        keep_time(&mut next, period, &mut report.skipped_cycles);
    }
    report.elapsed = start.elapsed();
    end_watchdog(dog, &[&*leader, &*follower]);
    stop_follower(follower);
    report.leader_bus = leader.bus().stats();
    report.follower_bus = follower.bus().stats();
    report
}

fn stop_follower(follower: &mut So101Arm) {
    if let Err(e) = follower.stop() {
        tracing::warn!("torque off at the end of teleop failed: {e}");
    }
}

/// One telemetry read of the follower; a protection halt (the driver has halted the arm)
/// ends teleoperation with its reason, and so do `max_failures` failed reads in a row.
fn poll_telemetry(
    follower: &mut So101Arm,
    report: &mut TeleopReport,
    failures: &mut u32,
    max_failures: u32,
) -> Result<()> {
    let poll = match follower.poll_telemetry() {
        Ok(p) => {
            *failures = 0;
            p
        }
        Err(e) if e.is_fatal() || *failures + 1 >= max_failures => return Err(e),
        Err(e) => {
            *failures += 1;
            tracing::debug!("telemetry read failed: {e}");
            return Ok(());
        }
    };
    if let Some(t) = poll.sample {
        report.telemetry[poll.motor] = Some(t);
        let max = report.max_temperature_c[poll.motor].get_or_insert(t.temperature_c);
        *max = max.max(t.temperature_c);
    }
    match poll.verdict {
        Verdict::Ok => Ok(()),
        Verdict::Warn(_) | Verdict::LimitGrip(_) => {
            report.warnings += 1;
            Ok(())
        }
        Verdict::Halt(reason) => Err(Error::Protection { reason }),
    }
}

fn cycle(
    leader: &mut So101Arm,
    follower: &mut So101Arm,
    report: &mut TeleopReport,
    start: Instant,
    approach: Option<&mut Approach>,
) -> Result<CycleSample> {
    // The follower first: its reads are what the watchdog watches, whatever the leader does.
    let follower_pos = match follower.read_normalized() {
        Ok(p) => {
            report.follower_reads += 1;
            Some(p)
        }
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
    let leader_pos = leader
        .read_normalized()
        .inspect_err(|_| report.leader_read_errors += 1)?;
    let mut requested = follower.normalized_to_ticks(leader_pos)?;
    if let Some(a) = approach {
        requested = a.limit(follower.last_goal(), requested);
    }
    let goals = follower
        .write_goals(requested)
        .inspect_err(|_| report.follower_write_errors += 1)?;
    let sample = CycleSample {
        t: start.elapsed(),
        leader: leader_pos,
        follower: follower_pos,
        goals,
        requested,
    };
    tracing::trace!(?sample.goals, "teleop cycle");
    Ok(sample)
}
