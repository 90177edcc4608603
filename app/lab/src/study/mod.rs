//! The study of the seed's Tables 1–3 on the hardened benchmark: the plan of rows
//! ([`plan`]); the resumable runner that makes and evaluates each row's model with this
//! binary's own subcommands ([`runner`]), with each row's journal of the commands it ran
//! ([`journal`]) and the long rows' finished steps kept beside the results ([`carry`]); and
//! the record, report ([`report`]) and figures ([`figures`]).

pub mod carry;
pub mod figures;
mod format;
pub mod journal;
pub mod overlay_grid;
pub mod plan;
pub mod report;
pub mod row_steps;
pub mod runner;
