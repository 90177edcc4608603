//! The lab: everything that runs policies in the simulator to measure or improve them, and
//! the long pipelines built on that. Evaluation ([`rollout`], with its [`tally`] and the
//! lockstep batches), demonstrations ([`record`]) and DAgger ([`dagger`], [`act_dagger`]),
//! adaptation to a desk ([`desk`], [`adapt`]) and to recordings made on one
//! ([`adapt_demos`]), replays of recorded episodes ([`sim_replay`], [`review`]), recorded sets
//! as training data ([`import`]), the study, and the journals that let long runs resume.

pub mod act_dagger;
pub mod act_eval;
pub mod adapt;
pub mod adapt_demos;
mod batched;
pub mod dagger;
pub mod desk;
pub mod desk_cube;
pub mod eval_journal;
pub mod image;
pub mod import;
pub mod parallel;
pub mod progress;
pub mod record;
pub mod review;
mod review_frames;
pub mod rollout;
pub mod sim_replay;
pub mod stats;
pub mod steps;
pub mod study;
pub mod tally;
