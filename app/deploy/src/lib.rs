//! The deployment loop, hardware-agnostic: a [`Source`] (the simulator, or a camera plus the
//! SO-101's servo bus) observed and driven by a policy at a fixed rate on its own thread, with
//! what it needs around it: opening and checking an arm, the joints' units, the camera pose,
//! recording, loading the policy.
//!
//! * [`LoopHandle::spawn`] opens the source and the policy on the `pfp-control` thread; the
//!   loop then ticks at [`LoopConfig::hz`], sleeping to each deadline, and never waits for a
//!   reader.
//! * Each tick publishes a [`Snapshot`] (frame, predicted and true state, action, joints,
//!   timing, counters); readers take the latest with [`LoopHandle::snapshot`].
//! * [`Command`]s go in through a bounded queue; the emergency stop also sets a flag that the
//!   loop checks right before every action, so no action is sent after it is seen.
//! * Frames older than [`LoopConfig::max_frame_age`] are never fed to the policy.

mod act;
pub mod act_options;
mod act_ort;
mod act_worker;
pub mod arm_check;
pub mod arms;
mod camera_config;
mod camera_pose;
mod commands;
mod config;
mod control;
mod controller;
pub mod engine;
mod episodes;
pub mod exit;
pub mod files;
mod handle;
mod hardware_arm;
mod hardware_config;
mod hardware_source;
pub mod joint_units;
pub mod paths;
mod pinhole;
pub mod policy;
mod recording;
mod shared;
mod sim_source;
mod snapshot;
mod source;
mod stats;
pub mod takeover;
mod timing;
mod writer;

#[cfg(test)]
mod act_tests;
#[cfg(test)]
mod fault_tests;
#[cfg(test)]
mod hardware_tests;
#[cfg(test)]
mod takeover_tests;
#[cfg(test)]
mod tests;

pub use act::ActController;
pub use camera_config::{CameraPoseFile, KnownPoint, PairsFile, load_known_points};
pub use camera_pose::{CameraFit, PointPair, PoseError, reproject, solve_camera};
pub use config::LoopConfig;
pub use handle::{LoopHandle, SourceChoice};
pub use hardware_config::{ArmConfig, HardwareConfig};
pub use hardware_source::HardwareSource;
pub use pfp_feetech::HaltMode;
pub use pinhole::PinholeCamera;
pub use recording::{INTERVENTION, RecordConfig, RecordingStatus};
pub use sim_source::{OVERVIEW_CAMERA, SimConfig, SimSource, overview_camera};
pub use snapshot::{ActStats, BusReport, Command, EpisodeReport, RunReport, RunState, Snapshot};
pub use source::{
    ConnectionStatus, Frame, Halter, JointState, Sample, Source, SourceStatus, TelemetryStatus,
};
pub use timing::Percentiles;
