//! What the deployment loop talks to: a [`Source`] yields samples (policy observation, a
//! full-size frame, joint state) and takes actions. The simulator is one; a camera plus a
//! servo bus is another. Real or simulated is chosen at run time.

use std::sync::Arc;
use std::time::Instant;

use pfp_api::{ARM_JOINTS, Action, Observation, SceneState};
use pfp_feetech::MotorTelemetry;

use super::PinholeCamera;

/// Halts the arm from any thread (torque off or hold, as configured): the safety thread's
/// handle on a hardware source.
pub trait Halter: Send + Sync {
    fn halt(&self) -> anyhow::Result<()>;
}

/// One full-size RGB8 image (top row first) and when it was captured.
#[derive(Debug, Clone)]
pub struct Frame {
    pub rgb: Arc<Vec<u8>>,
    pub width: u32,
    pub height: u32,
    pub captured_at: Instant,
}

/// Arm and gripper joint positions and the goals last sent, radians.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointState {
    pub position_rad: [f64; ARM_JOINTS],
    pub goal_rad: [f64; ARM_JOINTS],
    pub gripper_rad: f64,
    pub gripper_goal_rad: f64,
}

impl JointState {
    /// The six positions (arm joints, then the gripper), degrees, as a data set stores them.
    pub fn positions_deg(&self) -> [f32; 6] {
        six_deg(self.position_rad, self.gripper_rad)
    }

    /// The six goals, degrees.
    pub fn goals_deg(&self) -> [f32; 6] {
        six_deg(self.goal_rad, self.gripper_goal_rad)
    }
}

fn six_deg(arm: [f64; ARM_JOINTS], gripper: f64) -> [f32; 6] {
    let mut out = [0.0; 6];
    for (o, r) in out.iter_mut().zip(arm.iter().chain([gripper].iter())) {
        *o = r.to_degrees() as f32;
    }
    out
}

/// What one observation of a source gives.
#[derive(Debug, Clone)]
pub struct Sample {
    /// What the policy sees (96×96 image and proprioception).
    pub observation: Observation,
    /// The same view at display size, with its capture time (checked against the loop's
    /// maximum frame age before the observation is used).
    pub frame: Frame,
    pub joints: JointState,
    /// The true scene state, where the source knows it (the simulator).
    pub truth: Option<SceneState>,
    /// The camera that took `frame`, where it is calibrated or simulated.
    pub camera: Option<PinholeCamera>,
    /// When the joints were read (the frame has its own capture time; the difference is the
    /// frame/joint skew).
    pub joints_read_at: Instant,
    /// The joints could not be read this tick (the read failed after its retries): `joints`
    /// and the proprioception are the last reading, and the loop holds the last goals.
    pub held: bool,
    /// The latest telemetry sample of each motor, where the source has motors.
    pub telemetry: Option<[Option<MotorTelemetry>; 6]>,
    /// The simulator episode (domain and seed), where the source is the simulator; recorded
    /// with the episode so that `pfp replay --sim` can reset to the same scene.
    pub sim_episode: Option<pfp_lerobot::SimOrigin>,
}

impl Sample {
    /// Joint read time minus frame capture time, milliseconds (positive: joints read later).
    pub fn skew_ms(&self) -> f64 {
        let (j, f) = (self.joints_read_at, self.frame.captured_at);
        if j >= f {
            (j - f).as_secs_f64() * 1e3
        } else {
            -(f - j).as_secs_f64() * 1e3
        }
    }
}

/// The motors' telemetry and what their protection did, for the GUI and the status lines.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TelemetryStatus {
    pub motors: [Option<MotorTelemetry>; 6],
    /// The latest warning, if any since the last reset.
    pub warning: Option<String>,
    /// Why motor protection halted the arm, while it holds.
    pub protection: Option<String>,
    /// The gripper's torque is limited after a sustained grip.
    pub grip_limited: bool,
}

/// What a hardware source is connected to, for the status line.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ConnectionStatus {
    pub follower_port: String,
    pub leader_port: Option<String>,
    /// Motors found on the follower's bus (all six, or the source would not have opened).
    pub motors: usize,
    pub camera: String,
    pub camera_fps: Option<f64>,
    pub camera_errors: u64,
    /// Bus transactions that failed after their retries (follower, leader).
    pub bus_failures: u64,
    /// The follower's bus counters (retries, resyncs, late replies dropped, …).
    pub follower_bus: pfp_feetech::BusStats,
    /// Cycles whose follower read failed after its retries (held), and leader reads that
    /// did (the follower kept its goals).
    pub missed_reads: u64,
    pub missed_leader_reads: u64,
}

/// Episode progress as the source sees it. Sources without success detection (hardware)
/// report `success: None` and never end an episode by themselves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SourceStatus {
    /// Control steps taken in the current episode.
    pub episode_steps: u32,
    /// The episode is over (success, step limit, failure).
    pub episode_done: bool,
    /// Whether the task succeeded, where the source can tell.
    pub success: Option<bool>,
    /// Actions applied since the source was created (all episodes).
    pub actions_applied: u64,
}

/// A robot and its camera, real or simulated. Synchronous and object-safe; created and used on
/// the control thread only (so it need not be `Send`).
///
/// Units: radians and rad/s inside, in the simulator model's joint convention (on hardware the
/// driver's `JointMap` maps each joint, the gripper range end to range end); degrees only at
/// the LeRobot boundary ([`JointState::positions_deg`], the recorded data set) and LeRobot's
/// normalised units only for teleoperation goals ([`Source::apply_normalized`]).
pub trait Source {
    /// A short human-readable description ("simulator, domain train, seed 0").
    fn describe(&self) -> String;
    /// The camera's short name, as `--camera-map` names it (`overview`, `usb:0`, `pattern`).
    fn camera_name(&self) -> String {
        "camera".into()
    }
    /// Reads the current camera frame and joint state.
    fn observe(&mut self) -> anyhow::Result<Sample>;
    /// Sends one action (joint-goal deltas and gripper command).
    fn apply(&mut self, action: Action) -> anyhow::Result<SourceStatus>;
    /// The current status without acting.
    fn status(&self) -> SourceStatus;
    /// Joint positions as last read and the goals as last sent (no I/O).
    fn joints(&self) -> JointState;
    /// Starts a new episode (the simulator resets; hardware would move home or wait).
    fn new_episode(&mut self) -> anyhow::Result<()>;
    /// Halt: stop moving at once (hardware: hold or torque off, as configured). Used for the
    /// emergency stop, Stop, failures and shutdown; the next action resumes (torque on with
    /// goal = present first).
    fn halt(&mut self) -> anyhow::Result<()>;
    /// A handle that halts the arm from another thread (the safety thread: e-stop, watchdog);
    /// `None` for sources without hardware.
    fn halter(&self) -> Option<Arc<dyn Halter>> {
        None
    }
    /// Half of each arm joint's calibrated range as a model angle, radians (what LeRobot's
    /// range units, −100..100, are relative to), where the source knows it.
    fn arm_half_spans_rad(&self) -> Option<[f64; ARM_JOINTS]> {
        None
    }
    /// Releases the latch of a halt the safety thread made (the operator's Reset): until then
    /// the arm refuses goals and torque on.
    fn release_halt(&mut self) {}
    /// Motor telemetry and protection, where the source has motors.
    fn telemetry(&self) -> Option<TelemetryStatus> {
        None
    }
    /// Clears a motor-protection halt (Reset, after the operator checked the arm).
    fn clear_protection(&mut self) {}
    /// The leader arm's positions in LeRobot's normalised units, where the source has a
    /// leader (teleoperation); `None` otherwise.
    fn leader_goals(&mut self) -> Option<anyhow::Result<[f64; 6]>> {
        None
    }
    /// The operator takes the arm from the policy: a source with a leader makes the follower
    /// approach the leader's pose slowly before it follows.
    fn begin_takeover(&mut self) {}
    /// Sends absolute follower goals in LeRobot's normalised units (teleoperation).
    fn apply_normalized(&mut self, _goals: [f64; 6]) -> anyhow::Result<SourceStatus> {
        anyhow::bail!("this source has no arm to teleoperate")
    }
    /// Ports, motors and camera, for sources with hardware.
    fn connection(&self) -> Option<ConnectionStatus> {
        None
    }
    /// The frame period of a camera that captures on its own clock (hardware), whose frames
    /// the loop's ticks are placed between; `None` where frames are made on demand.
    fn camera_period(&self) -> Option<std::time::Duration> {
        None
    }
    /// The privileged oracle's action and state label, where the source has full state.
    fn privileged_action(&self) -> Option<(Action, SceneState)> {
        None
    }
}
