//! Goal limits in physical units, the same on every path that moves the follower (policy,
//! ACT chunks, replay, leader, approach), whatever the loop's rate:
//!
//! 1. the calibrated range;
//! 2. a speed limit: a goal moves at most `max_speed_dps` × (time since the last goal) from
//!    the last goal, the time counted up to [`MAX_STEP_INTERVAL`], so a loop at 1000 Hz moves
//!    no faster than one at 30 Hz and a pause never banks a jump;
//! 3. a lead limit: a goal is at most `max_lead_deg` from the present position (LeRobot's
//!    `max_relative_target`), so a blocked arm pushes with a bounded position error rather
//!    than the whole way to its goal.
//!
//! The speed and lead limits come after the range clamp, so the range never makes a goal jump:
//! a joint resting outside its range is led back in at the speed limit.

use std::time::Duration;

use crate::registers::TICKS_PER_TURN;

/// Position ticks per degree (4096 per turn).
pub const TICKS_PER_DEG: f64 = TICKS_PER_TURN as f64 / 360.0;

/// The longest interval a speed-limited step is allowed for: after a pause the first step is
/// what this long at the limit would give.
pub const MAX_STEP_INTERVAL: Duration = Duration::from_millis(100);

/// Default speed limit, °/s: about 60 % of the STS3215's no-load speed at 12 V (about
/// 300 °/s). The PFP moves a joint at most 0.05 rad per step, 86 °/s at 30 Hz.
pub const DEFAULT_MAX_SPEED_DPS: f64 = 180.0;

/// Default lead over the present position, degrees: the same 0.35 rad the policy's
/// anti-windup applies in the simulator.
pub const DEFAULT_MAX_LEAD_DEG: f64 = 20.0;

/// A slow first run (`--slow`): the driver's limits, and the servos' own speed, acceleration
/// and torque limits, so that even a goal that slipped past the driver moves gently.
pub const SLOW_SPEED_DPS: f64 = 45.0;
pub const SLOW_LEAD_DEG: f64 = 10.0;
/// `Goal_Velocity`, ticks/s (45 °/s), `Acceleration` (100 ticks/s² units; LeRobot sets 254),
/// `Torque_Limit` (per mille: 30 %).
pub const SLOW_GOAL_VELOCITY: i32 = 512;
pub const SLOW_ACCELERATION: i32 = 20;
pub const SLOW_TORQUE_LIMIT: i32 = 300;

/// How far a joint's goal may move per step and lead its position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedLimits {
    /// Largest goal speed, degrees per second.
    pub max_speed_dps: f64,
    /// Largest distance between a goal and the present position, degrees.
    pub max_lead_deg: f64,
    /// Largest change of a goal from one write to the next, ticks, whatever the interval.
    pub max_step_ticks: i32,
    /// At torque on, also set the servos' own speed, acceleration and torque limits to the
    /// slow first run's ([`SLOW_GOAL_VELOCITY`], …).
    pub servo_slow: bool,
}

impl Default for SpeedLimits {
    fn default() -> Self {
        Self {
            max_speed_dps: DEFAULT_MAX_SPEED_DPS,
            max_lead_deg: DEFAULT_MAX_LEAD_DEG,
            max_step_ticks: 150,
            servo_slow: false,
        }
    }
}

impl SpeedLimits {
    /// The slow first run's limits.
    pub fn slow() -> Self {
        Self {
            max_speed_dps: SLOW_SPEED_DPS,
            max_lead_deg: SLOW_LEAD_DEG,
            servo_slow: true,
            ..Self::default()
        }
    }

    /// The largest step, ticks, for a write `since` the last one (at least one tick).
    pub fn step_ticks(&self, since: Duration) -> i32 {
        let dt = since.min(MAX_STEP_INTERVAL).as_secs_f64();
        let by_speed = (self.max_speed_dps.max(0.0) * dt * TICKS_PER_DEG).floor();
        (by_speed as i32).min(self.max_step_ticks).max(1)
    }

    /// The lead limit, ticks (at least one).
    pub fn lead_ticks(&self) -> i32 {
        ((self.max_lead_deg.max(0.0) * TICKS_PER_DEG).round() as i32).max(1)
    }
}

/// One joint's goal: `requested` clamped to `range`, then to `step` ticks from `last` (the
/// goal in force), then to `lead` ticks from `present`. A goal pulled toward the present
/// position only ever pushes less.
pub fn limit_joint(
    requested: i32,
    range: (i32, i32),
    last: Option<i32>,
    present: Option<i32>,
    step: i32,
    lead: i32,
) -> i32 {
    let mut goal = requested.clamp(range.0, range.1);
    if let Some(last) = last {
        goal = goal.clamp(last - step, last + step);
    }
    if let Some(present) = present {
        goal = goal.clamp(present - lead, present + lead);
    }
    goal
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_step_follows_the_time_not_the_rate() {
        let limits = SpeedLimits {
            max_step_ticks: 4095,
            ..SpeedLimits::default()
        };
        assert!(
            SpeedLimits::slow().step_ticks(MAX_STEP_INTERVAL)
                < limits.step_ticks(MAX_STEP_INTERVAL)
        );
        // 180 °/s: 2048 ticks/s. Over one second of writes at 30, 60 and 1000 Hz the goal
        // moves about as far.
        for hz in [30.0, 60.0, 1000.0] {
            let dt = Duration::from_secs_f64(1.0 / hz);
            let per_second = f64::from(limits.step_ticks(dt)) * hz;
            assert!(
                (1900.0..=2048.0).contains(&per_second),
                "{hz} Hz: {per_second} ticks/s"
            );
        }
        // A pause banks nothing beyond MAX_STEP_INTERVAL.
        assert_eq!(
            limits.step_ticks(Duration::from_secs(5)),
            limits.step_ticks(MAX_STEP_INTERVAL)
        );
        assert_eq!(limits.step_ticks(Duration::ZERO), 1);
    }

    #[test]
    fn the_range_clamp_never_makes_a_joint_outside_its_range_jump() {
        // Resting at 500, below a range of 1000..3000: the first goals lead it back in at the
        // step, not to 1000 at once.
        let g = limit_joint(2000, (1000, 3000), Some(500), Some(500), 60, 228);
        assert_eq!(g, 560);
    }

    #[test]
    fn a_goal_never_leads_the_present_position_by_more_than_the_lead() {
        // A blocked joint at 2000: however long the goals keep coming, they stay within the lead.
        let mut last = 2000;
        for _ in 0..100 {
            last = limit_joint(3000, (0, 4095), Some(last), Some(2000), 60, 228);
        }
        assert_eq!(last, 2228);
        // A joint pushed away by hand pulls its goal toward where it is.
        assert_eq!(
            limit_joint(2228, (0, 4095), Some(2228), Some(1500), 60, 228),
            1728
        );
    }
}
