//! The training loss against LeRobot's own: `scripts/make_lerobot_act.py DIR --from-folder`
//! writes, for a folder this trainer made, LeRobot's loss on a fixed observation and action
//! chunk (no dropout, the CVAE's latent at its mean); `PFP_LEROBOT_ACT=DIR` computes ours on
//! the same batch. Outside CI (it needs PyTorch); without the variable it is skipped.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use pfp_act_train::folder::{IMAGENET_MEAN, IMAGENET_STD, load_weights, read_stats};
use pfp_act_train::{Batch, Graph, RunFile};
use rand::SeedableRng;

#[test]
fn the_training_loss_matches_lerobots_when_given() {
    let Some(dir) = std::env::var_os("PFP_LEROBOT_ACT") else {
        eprintln!("PFP_LEROBOT_ACT not set: the comparison with LeRobot is skipped");
        return;
    };
    let dir = std::path::Path::new(&dir);
    let read = |name: &str| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(dir.join(name)).unwrap()).unwrap()
    };
    if !dir.join("act_run.json").exists() {
        eprintln!(
            "{}: not a folder `pfp train --arch act` wrote; skipped",
            dir.display()
        );
        return;
    }
    let (reference, run) = (read("reference.json"), read("act_run.json"));
    let run: RunFile = serde_json::from_value(run).unwrap();
    let spec = pfp_act_train::ActSpec {
        dropout: 0.0,
        ..run.spec
    };
    let mut p = spec.param_set();
    load_weights(&dir.join("model.safetensors"), &mut p).unwrap();
    let stats = read_stats(dir).unwrap();
    let side = spec.image[0];
    let mut images = vec![0.0f32; 3 * side * side];
    for y in 0..side {
        for x in 0..side {
            let rgb = [(2 * x + y) % 256, (3 * y) % 256, (x + 5 * y) % 256];
            for c in 0..3 {
                images[c * side * side + y * side + x] =
                    (rgb[c] as f32 / 255.0 - IMAGENET_MEAN[c]) / IMAGENET_STD[c];
            }
        }
    }
    let f = |v: &serde_json::Value| v.as_f64().unwrap() as f32;
    let state: Vec<f32> = reference["state"]
        .as_array()
        .unwrap()
        .iter()
        .map(f)
        .collect();
    let train = &reference["train"];
    let norm = |x: &[f32], m: &[f32], s: &[f32]| -> Vec<f32> {
        x.iter()
            .zip(m)
            .zip(s)
            .map(|((x, m), s)| (x - m) / (s + 1e-8))
            .collect()
    };
    let mut actions = Vec::new();
    for row in train["actions"].as_array().unwrap() {
        let row: Vec<f32> = row.as_array().unwrap().iter().map(f).collect();
        actions.extend(norm(&row, &stats.action_mean, &stats.action_std));
    }
    let batch = Batch {
        n: 1,
        images,
        state: norm(&state, &stats.state_mean, &stats.state_std),
        actions,
        pad: train["pad"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_bool().unwrap())
            .collect(),
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut g = Graph::new(&spec, &p, Some(&mut rng)).mean_latent();
    let out = g.forward(&batch);
    let (loss, l1, kl) = out.loss.unwrap();
    let v = |id| f64::from(g.tape.value(id)[0]);
    let (loss, l1, kl) = (v(loss), v(l1), v(kl));
    let want = |k: &str| train[k].as_f64().unwrap();
    eprintln!(
        "loss {loss:.6} (L1 {l1:.6}, KL {kl:.6}); LeRobot {:.6} ({:.6}, {:.6})",
        want("loss"),
        want("l1"),
        want("kld")
    );
    for (ours, theirs) in [(loss, want("loss")), (l1, want("l1")), (kl, want("kld"))] {
        assert!(
            (ours - theirs).abs() <= 1e-4 * theirs.abs().max(1.0),
            "{ours} vs {theirs}"
        );
    }
}
