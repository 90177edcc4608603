//! An ACT checkpoint exported to ONNX and run by ONNX Runtime gives the chunk of the native
//! inference pass.
#![allow(clippy::unwrap_used)]

use crate::common;

use pfp_act::fixture::{Fixture, Weights};
use pfp_act::{ActInput, ActNet, Checkpoint};
use pfp_runtime::OrtAct;

#[test]
fn the_exported_act_runs_in_onnx_runtime_as_the_native_pass() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = Fixture::tiny();
    f.cameras = vec![("observation.images.front".into(), [48, 64])];
    f.action_mean = vec![10.0, -20.0, 30.0, 0.0, 5.0, 50.0];
    f.action_std = vec![2.0, 3.0, 1.0, 4.0, 0.5, 20.0];
    f.state_mean = vec![1.0, -1.0, 0.5, 2.0, 0.0, 30.0];
    f.state_std = vec![10.0, 5.0, 2.0, 1.0, 3.0, 15.0];
    f.weights = Weights::Random {
        seed: 11,
        scale: 0.08,
    };
    f.write(dir.path()).unwrap();
    let net = ActNet::load(&Checkpoint::open(dir.path()).unwrap()).unwrap();
    let onnx = dir.path().join("act.onnx");
    std::fs::write(
        &onnx,
        pfp_onnx::encode(&pfp_onnx::export_act(&net).unwrap()),
    )
    .unwrap();
    let mut ort = OrtAct::load(&onnx, &common::config()).unwrap();
    let image: Vec<u8> = (0..48 * 64 * 3).map(|i| ((i * 37) % 251) as u8).collect();
    let state = [3.0f32, -7.0, 1.5, 20.0, -4.0, 40.0];
    let native = net
        .predict_chunk(&ActInput {
            images: vec![&image],
            state: Some(&state),
            env_state: None,
        })
        .unwrap();
    let exported = ort.predict_chunk(&[&image], &[&state]).unwrap();
    assert_eq!(exported.len(), native.len());
    let mut worst = 0.0f32;
    for (a, b) in native.iter().zip(&exported) {
        for (x, y) in a.iter().zip(b) {
            worst = worst.max((x - y).abs() / (1.0 + x.abs()));
        }
    }
    // The chunk varies with the input, so the comparison says something.
    assert!(native[0] != native[1] || native[0][0] != f.action_mean[0]);
    assert!(worst < 1e-4, "largest relative difference {worst}");
}
