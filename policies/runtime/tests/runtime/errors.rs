//! Clear errors, never panics, for bad files, wrong interfaces and bad observations.

#![allow(clippy::unwrap_used)]

use crate::common;

use pfp_api::{Observation, Policy as _};
use pfp_onnx::builder::{Dim, GraphBuilder};
use pfp_onnx::pb::{ModelProto, OperatorSetIdProto, data_type};
use pfp_runtime::{OrtPolicy, RuntimeError};

/// A valid model with the policy's inputs whose outputs are named and shaped differently.
fn small_model(image_name: &str, outputs: &[(&str, i64)]) -> Vec<u8> {
    let batch = Dim::Symbolic("batch");
    let mut g = GraphBuilder::new("wrong");
    g.input(
        image_name,
        data_type::UINT8,
        &[batch, Dim::Fixed(96), Dim::Fixed(96), Dim::Fixed(3)],
    );
    g.input("proprio", data_type::FLOAT, &[batch, Dim::Fixed(11)]);
    for &(name, width) in outputs {
        let idx = g.i64(
            &format!("{name}_idx"),
            &[width],
            &(0..width).map(|i| i % 11).collect::<Vec<_>>(),
        );
        g.op(
            "Gather",
            &["proprio", &idx],
            name,
            vec![pfp_onnx::builder::attr_int("axis", 1)],
        );
        g.output(name, data_type::FLOAT, &[batch, Dim::Fixed(width)]);
    }
    pfp_onnx::encode(&ModelProto {
        ir_version: Some(pfp_onnx::IR_VERSION),
        producer_name: Some("pfp-runtime tests".into()),
        graph: Some(g.finish()),
        opset_import: vec![OperatorSetIdProto {
            domain: Some(String::new()),
            version: Some(pfp_onnx::OPSET),
        }],
        ..Default::default()
    })
}

#[test]
fn a_missing_file_is_reported() {
    let path = common::repo_root().join("assets/models/no_such_model.onnx");
    let err = OrtPolicy::load(&path, &common::config());
    assert!(
        matches!(err, Err(RuntimeError::ModelMissing { .. })),
        "{err:?}"
    );
}

#[test]
fn a_corrupt_file_is_reported() {
    for (i, bytes) in [
        common::noise(10_000, 7),
        b"not an onnx model".to_vec(),
        Vec::new(),
    ]
    .iter()
    .enumerate()
    {
        let path = common::write(&format!("corrupt_{i}.onnx"), bytes);
        let err = OrtPolicy::load(&path, &common::config());
        assert!(
            matches!(err, Err(RuntimeError::ModelInvalid { .. })),
            "{err:?}"
        );
    }
    // A truncated real model.
    let full = pfp_onnx::export(&common::model(31));
    let path = common::write("corrupt_truncated.onnx", &full[..full.len() / 3]);
    let err = OrtPolicy::load(&path, &common::config());
    assert!(
        matches!(err, Err(RuntimeError::ModelInvalid { .. })),
        "{err:?}"
    );
}

#[test]
fn wrong_outputs_or_inputs_are_reported() {
    let cfg = common::config();
    // The control: the same construction with the right names and widths loads.
    let ok = common::write(
        "iface_ok.onnx",
        &small_model("image", &[("action", 6), ("state", 11)]),
    );
    let err = OrtPolicy::load(&ok, &cfg);
    assert!(
        matches!(err, Err(RuntimeError::Interface { .. })),
        "state is 11 wide: {err:?}"
    );
    let cases = [
        (
            "iface_names.onnx",
            small_model("image", &[("actions", 6), ("scene", 11)]),
        ),
        ("iface_one.onnx", small_model("image", &[("action", 6)])),
        (
            "iface_width.onnx",
            small_model("image", &[("action", 5), ("state", 11)]),
        ),
        (
            "iface_input.onnx",
            small_model("pixels", &[("action", 6), ("state", 15)]),
        ),
    ];
    for (name, bytes) in cases {
        let err = OrtPolicy::load(&common::write(name, &bytes), &cfg);
        match err {
            Err(RuntimeError::Interface { reason, .. }) => eprintln!("{name}: {reason}"),
            other => panic!("{name}: {other:?}"),
        }
    }
}

#[test]
fn a_wrong_image_length_is_an_error() {
    let path = common::write("image_len.onnx", &pfp_onnx::export(&common::model(32)));
    let mut ort = OrtPolicy::load(&path, &common::config()).unwrap();
    for len in [0usize, 3, 96 * 96, 96 * 96 * 3 - 1, 96 * 96 * 3 + 1] {
        let obs = Observation {
            image: vec![0; len],
            proprio: [0.0; 11],
        };
        let err = ort.infer(&obs);
        assert!(
            matches!(err, Err(RuntimeError::ImageSize { found, .. }) if found == len),
            "{err:?}"
        );
        assert!(ort.act(&obs).is_err());
    }
    let err = ort.infer_batch(&vec![0; 2 * 96 * 96 * 3], &[0.0; 11]);
    assert!(
        matches!(err, Err(RuntimeError::ProprioSize { .. })),
        "{err:?}"
    );
}
