//! The training graph against the inference path that deployment runs.

#![allow(clippy::unwrap_used)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::folder::{IMAGENET_MEAN, IMAGENET_STD, Stats, save};
use crate::model::{Batch, Graph, calibrate_batch_norms};
use crate::spec::{ActSpec, init};

pub(crate) fn tiny_spec() -> ActSpec {
    ActSpec {
        image: [40, 48],
        state_dim: 6,
        action_dim: 6,
        chunk_size: 4,
        backbone_blocks: [2, 2, 2, 2],
        dim_model: 16,
        n_heads: 2,
        dim_feedforward: 24,
        n_encoder_layers: 2,
        n_decoder_layers: 1,
        n_vae_encoder_layers: 1,
        latent_dim: 4,
        dropout: 0.1,
        kl_weight: 10.0,
    }
}

/// A random batch: images as bytes and normalised, states, action chunks, padding.
pub(crate) fn random_batch(spec: &ActSpec, n: usize, seed: u64) -> (Vec<Vec<u8>>, Batch) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let [h, w] = spec.image;
    let bytes: Vec<Vec<u8>> = (0..n)
        .map(|_| (0..h * w * 3).map(|_| rng.random()).collect())
        .collect();
    let mut images = vec![0.0f32; 3 * n * h * w];
    for (b, img) in bytes.iter().enumerate() {
        for (i, px) in img.chunks_exact(3).enumerate() {
            for c in 0..3 {
                images[(c * n + b) * h * w + i] =
                    (f32::from(px[c]) / 255.0 - IMAGENET_MEAN[c]) / IMAGENET_STD[c];
            }
        }
    }
    let k = spec.chunk_size;
    let batch = Batch {
        n,
        images,
        state: (0..n * spec.state_dim)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect(),
        actions: (0..n * k * spec.action_dim)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect(),
        pad: (0..n * k).map(|i| i % k == k - 1 && i / k == 0).collect(),
    };
    (bytes, batch)
}

#[test]
fn the_saved_checkpoint_predicts_what_the_training_graph_computes() {
    let spec = tiny_spec();
    let mut p = spec.param_set();
    init(&mut p, 3);
    let (bytes, batch) = random_batch(&spec, 2, 4);
    calibrate_batch_norms(&spec, &mut p, &batch);
    let stats = Stats {
        state_mean: vec![1.0, -2.0, 3.0, 0.5, 0.0, 10.0],
        state_std: vec![2.0, 1.0, 0.5, 1.0, 3.0, 4.0],
        action_mean: vec![5.0, 0.0, -5.0, 1.0, 2.0, 30.0],
        action_std: vec![10.0, 1.0, 2.0, 0.5, 1.0, 20.0],
    };
    let dir = tempfile::tempdir().unwrap();
    save(dir.path(), &spec, &stats, &p).unwrap();
    let ck = pfp_act::Checkpoint::open(dir.path()).unwrap();
    assert_eq!(ck.parameters, p.data.len());
    let net = pfp_act::ActNet::load(&ck).unwrap();

    let mut g = Graph::new(&spec, &p, None);
    let out = g.forward(&batch);
    let ours = g.tape.value(out.actions);
    for b in 0..2 {
        let state: Vec<f32> = batch.state[b * 6..(b + 1) * 6]
            .iter()
            .enumerate()
            .map(|(i, v)| v * (stats.state_std[i] + 1e-8) + stats.state_mean[i])
            .collect();
        let chunk = net
            .predict_chunk(&pfp_act::ActInput {
                images: vec![&bytes[b]],
                state: Some(&state),
                env_state: None,
            })
            .unwrap();
        for (t, row) in chunk.iter().enumerate() {
            for (j, a) in row.iter().enumerate() {
                let n = ours[(b * spec.chunk_size + t) * 6 + j];
                let real = n * (stats.action_std[j] + 1e-8) + stats.action_mean[j];
                assert!(
                    (real - a).abs() < 1e-3 * (1.0 + a.abs()),
                    "sample {b} step {t} joint {j}: {real} vs {a}"
                );
            }
        }
    }
}

#[test]
fn calibrated_batch_norms_give_unit_scale_features_and_the_loss_has_both_terms() {
    let spec = tiny_spec();
    let mut p = spec.param_set();
    init(&mut p, 1);
    let (_, batch) = random_batch(&spec, 3, 2);
    calibrate_batch_norms(&spec, &mut p, &batch);
    let var = p.get("model.backbone.layer4.1.bn2.running_var");
    assert!(var.iter().all(|v| v.is_finite() && *v > 0.0));
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut g = Graph::new(&spec, &p, Some(&mut rng));
    let out = g.forward(&batch);
    let (loss, l1, kl) = out.loss.unwrap();
    let (loss, l1, kl) = (
        g.tape.value(loss)[0],
        g.tape.value(l1)[0],
        g.tape.value(kl)[0],
    );
    assert!(l1 > 0.0 && kl > 0.0);
    assert!((loss - (l1 + 10.0 * kl)).abs() < 1e-4 * loss);
    let mut grads = vec![0.0f32; p.data.len()];
    g.tape.backward(out.loss.unwrap().0, &mut grads);
    // Every trained tensor gets a gradient and buffers get none, except where the first
    // decoder layer's self-attention stands at a fresh start (in LeRobot too): its values
    // are the zero queries, all alike, so its output is the value bias whatever the
    // matrices; both biases start at zero, so the output and its layer norm's input are
    // zero, and that norm's weight meets only zeros.
    let idle = |name: &str| {
        let l = "model.decoder.layers.0.";
        [
            "self_attn.in_proj_weight",
            "self_attn.out_proj.weight",
            "norm1.weight",
        ]
        .iter()
        .any(|s| name == format!("{l}{s}"))
    };
    for e in &p.entries {
        let any = grads[e.range.clone()].iter().any(|v| *v != 0.0);
        assert_eq!(any, e.trained && !idle(&e.name), "{}", e.name);
    }
}
