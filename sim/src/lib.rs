//! The hardened SO-101 pick-and-place benchmark on MuJoCo, and its privileged scripted oracle.
//!
//! * [`Env`]: `reset(seed, domain)`, `step(action)`, observations (96×96 RGB from the fixed
//!   overview camera + 11-D proprioception) and the privileged 15-D scene state.
//! * [`Domain`]: the `train` and held-out `target` simulators of `assets/domains.toml`, and the
//!   `real` stand-in for a real camera and desk ([`Realism`], measurement only).
//! * [`Oracle`]: a reactive scripted teacher with full state, returning action and state label.
//! * [`meshes`]: deterministic decimation of the official meshes, run once at set-up.
//!
//! This is the one crate that wraps MuJoCo's C API; its few `unsafe` blocks (model edits
//! between episodes) carry `// SAFETY:` comments.
#![allow(unsafe_code)]

mod camera_effects;
mod domain;
mod env;
mod error;
mod ids;
mod ik;
mod jaws;
mod knobs;
pub mod meshes;
mod oracle;
mod paths;
mod realism;
mod rng;
mod task;

pub use camera_effects::CameraEffects;
pub use domain::{CameraKnobs, Domain, DomainSet, is_domain_file};
pub use env::{Env, EpisodeStatus, GraspPose};
pub use error::SimError;
pub use oracle::{NominalProbe, Oracle, OraclePhase, reach};
pub use paths::SimPaths;
pub use realism::Realism;
pub use task::{CONTROL_HZ, SUBSTEPS, Task};
