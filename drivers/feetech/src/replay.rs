//! Replaying recorded goals on the follower at the recording's rate, through the arm's own
//! safety: goal = present position before torque on, the calibrated range and the step limit
//! on every goal, motor protection from telemetry, and torque off at the end or on `stop`.
//!
//! When the follower starts away from the first recorded goal it first approaches it slowly
//! (as teleoperation approaches the leader), then plays the frames.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::arm::So101Arm;
use crate::error::{Error, Result};
use crate::telemetry::Verdict;
use crate::teleop::{Approach, LeaderCheck, MAX_TELEMETRY_FAILURES, start_watchdog};

/// Replay settings.
#[derive(Debug, Clone, Copy)]
pub struct ReplayConfig {
    /// Frames per second (the data set's).
    pub fps: f64,
    /// How far the follower may start from the first goal before it approaches slowly, and
    /// how fast it approaches.
    pub approach: LeaderCheck,
    /// Give up the approach after this long.
    pub approach_timeout: Duration,
    /// Read the follower's telemetry, one motor per frame, with its protection; this many
    /// failed reads in a row stop the replay.
    pub telemetry: bool,
    pub max_telemetry_failures: u32,
    /// Stop with torque off when a frame is this much later than its period.
    pub watchdog: Option<Duration>,
}

impl Default for ReplayConfig {
    fn default() -> Self {
        Self {
            fps: 30.0,
            approach: LeaderCheck::default(),
            approach_timeout: Duration::from_secs(30),
            telemetry: true,
            max_telemetry_failures: MAX_TELEMETRY_FAILURES,
            watchdog: Some(Duration::from_millis(150)),
        }
    }
}

/// What a replay did. `error` is why it stopped early, if it did.
#[derive(Debug, Default)]
pub struct ReplayReport {
    /// Cycles spent approaching the first goal.
    pub approach_cycles: u64,
    /// Recorded frames sent.
    pub frames: usize,
    /// Frames whose goal the step limit changed.
    pub limited_frames: usize,
    pub elapsed: Duration,
    /// `stop` ended it.
    pub stopped: bool,
    pub error: Option<Error>,
}

fn pause_until(next: &mut Instant, period: Duration) {
    *next += period;
    let now = Instant::now();
    if *next > now {
        std::thread::sleep(*next - now);
    } else {
        *next = now;
    }
}

fn check_telemetry(follower: &mut So101Arm, failures: &mut u32, max_failures: u32) -> Result<()> {
    match follower.poll_telemetry() {
        Ok(poll) => {
            *failures = 0;
            match poll.verdict {
                Verdict::Halt(reason) => Err(Error::Protection { reason }),
                _ => Ok(()),
            }
        }
        Err(e) if e.is_fatal() || *failures + 1 >= max_failures => Err(e),
        Err(_) => {
            *failures += 1;
            Ok(())
        }
    }
}

/// Sends `goals_rad` (the simulator model's joint angles, one row per frame) to the
/// follower. `on_frame` sees each frame's index and the goals written (ticks). The follower
/// needs its calibration.
pub fn replay(
    follower: &mut So101Arm,
    goals_rad: &[[f64; 6]],
    config: &ReplayConfig,
    stop: &AtomicBool,
    mut on_frame: impl FnMut(usize, [i32; 6]),
) -> ReplayReport {
    let mut report = ReplayReport::default();
    let start = Instant::now();
    let result = run(
        follower,
        goals_rad,
        config,
        stop,
        &mut report,
        &mut on_frame,
    );
    // The watchdog (gone with `run`) may have aborted the bus: lift it for the torque off.
    follower.abort_handle().clear();
    report.elapsed = start.elapsed();
    report.stopped = stop.load(Ordering::Relaxed);
    if let Err(e) = result {
        report.error = Some(e);
    }
    if let Err(e) = follower.stop() {
        tracing::warn!("torque off at the end of the replay failed: {e}");
    }
    report
}

fn run(
    follower: &mut So101Arm,
    goals_rad: &[[f64; 6]],
    config: &ReplayConfig,
    stop: &AtomicBool,
    report: &mut ReplayReport,
    on_frame: &mut impl FnMut(usize, [i32; 6]),
) -> Result<()> {
    let map = *follower.joint_map()?;
    let targets: Vec<[i32; 6]> = goals_rad.iter().map(|g| map.goal_ticks(*g)).collect();
    let Some(&first) = targets.first() else {
        return Ok(());
    };
    let period = Duration::from_secs_f64(1.0 / config.fps.clamp(0.1, 1000.0));
    follower.torque_on()?;
    let dog = start_watchdog(&[&*follower], period, config.watchdog)?;
    let beat = || -> Result<()> {
        if let Some(d) = &dog {
            if let Some(e) = d.trip_error() {
                return Err(e);
            }
            d.beat();
        }
        Ok(())
    };
    let mut telemetry_failures = 0u32;
    let mut next = Instant::now();

    // Approach the first goal.
    let mut approach = Approach::start(config.approach);
    let approach_start = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        beat()?;
        let goals = approach.limit(follower.last_goal(), first);
        let written = follower.write_goals(goals)?;
        // Done once the first pose itself went out (the speed limit may still hold it back
        // when the approach's own limit lets go).
        if approach.done() && written == first {
            break;
        }
        report.approach_cycles += 1;
        if approach_start.elapsed() > config.approach_timeout {
            return Err(Error::Protection {
                reason: format!(
                    "the follower did not reach the first recorded pose within {:.0} s",
                    config.approach_timeout.as_secs_f64()
                ),
            });
        }
        pause_until(&mut next, period);
    }

    for (i, target) in targets.iter().enumerate() {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        beat()?;
        let written = follower.write_goals(*target)?;
        // The targets are inside the calibrated range already: only the step limit changes one.
        if written != *target {
            report.limited_frames += 1;
        }
        report.frames += 1;
        on_frame(i, written);
        if config.telemetry {
            check_telemetry(
                follower,
                &mut telemetry_failures,
                config.max_telemetry_failures,
            )?;
        }
        pause_until(&mut next, period);
    }
    Ok(())
}
