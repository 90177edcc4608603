//! Command-line flags shared by the commands that open a deployment source: recording and
//! the hardware (camera, follower, leader).

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context as _;
use pfp_camera::CameraSpec;
use pfp_feetech::ArmRole;
use pfp_feetech::teleop::LeaderCheck;
use pfp_lerobot::VideoCodec;

use pfp_deploy::arms::calibration_file;
use pfp_deploy::{ArmConfig, CameraPoseFile, HardwareConfig, RecordConfig};

/// Recording a LeRobot v3.0 data set.
#[derive(Debug, clap::Args)]
pub struct RecordArgs {
    /// Record every episode into this LeRobot v3.0 data set folder.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Task text stored with the recorded episodes.
    #[arg(
        long,
        default_value = "pick the cube and place it on the target",
        requires = "record"
    )]
    task: String,
    /// Append to the data set in the --record folder instead of starting a new one.
    #[arg(long, requires = "record")]
    resume: bool,
    /// Video codec: h264 (cheap to encode live) or av1 (LeRobot's default, smaller files).
    #[arg(long, default_value = "h264", requires = "record")]
    vcodec: String,
    /// Recorded frames per second (default: the control rate; it must divide it).
    #[arg(long, requires = "record")]
    record_fps: Option<f64>,
    /// Also record the motors' telemetry (`observation.temperature`, `.effort`, `.current`,
    /// `.voltage`; the real arm only).
    #[arg(long, requires = "record")]
    record_telemetry: bool,
}

impl RecordArgs {
    pub fn config(&self, hz: f64) -> anyhow::Result<Option<RecordConfig>> {
        let Some(root) = &self.record else {
            return Ok(None);
        };
        let fps = self.record_fps.unwrap_or(hz);
        let every = hz / fps;
        anyhow::ensure!(
            fps > 0.0 && every >= 1.0 && (every - every.round()).abs() < 1e-9,
            "--record-fps {fps} must divide the control rate {hz} Hz"
        );
        Ok(Some(RecordConfig {
            task: self.task.clone(),
            resume: self.resume,
            codec: VideoCodec::parse(&self.vcodec)?,
            every: every.round() as u32,
            telemetry: self.record_telemetry,
            ..RecordConfig::new(root.clone())
        }))
    }
}

/// The real arm and camera.
#[derive(Debug, clap::Args)]
pub struct HardwareArgs {
    /// Camera: `usb:N[:WxH][@FPS]` (a USB camera), `pattern[:WxH][@FPS]` (synthetic) or
    /// `images:DIR[@FPS]` (a PNG sequence).
    #[arg(long, default_value = "pattern")]
    camera: String,
    /// Serial port of the follower arm.
    #[arg(long)]
    pub follower: Option<String>,
    /// Follower calibration (LeRobot JSON). Default: LeRobot's place for `so101_follower/follower`.
    #[arg(long)]
    calibration: Option<PathBuf>,
    /// Serial port of the leader arm (teleoperation with `--policy leader`).
    #[arg(long)]
    leader: Option<String>,
    /// Leader calibration (LeRobot JSON). Default: LeRobot's place for `so101_leader/leader`.
    #[arg(long)]
    leader_calibration: Option<PathBuf>,
    #[command(flatten)]
    pub protection: super::protection_args::ProtectionArgs,
    #[command(flatten)]
    pub confirm: super::protection_args::ConfirmArgs,
    /// Teleoperation: refuse to start when leader and follower disagree by more than
    /// --max-mismatch-deg (instead of moving the follower there slowly).
    #[arg(long)]
    strict: bool,
    /// Teleoperation: the largest leader/follower difference at the start, degrees.
    #[arg(long, default_value_t = LeaderCheck::default().max_mismatch_deg)]
    max_mismatch_deg: f64,
    #[command(flatten)]
    speed: super::speed_args::SpeedArgs,
    /// The reply window's slack over wire time, ms (the USB adapter's latency); by default
    /// measured at connect from ping round trips.
    #[arg(long)]
    latency_ms: Option<u64>,
    /// The camera pose file of the calibration tool (draws the overlay on the real camera).
    #[arg(long)]
    camera_pose: Option<PathBuf>,
    /// Seconds per episode on hardware (it cannot tell when the task is done).
    #[arg(long, default_value_t = 60.0)]
    episode_time: f64,
    /// Seconds between episodes to reset the scene (the loop keeps acting, nothing is recorded).
    #[arg(long, default_value_t = 10.0)]
    reset_time: f64,
}

fn seconds(flag: &str, s: f64) -> anyhow::Result<Duration> {
    Duration::try_from_secs_f64(s).with_context(|| format!("{flag} must be ≥ 0 seconds, not {s}"))
}

impl HardwareArgs {
    pub fn episode_time(&self) -> anyhow::Result<Duration> {
        let d = seconds("--episode-time", self.episode_time)?;
        anyhow::ensure!(!d.is_zero(), "--episode-time must be positive");
        Ok(d)
    }

    pub fn reset_time(&self) -> anyhow::Result<Duration> {
        seconds("--reset-time", self.reset_time)
    }

    pub fn config(&self) -> anyhow::Result<HardwareConfig> {
        let port = self
            .follower
            .clone()
            .context("--follower PORT is required")?;
        let calibration = calibration_file(self.calibration.as_deref(), ArmRole::Follower)?;
        let leader = match &self.leader {
            Some(port) => Some(ArmConfig {
                port: port.clone(),
                calibration: calibration_file(self.leader_calibration.as_deref(), ArmRole::Leader)?,
                latency_ms: self.latency_ms,
            }),
            None => None,
        };
        let halt = self.protection.halt_mode()?;
        anyhow::ensure!(
            self.max_mismatch_deg > 0.0,
            "--max-mismatch-deg must be positive"
        );
        let thresholds = self.protection.thresholds()?;
        Ok(HardwareConfig {
            camera: CameraSpec::parse(&self.camera)?,
            follower: ArmConfig {
                port,
                calibration,
                latency_ms: self.latency_ms,
            },
            leader,
            halt,
            limits: self.speed.limits()?,
            thresholds,
            telemetry: !self.protection.no_telemetry,
            leader_check: LeaderCheck {
                max_mismatch_deg: self.max_mismatch_deg,
                strict: self.strict,
                ..LeaderCheck::default()
            },
            eeprom_writes: self.confirm.eeprom_writes(),
            camera_model: match &self.camera_pose {
                Some(p) => Some(CameraPoseFile::load(p)?.camera()),
                None => None,
            },
        })
    }
}
