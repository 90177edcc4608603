//! Small constructors and readers for the [`pb`](crate::pb) messages: tensors, attributes,
//! nodes, value infos, a graph builder, and model encoding/decoding.

use prost::Message as _;

use crate::error::OnnxError;
use crate::pb::tensor_shape_proto::{Dimension, dimension};
use crate::pb::type_proto::{self, Value};
use crate::pb::{
    AttributeProto, GraphProto, ModelProto, NodeProto, TensorProto, TensorShapeProto, TypeProto,
    ValueInfoProto, attribute_type, data_type,
};

/// One dimension of a graph input or output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dim {
    Fixed(i64),
    Symbolic(&'static str),
}

/// Serialises a model to bytes.
pub fn encode(model: &ModelProto) -> Vec<u8> {
    model.encode_to_vec()
}

/// Parses ONNX bytes and checks that they describe a model with a graph and an IR version.
pub fn decode(bytes: &[u8]) -> Result<ModelProto, OnnxError> {
    let model = ModelProto::decode(bytes)?;
    if model.ir_version.unwrap_or(0) <= 0 {
        return Err(OnnxError::NotAModel("no IR version".into()));
    }
    match &model.graph {
        Some(g) if !g.node.is_empty() => Ok(model),
        _ => Err(OnnxError::NotAModel("no graph or an empty graph".into())),
    }
}

/// The value of a `metadata_props` entry.
pub fn metadata<'m>(model: &'m ModelProto, key: &str) -> Option<&'m str> {
    model
        .metadata_props
        .iter()
        .find(|e| e.key.as_deref() == Some(key))
        .and_then(|e| e.value.as_deref())
}

fn tensor(name: &str, dims: &[i64], ty: i32, raw: Vec<u8>) -> TensorProto {
    TensorProto {
        dims: dims.to_vec(),
        data_type: Some(ty),
        name: Some(name.to_string()),
        raw_data: Some(raw),
        ..Default::default()
    }
}

/// A float tensor, stored little-endian in `raw_data`.
pub fn tensor_f32(name: &str, dims: &[i64], data: &[f32]) -> TensorProto {
    let raw = data.iter().flat_map(|v| v.to_le_bytes()).collect();
    tensor(name, dims, data_type::FLOAT, raw)
}

/// An int8 tensor in `raw_data`.
pub fn tensor_i8(name: &str, dims: &[i64], data: &[i8]) -> TensorProto {
    let raw = data.iter().flat_map(|v| v.to_le_bytes()).collect();
    tensor(name, dims, data_type::INT8, raw)
}

/// An int64 tensor, stored little-endian in `raw_data`.
pub fn tensor_i64(name: &str, dims: &[i64], data: &[i64]) -> TensorProto {
    let raw = data.iter().flat_map(|v| v.to_le_bytes()).collect();
    tensor(name, dims, data_type::INT64, raw)
}

fn tensor_err(t: &TensorProto, reason: &str) -> OnnxError {
    OnnxError::Tensor {
        name: t.name.clone().unwrap_or_default(),
        reason: reason.to_string(),
    }
}

/// Element count the dimensions promise (`None` on a negative dimension or overflow).
pub fn element_count(dims: &[i64]) -> Option<usize> {
    dims.iter().try_fold(1usize, |n, &d| {
        usize::try_from(d).ok().and_then(|d| n.checked_mul(d))
    })
}

/// The values of a float tensor (from `raw_data` or `float_data`).
pub fn tensor_f32_values(t: &TensorProto) -> Result<Vec<f32>, OnnxError> {
    if t.data_type != Some(data_type::FLOAT) {
        return Err(tensor_err(t, "not a float tensor"));
    }
    let n = element_count(&t.dims).ok_or_else(|| tensor_err(t, "bad dimensions"))?;
    let values: Vec<f32> = match &t.raw_data {
        Some(raw) => raw
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect(),
        None => t.float_data.clone(),
    };
    if values.len() != n {
        return Err(tensor_err(t, "data length does not match the dimensions"));
    }
    Ok(values)
}

/// The values of an int8 tensor (from `raw_data` or `int32_data`).
pub fn tensor_i8_values(t: &TensorProto) -> Result<Vec<i8>, OnnxError> {
    if t.data_type != Some(data_type::INT8) {
        return Err(tensor_err(t, "not an int8 tensor"));
    }
    let n = element_count(&t.dims).ok_or_else(|| tensor_err(t, "bad dimensions"))?;
    let values: Vec<i8> = match &t.raw_data {
        Some(raw) => raw.iter().map(|&b| i8::from_le_bytes([b])).collect(),
        None => t
            .int32_data
            .iter()
            .map(|&v| i8::try_from(v).map_err(|_| tensor_err(t, "value out of int8 range")))
            .collect::<Result<_, _>>()?,
    };
    if values.len() != n {
        return Err(tensor_err(t, "data length does not match the dimensions"));
    }
    Ok(values)
}

/// An integer attribute.
pub fn attr_int(name: &str, v: i64) -> AttributeProto {
    AttributeProto {
        name: Some(name.into()),
        i: Some(v),
        r#type: Some(attribute_type::INT),
        ..Default::default()
    }
}

/// An integer-list attribute.
pub fn attr_ints(name: &str, v: &[i64]) -> AttributeProto {
    AttributeProto {
        name: Some(name.into()),
        ints: v.to_vec(),
        r#type: Some(attribute_type::INTS),
        ..Default::default()
    }
}

/// The integer value of a node's attribute, if it has one.
pub fn int_attribute(node: &NodeProto, name: &str) -> Option<i64> {
    node.attribute
        .iter()
        .find(|a| a.name.as_deref() == Some(name))
        .and_then(|a| a.i)
}

/// A node; it is named after its first output.
pub fn node(op: &str, inputs: &[&str], outputs: &[&str], attrs: Vec<AttributeProto>) -> NodeProto {
    NodeProto {
        input: inputs.iter().map(|s| s.to_string()).collect(),
        output: outputs.iter().map(|s| s.to_string()).collect(),
        name: outputs.first().map(|o| format!("{op}_{o}")),
        op_type: Some(op.into()),
        attribute: attrs,
        ..Default::default()
    }
}

/// A tensor-typed graph input or output.
pub fn value_info(name: &str, elem_type: i32, dims: &[Dim]) -> ValueInfoProto {
    let dim = dims
        .iter()
        .map(|d| Dimension {
            value: Some(match *d {
                Dim::Fixed(v) => dimension::Value::DimValue(v),
                Dim::Symbolic(s) => dimension::Value::DimParam(s.into()),
            }),
            denotation: None,
        })
        .collect();
    ValueInfoProto {
        name: Some(name.into()),
        r#type: Some(TypeProto {
            value: Some(Value::TensorType(type_proto::Tensor {
                elem_type: Some(elem_type),
                shape: Some(TensorShapeProto { dim }),
            })),
            denotation: None,
        }),
        doc_string: None,
    }
}

/// Accumulates nodes, initializers, inputs and outputs of one graph.
#[derive(Debug, Default)]
pub struct GraphBuilder {
    graph: GraphProto,
}

impl GraphBuilder {
    pub fn new(name: &str) -> Self {
        Self {
            graph: GraphProto {
                name: Some(name.into()),
                ..Default::default()
            },
        }
    }

    pub fn input(&mut self, name: &str, elem_type: i32, dims: &[Dim]) {
        self.graph.input.push(value_info(name, elem_type, dims));
    }

    pub fn output(&mut self, name: &str, elem_type: i32, dims: &[Dim]) {
        self.graph.output.push(value_info(name, elem_type, dims));
    }

    pub fn initializer(&mut self, t: TensorProto) {
        self.graph.initializer.push(t);
    }

    /// Adds a float initializer and returns its name.
    pub fn f32(&mut self, name: &str, dims: &[i64], data: &[f32]) -> String {
        self.initializer(tensor_f32(name, dims, data));
        name.to_string()
    }

    /// Adds an int64 initializer and returns its name.
    pub fn i64(&mut self, name: &str, dims: &[i64], data: &[i64]) -> String {
        self.initializer(tensor_i64(name, dims, data));
        name.to_string()
    }

    /// Adds a node with one output and returns the output's name.
    pub fn op(
        &mut self,
        op: &str,
        inputs: &[&str],
        out: &str,
        attrs: Vec<AttributeProto>,
    ) -> String {
        self.graph.node.push(node(op, inputs, &[out], attrs));
        out.to_string()
    }

    /// Adds a node with several outputs.
    pub fn op_multi(
        &mut self,
        op: &str,
        inputs: &[&str],
        outs: &[&str],
        attrs: Vec<AttributeProto>,
    ) {
        self.graph.node.push(node(op, inputs, outs, attrs));
    }

    pub fn finish(self) -> GraphProto {
        self.graph
    }
}
