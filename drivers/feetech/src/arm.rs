//! The SO-101 arm on one bus: connect, torque, one sync read and one sync write per cycle,
//! and the safety that lives in the driver (range clamp, step limit, torque off on drop).

use crate::bus::{Bus, decode_value};
use crate::calibration::Calibration;
use crate::error::{Error, Result};
use crate::registers::{self as reg, STS3215_MODEL};
use crate::so101::{self, ArmRole, IDS, MOTORS};

/// Goal safety of a follower.
#[derive(Debug, Clone, Copy)]
pub struct Safety {
    /// Largest change of a goal from one cycle to the next, in ticks (4096 per turn).
    /// The first goal after torque-on is limited relative to the present position, so an arm
    /// never jumps (the gripper does not snap open at start).
    pub max_step_ticks: i32,
}

impl Default for Safety {
    fn default() -> Self {
        Self {
            max_step_ticks: 150,
        }
    }
}

/// Positions and velocities of the six motors, raw ticks and ticks/s, in id order.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct JointState {
    pub position: [i32; 6],
    pub velocity: [i32; 6],
}

/// An SO-101 arm (follower or leader) on its own bus.
pub struct So101Arm {
    bus: Bus,
    role: ArmRole,
    calibration: Option<Calibration>,
    safety: Safety,
    last_goal: Option<[i32; 6]>,
    torque_on: bool,
}

impl std::fmt::Debug for So101Arm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("So101Arm")
            .field("bus", &self.bus)
            .field("role", &self.role)
            .finish()
    }
}

/// Pings ids 1..6 and reads their model number; errors name what is missing.
pub fn check_motors(bus: &mut Bus) -> Result<()> {
    let mut found = Vec::new();
    for motor in MOTORS {
        if bus.ping(motor.id).is_ok() {
            let model = bus.read_register(motor.id, reg::MODEL_NUMBER)?;
            if model != i32::from(STS3215_MODEL) {
                return Err(Error::WrongModel {
                    id: motor.id,
                    expected: STS3215_MODEL,
                    got: model as u16,
                });
            }
            found.push(motor.id);
        }
    }
    if found.is_empty() {
        return Err(Error::NoServos {
            port: bus.port().to_owned(),
            baud: bus.baud_rate(),
        });
    }
    if found.len() < MOTORS.len() {
        let missing: Vec<String> = MOTORS
            .iter()
            .filter(|m| !found.contains(&m.id))
            .map(|m| format!("{} (id {})", m.name, m.id))
            .collect();
        return Err(Error::MissingMotors {
            port: bus.port().to_owned(),
            missing: missing.join(", "),
            found,
        });
    }
    Ok(())
}

impl So101Arm {
    /// Checks that motors 1..6 answer as STS3215 and writes LeRobot's connect-time settings.
    /// Torque is off afterwards.
    pub fn connect(mut bus: Bus, role: ArmRole) -> Result<Self> {
        check_motors(&mut bus)?;
        so101::configure(&mut bus, role)?;
        Ok(Self {
            bus,
            role,
            calibration: None,
            safety: Safety::default(),
            last_goal: None,
            torque_on: false,
        })
    }

    pub fn role(&self) -> ArmRole {
        self.role
    }

    pub fn bus(&self) -> &Bus {
        &self.bus
    }

    pub fn bus_mut(&mut self) -> &mut Bus {
        &mut self.bus
    }

    pub fn calibration(&self) -> Option<&Calibration> {
        self.calibration.as_ref()
    }

    pub fn set_safety(&mut self, safety: Safety) {
        self.safety = safety;
    }

    /// Uses `calibration`; where the motors hold other offsets or limits, writes the file's
    /// values to them (so a file is never silently ignored).
    pub fn set_calibration(&mut self, calibration: Calibration) -> Result<()> {
        calibration.validate()?;
        let mut differs = false;
        for motor in MOTORS {
            let c = calibration.motor(&motor)?;
            let held = [
                self.bus.read_register(motor.id, reg::HOMING_OFFSET)?,
                self.bus.read_register(motor.id, reg::MIN_POSITION_LIMIT)?,
                self.bus.read_register(motor.id, reg::MAX_POSITION_LIMIT)?,
            ];
            differs |= held != [c.homing_offset, c.range_min, c.range_max];
        }
        if differs {
            tracing::info!(
                port = self.bus.port(),
                "writing the calibration file to the motors"
            );
            self.torque_off()?;
            so101::torque_off_unlocked(&mut self.bus)?;
            for motor in MOTORS {
                let c = calibration.motor(&motor)?;
                self.bus
                    .write_register(motor.id, reg::HOMING_OFFSET, c.homing_offset)?;
                self.bus
                    .write_register(motor.id, reg::MIN_POSITION_LIMIT, c.range_min)?;
                self.bus
                    .write_register(motor.id, reg::MAX_POSITION_LIMIT, c.range_max)?;
                self.bus.write_register(motor.id, reg::LOCK, 1)?;
            }
        }
        self.calibration = Some(calibration);
        Ok(())
    }

    /// Torque on (Torque_Enable = 1, then Lock = 1). The step limit starts from the present
    /// position.
    pub fn torque_on(&mut self) -> Result<()> {
        let state = self.read_state()?;
        for id in IDS {
            self.bus.write_register(id, reg::TORQUE_ENABLE, 1)?;
            self.bus.write_register(id, reg::LOCK, 1)?;
        }
        self.torque_on = true;
        self.last_goal = Some(state.position);
        Ok(())
    }

    /// Torque off (Torque_Enable = 0, Lock = 0) on every motor; tries all six even if one fails.
    pub fn torque_off(&mut self) -> Result<()> {
        let mut first_error = None;
        for id in IDS {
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
        self.last_goal = None;
        match first_error {
            Some(e) => Err(e),
            None => {
                self.torque_on = false;
                Ok(())
            }
        }
    }

    /// Explicit stop: torque off.
    pub fn stop(&mut self) -> Result<()> {
        self.torque_off()
    }

    pub fn is_torque_on(&self) -> bool {
        self.torque_on
    }

    /// One SYNC_READ of Present_Position and Present_Velocity for all six motors.
    pub fn read_state(&mut self) -> Result<JointState> {
        let data = self.bus.sync_read(reg::PRESENT_POSITION.addr, 4, &IDS)?;
        let mut state = JointState::default();
        for (i, bytes) in data.iter().enumerate().take(6) {
            state.position[i] = decode_value(reg::PRESENT_POSITION, &bytes[..2]);
            state.velocity[i] = decode_value(reg::PRESENT_VELOCITY, &bytes[2..4]);
        }
        tracing::trace!(port = self.bus.port(), position = ?state.position, "state");
        Ok(state)
    }

    /// Present positions normalized in each joint's LeRobot mode.
    pub fn read_normalized(&mut self) -> Result<[f64; 6]> {
        let state = self.read_state()?;
        let calibration = self.calibration.as_ref().ok_or(Error::NotCalibrated)?;
        let mut out = [0.0; 6];
        for (i, motor) in MOTORS.iter().enumerate() {
            out[i] = calibration
                .motor(motor)?
                .normalize(state.position[i], motor.mode);
        }
        Ok(out)
    }

    /// Present positions in radians, zero at the middle of each calibrated range.
    pub fn read_radians(&mut self) -> Result<[f64; 6]> {
        let state = self.read_state()?;
        let calibration = self.calibration.as_ref().ok_or(Error::NotCalibrated)?;
        let mut out = [0.0; 6];
        for (i, motor) in MOTORS.iter().enumerate() {
            out[i] = calibration.motor(motor)?.to_radians(state.position[i]);
        }
        Ok(out)
    }

    /// The goals that would be written for `goal_ticks`: clamped to the calibrated range, then
    /// to at most `max_step_ticks` from the last goal.
    pub fn safe_goals(&self, goal_ticks: [i32; 6]) -> Result<[i32; 6]> {
        let calibration = self.calibration.as_ref().ok_or(Error::NotCalibrated)?;
        let mut out = [0; 6];
        for (i, motor) in MOTORS.iter().enumerate() {
            let c = calibration.motor(motor)?;
            let mut goal = goal_ticks[i].clamp(c.range_min, c.range_max);
            if let Some(last) = self.last_goal {
                let step = self.safety.max_step_ticks.max(1);
                goal = goal
                    .clamp(last[i] - step, last[i] + step)
                    .clamp(c.range_min, c.range_max);
            }
            out[i] = goal;
        }
        Ok(out)
    }

    /// One SYNC_WRITE of Goal_Position to all six motors, through [`So101Arm::safe_goals`].
    /// Returns what was written.
    pub fn write_goals(&mut self, goal_ticks: [i32; 6]) -> Result<[i32; 6]> {
        let goals = self.safe_goals(goal_ticks)?;
        let bytes: Vec<[u8; 2]> = goals.iter().map(|g| (*g as u16).to_le_bytes()).collect();
        let items: Vec<(u8, &[u8])> = IDS
            .iter()
            .zip(&bytes)
            .map(|(id, b)| (*id, &b[..]))
            .collect();
        self.bus.sync_write(reg::GOAL_POSITION.addr, 2, &items)?;
        self.last_goal = Some(goals);
        tracing::trace!(port = self.bus.port(), ?goals, "goals");
        Ok(goals)
    }

    /// Goals in each joint's normalized mode.
    pub fn write_normalized(&mut self, values: [f64; 6]) -> Result<[i32; 6]> {
        let calibration = self.calibration.as_ref().ok_or(Error::NotCalibrated)?;
        let mut ticks = [0; 6];
        for (i, motor) in MOTORS.iter().enumerate() {
            ticks[i] = calibration.motor(motor)?.unnormalize(values[i], motor.mode);
        }
        self.write_goals(ticks)
    }

    /// Goals in radians (simulator convention).
    pub fn write_radians(&mut self, rad: [f64; 6]) -> Result<[i32; 6]> {
        let calibration = self.calibration.as_ref().ok_or(Error::NotCalibrated)?;
        let mut ticks = [0; 6];
        for (i, motor) in MOTORS.iter().enumerate() {
            ticks[i] = calibration.motor(motor)?.from_radians(rad[i]);
        }
        self.write_goals(ticks)
    }
}

impl Drop for So101Arm {
    fn drop(&mut self) {
        if self.torque_on
            && let Err(e) = self.torque_off()
        {
            tracing::warn!(port = self.bus.port(), "torque off on drop failed: {e}");
        }
    }
}
