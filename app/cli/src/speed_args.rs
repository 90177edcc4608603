//! The follower's goal limits, the same flags on every command that moves it (`run`, `gui`,
//! `teleop`, `replay`): a speed in degrees per second and a lead over the present position,
//! both independent of the loop's rate, and a per-write cap in ticks.

use clap::Args;
use pfp_feetech::SpeedLimits;

#[derive(Debug, Clone, Args)]
pub struct SpeedArgs {
    /// Largest speed of any joint's goal, degrees per second, whatever the loop's rate.
    /// LeRobot has no speed limit (its `max_relative_target` is the lead below).
    #[arg(long, default_value_t = SpeedLimits::default().max_speed_dps)]
    pub max_speed_dps: f64,
    /// Largest distance between a joint's goal and where it is, degrees (LeRobot's
    /// `max_relative_target`, which it leaves off by default for the SO-101).
    #[arg(long, default_value_t = SpeedLimits::default().max_lead_deg)]
    pub max_lead_deg: f64,
    /// Largest goal change from one write to the next, ticks (4096 per turn), on top of the
    /// speed limit.
    #[arg(long, default_value_t = SpeedLimits::default().max_step_ticks)]
    pub max_step: i32,
    /// A slow first run: at most 45 °/s and 10° of lead (whatever the two flags above say),
    /// and the servos' own speed, acceleration and torque limit (30 %) set to match.
    #[arg(long)]
    pub slow: bool,
}

impl SpeedArgs {
    pub fn limits(&self) -> anyhow::Result<SpeedLimits> {
        anyhow::ensure!(self.max_step > 0, "--max-step must be positive");
        anyhow::ensure!(
            self.max_speed_dps > 0.0 && self.max_speed_dps.is_finite(),
            "--max-speed-dps must be a positive number of degrees per second"
        );
        anyhow::ensure!(
            self.max_lead_deg > 0.0 && self.max_lead_deg.is_finite(),
            "--max-lead-deg must be a positive number of degrees"
        );
        if self.slow {
            return Ok(SpeedLimits {
                max_step_ticks: self.max_step,
                ..SpeedLimits::slow()
            });
        }
        Ok(SpeedLimits {
            max_speed_dps: self.max_speed_dps,
            max_lead_deg: self.max_lead_deg,
            max_step_ticks: self.max_step,
            servo_slow: false,
        })
    }
}
