//! Runs exported PFP ONNX models (from `pfp-onnx`) through ONNX Runtime, and exported ACT
//! graphs ([`OrtAct`]).
//!
//! This is the only crate that links ONNX Runtime. The shared library is loaded at run time
//! (`ort`'s `load-dynamic`) from a path the caller gives, once per process; see
//! [`default_library`] for where the set-up puts it.
//!
//! Sessions run with one intra-op thread by default and with the session option
//! `session.disable_quant_qdq = 1`, so the weight-only int8 models of `pfp_onnx::quantize` are
//! dequantized once at load instead of on every call.

mod act;
mod env;
mod error;
mod interface;
mod policy;

pub use act::OrtAct;
pub use env::{LIBRARY_RELATIVE, default_library};
pub use error::RuntimeError;
pub use interface::{ACTION, IMAGE, PROPRIO, STATE};
pub use policy::{IMAGE_BYTES, OrtPolicy, Output, RuntimeConfig};
