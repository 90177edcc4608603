//! ONNX Runtime on the exported fp32 graph against pfp-net's own forward pass, on real
//! simulator observations.

#![allow(clippy::unwrap_used)]

use crate::common;

use pfp_api::Policy as _;
use pfp_net::NetPolicy;
use pfp_runtime::OrtPolicy;

#[test]
fn fp32_onnx_matches_the_rust_forward_pass_for_every_architecture() {
    let obs = common::observations(3, 4);
    for arch in pfp_net::Arch::ALL {
        let mut model = common::model(11);
        model.params = pfp_net::Params::init(arch, 11);
        let path = common::write(&format!("parity_{arch}.onnx"), &pfp_onnx::export(&model));
        let mut ort = OrtPolicy::load(&path, &common::config()).expect("loads");
        assert_eq!(ort.arch(), arch);
        let mut net = NetPolicy::new(model);
        let (mut da, mut ds) = (0.0f32, 0.0f32);
        for o in &obs {
            let (a_ort, s_ort) = ort.infer(o).unwrap();
            let (a_net, s_net) = net.infer(o).unwrap();
            da = da.max(common::max_diff(&a_ort, &a_net));
            assert_eq!(s_ort.is_some(), arch.has_state(), "{arch}");
            if let (Some(s_ort), Some(s_net)) = (s_ort, s_net) {
                ds = ds.max(common::max_diff(&s_ort, &s_net));
            }
        }
        eprintln!(
            "{arch} fp32 parity over {} observations: action {da:e}, state {ds:e}",
            obs.len()
        );
        assert!(da < 1e-4, "{arch}: action differs by {da}");
        assert!(ds < 1e-4, "{arch}: state differs by {ds}");
    }
}

#[test]
fn a_batch_gives_the_same_rows_as_single_calls() {
    let model = common::model(12);
    let path = common::write("parity_batch.onnx", &pfp_onnx::export(&model));
    let mut ort = OrtPolicy::load(&path, &common::config()).unwrap();
    let obs = common::observations(2, 3);
    let images: Vec<u8> = obs.iter().flat_map(|o| o.image.iter().copied()).collect();
    let proprio: Vec<f32> = obs.iter().flat_map(|o| o.proprio).collect();
    let batch = ort.infer_batch(&images, &proprio).unwrap();
    assert_eq!(batch.len(), obs.len());
    for (o, (a, s)) in obs.iter().zip(&batch) {
        let (a1, s1) = ort.infer(o).unwrap();
        assert!(common::max_diff(a, &a1) < 1e-5);
        assert!(common::max_diff(&s.unwrap(), &s1.unwrap()) < 1e-5);
    }
}

#[test]
fn the_policy_trait_decodes_the_outputs() {
    let model = common::model(13);
    let path = common::write("parity_policy.onnx", &pfp_onnx::export(&model));
    let mut ort = OrtPolicy::load(&path, &common::config()).unwrap();
    let obs = common::observations(1, 2);
    for o in &obs {
        let (raw_a, raw_s) = ort.infer(o).unwrap();
        let (action, state) = ort.act(o).unwrap();
        assert_eq!(action, pfp_net::action_from_output(&raw_a));
        assert_eq!(state.map(|s| s.0), raw_s);
    }
}
