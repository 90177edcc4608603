//! What the control loop publishes (the latest [`Snapshot`], the final [`RunReport`]) and
//! what it takes ([`Command`]).

use pfp_api::{Action, SceneState};

use pfp_lerobot::EpisodeSummary;

use super::PinholeCamera;
use super::recording::RecordingStatus;
use super::source::{ConnectionStatus, Frame, JointState, TelemetryStatus};
use super::takeover::{Driver, Handover};
use super::timing::Percentiles;

/// Commands into the loop. The emergency stop also has its own flag (see
/// [`super::LoopHandle::emergency_stop`]) so that it is never queued behind others.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// Run the policy (a new episode if the last one was stopped part-way).
    Start,
    /// Hold: no actions, the episode is kept.
    Pause,
    /// End the episode; the next start begins a new one.
    Stop,
    /// New episode, clears an emergency stop, stays stopped. A motor-protection halt stays:
    /// it has its own command.
    Reset,
    /// Clears a motor-protection halt once the operator has checked the motor it names.
    ClearProtection,
    /// Stop sending actions at once; only a reset clears it.
    EmergencyStop,
    /// End the episode now (recorded: commit it) and start the next one.
    EndEpisode,
    /// Throw the episode in progress away (not recorded) and start it again.
    Rerecord,
    /// The operator takes the arm from the policy (a takeover is configured; see
    /// [`super::takeover`]).
    TakeOver,
    /// The operator gives the arm back to the policy.
    HandBack,
}

/// Where the loop stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub enum RunState {
    /// Observing, not acting.
    #[default]
    Stopped,
    /// Observing and acting.
    Running,
    /// Acting suspended, episode kept.
    Paused,
    /// Emergency stop engaged: nothing is sent until a reset.
    EmergencyStopped,
    /// The requested number of episodes is done.
    Finished,
}

impl RunState {
    pub fn label(self) -> &'static str {
        match self {
            Self::Stopped => "stopped",
            Self::Running => "running",
            Self::Paused => "paused",
            Self::EmergencyStopped => "EMERGENCY STOP",
            Self::Finished => "finished",
        }
    }
}

/// One finished episode.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EpisodeReport {
    /// 0-based index of the episode in this run.
    pub index: u64,
    /// Source description at the episode's start (in sim: domain and seed).
    pub source: String,
    /// `None` where the source cannot tell.
    pub success: Option<bool>,
    pub steps: u32,
    /// Mean predicted-to-true cube distance over the episode (where both are known), mm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cube_error_mm: Option<f64>,
    /// Joint read time minus frame capture time over the recorded ticks, mean and largest
    /// magnitude, ms.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skew_mean_ms: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skew_max_ms: Option<f64>,
    /// Times the operator took over, and the steps the operator drove.
    pub takeovers: u32,
    pub operator_steps: u32,
}

/// The latest state of the loop, published once per control tick. Cheap to clone: the frame
/// is shared.
#[derive(Debug, Clone, Default)]
pub struct Snapshot {
    /// Control ticks since the loop started.
    pub tick: u64,
    pub state: RunState,
    pub source: String,
    pub frame: Option<Frame>,
    pub camera: Option<PinholeCamera>,
    /// What the policy believes about the scene (the oracle: its privileged label).
    pub predicted: Option<SceneState>,
    /// The true scene state (simulator only).
    pub truth: Option<SceneState>,
    /// The last action sent.
    pub action: Option<Action>,
    pub joints: JointState,
    /// Last inference time and its rolling median / 99th percentile, milliseconds.
    pub inference_ms: Option<f64>,
    pub inference_window_ms: Option<Percentiles>,
    /// Achieved tick rate over the last ticks, Hz.
    pub achieved_hz: Option<f64>,
    /// Rolling 99th percentile of |tick period − nominal period|, milliseconds.
    pub jitter_p99_ms: Option<f64>,
    /// Ticks whose work ran past the next deadline.
    pub missed_deadlines: u64,
    /// Ticks skipped because their time had passed (the loop ran more than a period late).
    pub skipped_ticks: u64,
    /// Cycles whose arm read failed after its retries: the last goals held.
    pub missed_cycles: u64,
    /// Frames older than the maximum age, not fed to the policy.
    pub stale_frames: u64,
    pub episode_steps: u32,
    pub episodes_done: u64,
    pub successes: u64,
    pub last_episode: Option<EpisodeReport>,
    /// Actions the source has applied since it was created.
    pub actions_applied: u64,
    /// `actions_applied` when the emergency stop took effect.
    pub estop_actions: Option<u64>,
    /// The last error, with what to do about it.
    pub error: Option<String>,
    /// The data set being recorded, if any.
    pub recording: Option<RecordingStatus>,
    /// Between episodes: the scene is being reset (not recorded).
    pub resetting: bool,
    /// Ports, motors and camera of a hardware source.
    pub connection: Option<ConnectionStatus>,
    /// Motor telemetry and protection of a hardware source.
    pub telemetry: Option<TelemetryStatus>,
    /// Times the watchdog halted the arm because the loop stalled.
    pub watchdog_trips: u64,
    /// Ticks the loop held (acted on nothing) while an episode was committed.
    pub held_ticks: u64,
    /// Ticks of the reset windows between episodes, when no policy output reaches the arm.
    pub reset_ticks: u64,
    /// Joint read time minus frame capture time of the last sample, ms.
    pub skew_ms: Option<f64>,
    /// Whether the operator can take over (a takeover is configured), and who drives.
    pub takeover: bool,
    pub driver: Driver,
    /// Takeovers in the current episode.
    pub takeovers: u32,
}

impl Snapshot {
    /// Predicted-to-true cube and target distances, mm (where both are known).
    pub fn perception_error_mm(&self) -> Option<(f64, f64)> {
        let (p, t) = (self.predicted?, self.truth?);
        Some((
            distance_mm(p.cube_pos(), t.cube_pos()),
            distance_mm(p.target_pos(), t.target_pos()),
        ))
    }
}

pub(crate) fn distance_mm(a: [f32; 3], b: [f32; 3]) -> f64 {
    let d2: f32 = (0..3).map(|i| (a[i] - b[i]).powi(2)).sum();
    f64::from(d2.sqrt()) * 1000.0
}

/// What an ACT checkpoint's inference did over a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct ActStats {
    /// Chunks were predicted on the `pfp-act` worker thread (else on the control thread).
    pub on_worker: bool,
    pub chunks: u64,
    /// Mean time of one chunk, milliseconds.
    pub chunk_ms_mean: f64,
    /// Steps the arm held because no chunk covered them yet (the worker's first chunk of each
    /// episode, or chunks slower than the queue).
    pub held_steps: u64,
}

/// What the follower's bus went through over a run: the driver's counters and the reads that
/// failed after their retries.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct BusReport {
    #[serde(flatten)]
    pub follower: pfp_feetech::BusStats,
    /// Follower reads (held cycles) and leader reads that failed after their retries.
    pub missed_reads: u64,
    pub missed_leader_reads: u64,
}

impl BusReport {
    pub fn of(c: &ConnectionStatus) -> Self {
        Self {
            follower: c.follower_bus,
            missed_reads: c.missed_reads,
            missed_leader_reads: c.missed_leader_reads,
        }
    }
}

/// Summary of a whole run, returned when the loop is shut down.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct RunReport {
    pub episodes: Vec<EpisodeReport>,
    pub ticks: u64,
    pub actions_applied: u64,
    pub wall_s: f64,
    pub nominal_hz: f64,
    /// Ticks per second over the run.
    pub achieved_hz: f64,
    /// Tick period statistics, milliseconds.
    pub period_ms: Option<Percentiles>,
    /// |period − nominal| statistics, milliseconds.
    pub jitter_ms: Option<Percentiles>,
    /// Inference time statistics over all acting ticks, milliseconds.
    pub inference_ms: Option<Percentiles>,
    pub missed_deadlines: u64,
    /// Ticks skipped because their time had passed, never queued.
    pub skipped_ticks: u64,
    /// Cycles whose arm read failed after its retries (the last goals held).
    pub missed_cycles: u64,
    /// Recorded frames repeated for skipped ticks (frame *i* stays at *i* / fps).
    pub repeated_frames: u64,
    /// The follower's bus over the run, where the source has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bus: Option<BusReport>,
    pub stale_frames: u64,
    pub watchdog_trips: u64,
    /// Ticks held while an episode was committed on the writer thread.
    pub held_ticks: u64,
    /// Recorded frames left out because the video encoders were behind.
    pub dropped_frames: u64,
    /// Episodes committed to the data set in this run.
    pub recorded: Vec<EpisodeSummary>,
    /// The error that stopped the loop, if any.
    pub error: Option<String>,
    /// The last halt (at shutdown) failed: torque may still be on.
    pub halt_failed: bool,
    /// An ACT checkpoint's chunks, where the policy is one.
    pub act: Option<ActStats>,
    /// Every handover between the policy and the operator, with its largest step.
    pub handovers: Vec<Handover>,
}
