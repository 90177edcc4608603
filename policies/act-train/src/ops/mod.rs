//! The tape's operations, each a forward method on [`crate::Tape`] and its backward pass.

pub mod attention;
pub mod conv;
pub mod dense;
pub mod seq;

#[cfg(test)]
mod gradcheck;
