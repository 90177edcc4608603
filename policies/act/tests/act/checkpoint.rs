//! ACT checkpoint folders in LeRobot 0.4's layout: one these tests write themselves opens,
//! and each kind of damage is named. `PFP_LEROBOT_ACT=DIR` also opens a folder LeRobot itself
//! saved (`scripts/make_lerobot_act.py`; outside CI, it needs PyTorch).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::HashMap;
use std::path::Path;

use pfp_act::fixture::Fixture;
use pfp_act::{ActConfig, ActError, Checkpoint, expected_weights};
use serde_json::json;

/// The tiny fixture's `config.json` (one 32×32 camera, chunks of 5, dim 16), to damage.
fn config() -> serde_json::Value {
    serde_json::from_str(&Fixture::tiny().config_text()).unwrap()
}

fn f32_bytes(n: usize, v: f32) -> Vec<u8> {
    std::iter::repeat_n(v.to_le_bytes(), n).flatten().collect()
}

fn write_safetensors(path: &Path, tensors: &[(String, Vec<usize>, Vec<u8>)]) {
    let views: Vec<(String, safetensors::tensor::TensorView<'_>)> = tensors
        .iter()
        .map(|(n, s, b)| {
            let view = safetensors::tensor::TensorView::new(safetensors::Dtype::F32, s.clone(), b)
                .unwrap();
            (n.clone(), view)
        })
        .collect();
    safetensors::serialize_to_file(views, None, path).unwrap();
}

fn processor(name: &str, step: &str, index: usize) -> serde_json::Value {
    json!({"name": name, "steps": [
        {"registry_name": "to_batch_processor", "config": {}},
        {"registry_name": step, "config": {"eps": 1e-8},
         "state_file": format!("{name}_step_{index}_{step}.safetensors")}
    ]})
}

/// Writes a complete tiny checkpoint; `damage` may change the config, the statistics or
/// the weights before they are written.
fn write(
    dir: &Path,
    config: &serde_json::Value,
    drop_stat: Option<&str>,
    weights: impl FnOnce(&mut Vec<(String, Vec<usize>, Vec<u8>)>),
) {
    std::fs::write(dir.join("config.json"), config.to_string()).unwrap();
    let mut stats = Vec::new();
    for (key, n) in [
        ("observation.state", 6),
        ("action", 6),
        ("observation.images.front", 3),
    ] {
        for stat in ["mean", "std", "min", "max"] {
            let name = format!("{key}.{stat}");
            if drop_stat == Some(name.as_str()) {
                continue;
            }
            let shape = if n == 3 { vec![3, 1, 1] } else { vec![n] };
            stats.push((name, shape, f32_bytes(n, 1.0)));
        }
    }
    for (name, step, index) in [
        ("policy_preprocessor", "normalizer_processor", 1),
        ("policy_postprocessor", "unnormalizer_processor", 1),
    ] {
        let p = processor(name, step, index);
        std::fs::write(dir.join(format!("{name}.json")), p.to_string()).unwrap();
        write_safetensors(
            &dir.join(format!("{name}_step_{index}_{step}.safetensors")),
            &stats,
        );
    }
    let parsed = {
        std::fs::write(dir.join("probe.json"), config.to_string()).unwrap();
        ActConfig::load(&dir.join("probe.json"))
    };
    let mut tensors: Vec<(String, Vec<usize>, Vec<u8>)> = match parsed {
        Ok(c) => expected_weights(&c)
            .into_iter()
            .map(|(n, s)| {
                let len = s.iter().product();
                (n, s, f32_bytes(len, 0.0))
            })
            .collect(),
        Err(_) => Vec::new(),
    };
    // A training-only tensor, counted among the parameters but not needed to run.
    tensors.push((
        "model.vae_encoder_cls_embed.weight".into(),
        vec![1, 16],
        f32_bytes(16, 0.0),
    ));
    weights(&mut tensors);
    write_safetensors(&dir.join("model.safetensors"), &tensors);
}

#[test]
fn a_checkpoint_in_lerobots_layout_opens() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), &config(), None, |_| {});
    let ck = Checkpoint::open(dir.path()).unwrap();
    assert_eq!(ck.config.chunk_size, 5);
    assert_eq!(ck.config.images.len(), 1);
    assert_eq!(ck.config.tokens_1d(), 2);
    assert_eq!(
        ck.inputs.features["observation.state"].stats["std"],
        vec![1.0; 6]
    );
    assert!(ck.outputs.features.contains_key("action"));
    // ResNet-18 alone holds 11.2 M parameters (its classifier dropped).
    assert!(ck.parameters > 11_000_000, "{}", ck.parameters);
    assert!(
        ck.weights
            .iter()
            .any(|(n, _)| n == "model.backbone.layer4.0.downsample.0.weight")
    );
}

#[test]
fn each_kind_of_damage_is_named_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut other = config();
    other["type"] = json!("diffusion");
    write(d, &other, None, |_| {});
    let err = Checkpoint::open(d).unwrap_err();
    assert!(
        matches!(err, ActError::NotAct { ref found, .. } if found == "diffusion"),
        "{err}"
    );

    write(d, &config(), Some("observation.state.std"), |_| {});
    let err = Checkpoint::open(d).unwrap_err();
    assert!(
        matches!(err, ActError::MissingStats { ref feature, ref stat, .. }
            if feature == "observation.state" && stat == "std"),
        "{err}"
    );

    write(d, &config(), None, |t| {
        t.retain(|(n, _, _)| n != "model.action_head.weight")
    });
    let err = Checkpoint::open(d).unwrap_err();
    assert!(
        err.to_string().contains("model.action_head.weight"),
        "{err}"
    );

    write(d, &config(), None, |t| {
        for (n, s, b) in t.iter_mut() {
            if n == "model.decoder_pos_embed.weight" {
                *s = vec![7, 16];
                *b = f32_bytes(7 * 16, 0.0);
            }
        }
    });
    let err = Checkpoint::open(d).unwrap_err();
    assert!(
        matches!(err, ActError::Shape { ref expected, .. } if *expected == vec![5, 16]),
        "{err}"
    );

    let mut odd = config();
    odd["n_heads"] = json!(3);
    write(d, &odd, None, |_| {});
    assert!(
        Checkpoint::open(d)
            .unwrap_err()
            .to_string()
            .contains("n_heads")
    );
    let mut blind = config();
    blind["input_features"] = json!({"observation.state": {"type": "STATE", "shape": [6]}});
    write(d, &blind, None, |_| {});
    assert!(
        Checkpoint::open(d)
            .unwrap_err()
            .to_string()
            .contains("at least one camera")
    );
}

/// A folder LeRobot saved (`PFP_LEROBOT_ACT=DIR`): every weight of the inference path is
/// where and as large as this crate expects.
#[test]
fn a_folder_lerobot_saved_opens_when_given() {
    let Some(dir) = std::env::var_os("PFP_LEROBOT_ACT") else {
        eprintln!("PFP_LEROBOT_ACT not set: LeRobot's own checkpoint not checked");
        return;
    };
    let ck = Checkpoint::open(Path::new(&dir)).unwrap();
    let by_name: HashMap<_, _> = ck.weights.iter().cloned().collect();
    assert_eq!(by_name.len(), expected_weights(&ck.config).len());
    eprintln!(
        "{}: {} weights checked, {} parameters",
        Path::new(&dir).display(),
        ck.weights.len(),
        ck.parameters
    );
}

/// The inference pass end to end on zero weights but the action head's bias: every action of
/// the chunk is that bias, unnormalised (× std + mean); wrong inputs are errors.
#[test]
fn the_inference_pass_runs_from_inputs_to_unnormalised_actions() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), &config(), None, |t| {
        for (n, _, b) in t.iter_mut() {
            if n == "model.action_head.bias" {
                *b = f32_bytes(6, 0.5);
            }
        }
    });
    let ck = Checkpoint::open(dir.path()).unwrap();
    let net = pfp_act::ActNet::load(&ck).unwrap();
    let image = vec![128u8; 32 * 32 * 3];
    let state = [0.1f32; 6];
    let input = pfp_act::ActInput {
        images: vec![&image],
        state: Some(&state),
        env_state: None,
    };
    let chunk = net.predict_chunk(&input).unwrap();
    assert_eq!(chunk.len(), 5);
    for row in &chunk {
        for a in row {
            assert!((a - 1.5).abs() < 1e-5, "{a}");
        }
    }
    // Stepped with the checkpoint's chunking: n_action_steps (5) actions per chunk.
    let mut runner = pfp_act::ActRunner::new(Box::new(net.clone()));
    for _ in 0..6 {
        assert!((runner.step(&input).unwrap()[0] - 1.5).abs() < 1e-5);
    }
    assert_eq!(runner.chunks, 2);
    let small = vec![0u8; 10];
    let err = net
        .predict_chunk(&pfp_act::ActInput {
            images: vec![&small],
            ..input.clone()
        })
        .unwrap_err();
    assert!(err.to_string().contains("32×32×3"), "{err}");
    let err = net
        .predict_chunk(&pfp_act::ActInput {
            state: None,
            ..input
        })
        .unwrap_err();
    assert!(err.to_string().contains("observation.state"), "{err}");
}
