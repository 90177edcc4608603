//! PFP Studio application crate: the command-line interface, the deployment loop and the
//! desktop GUI.
//! It is the only crate that knows about user interaction; the libraries below it never print.

pub mod act_dagger;
pub mod act_eval;
pub mod act_options;
pub mod adapt;
pub mod arm_check;
pub mod arms;
pub mod batched;
pub mod cli;
pub mod dagger;
pub mod deploy;
pub mod desk;
pub mod desk_cube;
pub mod eval_journal;
pub mod files;
pub mod gui;
pub mod image;
pub mod joint_units;
pub mod parallel;
pub mod paths;
pub mod progress;
pub mod record;
pub mod review;
pub mod rollout;
pub mod sim_replay;
pub mod stats;
pub mod steps;
pub mod study;

/// Sets up the `tracing` subscriber once, from `RUST_LOG` (default: warnings only).
pub fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .init();
}
