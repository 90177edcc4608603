//! The integration tests of `pfp-act`, one module per area, built as one test binary.

mod checkpoint;
mod reference;
