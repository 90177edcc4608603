//! ONNX export of the PFP network, post-training weight quantization and graph inspection.
//!
//! This crate knows the ONNX file format but not ONNX Runtime: it writes and reads
//! `ModelProto` bytes through hand-declared protobuf messages ([`pb`]) and never links a
//! runtime. Running the files is `pfp-runtime`'s job.
//!
//! * [`export`] writes the fp32 graph of a [`pfp_net::Model`] (inputs `image`, `proprio`;
//!   outputs `action`, `state`; the head's raw output is the tensor `state_raw`).
//! * [`export_act`] writes the fp32 graph of an ACT checkpoint ([`pfp_act::ActNet`]).
//! * [`quantize`] turns it into a weight-only int8 model (8, 6 or 4 bits of precision).
//! * [`integer_ops`] rewrites a quantized file's convolutions and large layers to ONNX's
//!   integer operators, so that ONNX Runtime runs its integer kernels on them.
//! * [`quant_net`] reads a quantized file into `pfp-net`'s integer network (the native int8
//!   engine).
//! * [`graph::Dependencies`] answers which tensors a tensor depends on, which is how the
//!   tests prove there is no visual bypass around the scene-state bottleneck.

mod act;
pub mod builder;
mod error;
mod export;
pub mod graph;
mod import;
mod integer;
mod native;
pub mod pb;
mod quant;

pub use act::{ACT_ACTIONS, ACT_KEY, export_act};
pub use builder::{decode, encode, metadata, tensor_f32_values, tensor_i8_values};
pub use error::OnnxError;
pub use export::{ACTION, FEATURE, STATE};
pub use export::{ARCH_KEY, arch};
pub use export::{
    CONTROLLER_INPUT, IMAGE, INFO_KEY, IR_VERSION, NORMALIZER_KEY, OPSET, PRODUCER, PROPRIO,
    STATE_RAW, export, export_proto, normalizer,
};
pub use import::import;
pub use integer::{INTEGER_KEY, MIN_INTEGER_WEIGHTS, integer_ops};
pub use native::quant_net;
pub use quant::{QuantReport, dequantized_weight, quantize};
