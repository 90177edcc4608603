//! Torque on and off, and the halts of an [`So101Arm`]: goal = present read back before
//! torque on, torque on refused out of range or while a halt latches, a slow first run's
//! servo-side limits, a broadcast torque off first, hold or torque off as configured.

use std::time::Instant;

use super::{GOAL_SET_ATTEMPTS, HaltMode, So101Arm, TORQUE_ON_RANGE_SLACK_TICKS};
use crate::bus::{AbortHandle, decode_value, encode_value};
use crate::error::{Error, Result};
use crate::registers::{self as reg, Register};
use crate::so101::{IDS, MOTORS};

/// How recent the last reading must be for a hold that cannot read the arm now.
const HOLD_LAST_READ_WITHIN: std::time::Duration = std::time::Duration::from_millis(500);

impl So101Arm {
    /// Torque on: first every goal is set to the present position (a servo keeps whatever goal
    /// it last held, and would jump there) and read back, since a SYNC_WRITE is never
    /// acknowledged; then Torque_Enable = 1 and Lock = 1. The step limit starts from the
    /// present position. Refused while motor protection holds a halt, while a joint rests
    /// outside its calibrated range (the servo would jump to the range end), and when the goals
    /// do not read back as written.
    pub fn torque_on(&mut self) -> Result<()> {
        self.check_not_halted()?;
        let state = self.read_state()?;
        self.check_in_range(&state.position)?;
        self.set_goals_to(&state.position)?;
        if self.safety.limits.servo_slow {
            self.slow_servos()?;
        }
        // From the first Torque_Enable on, some motor may hold torque: Drop and halts must
        // turn every one off even if a later write fails.
        self.torque_on = true;
        for register in [reg::TORQUE_ENABLE, reg::LOCK] {
            let unconfirmed = self.set_all(register, 1)?;
            for id in unconfirmed {
                self.bus.write_register(id, register, 1)?;
            }
        }
        self.last_goal = Some(state.position);
        self.last_goal_at = Some(Instant::now());
        Ok(())
    }

    /// The slow first run's servo-side limits on every motor: speed, acceleration, and the
    /// torque limit at most 30 %.
    fn slow_servos(&mut self) -> Result<()> {
        use crate::limits::{SLOW_ACCELERATION, SLOW_GOAL_VELOCITY, SLOW_TORQUE_LIMIT};
        for id in IDS {
            self.bus
                .write_register(id, reg::GOAL_VELOCITY, SLOW_GOAL_VELOCITY)?;
            self.bus
                .write_register(id, reg::ACCELERATION, SLOW_ACCELERATION)?;
            let held = self.bus.read_register(id, reg::TORQUE_LIMIT)?;
            self.bus
                .write_register(id, reg::TORQUE_LIMIT, held.min(SLOW_TORQUE_LIMIT))?;
        }
        Ok(())
    }

    /// Refuses while motor protection or another thread's halt latches.
    pub(super) fn check_not_halted(&self) -> Result<()> {
        if let Some(reason) = &self.protection {
            return Err(Error::Protection {
                reason: reason.clone(),
            });
        }
        if let Some(reason) = &self.latched {
            return Err(Error::Latched {
                reason: reason.clone(),
            });
        }
        Ok(())
    }

    /// Halts the arm for `reason` (the e-stop, the watchdog) and latches: goals and torque on
    /// are refused until [`So101Arm::release_latch`].
    pub fn halt_latched(&mut self, reason: &str) -> Result<()> {
        self.latched = Some(reason.to_owned());
        self.halt()
    }

    /// Ends a latch of [`So101Arm::halt_latched`] (the operator's Reset).
    pub fn release_latch(&mut self) {
        self.latched = None;
    }

    /// Why the arm is latched, while it is.
    pub fn latched(&self) -> Option<&str> {
        self.latched.as_deref()
    }

    /// Aborts this arm's bus transaction in progress from another thread.
    pub fn abort_handle(&self) -> AbortHandle {
        self.bus.abort_handle()
    }

    /// Refuses a pose with a joint outside its calibrated range (beyond a small slack).
    fn check_in_range(&self, position: &[i32; 6]) -> Result<()> {
        let Some(calibration) = self.calibration.as_ref() else {
            return Ok(());
        };
        for (i, motor) in MOTORS.iter().enumerate() {
            let c = calibration.motor(motor)?;
            let slack = TORQUE_ON_RANGE_SLACK_TICKS;
            if position[i] < c.range_min - slack || position[i] > c.range_max + slack {
                return Err(Error::JointOutOfRange {
                    joint: motor.name,
                    position: position[i],
                    min: c.range_min,
                    max: c.range_max,
                });
            }
        }
        Ok(())
    }

    /// Writes `goals` with one SYNC_WRITE and reads Goal_Position back, up to
    /// [`GOAL_SET_ATTEMPTS`] times: a lost or damaged packet would leave a stale goal.
    fn set_goals_to(&mut self, goals: &[i32; 6]) -> Result<()> {
        let mut mismatch = None;
        for _ in 0..GOAL_SET_ATTEMPTS {
            self.sync_write_goals(goals)?;
            let data = self.bus.sync_read(reg::GOAL_POSITION.addr, 2, &IDS)?;
            let held: Vec<i32> = data
                .iter()
                .map(|b| decode_value(reg::GOAL_POSITION, b))
                .collect();
            mismatch = (0..6)
                .find(|&i| held.get(i) != Some(&goals[i]))
                .map(|i| (i, held.get(i).copied().unwrap_or(-1)));
            if mismatch.is_none() {
                return Ok(());
            }
            tracing::warn!(
                port = self.bus.port(),
                ?held,
                ?goals,
                "a goal did not read back as written: writing again"
            );
        }
        let (i, got) = mismatch.unwrap_or((0, -1));
        Err(Error::GoalNotSet {
            joint: MOTORS[i].name,
            wanted: goals[i],
            got,
            attempts: GOAL_SET_ATTEMPTS,
        })
    }

    /// Writes `value` into `register` of every motor with one SYNC_WRITE and reads it back
    /// with one SYNC_READ (a SYNC_WRITE is never acknowledged): two round trips instead of six
    /// acknowledged writes. Returns the motors that did not read back `value` (all of them
    /// where the read-back failed), for the caller to write one by one.
    fn set_all(&mut self, register: Register, value: i32) -> Result<Vec<u8>> {
        let data = encode_value(register, value)?;
        let items: Vec<(u8, &[u8])> = IDS.iter().map(|id| (*id, data.as_slice())).collect();
        self.bus.sync_write(register.addr, register.len, &items)?;
        match self.bus.sync_read(register.addr, register.len, &IDS) {
            Ok(held) => Ok(IDS
                .iter()
                .zip(&held)
                .filter(|(_, b)| decode_value(register, b) != value)
                .map(|(id, _)| *id)
                .collect()),
            Err(e) if e.is_fatal() => Err(e),
            Err(e) => {
                tracing::debug!(
                    port = self.bus.port(),
                    "reading {} back: {e}",
                    register.name
                );
                Ok(IDS.to_vec())
            }
        }
    }

    /// Torque off (Torque_Enable = 0, Lock = 0) on every motor: first one broadcast that every
    /// servo hearing it obeys at once (it has no reply to wait for), then Lock = 0 to all and
    /// both read back; a motor that does not read back off is written in turn, confirmed.
    /// Tries all six even if one fails.
    pub fn torque_off(&mut self) -> Result<()> {
        if let Err(e) =
            self.bus
                .write_register(crate::protocol::BROADCAST_ID, reg::TORQUE_ENABLE, 0)
        {
            tracing::warn!(port = self.bus.port(), "broadcast torque off failed: {e}");
        }
        let mut unconfirmed = self.read_back_off()?;
        unconfirmed.sort_unstable();
        unconfirmed.dedup();
        let mut first_error = None;
        for id in unconfirmed {
            let r = self
                .bus
                .write_register(id, reg::TORQUE_ENABLE, 0)
                .and_then(|()| self.bus.write_register(id, reg::LOCK, 0));
            if let Err(e) = r {
                let fatal = e.is_fatal();
                first_error.get_or_insert(e);
                if fatal {
                    break;
                }
            }
        }
        match first_error {
            // Torque may still be on somewhere: the flag and the last goal (the step limit's
            // origin) stay, so the next goal is still limited and Drop tries again.
            Some(e) => Err(e),
            None => {
                self.torque_on = false;
                self.last_goal = None;
                self.last_goal_at = None;
                Ok(())
            }
        }
    }

    /// After the broadcast torque off: Lock = 0 to all, then both registers read back. The
    /// motors that do not read back 0 in either (all where a read-back failed).
    fn read_back_off(&mut self) -> Result<Vec<u8>> {
        let torque = match self.bus.sync_read(reg::TORQUE_ENABLE.addr, 1, &IDS) {
            Ok(held) => held,
            Err(e) if e.is_fatal() => return Err(e),
            // A motor that does not answer (a dead servo) gets its own writes, as before.
            Err(_) => return Ok(IDS.to_vec()),
        };
        let mut out: Vec<u8> = IDS
            .iter()
            .zip(&torque)
            .filter(|(_, b)| b.first() != Some(&0))
            .map(|(id, _)| *id)
            .collect();
        out.extend(self.set_all(reg::LOCK, 0)?);
        Ok(out)
    }

    /// Explicit stop: torque off.
    pub fn stop(&mut self) -> Result<()> {
        self.torque_off()
    }

    /// The configured halt: torque off, or hold (goal = present position, torque kept on).
    /// A hold that cannot read the arm holds where it was last read (within 500 ms), or keeps
    /// the goals in force; with neither it falls back to torque off.
    pub fn halt(&mut self) -> Result<()> {
        match self.safety.halt {
            HaltMode::TorqueOff => self.torque_off(),
            HaltMode::Hold if !self.torque_on => Ok(()),
            HaltMode::Hold => {
                // Where the arm cannot be read now (a servo whose every reply carries its
                // overheat bit), it holds where it was last read, if that was a moment ago.
                let position = match self.read_state() {
                    Ok(state) => Ok(state.position),
                    Err(e) => match self.present {
                        Some((p, at)) if at.elapsed() < HOLD_LAST_READ_WITHIN => {
                            tracing::warn!(
                                port = self.bus.port(),
                                "reading the arm failed ({e}): holding where it was last read"
                            );
                            Ok(p)
                        }
                        // Held already: the servos keep the goals in force.
                        _ if self.last_goal.is_some() => return Ok(()),
                        _ => Err(e),
                    },
                };
                let held = position.and_then(|p| self.sync_write_goals(&p).map(|()| p));
                match held {
                    Ok(position) => {
                        self.last_goal = Some(position);
                        self.last_goal_at = Some(Instant::now());
                        Ok(())
                    }
                    Err(e) => {
                        tracing::warn!(port = self.bus.port(), "hold failed ({e}): torque off");
                        self.torque_off()
                    }
                }
            }
        }
    }
}
