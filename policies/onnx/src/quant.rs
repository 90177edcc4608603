//! Post-training, weight-only, symmetric, per-output-channel quantization.
//!
//! Every float initializer of rank ≥ 2 that is the weight of a `Conv` (output channels on
//! axis 0), a `Gemm` (axis 0 with `transB = 1`, else 1) or a `MatMul` (the last axis) becomes
//! an int8 tensor `<name>_quantized`, a float scale per output channel `<name>_scale` and an
//! all-zero int8 zero point `<name>_zero_point`; a `DequantizeLinear` node rebuilds a float
//! tensor under the original name, so the rest of the graph is unchanged. Biases stay fp32.
//!
//! With `bits` < 8 the values are clamped to ±(2^(bits−1) − 1) but still stored in int8
//! containers: a 6- or 4-bit file is exactly as large as the 8-bit one; only the precision
//! differs.

use std::collections::HashMap;

use crate::builder::{
    attr_int, decode, encode, int_attribute, node, tensor_f32, tensor_f32_values, tensor_i8,
    tensor_i8_values,
};
use crate::error::OnnxError;
use crate::pb::{GraphProto, ModelProto, TensorProto, data_type};

/// `DequantizeLinear` with an `axis` attribute first appears in opset 13.
const MIN_OPSET: i64 = 13;

/// What [`quantize`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct QuantReport {
    pub bits: u8,
    /// Weight tensors replaced by int8 + scale + zero point.
    pub tensors: usize,
    pub bytes_before: usize,
    pub bytes_after: usize,
    /// Largest |dequantized − original| over every quantized weight.
    pub max_abs_error: f32,
}

/// The output-channel axis of each quantizable weight initializer, by name.
fn weight_axes(graph: &GraphProto) -> HashMap<String, usize> {
    let ranks: HashMap<&str, usize> = graph
        .initializer
        .iter()
        .filter(|t| t.data_type == Some(data_type::FLOAT) && t.dims.len() >= 2)
        .filter_map(|t| Some((t.name.as_deref()?, t.dims.len())))
        .collect();
    let mut axes = HashMap::new();
    for n in &graph.node {
        let Some(w) = n.input.get(1) else { continue };
        let Some(&rank) = ranks.get(w.as_str()) else {
            continue;
        };
        let axis = match n.op_type.as_deref() {
            Some("Conv") => 0,
            Some("Gemm") if int_attribute(n, "transB") == Some(1) => 0,
            Some("Gemm") => 1,
            Some("MatMul") => rank - 1,
            _ => continue,
        };
        axes.entry(w.clone()).or_insert(axis);
    }
    axes
}

/// Per-channel scales, quantized values and the largest reconstruction error.
fn quantize_tensor(w: &[f32], dims: &[i64], axis: usize, qmax: f32) -> (Vec<f32>, Vec<i8>, f32) {
    let channels = dims[axis] as usize;
    let inner: usize = dims[axis + 1..].iter().map(|&d| d as usize).product();
    let channel = |i: usize| (i / inner) % channels;
    let mut max_abs = vec![0.0f32; channels];
    for (i, v) in w.iter().enumerate() {
        let c = channel(i);
        max_abs[c] = max_abs[c].max(v.abs());
    }
    let scales: Vec<f32> = max_abs
        .iter()
        .map(|&m| if m > 0.0 { m / qmax } else { 1.0 })
        .collect();
    let mut err = 0.0f32;
    let q = w
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let s = scales[channel(i)];
            let q = (v / s).round().clamp(-qmax, qmax);
            err = err.max((q * s - v).abs());
            q as i8
        })
        .collect();
    (scales, q, err)
}

/// Quantizes the weights of an fp32 ONNX model to `bits` ∈ {8, 6, 4} (see the module docs).
pub fn quantize(onnx: &[u8], bits: u8) -> Result<(Vec<u8>, QuantReport), OnnxError> {
    if !matches!(bits, 8 | 6 | 4) {
        return Err(OnnxError::UnsupportedBits(bits));
    }
    let mut model = decode(onnx)?;
    let opset = default_opset(&model);
    if opset < MIN_OPSET {
        return Err(OnnxError::Opset {
            found: opset,
            needed: MIN_OPSET,
        });
    }
    let qmax = f32::from((1u8 << (bits - 1)) - 1);
    let Some(graph) = model.graph.as_mut() else {
        return Err(OnnxError::NotAModel("no graph".into()));
    };
    let axes = weight_axes(graph);
    let mut kept = Vec::with_capacity(graph.initializer.len());
    let mut dq_nodes = Vec::new();
    let mut max_abs_error = 0.0f32;
    for t in std::mem::take(&mut graph.initializer) {
        let name = t.name.clone().unwrap_or_default();
        let Some(&axis) = axes.get(&name) else {
            kept.push(t);
            continue;
        };
        let w = tensor_f32_values(&t)?;
        let (scales, q, err) = quantize_tensor(&w, &t.dims, axis, qmax);
        max_abs_error = max_abs_error.max(err);
        let channels = [scales.len() as i64];
        let (qn, sn, zn) = (
            format!("{name}_quantized"),
            format!("{name}_scale"),
            format!("{name}_zero_point"),
        );
        kept.push(tensor_i8(&qn, &t.dims, &q));
        kept.push(tensor_f32(&sn, &channels, &scales));
        kept.push(tensor_i8(&zn, &channels, &vec![0; scales.len()]));
        dq_nodes.push(node(
            "DequantizeLinear",
            &[&qn, &sn, &zn],
            &[&name],
            vec![attr_int("axis", axis as i64)],
        ));
    }
    graph.initializer = kept;
    let tensors = dq_nodes.len();
    dq_nodes.append(&mut graph.node);
    graph.node = dq_nodes;
    let out = encode(&model);
    let report = QuantReport {
        bits,
        tensors,
        bytes_before: onnx.len(),
        bytes_after: out.len(),
        max_abs_error,
    };
    tracing::info!(?report, "quantized weights");
    Ok((out, report))
}

/// The version of the default-domain (`""` or `ai.onnx`) opset, 0 when absent.
pub fn default_opset(model: &ModelProto) -> i64 {
    model
        .opset_import
        .iter()
        .find(|o| matches!(o.domain.as_deref(), None | Some("") | Some("ai.onnx")))
        .and_then(|o| o.version)
        .unwrap_or(0)
}

fn initializer<'g>(graph: &'g GraphProto, name: &str) -> Option<&'g TensorProto> {
    graph
        .initializer
        .iter()
        .find(|t| t.name.as_deref() == Some(name))
}

/// The float values of weight `name` as the model computes them: the initializer itself, or
/// `(q − zero_point) · scale` for a weight [`quantize`] replaced. `None` when there is no such
/// weight.
pub fn dequantized_weight(model: &ModelProto, name: &str) -> Result<Option<Vec<f32>>, OnnxError> {
    let Some(graph) = model.graph.as_ref() else {
        return Ok(None);
    };
    if let Some(t) = initializer(graph, name) {
        return tensor_f32_values(t).map(Some);
    }
    let Some(dq) = graph.node.iter().find(|n| {
        n.op_type.as_deref() == Some("DequantizeLinear") && n.output.iter().any(|o| o == name)
    }) else {
        return Ok(None);
    };
    let get = |i: usize| {
        dq.input
            .get(i)
            .and_then(|n| initializer(graph, n))
            .ok_or_else(|| OnnxError::Tensor {
                name: name.into(),
                reason: format!("DequantizeLinear input {i} is not an initializer"),
            })
    };
    let (qt, st, zt) = (get(0)?, get(1)?, get(2)?);
    let q = tensor_i8_values(qt)?;
    let s = tensor_f32_values(st)?;
    let z = tensor_i8_values(zt)?;
    let axis = int_attribute(dq, "axis").unwrap_or(1) as usize;
    let channels = s.len();
    let inner: usize = qt
        .dims
        .get(axis + 1..)
        .unwrap_or(&[])
        .iter()
        .map(|&d| d as usize)
        .product();
    if channels == 0 || z.len() != channels || inner == 0 {
        return Err(OnnxError::Tensor {
            name: name.into(),
            reason: "scale and zero point do not match the weight".into(),
        });
    }
    Ok(Some(
        q.iter()
            .enumerate()
            .map(|(i, &v)| {
                let c = (i / inner) % channels;
                (f32::from(v) - f32::from(z[c])) * s[c]
            })
            .collect(),
    ))
}
