//! The integration tests of `pfp-act-train`, one module per area, built as one test binary.

mod lerobot_loss;
mod train;
