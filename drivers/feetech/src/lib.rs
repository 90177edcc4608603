//! Feetech STS3215 servo bus driver and the SO-101 arm built on it (docs in progress).

pub mod bus;
pub mod error;
pub mod protocol;
pub mod registers;
pub mod transport;

pub use bus::{Bus, BusConfig, BusStats};
pub use error::{Error, Result};
pub use transport::{SerialTransport, Transport};
