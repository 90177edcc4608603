//! End-to-end tests of the `pfp` binary, one module per area: each runs the real binary on
//! the simulator, the emulated servo bus or recorded data sets.

#[path = "../common/arms.rs"]
mod arms;
#[path = "../common/dataset.rs"]
mod dataset;
#[path = "../common/pfp.rs"]
mod run_pfp;

mod act;
mod bus;
mod policy;
mod readme;
mod record;
mod recorded;
mod run;
mod sim;
mod takeover;
mod trim;
