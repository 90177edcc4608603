//! PFP training data on disk.
//!
//! A data set is a folder of episode files, `episode_NNNNNN.pfpep`, plus an optional
//! `dataset.json` describing how it was made. Each episode file is written whole to a
//! temporary name, synced and renamed into place, so a crash or Ctrl-C loses at most the
//! episode being recorded and every `.pfpep` file present is complete.
//!
//! Episode file, little-endian:
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `PFPEPIS1` |
//! | 4 | `steps` (u32, T) |
//! | 4 | flags (u32; bit 0: the episode succeeded, bit 1: DAgger data, bit 2: goals follow, bit 3: no state labels, bit 4: targets follow) |
//! | 8 | seed (u64) |
//! | 16 | domain name (UTF-8, zero padded) |
//! | T × 27 648 | images, `96 × 96 × 3` RGB bytes each, row-major, top row first |
//! | T × 11 × 4 | proprioception (f32): 5 joint positions, 5 velocities, gripper |
//! | T × 6 × 4 | oracle action (f32): 5 arm deltas (rad per step), gripper (1 closes) |
//! | T × 15 × 4 | privileged scene state (f32), see `pfp_api::SceneState`; NaN with flag bit 3 |
//! | T × 5 × 4 | only with flag bit 2: the arm's joint goals before the step (f32, rad) |
//! | T × 6 × 4 | only with flag bit 4: the six joint targets commanded after the step (f32, rad) |
//!
//! The goals are what the simulator commanded when the step began. They are not needed by
//! the PFP, whose actions are deltas, but an absolute-goal policy such as ACT learns
//! `goal + oracle delta`, and where the executed action was not the oracle's (noise
//! injection, DAgger rollouts) the goal cannot be rebuilt from the labels. Files without
//! them (written before they were recorded) read as before.
//!
//! An episode imported from a recording of a real desk (a LeRobot data set) has no scene-state
//! labels (bit 3): trainers leave the state loss out for its steps. It keeps the recorded
//! targets (bit 4), which an absolute-goal policy learns as they are, where the oracle's goal
//! is rebuilt from the held goal and the delta.
//!
//! Images are read one sample at a time with positioned reads on the files kept open, so
//! training streams the data set through the page cache instead of holding it in memory;
//! the small vectors are loaded at open. [`Dataset::will_read`] asks the kernel to fetch an
//! image ahead of its read.

mod dataset;
mod episode;
mod error;

pub use dataset::{Dataset, EpisodeInfo, Sample, episode_files, next_episode_index};
pub use episode::{
    ACTION_DIM, Episode, EpisodeHeader, GOAL_DIM, HEADER_BYTES, MAGIC, Step, TARGET_DIM, file_name,
};
pub use error::DatasetError;
