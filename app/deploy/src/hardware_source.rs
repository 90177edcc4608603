//! A camera plus the SO-101 follower on its servo bus (and optionally the leader arm on a
//! second bus) as a deployment [`Source`]. The camera captures on its own thread; the bus is
//! read and written from the control thread, with the driver's safety (calibrated range,
//! per-cycle step limit, goal = present before torque on, motor protection, torque off on
//! drop) on every goal. The follower sits behind a mutex so that the safety thread can halt
//! it while the control thread is busy elsewhere.
//!
//! Joint angles go through the driver's [`pfp_feetech::JointMap`], the one convention shared
//! with the simulator; the gripper's open/closed targets and the goal lead are `pfp-api`'s.
//!
//! The policy image is the frame's centre square shrunk to 96 × 96 (the simulator renders a
//! square view): its field of view is the camera's vertical one, which should match the
//! training domain's camera (`pfp camera-calibrate` writes the real one into the pose file,
//! and the overlay projects through it).

use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use pfp_api::{
    ARM_JOINTS, Action, GRIPPER_CLOSED_RAD, GRIPPER_OPEN_RAD, IMAGE_SIDE, MAX_GOAL_LEAD_RAD,
    Observation,
};
use pfp_camera::{CaptureThread, centre_square};
use pfp_feetech::teleop::{Approach, check_leader};
use pfp_feetech::{ArmRole, MOTORS, Safety, So101Arm};

use super::hardware_arm::{ArmHalter, SharedArm, lock};
use super::hardware_config::HardwareConfig;
use super::source::{
    ConnectionStatus, Frame, Halter, JointState, Sample, Source, SourceStatus, TelemetryStatus,
};
use crate::arms::open_arm;

mod reads;

/// Failed telemetry reads in a row that stop the loop (no protection without telemetry).
const MAX_TELEMETRY_FAILURES: u32 = 10;
/// Failed leader reads in a row that the follower rides through holding its goals (about
/// 170 ms at 30 Hz); one more is an error.
const MAX_LEADER_MISSES: u32 = 5;

pub struct HardwareSource {
    config: HardwareConfig,
    camera: CaptureThread,
    follower: SharedArm,
    leader: Option<So101Arm>,
    /// Last present positions and velocities, model radians and rad/s, motor order.
    position_rad: [f64; 6],
    velocity_rad_s: [f64; 6],
    /// Last goals written, model radians.
    goal_rad: Option<[f64; 6]>,
    /// Teleoperation: whether the leader check ran, and the slow approach after a mismatch.
    leader_checked: bool,
    approach: Option<Approach>,
    telemetry: TelemetryStatus,
    telemetry_failures: u32,
    steps: u32,
    applied: u64,
    /// When the follower was last read.
    read_at: Instant,
    /// Follower reads that failed after their retries (the cycle held), leader reads that
    /// did, the leader's last good reading and its failures in a row.
    missed_reads: u64,
    missed_leader_reads: u64,
    leader_last: Option<[f64; 6]>,
    leader_misses: u32,
}

impl HardwareSource {
    /// Opens the camera (first frame within 5 s) and the arms, and reads every motor's
    /// telemetry once.
    pub fn open(config: HardwareConfig) -> anyhow::Result<Self> {
        let spec = config.camera.clone();
        let camera = CaptureThread::spawn(move || spec.open(), Duration::from_secs(5))
            .context("opening the camera")?;
        let f = &config.follower;
        let writes = config.eeprom_writes;
        let mut follower = open_arm(
            &f.port,
            ArmRole::Follower,
            &f.calibration,
            f.latency_ms,
            writes,
        )?;
        follower.set_safety(Safety {
            limits: config.limits,
            halt: config.halt,
            thresholds: config.thresholds,
        });
        let leader = match &config.leader {
            Some(l) => Some(open_arm(
                &l.port,
                ArmRole::Leader,
                &l.calibration,
                l.latency_ms,
                writes,
            )?),
            None => None,
        };
        let mut me = Self {
            config,
            camera,
            follower: Arc::new(Mutex::new(follower)),
            leader,
            position_rad: [0.0; 6],
            velocity_rad_s: [0.0; 6],
            goal_rad: None,
            leader_checked: false,
            approach: None,
            telemetry: TelemetryStatus::default(),
            telemetry_failures: 0,
            steps: 0,
            applied: 0,
            read_at: Instant::now(),
            missed_reads: 0,
            missed_leader_reads: 0,
            leader_last: None,
            leader_misses: 0,
        };
        me.read_follower().context("reading the follower arm")?;
        if me.config.telemetry {
            for _ in 0..MOTORS.len() {
                me.poll_telemetry()?;
            }
        }
        Ok(me)
    }

    fn arm(&self) -> MutexGuard<'_, So101Arm> {
        lock(&self.follower)
    }

    fn read_follower(&mut self) -> pfp_feetech::Result<()> {
        let mut arm = self.arm();
        let state = arm.read_state()?;
        let map = *arm.joint_map()?;
        drop(arm);
        self.position_rad = map.positions_rad(state.position);
        self.velocity_rad_s = map.velocities_rad_s(state.velocity);
        self.read_at = Instant::now();
        Ok(())
    }

    fn ensure_torque(&mut self) -> anyhow::Result<()> {
        let mut arm = self.arm();
        if !arm.is_torque_on() {
            arm.torque_on().context("torque on")?;
        }
        Ok(())
    }

    fn remember_goals(&mut self, ticks: [i32; 6]) -> anyhow::Result<()> {
        let map = *self.arm().joint_map()?;
        self.goal_rad = Some(map.positions_rad(ticks));
        self.steps += 1;
        self.applied += 1;
        Ok(())
    }
}

/// The centre square of a frame, shrunk to the policy's image side.
fn policy_image(rgb: &[u8], w: u32, h: u32) -> Vec<u8> {
    centre_square(rgb, w, h, IMAGE_SIDE as u32)
}

impl Source for HardwareSource {
    fn describe(&self) -> String {
        let leader = self
            .config
            .leader
            .as_ref()
            .map_or(String::new(), |l| format!(", leader on {}", l.port));
        let window = self.arm().bus().latency_fit().map_or(String::new(), |f| {
            format!(
                " (reply windows: wire time + {:.1} ms)",
                f.slack.as_secs_f64() * 1e3
            )
        });
        format!(
            "follower on {}{window}{leader}, camera {}",
            self.config.follower.port,
            self.camera.stats().description
        )
    }

    fn camera_name(&self) -> String {
        self.config.camera.name()
    }

    fn observe(&mut self) -> anyhow::Result<Sample> {
        let frame = self.camera.latest().context("the camera has no frame")?;
        anyhow::ensure!(
            self.camera.is_alive(),
            "the camera stopped: {}",
            self.camera.stats().last_error.unwrap_or_default()
        );
        // A read that fails after its retries is a missed cycle, not an error: the loop holds
        // the last goals, and the safety thread halts the arm when no read succeeds for longer
        // than the watchdog's limit (a servo that stopped answering).
        let retries = self.arm().bus().stats().retries;
        let held = match self.read_follower() {
            Ok(()) => false,
            Err(e) if e.is_retryable() => {
                self.missed_reads += 1;
                tracing::debug!("follower read failed, the cycle holds: {e}");
                true
            }
            Err(e) => return Err(anyhow::Error::new(e).context("reading the follower arm")),
        };
        let joints_read_at = self.read_at;
        // A read that needed retries spent the cycle's slack: the telemetry read (one motor a
        // cycle, in turn) waits for the next cycle.
        let retried = self.arm().bus().stats().retries > retries;
        if self.config.telemetry && !held && !retried {
            self.poll_telemetry()?;
        }
        let (p, v) = (self.position_rad, self.velocity_rad_s);
        let proprio = pfp_api::proprio(
            std::array::from_fn(|i| p[i]),
            std::array::from_fn(|i| v[i]),
            p[5],
        );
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
            joints_read_at,
            held,
            telemetry: self.config.telemetry.then_some(self.telemetry.motors),
            sim_episode: None,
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
            .arm()
            .write_model_rad(goal)
            .context("writing the follower's goals")?;
        self.remember_goals(ticks)?;
        Ok(self.status())
    }

    fn leader_goals(&mut self) -> Option<anyhow::Result<[f64; 6]>> {
        if !self.leader_checked {
            self.leader_checked = true;
            let check = self.config.leader_check;
            let follower = Arc::clone(&self.follower);
            let leader = self.leader.as_mut()?;
            let mut arm = lock(&follower);
            match check_leader(leader, &mut arm, check) {
                Ok(true) => self.approach = Some(Approach::start(check)),
                Ok(false) => {}
                Err(e) => return Some(Err(anyhow::Error::new(e))),
            }
        }
        self.read_leader()
    }

    fn begin_takeover(&mut self) {
        if self.leader.is_some() {
            self.approach = Some(Approach::start(self.config.leader_check));
        }
    }

    fn apply_normalized(&mut self, goals: [f64; 6]) -> anyhow::Result<SourceStatus> {
        self.ensure_torque()?;
        let mut arm = lock(&self.follower);
        let mut requested = arm.normalized_to_ticks(goals)?;
        if let Some(a) = self.approach.as_mut() {
            requested = a.limit(arm.last_goal(), requested);
        }
        let ticks = arm
            .write_goals(requested)
            .context("writing the follower's goals")?;
        drop(arm);
        if self.approach.as_ref().is_some_and(Approach::done) {
            tracing::info!("the follower has caught up with the leader");
            self.approach = None;
        }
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
        let follower_bus = self.arm().bus().stats();
        Some(ConnectionStatus {
            follower_port: self.config.follower.port.clone(),
            leader_port: self.config.leader.as_ref().map(|l| l.port.clone()),
            motors: MOTORS.len(),
            camera: camera.description,
            camera_fps: camera.achieved_fps,
            camera_errors: camera.errors,
            bus_failures: follower_bus.failures + leader_failures,
            follower_bus,
            missed_reads: self.missed_reads,
            missed_leader_reads: self.missed_leader_reads,
        })
    }

    fn new_episode(&mut self) -> anyhow::Result<()> {
        self.steps = 0;
        Ok(())
    }

    fn halt(&mut self) -> anyhow::Result<()> {
        self.goal_rad = None;
        self.arm().halt().context("halting the follower")
    }

    fn halter(&self) -> Option<Arc<dyn Halter>> {
        let abort = self.arm().abort_handle();
        Some(Arc::new(ArmHalter {
            arm: Arc::clone(&self.follower),
            abort,
        }))
    }

    fn arm_half_spans_rad(&self) -> Option<[f64; ARM_JOINTS]> {
        let arm = self.arm();
        crate::joint_units::calibrated_half_spans_rad(arm.calibration()?).ok()
    }

    fn release_halt(&mut self) {
        self.arm().release_latch();
    }

    fn camera_period(&self) -> Option<Duration> {
        // The rate measured over the last frames, else the one asked for.
        let asked = match &self.config.camera {
            pfp_camera::CameraSpec::Pattern { fps, .. }
            | pfp_camera::CameraSpec::Images { fps, .. }
            | pfp_camera::CameraSpec::Usb { fps, .. } => *fps,
        };
        let fps = self.camera.stats().achieved_fps.unwrap_or(asked);
        (fps > 0.0).then(|| Duration::from_secs_f64(1.0 / fps))
    }

    fn telemetry(&self) -> Option<TelemetryStatus> {
        self.config.telemetry.then(|| self.telemetry.clone())
    }

    fn clear_protection(&mut self) {
        self.arm().clear_protection();
        self.telemetry.protection = None;
        self.telemetry.warning = None;
    }
}
