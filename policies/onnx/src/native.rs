//! Reading a weight-only quantized ONNX file (as [`crate::quantize`] writes it) into
//! `pfp-net`'s integer network, so the same standard file runs either in ONNX Runtime or on
//! the int8 kernels of [`pfp_net::QuantNet`].

use pfp_net::spec::{CONV1, CONV2, CONV3, L_CONV1, L_CONV2, L_CONV3};
use pfp_net::{QuantLayer, QuantNet};

use crate::builder::{decode, tensor_f32_values, tensor_i8_values};
use crate::error::OnnxError;
use crate::export::{arch, conv_layout, normalizer};
use crate::pb::{GraphProto, TensorProto};

fn initializer<'g>(graph: &'g GraphProto, name: &str) -> Result<&'g TensorProto, OnnxError> {
    graph
        .initializer
        .iter()
        .find(|t| t.name.as_deref() == Some(name))
        .ok_or_else(|| {
            OnnxError::NotAModel(format!(
                "no initializer `{name}`: the native int8 engine needs a quantized model \
                 (`pfp quantize --bits 8`)"
            ))
        })
}

/// The integer network of a quantized ONNX model's bytes: its architecture and normaliser
/// from the metadata, each layer's int8 weights and scales (symmetric: every zero point must
/// be 0) and fp32 biases.
pub fn quant_net(bytes: &[u8]) -> Result<QuantNet, OnnxError> {
    let model = decode(bytes)?;
    let arch = arch(&model)?;
    let norm = normalizer(&model)?;
    let graph = model
        .graph
        .as_ref()
        .ok_or_else(|| OnnxError::NotAModel("no graph".into()))?;
    let mut layers = Vec::with_capacity(arch.layers().len());
    for (l, spec) in arch.layers().iter().enumerate() {
        if spec.weights() == 0 {
            layers.push(QuantLayer {
                q: Vec::new(),
                scale: Vec::new(),
                bias: Vec::new(),
            });
            continue;
        }
        let w = format!("{}.weight", spec.name);
        let q = tensor_i8_values(initializer(graph, &format!("{w}_quantized"))?)?;
        let scale = tensor_f32_values(initializer(graph, &format!("{w}_scale"))?)?;
        let zero = tensor_i8_values(initializer(graph, &format!("{w}_zero_point"))?)?;
        if zero.iter().any(|&z| z != 0) {
            return Err(OnnxError::Tensor {
                name: format!("{w}_zero_point"),
                reason: "the native int8 engine takes symmetric weights only".into(),
            });
        }
        let bias = tensor_f32_values(initializer(graph, &format!("{}.bias", spec.name))?)?;
        let conv = match l {
            L_CONV1 => Some(CONV1),
            L_CONV2 => Some(CONV2),
            L_CONV3 => Some(CONV3),
            _ => None,
        };
        let q = match conv {
            Some(c) if q.len() == spec.weights() => conv_layout(&q, &c, false),
            _ => q,
        };
        layers.push(QuantLayer { q, scale, bias });
    }
    QuantNet::new(arch, norm, layers).map_err(|e| OnnxError::NotAModel(e.to_string()))
}
