//! The SO-101 arm on one bus: connect, torque, one sync read and one sync write per cycle,
//! and the safety that lives in the driver (range clamp, speed and lead limits in physical
//! units, goal = present before torque on, read back, halts, motor protection from telemetry,
//! torque off on drop). Torque and the halts are in `arm_torque.rs`, motor protection in
//! `arm_protection.rs`, the calibration in use in `arm_calibration.rs`, all child modules of
//! this one.

use std::time::Instant;

use crate::bus::{Bus, decode_value};
use crate::calibration::Calibration;
use crate::error::{Error, Result};
use crate::joints::{GRIPPER, JointMap};
use crate::limits::{SpeedLimits, limit_joint};
use crate::registers::{self as reg, STS3215_MODEL};
use crate::so101::{self, ArmRole, IDS, MOTORS, NormMode};
use crate::telemetry::{Monitor, MotorTelemetry, Thresholds, Verdict};

/// What a halt does to the arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HaltMode {
    /// Torque off on every motor: the arm goes limp (it may sag).
    #[default]
    TorqueOff,
    /// Keep torque and make the present position the goal: the arm stops where it is.
    Hold,
}

/// Goal safety of a follower.
#[derive(Debug, Clone, Copy, Default)]
pub struct Safety {
    /// Speed, lead and per-write step limits of every goal ([`crate::limits`]). The first
    /// goal after torque-on is limited relative to the present position, so an arm never
    /// jumps (the gripper does not snap open at start).
    pub limits: SpeedLimits,
    /// What a halt (stop, failure, protection) does. A motor that motor protection halts
    /// always gets torque off.
    pub halt: HaltMode,
    /// When telemetry warns, limits the grip and halts.
    pub thresholds: Thresholds,
}

/// How far outside its calibrated range a joint may rest when torque goes on, ticks (2.6°).
/// A servo clamps its goal to its own position limits, so a joint farther out would jump to
/// the range end the moment torque is on.
pub const TORQUE_ON_RANGE_SLACK_TICKS: i32 = 30;

/// The gripper's torque limit, per mille, unless the user sets another (LeRobot writes 500
/// "to avoid burnout").
pub const GRIPPER_TORQUE_LIMIT: i32 = 500;

/// A present position older than this is read again before goals are written, so the lead
/// limit counts from where the arm is, whatever the caller reads.
const PRESENT_MAX_AGE: std::time::Duration = std::time::Duration::from_millis(50);

/// Attempts at setting goal = present before torque on (each written, then read back).
const GOAL_SET_ATTEMPTS: usize = 3;

/// One telemetry poll: which motor was read, what it said and what the protection did.
#[derive(Debug, Clone, PartialEq)]
pub struct TelemetryPoll {
    pub motor: usize,
    pub sample: Option<MotorTelemetry>,
    pub verdict: Verdict,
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
    /// When `last_goal` was written (the speed limit counts from it).
    last_goal_at: Option<Instant>,
    /// The present positions last read, and when.
    present: Option<([i32; 6], Instant)>,
    /// Torque may be on in some motor: set before the first Torque_Enable is written and
    /// cleared only once every motor confirmed torque off.
    torque_on: bool,
    joints: Option<JointMap>,
    monitor: Monitor,
    telemetry: [Option<MotorTelemetry>; 6],
    next_telemetry: usize,
    /// Why motor protection halted the arm; goals are refused until it is cleared.
    protection: Option<String>,
    /// Why another thread halted the arm (e-stop, watchdog); goals and torque on are refused
    /// until the loop releases it, so a goal computed before the halt never follows it.
    latched: Option<String>,
    /// The gripper's torque limit before a sustained grip limited it (restored on open).
    grip_limited: Option<i32>,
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
    /// Checks that motors 1..6 answer as STS3215, writes LeRobot's connect-time settings and
    /// fits the bus's reply window to its measured latency ([`Bus::fit_latency`]). Torque is
    /// off afterwards.
    pub fn connect(mut bus: Bus, role: ArmRole) -> Result<Self> {
        // First the reply window is fitted to the adapter (the pings wait the longest), then
        // every transaction of the set-up uses it.
        bus.fit_latency(&IDS)?;
        check_motors(&mut bus)?;
        so101::configure(&mut bus, role)?;
        // The servos answer at once from here on.
        bus.set_return_delay(std::time::Duration::ZERO);
        Ok(Self {
            bus,
            role,
            calibration: None,
            safety: Safety::default(),
            last_goal: None,
            last_goal_at: None,
            present: None,
            torque_on: false,
            joints: None,
            monitor: Monitor::default(),
            telemetry: [None; 6],
            next_telemetry: 0,
            protection: None,
            latched: None,
            grip_limited: None,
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
        self.monitor = Monitor::new(safety.thresholds);
    }

    pub fn safety(&self) -> Safety {
        self.safety
    }

    /// The joint convention of this arm's calibration.
    pub fn joint_map(&self) -> Result<&JointMap> {
        self.joints.as_ref().ok_or(Error::NotCalibrated)
    }

    pub fn is_torque_on(&self) -> bool {
        self.torque_on
    }

    /// The goals last written (the present position right after torque on).
    pub fn last_goal(&self) -> Option<[i32; 6]> {
        self.last_goal
    }

    /// One SYNC_READ of Present_Position and Present_Velocity for all six motors.
    pub fn read_state(&mut self) -> Result<JointState> {
        let data = self.bus.sync_read(reg::PRESENT_POSITION.addr, 4, &IDS)?;
        let mut state = JointState::default();
        for (i, bytes) in data.iter().enumerate().take(6) {
            state.position[i] = decode_value(reg::PRESENT_POSITION, &bytes[..2]);
            state.velocity[i] = decode_value(reg::PRESENT_VELOCITY, &bytes[2..4]);
        }
        self.present = Some((state.position, Instant::now()));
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

    /// Present positions as the simulator model's joint angles, radians ([`crate::joints`]).
    pub fn read_model_rad(&mut self) -> Result<[f64; 6]> {
        let state = self.read_state()?;
        Ok(self.joint_map()?.positions_rad(state.position))
    }

    /// The goals that would be written now for `goal_ticks`: clamped to the calibrated range,
    /// then to the speed limit from the last goal and the lead limit from the present position
    /// last read ([`crate::limits`]).
    pub fn safe_goals(&self, goal_ticks: [i32; 6]) -> Result<[i32; 6]> {
        let calibration = self.calibration.as_ref().ok_or(Error::NotCalibrated)?;
        let limits = self.safety.limits;
        let step = limits.step_ticks(
            self.last_goal_at
                .map_or(crate::limits::MAX_STEP_INTERVAL, |t| t.elapsed()),
        );
        let lead = limits.lead_ticks();
        let mut out = [0; 6];
        for (i, motor) in MOTORS.iter().enumerate() {
            let c = calibration.motor(motor)?;
            out[i] = limit_joint(
                goal_ticks[i],
                (c.range_min, c.range_max),
                self.last_goal.map(|g| g[i]),
                self.present.map(|(p, _)| p[i]),
                step,
                lead,
            );
        }
        Ok(out)
    }

    /// One SYNC_WRITE of Goal_Position to all six motors, through [`So101Arm::safe_goals`]
    /// (the present position read first where the last reading is older than 50 ms).
    /// Returns what was written.
    /// Refused while motor protection holds a halt. A limited grip is released (the gripper's
    /// torque limit from before, at most [`GRIPPER_TORQUE_LIMIT`]) once the gripper is
    /// commanded past half open.
    pub fn write_goals(&mut self, goal_ticks: [i32; 6]) -> Result<[i32; 6]> {
        self.check_not_halted()?;
        if self
            .present
            .is_none_or(|(_, at)| at.elapsed() > PRESENT_MAX_AGE)
            && let Err(e) = self.read_state()
        {
            // The lead is then counted from the last position known.
            tracing::debug!(
                port = self.bus.port(),
                "reading the present position failed: {e}"
            );
        }
        let goals = self.safe_goals(goal_ticks)?;
        if let Some(restore) = self.grip_limited
            && self.opening(goals[GRIPPER])
        {
            // A lost packet only delays the release: the next goal tries again.
            match self
                .bus
                .write_register(MOTORS[GRIPPER].id, reg::TORQUE_LIMIT, restore)
            {
                Ok(()) => self.grip_limited = None,
                Err(e) if e.is_retryable() => tracing::debug!(
                    port = self.bus.port(),
                    "restoring the gripper's torque limit failed, again next goal: {e}"
                ),
                Err(e) => return Err(e),
            }
        }
        self.sync_write_goals(&goals)?;
        self.last_goal = Some(goals);
        self.last_goal_at = Some(Instant::now());
        tracing::trace!(port = self.bus.port(), ?goals, "goals");
        Ok(goals)
    }

    fn opening(&self, gripper_goal: i32) -> bool {
        self.calibration
            .as_ref()
            .and_then(|c| c.motor(&MOTORS[GRIPPER]).ok())
            .is_some_and(|c| c.normalize(gripper_goal, NormMode::Range0To100) > 50.0)
    }

    /// One SYNC_WRITE of Goal_Position, no safety applied (callers apply it).
    fn sync_write_goals(&mut self, goals: &[i32; 6]) -> Result<()> {
        let bytes: Vec<[u8; 2]> = goals.iter().map(|g| (*g as u16).to_le_bytes()).collect();
        let items: Vec<(u8, &[u8])> = IDS
            .iter()
            .zip(&bytes)
            .map(|(id, b)| (*id, &b[..]))
            .collect();
        self.bus.sync_write(reg::GOAL_POSITION.addr, 2, &items)
    }

    /// Normalized values to this arm's ticks (inside its calibrated range).
    pub fn normalized_to_ticks(&self, values: [f64; 6]) -> Result<[i32; 6]> {
        let calibration = self.calibration.as_ref().ok_or(Error::NotCalibrated)?;
        let mut ticks = [0; 6];
        for (i, motor) in MOTORS.iter().enumerate() {
            ticks[i] = calibration.motor(motor)?.unnormalize(values[i], motor.mode);
        }
        Ok(ticks)
    }

    /// Goals in each joint's normalized mode.
    pub fn write_normalized(&mut self, values: [f64; 6]) -> Result<[i32; 6]> {
        let ticks = self.normalized_to_ticks(values)?;
        self.write_goals(ticks)
    }

    /// Goals as the simulator model's joint angles, radians ([`crate::joints`]).
    pub fn write_model_rad(&mut self, rad: [f64; 6]) -> Result<[i32; 6]> {
        let ticks = self.joint_map()?.goal_ticks(rad);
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

#[path = "arm_torque.rs"]
mod torque;

#[path = "arm_protection.rs"]
mod protection;

#[path = "arm_calibration.rs"]
mod calibration;
