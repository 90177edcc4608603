//! The learned-blind control (`pfp train --blind`): the image is zeroed by pfp-net's forward
//! pass and inside the exported ONNX graph, and the flag travels with the model.

#![allow(clippy::unwrap_used)]

use crate::common;

use pfp_net::NetPolicy;
use pfp_runtime::OrtPolicy;

/// The largest difference between the outputs for two observations with different images.
fn image_effect(ort: &mut OrtPolicy, net: &mut NetPolicy) -> (f32, f32) {
    let obs = common::observations(2, 1);
    let (a, b) = (&obs[0], &obs[1]);
    // The same proprioception, two different scenes.
    let b = pfp_api::Observation {
        image: b.image.clone(),
        proprio: a.proprio,
    };
    assert_ne!(a.image, b.image);
    let (oa, sa) = ort.infer(a).unwrap();
    let (ob, sb) = ort.infer(&b).unwrap();
    let (na, _) = net.infer(a).unwrap();
    let (nb, _) = net.infer(&b).unwrap();
    let ort_effect = common::max_diff(&oa, &ob).max(common::max_diff(&sa.unwrap(), &sb.unwrap()));
    (ort_effect, common::max_diff(&na, &nb))
}

#[test]
fn a_blind_model_ignores_the_image_in_rust_and_in_onnx_runtime() {
    let mut model = common::model(21);
    model.norm.blind = true;
    let bytes = pfp_onnx::export(&model);
    let proto = pfp_onnx::decode(&bytes).unwrap();
    assert!(
        pfp_onnx::normalizer(&proto).unwrap().blind,
        "recorded in the export"
    );
    let path = common::write("blind_fp32.onnx", &bytes);
    let mut ort = OrtPolicy::load(&path, &common::config()).unwrap();
    let mut net = NetPolicy::new(model.clone());
    let (ort_effect, net_effect) = image_effect(&mut ort, &mut net);
    assert_eq!(ort_effect, 0.0, "ONNX Runtime: the image changes nothing");
    assert_eq!(net_effect, 0.0, "pfp-net: the image changes nothing");
    // The flag survives the model file.
    let back = pfp_net::Model::from_bytes(&model.to_bytes(), std::path::Path::new("m")).unwrap();
    assert!(back.norm.blind);

    // The same weights without the flag do see the image.
    model.norm.blind = false;
    let path = common::write("seeing_fp32.onnx", &pfp_onnx::export(&model));
    let mut ort = OrtPolicy::load(&path, &common::config()).unwrap();
    let mut net = NetPolicy::new(model);
    let (ort_effect, net_effect) = image_effect(&mut ort, &mut net);
    assert!(
        ort_effect > 0.0 && net_effect > 0.0,
        "{ort_effect} {net_effect}"
    );
}
