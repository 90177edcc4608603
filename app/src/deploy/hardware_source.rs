//! A camera plus the SO-101 follower on its servo bus (and optionally the leader arm on a
//! second bus) as a deployment [`Source`]. The camera captures on its own thread; the bus is
//! read and written from the control thread, with the driver's safety (calibrated range,
//! per-cycle step limit, torque off on drop) on every goal.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context as _;
use pfp_api::{ARM_JOINTS, Action, IMAGE_SIDE, Observation, PROPRIO_DIM};
use pfp_camera::{CameraSpec, CaptureThread, resize_rgb};
use pfp_feetech::{ArmRole, MOTORS, Safety, So101Arm};

use super::PinholeCamera;
use super::source::{ConnectionStatus, Frame, JointState, Sample, Source, SourceStatus};
use crate::arms::open_arm;

/// Gripper goals of the policy's binary command, radians (the simulator's values).
const GRIPPER_OPEN_RAD: f64 = 1.0;
const GRIPPER_CLOSED_RAD: f64 = -0.17;
/// How far an arm goal may lead the present position, radians (as in the simulator).
const MAX_GOAL_LEAD_RAD: f64 = 0.35;
/// Radians per encoder tick (4096 per turn).
const RAD_PER_TICK: f64 = std::f64::consts::TAU / 4096.0;

/// One arm: its port and calibration file.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmConfig {
    pub port: String,
    pub calibration: PathBuf,
    /// Reply timeout slack per packet, ms (USB latency).
    pub latency_ms: u64,
}

/// What the emergency stop does to the follower.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HaltMode {
    /// Torque off on every motor: the arm goes limp (it may sag).
    #[default]
    TorqueOff,
    /// Keep torque and make the present position the goal: the arm stops where it is.
    Hold,
}

#[derive(Debug, Clone, PartialEq)]
pub struct HardwareConfig {
    pub camera: CameraSpec,
    pub follower: ArmConfig,
    /// Leader arm for teleoperation.
    pub leader: Option<ArmConfig>,
    pub halt: HaltMode,
    /// Largest goal change per cycle, ticks.
    pub max_step_ticks: i32,
    /// The calibrated camera, for the overlay.
    pub camera_model: Option<PinholeCamera>,
}

pub struct HardwareSource {
    config: HardwareConfig,
    camera: CaptureThread,
    follower: So101Arm,
    leader: Option<So101Arm>,
    /// Last present positions and velocities, radians and rad/s, motor order.
    position_rad: [f64; 6],
    velocity_rad_s: [f64; 6],
    /// Last goals written, radians.
    goal_rad: Option<[f64; 6]>,
    steps: u32,
    applied: u64,
}

impl HardwareSource {
    /// Opens the camera (first frame within 5 s) and the arms.
    pub fn open(config: HardwareConfig) -> anyhow::Result<Self> {
        let spec = config.camera.clone();
        let camera = CaptureThread::spawn(move || spec.open(), Duration::from_secs(5))
            .context("opening the camera")?;
        let f = &config.follower;
        let mut follower = open_arm(&f.port, ArmRole::Follower, &f.calibration, f.latency_ms)?;
        follower.set_safety(Safety {
            max_step_ticks: config.max_step_ticks,
        });
        let leader = match &config.leader {
            Some(l) => Some(open_arm(
                &l.port,
                ArmRole::Leader,
                &l.calibration,
                l.latency_ms,
            )?),
            None => None,
        };
        let mut me = Self {
            config,
            camera,
            follower,
            leader,
            position_rad: [0.0; 6],
            velocity_rad_s: [0.0; 6],
            goal_rad: None,
            steps: 0,
            applied: 0,
        };
        me.read_follower()?;
        Ok(me)
    }

    fn read_follower(&mut self) -> anyhow::Result<()> {
        let state = self
            .follower
            .read_state()
            .context("reading the follower arm")?;
        let cal = self
            .follower
            .calibration()
            .context("the follower has no calibration")?;
        for (i, motor) in MOTORS.iter().enumerate() {
            self.position_rad[i] = cal.motor(motor)?.to_radians(state.position[i]);
            self.velocity_rad_s[i] = f64::from(state.velocity[i]) * RAD_PER_TICK;
        }
        Ok(())
    }

    fn ensure_torque(&mut self) -> anyhow::Result<()> {
        if !self.follower.is_torque_on() {
            self.follower.torque_on().context("torque on")?;
        }
        Ok(())
    }

    fn remember_goals(&mut self, ticks: [i32; 6]) -> anyhow::Result<()> {
        let cal = self
            .follower
            .calibration()
            .context("the follower has no calibration")?;
        let mut rad = [0.0; 6];
        for (i, motor) in MOTORS.iter().enumerate() {
            rad[i] = cal.motor(motor)?.to_radians(ticks[i]);
        }
        self.goal_rad = Some(rad);
        self.steps += 1;
        self.applied += 1;
        Ok(())
    }

    /// Camera state for the status line.
    pub fn camera_stats(&self) -> pfp_camera::CameraStats {
        self.camera.stats()
    }
}

/// The centre square of a frame, shrunk to the policy's image side.
fn policy_image(rgb: &[u8], w: u32, h: u32) -> Vec<u8> {
    let side = w.min(h);
    let (x0, y0) = ((w - side) / 2, (h - side) / 2);
    let mut square = Vec::with_capacity((side * side * 3) as usize);
    for y in y0..y0 + side {
        let start = ((y * w + x0) * 3) as usize;
        square.extend_from_slice(&rgb[start..start + (side * 3) as usize]);
    }
    resize_rgb(&square, side, side, IMAGE_SIDE as u32, IMAGE_SIDE as u32)
}

impl Source for HardwareSource {
    fn describe(&self) -> String {
        let leader = self
            .config
            .leader
            .as_ref()
            .map_or(String::new(), |l| format!(", leader on {}", l.port));
        format!(
            "follower on {}{leader}, camera {}",
            self.config.follower.port,
            self.camera.stats().description
        )
    }

    fn observe(&mut self) -> anyhow::Result<Sample> {
        let frame = self.camera.latest().context("the camera has no frame")?;
        anyhow::ensure!(
            self.camera.is_alive(),
            "the camera stopped: {}",
            self.camera.stats().last_error.unwrap_or_default()
        );
        self.read_follower()?;
        let mut proprio = [0.0f32; PROPRIO_DIM];
        for i in 0..ARM_JOINTS {
            proprio[i] = self.position_rad[i] as f32;
            proprio[ARM_JOINTS + i] = self.velocity_rad_s[i] as f32;
        }
        proprio[10] = self.position_rad[5] as f32;
        Ok(Sample {
            observation: Observation {
                image: policy_image(&frame.rgb, frame.width, frame.height),
                proprio,
            },
            frame: Frame {
                rgb: frame.rgb,
                width: frame.width,
                height: frame.height,
                captured_at: frame.captured_at,
            },
            joints: self.joints(),
            truth: None,
            camera: self.config.camera_model,
        })
    }

    fn apply(&mut self, action: Action) -> anyhow::Result<SourceStatus> {
        self.ensure_torque()?;
        let a = action.clipped();
        let base = self.goal_rad.unwrap_or(self.position_rad);
        let mut goal = [0.0; 6];
        for i in 0..ARM_JOINTS {
            let p = self.position_rad[i];
            goal[i] = (base[i] + f64::from(a.arm_delta_rad[i]))
                .clamp(p - MAX_GOAL_LEAD_RAD, p + MAX_GOAL_LEAD_RAD);
        }
        goal[5] = if a.close_gripper {
            GRIPPER_CLOSED_RAD
        } else {
            GRIPPER_OPEN_RAD
        };
        let ticks = self
            .follower
            .write_radians(goal)
            .context("writing the follower's goals")?;
        self.remember_goals(ticks)?;
        Ok(self.status())
    }

    fn leader_goals(&mut self) -> Option<anyhow::Result<[f64; 6]>> {
        let leader = self.leader.as_mut()?;
        Some(leader.read_normalized().context("reading the leader arm"))
    }

    fn apply_normalized(&mut self, goals: [f64; 6]) -> anyhow::Result<SourceStatus> {
        self.ensure_torque()?;
        let ticks = self
            .follower
            .write_normalized(goals)
            .context("writing the follower's goals")?;
        self.remember_goals(ticks)?;
        Ok(self.status())
    }

    fn status(&self) -> SourceStatus {
        SourceStatus {
            episode_steps: self.steps,
            episode_done: false,
            success: None,
            actions_applied: self.applied,
        }
    }

    fn joints(&self) -> JointState {
        let goal = self.goal_rad.unwrap_or(self.position_rad);
        let mut j = JointState {
            gripper_rad: self.position_rad[5],
            gripper_goal_rad: goal[5],
            ..JointState::default()
        };
        j.position_rad
            .copy_from_slice(&self.position_rad[..ARM_JOINTS]);
        j.goal_rad.copy_from_slice(&goal[..ARM_JOINTS]);
        j
    }

    fn connection(&self) -> Option<ConnectionStatus> {
        let camera = self.camera.stats();
        let leader_failures = self.leader.as_ref().map_or(0, |l| l.bus().stats().failures);
        Some(ConnectionStatus {
            follower_port: self.config.follower.port.clone(),
            leader_port: self.config.leader.as_ref().map(|l| l.port.clone()),
            motors: MOTORS.len(),
            camera: camera.description,
            camera_fps: camera.achieved_fps,
            camera_errors: camera.errors,
            bus_failures: self.follower.bus().stats().failures + leader_failures,
        })
    }

    fn new_episode(&mut self) -> anyhow::Result<()> {
        self.steps = 0;
        Ok(())
    }

    fn halt(&mut self) -> anyhow::Result<()> {
        match self.config.halt {
            HaltMode::TorqueOff => self.follower.torque_off().context("torque off")?,
            HaltMode::Hold => {
                self.read_follower()?;
                let here = self.position_rad;
                self.follower
                    .write_radians(here)
                    .context("holding the follower")?;
            }
        }
        self.goal_rad = None;
        Ok(())
    }
}
