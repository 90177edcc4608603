//! Motor protection of an [`So101Arm`] from its telemetry: a sustained grip limited, a halt
//! verdict latched, the motor that tripped it turned off whatever the halt mode.

use std::time::Instant;

use super::{GRIPPER_TORQUE_LIMIT, HaltMode, So101Arm, TelemetryPoll};
use crate::error::{Error, Result};
use crate::joints::GRIPPER;
use crate::registers as reg;
use crate::so101::MOTORS;
use crate::telemetry::{self, Monitor, MotorTelemetry, Verdict};

impl So101Arm {
    /// Why motor protection halted the arm, while it holds.
    pub fn protection(&self) -> Option<&str> {
        self.protection.as_deref()
    }

    /// Clears a protection halt (the operator has checked the arm).
    pub fn clear_protection(&mut self) {
        self.protection = None;
        self.monitor = Monitor::new(self.safety.thresholds);
    }

    /// The latest telemetry sample of each motor.
    pub fn telemetry(&self) -> [Option<MotorTelemetry>; 6] {
        self.telemetry
    }

    /// Reads the next motor's telemetry (round-robin, one block read) and applies the
    /// protection: a sustained grip limits the gripper's torque, a halt verdict halts the arm
    /// and latches until [`So101Arm::clear_protection`]. Error bits in the reply count as a
    /// halt verdict; other bus errors are returned.
    pub fn poll_telemetry(&mut self) -> Result<TelemetryPoll> {
        let index = self.next_telemetry;
        self.next_telemetry = (index + 1) % MOTORS.len();
        let motor = MOTORS[index];
        let read = self
            .bus
            .read_bytes(motor.id, telemetry::BLOCK_ADDR, telemetry::BLOCK_LEN);
        let (sample, verdict) = match read {
            Ok(block) => {
                let sample = MotorTelemetry::decode(&block, Instant::now());
                let verdict = match &sample {
                    Some(t) => self.monitor.check(index, motor.name, t, index == GRIPPER),
                    None => Verdict::Ok,
                };
                (sample, verdict)
            }
            Err(Error::Servo { errors, .. }) => (
                None,
                Verdict::Halt(format!(
                    "{} reports {}",
                    motor.name,
                    telemetry::status_text(errors.0)
                )),
            ),
            Err(e) => return Err(e),
        };
        if let Some(t) = sample {
            self.telemetry[index] = Some(t);
        }
        match &verdict {
            Verdict::LimitGrip(reason) if self.grip_limited.is_none() => {
                tracing::warn!(port = self.bus.port(), "{reason}");
                let held = self.bus.read_register(motor.id, reg::TORQUE_LIMIT)?;
                let limit = (self.safety.thresholds.grip_torque_pct * 10.0).round() as i32;
                self.bus
                    .write_register(motor.id, reg::TORQUE_LIMIT, limit.clamp(0, 1000))?;
                self.grip_limited = Some(held.min(GRIPPER_TORQUE_LIMIT));
            }
            Verdict::Halt(reason) if self.protection.is_none() => {
                self.protect(index, reason);
            }
            Verdict::Warn(reason) => tracing::warn!(port = self.bus.port(), "{reason}"),
            _ => {}
        }
        Ok(TelemetryPoll {
            motor: index,
            sample,
            verdict,
        })
    }

    /// Motor protection halted the arm because of motor `index`: that motor gets torque off
    /// whatever the halt mode says (holding a hot or overloaded motor is what burns it out);
    /// the others get the configured halt. Latches until [`So101Arm::clear_protection`].
    fn protect(&mut self, index: usize, reason: &str) {
        let motor = MOTORS[index];
        let others = match self.safety.halt {
            HaltMode::TorqueOff => "torque off on every motor",
            HaltMode::Hold => "the other motors hold",
        };
        let message = format!("{reason}: torque off on {}, {others}", motor.name);
        tracing::error!(port = self.bus.port(), "motor protection: {message}");
        self.protection = Some(message);
        if let Err(e) = self.bus.write_register(motor.id, reg::TORQUE_ENABLE, 0) {
            tracing::error!(
                port = self.bus.port(),
                "torque off on {} failed: {e}",
                motor.name
            );
        }
        if let Err(e) = self.halt() {
            tracing::error!(port = self.bus.port(), "halting failed: {e}");
        }
    }

    /// Whether the gripper's torque is limited after a sustained grip (until it opens).
    pub fn is_grip_limited(&self) -> bool {
        self.grip_limited.is_some()
    }
}
