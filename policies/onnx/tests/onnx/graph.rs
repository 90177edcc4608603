//! Structure of the exported graph: inputs, outputs, metadata and the scene-state bottleneck,
//! checked on the graph's dependency relation.

#![allow(clippy::unwrap_used)]

use crate::common;

use std::collections::HashSet;

use pfp_onnx::graph::{Dependencies, check_state_bottleneck};
use pfp_onnx::pb::{
    GraphProto, tensor_shape_proto::dimension::Value as DimValue, type_proto::Value,
};
use pfp_onnx::{
    ACTION, CONTROLLER_INPUT, FEATURE, IMAGE, OnnxError, PROPRIO, STATE, STATE_RAW, decode, export,
};

fn exported_graph() -> GraphProto {
    decode(&export(&common::model(1)))
        .expect("decodes")
        .graph
        .expect("graph")
}

fn dims(graph: &GraphProto, name: &str, outputs: bool) -> Vec<String> {
    let list = if outputs { &graph.output } else { &graph.input };
    let vi = list
        .iter()
        .find(|v| v.name.as_deref() == Some(name))
        .unwrap();
    let Some(Value::TensorType(t)) = &vi.r#type.as_ref().unwrap().value else {
        panic!("not a tensor")
    };
    t.shape
        .as_ref()
        .unwrap()
        .dim
        .iter()
        .map(|d| match d.value.as_ref().unwrap() {
            DimValue::DimValue(v) => v.to_string(),
            DimValue::DimParam(p) => p.clone(),
        })
        .collect()
}

#[test]
fn export_has_the_documented_interface_and_metadata() {
    let m = common::model(1);
    let model = decode(&export(&m)).expect("decodes");
    assert_eq!(model.producer_name.as_deref(), Some("pfp-studio"));
    assert_eq!(model.ir_version, Some(pfp_onnx::IR_VERSION));
    assert_eq!(model.opset_import[0].version, Some(pfp_onnx::OPSET));
    assert_eq!(
        pfp_onnx::metadata(&model, pfp_onnx::INFO_KEY),
        Some(m.info.as_str())
    );
    assert_eq!(pfp_onnx::normalizer(&model).expect("normalizer"), m.norm);
    let g = model.graph.unwrap();
    let names = |v: &[pfp_onnx::pb::ValueInfoProto]| -> Vec<String> {
        v.iter().map(|v| v.name.clone().unwrap()).collect()
    };
    assert_eq!(names(&g.input), [IMAGE, PROPRIO]);
    assert_eq!(names(&g.output), [ACTION, STATE]);
    assert_eq!(dims(&g, IMAGE, false), ["batch", "96", "96", "3"]);
    assert_eq!(dims(&g, PROPRIO, false), ["batch", "11"]);
    assert_eq!(dims(&g, ACTION, true), ["batch", "6"]);
    assert_eq!(dims(&g, STATE, true), ["batch", "15"]);
    let head = Dependencies::new(&g)
        .producer(STATE_RAW)
        .expect("state_raw has a producer");
    assert_eq!(g.node[head].op_type.as_deref(), Some("Gemm"));
    assert_eq!(g.node[head].input[1], "head3.weight");
}

#[test]
fn action_sees_the_image_only_through_state_raw() {
    let g = exported_graph();
    let deps = Dependencies::new(&g);
    let none = HashSet::new();
    assert!(deps.depends_on(ACTION, IMAGE, &none));
    assert!(deps.depends_on(ACTION, PROPRIO, &none));
    assert!(deps.depends_on(STATE, IMAGE, &none));
    let head = HashSet::from([deps.producer(STATE_RAW).unwrap()]);
    assert!(
        !deps.depends_on(ACTION, IMAGE, &head),
        "a path avoids state_raw"
    );
    assert!(
        deps.depends_on(ACTION, PROPRIO, &head),
        "the proprioception still reaches it"
    );
    assert!(!deps.depends_on(CONTROLLER_INPUT, IMAGE, &head));
    check_state_bottleneck(&g).expect("no visual bypass");
}

#[test]
fn a_bypass_graph_is_detected() {
    let mut g = exported_graph();
    // Feed the image feature straight into the controller as well.
    let concat = g
        .node
        .iter_mut()
        .find(|n| n.output.iter().any(|o| o == CONTROLLER_INPUT))
        .unwrap();
    concat.input.push(FEATURE.to_string());
    let deps = Dependencies::new(&g);
    let head = HashSet::from([deps.producer(STATE_RAW).unwrap()]);
    assert!(deps.depends_on(ACTION, IMAGE, &head));
    let err = check_state_bottleneck(&g);
    assert!(matches!(err, Err(OnnxError::Bypass(_))), "{err:?}");
}

#[test]
fn a_graph_without_the_image_path_is_rejected() {
    let mut g = exported_graph();
    // Cut the image off: the head now reads the proprioception feature twice.
    let z = g
        .node
        .iter_mut()
        .find(|n| n.output.iter().any(|o| o == "z"))
        .unwrap();
    z.input[0] = "proprio_feature".into();
    let err = check_state_bottleneck(&g);
    assert!(matches!(err, Err(OnnxError::Bypass(_))), "{err:?}");
}

#[test]
fn the_bypass_and_concat_graphs_record_their_arch_and_fail_the_bottleneck_check() {
    use pfp_net::Arch;
    for arch in [Arch::Bypass, Arch::Concat] {
        let model = decode(&export(&common::model_of(arch, 2))).expect("decodes");
        assert_eq!(pfp_onnx::arch(&model).unwrap(), arch);
        let g = model.graph.unwrap();
        let outputs: Vec<&str> = g
            .output
            .iter()
            .map(|v| v.name.as_deref().unwrap())
            .collect();
        let want: &[&str] = if arch == Arch::Concat {
            &[ACTION]
        } else {
            &[ACTION, STATE]
        };
        assert_eq!(outputs, want, "{arch}");
        let err = check_state_bottleneck(&g);
        assert!(matches!(err, Err(OnnxError::Bypass(_))), "{arch}: {err:?}");
        let deps = Dependencies::new(&g);
        assert!(
            deps.depends_on(CONTROLLER_INPUT, FEATURE, &HashSet::new()),
            "{arch}"
        );
    }
    let pfp = decode(&export(&common::model(1))).unwrap();
    assert_eq!(pfp_onnx::arch(&pfp).unwrap(), pfp_net::Arch::Pfp);
}
