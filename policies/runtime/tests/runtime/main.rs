//! The integration tests of `pfp-runtime`, one module per area, built as one test binary.

mod common;

mod act_onnx;
mod blind;
mod errors;
mod parity;
mod quantized;
