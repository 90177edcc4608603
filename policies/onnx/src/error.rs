//! The error type of this crate.

/// Errors of decoding, inspecting and quantizing ONNX models.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OnnxError {
    /// The bytes are not a protobuf message of the ONNX model schema.
    #[error("not an ONNX model: {0}")]
    Decode(#[from] prost::DecodeError),
    /// The bytes decode but do not describe a usable model.
    #[error("not an ONNX model: {0}")]
    NotAModel(String),
    /// Only 8, 6 and 4 bits are supported.
    #[error("unsupported quantization bit count {0} (expected 8, 6 or 4)")]
    UnsupportedBits(u8),
    /// The default-domain opset is too old for an operator this crate writes.
    #[error("opset {found} is too old: {needed} or newer is needed")]
    Opset { found: i64, needed: i64 },
    /// A tensor's data cannot be read as the type or shape it claims.
    #[error("tensor `{name}`: {reason}")]
    Tensor { name: String, reason: String },
    /// A path from the image to the action avoids the scene-state bottleneck.
    #[error("visual bypass: {0}")]
    Bypass(String),
    /// The network to export lacks something the graph needs.
    #[error("cannot export: {0}")]
    Invalid(String),
}
