//! The integration tests of `pfp-onnx`, one module per area, built as one test binary.

mod common;

mod graph;
mod quant;
