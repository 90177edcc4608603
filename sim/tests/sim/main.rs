//! The integration tests of `pfp-sim`, one module per area, built as one test binary.

mod common;

mod domains;
mod episodes;
mod grasp;
mod history;
mod meshes;
mod observation;
