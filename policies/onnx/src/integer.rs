//! ONNX Runtime's integer kernels for a weight-only int8 model.
//!
//! [`quantize`](crate::quantize) stores int8 weights that a `DequantizeLinear` node turns
//! back into fp32, so ONNX Runtime runs fp32 kernels on them. [`integer_ops`] rewrites each
//! `Conv`, and each `Gemm` with at least `min_weights` weights, into standard ONNX integer
//! operators that ONNX Runtime's integer kernels (MLAS, dispatched per CPU) run:
//!
//! `DynamicQuantizeLinear(x)` → `ConvInteger` / `MatMulInteger` (`u8 × i8 → i32`) →
//! `Cast` → `· (x_scale · w_scale)` → `+ bias`.
//!
//! The activations are quantized per call, asymmetrically over the whole tensor (the
//! operator's rule), so results differ slightly from the weight-only model and from the
//! native engine (which quantizes per sample, from zero). The smaller layers keep their
//! weight-only form.

use std::collections::HashMap;

use crate::builder::{
    attr_int, decode, encode, node, tensor_f32, tensor_f32_values, tensor_i8, tensor_i8_values,
};
use crate::error::OnnxError;
use crate::pb::{NodeProto, TensorProto, data_type};

/// The metadata key that marks a file rewritten by [`integer_ops`].
pub const INTEGER_KEY: &str = "pfp.int8_ops";

/// `Gemm` layers with fewer weights than this keep their weight-only form (as in the native
/// engine, which runs them in fp32).
pub const MIN_INTEGER_WEIGHTS: usize = 65_536;

/// Name of the scalar int8 zero point shared by every rewritten layer.
const ZERO: &str = "int8_zero";

/// What a `DequantizeLinear` node of a weight reads.
struct Dequant {
    q: String,
    scale: String,
}

fn find<'a>(init: &'a [TensorProto], name: &str) -> Result<&'a TensorProto, OnnxError> {
    init.iter()
        .find(|t| t.name.as_deref() == Some(name))
        .ok_or_else(|| OnnxError::Tensor {
            name: name.into(),
            reason: "not an initializer".into(),
        })
}

/// Rewrites a weight-only int8 model (from [`crate::quantize`] at 8 bits) to integer
/// operators; see the module docs. Returns the new file and how many layers it rewrote.
pub fn integer_ops(int8: &[u8], min_weights: usize) -> Result<(Vec<u8>, usize), OnnxError> {
    let mut model = decode(int8)?;
    let Some(graph) = model.graph.as_mut() else {
        return Err(OnnxError::NotAModel("no graph".into()));
    };
    let dq: HashMap<String, Dequant> = graph
        .node
        .iter()
        .filter(|n| n.op_type.as_deref() == Some("DequantizeLinear"))
        .filter_map(|n| {
            Some((
                n.output.first()?.clone(),
                Dequant {
                    q: n.input.first()?.clone(),
                    scale: n.input.get(1)?.clone(),
                },
            ))
        })
        .collect();
    let mut nodes = Vec::with_capacity(graph.node.len() * 2);
    let mut extra: Vec<TensorProto> = vec![tensor_i8(ZERO, &[], &[0])];
    let mut rewritten = 0;
    for n in std::mem::take(&mut graph.node) {
        let op = n.op_type.clone().unwrap_or_default();
        let w = n.input.get(1).and_then(|w| dq.get(w));
        let (Some(w), true) = (w, op == "Conv" || op == "Gemm") else {
            nodes.push(n);
            continue;
        };
        let qt = find(&graph.initializer, &w.q)?;
        let count: i64 = qt.dims.iter().product();
        if op == "Gemm" && (count as usize) < min_weights {
            nodes.push(n);
            continue;
        }
        let scale = tensor_f32_values(find(&graph.initializer, &w.scale)?)?;
        let bias = match n.input.get(2) {
            Some(b) => Some(tensor_f32_values(find(&graph.initializer, b)?)?),
            None => None,
        };
        let y = n.output.first().cloned().unwrap_or_default();
        let x = n.input.first().cloned().unwrap_or_default();
        let c = scale.len() as i64;
        let (xq, xs, xz) = (format!("{y}_xq"), format!("{y}_xs"), format!("{y}_xz"));
        nodes.push(node(
            "DynamicQuantizeLinear",
            &[&x],
            &[&xq, &xs, &xz],
            vec![],
        ));
        let acc = format!("{y}_i32");
        let shape: Vec<i64> = if op == "Conv" {
            let attrs = n.attribute.clone();
            nodes.push(node("ConvInteger", &[&xq, &w.q, &xz, ZERO], &[&acc], attrs));
            vec![1, c, 1, 1]
        } else {
            // Gemm with transB = 1 holds W as [out, in]; MatMulInteger wants [in, out].
            let (out, fan_in) = (qt.dims[0] as usize, qt.dims[1] as usize);
            let q = tensor_i8_values(qt)?;
            let t: Vec<i8> = (0..fan_in * out)
                .map(|i| q[(i % out) * fan_in + i / out])
                .collect();
            let tn = format!("{}_t", w.q);
            extra.push(tensor_i8(&tn, &[fan_in as i64, out as i64], &t));
            nodes.push(node(
                "MatMulInteger",
                &[&xq, &tn, &xz, ZERO],
                &[&acc],
                vec![],
            ));
            vec![c]
        };
        let f = format!("{y}_f32");
        nodes.push(node(
            "Cast",
            &[&acc],
            &[&f],
            vec![attr_int("to", i64::from(data_type::FLOAT))],
        ));
        let ws = format!("{y}_wscale");
        extra.push(tensor_f32(&ws, &shape, &scale));
        let s = format!("{y}_scale");
        nodes.push(node("Mul", &[&xs, &ws], &[&s], vec![]));
        match bias {
            Some(b) => {
                let scaled = format!("{y}_scaled");
                nodes.push(node("Mul", &[&f, &s], &[&scaled], vec![]));
                let bn = format!("{y}_bias");
                extra.push(tensor_f32(&bn, &shape, &b));
                nodes.push(node("Add", &[&scaled, &bn], &[&y], vec![]));
            }
            None => nodes.push(node("Mul", &[&f, &s], &[&y], vec![])),
        }
        rewritten += 1;
    }
    // Drop the DequantizeLinear nodes (and weights) nothing reads any more.
    let used =
        |name: &str, nodes: &[NodeProto]| nodes.iter().any(|n| n.input.iter().any(|i| i == name));
    let dead: Vec<String> = nodes
        .iter()
        .filter(|n| n.op_type.as_deref() == Some("DequantizeLinear"))
        .filter_map(|n| n.output.first().cloned())
        .filter(|o| !used(o, &nodes) && !graph.output.iter().any(|v| v.name.as_deref() == Some(o)))
        .collect();
    nodes.retain(|n| !n.output.first().is_some_and(|o| dead.contains(o)));
    graph.node = nodes;
    graph.initializer.append(&mut extra);
    let nodes = &graph.node;
    graph
        .initializer
        .retain(|t| t.name.as_deref().is_some_and(|name| used(name, nodes)));
    model
        .metadata_props
        .push(crate::pb::StringStringEntryProto {
            key: Some(INTEGER_KEY.into()),
            value: Some(format!("{rewritten} layers on ConvInteger/MatMulInteger")),
        });
    Ok((encode(&model), rewritten))
}
