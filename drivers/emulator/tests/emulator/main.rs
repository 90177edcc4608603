//! The integration tests of `pfp-servo-emulator`, one module per area, built as one test binary.

mod common;

mod driver_over_pty;
mod faults_over_pty;
mod first_run_over_pty;
mod safety_over_pty;
mod teleop_over_pty;
