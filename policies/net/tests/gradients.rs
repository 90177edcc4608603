//! The analytic gradient of the backward pass agrees with finite differences of the loss,
//! layer by layer, on a small batch with augmentation, for each architecture.
#![allow(clippy::unwrap_used)]

use pfp_net::Arch;
use pfp_net::backward::{Scratch, backward};
use pfp_net::loss::{Targets, loss_and_grads};
use pfp_net::{Activations, IMAGE_BYTES, ImageAug, Inputs, Normalizer, Params, forward};

const B: usize = 3;

struct Fixture {
    images: Vec<u8>,
    augs: Vec<ImageAug>,
    proprio: Vec<f32>,
    state: Vec<f32>,
    grasp: Vec<f32>,
    action: Vec<f32>,
    gripper: Vec<f32>,
    norm: Normalizer,
}

fn fixture() -> Fixture {
    let mut h = 12345u64;
    let mut rnd = move || {
        h ^= h << 13;
        h ^= h >> 7;
        h ^= h << 17;
        (h % 10_000) as f32 / 10_000.0
    };
    let mut norm = Normalizer::identity();
    norm.image_mean = [0.4, 0.5, 0.45];
    norm.image_std = [0.2, 0.25, 0.3];
    Fixture {
        images: (0..B * IMAGE_BYTES)
            .map(|_| (rnd() * 255.0) as u8)
            .collect(),
        augs: vec![
            ImageAug::NONE,
            ImageAug {
                dx: 3.0,
                dy: -2.0,
                scale: 1.06,
                mix: [[1.1, 0.2, 0.0], [0.0, 0.9, 0.1], [-0.1, 0.0, 1.0]],
                offset: [0.02, -0.03, 0.0],
            },
            ImageAug {
                dx: -4.0,
                dy: 4.0,
                ..ImageAug::NONE
            },
        ],
        proprio: (0..B * 11).map(|_| rnd() * 2.0 - 1.0).collect(),
        state: (0..B * 14).map(|_| rnd() * 2.0 - 1.0).collect(),
        grasp: vec![1.0, 0.0, 1.0],
        action: (0..B * 5).map(|_| rnd() * 2.0 - 1.0).collect(),
        gripper: vec![0.0, 1.0, 1.0],
        norm,
    }
}

fn loss(
    p: &Params,
    f: &Fixture,
    act: &mut Activations,
    grads: Option<(&mut Params, &mut Scratch)>,
) -> f64 {
    let inputs = Inputs {
        images: &f.images,
        augs: Some(&f.augs),
        proprio: &f.proprio,
    };
    forward(p, &f.norm, &inputs, act);
    let t = Targets {
        state: &f.state,
        grasp: &f.grasp,
        action: &f.action,
        gripper: &f.gripper,
        action_weight: None,
    };
    let (mut ds, mut da) = (vec![0.0; B * 15], vec![0.0; B * 6]);
    let sums = loss_and_grads(act, &t, 0.7, B, &mut ds, &mut da);
    if let Some((g, sc)) = grads {
        backward(p, act, &ds, &da, g, sc);
    }
    sums.total(0.7)
}

#[test]
fn backward_matches_finite_differences_in_every_layer_of_every_architecture() {
    for arch in Arch::ALL {
        check(arch);
    }
}

fn check(arch: Arch) {
    let f = fixture();
    let mut p = Params::init(arch, 11);
    let mut act = Activations::new(arch, B);
    let mut g = Params::zeros(arch);
    let mut sc = Scratch::new(arch, B);
    loss(&p, &f, &mut act, Some((&mut g, &mut sc)));
    for (l, spec) in arch.layers().iter().enumerate() {
        if !arch.has_layer(l) {
            continue;
        }
        let off = arch.layer_offset(l);
        // The four entries with the largest gradient, weights and biases. A ReLU that flips
        // inside ±eps bends the finite difference, so one of the four may miss the tight bound.
        let mut idx: Vec<usize> = (off..off + spec.params()).collect();
        idx.sort_by(|&a, &b| g.data[b].abs().total_cmp(&g.data[a].abs()));
        let mut close = 0;
        for &i in idx.iter().take(4) {
            // Small enough that few ReLUs flip, large enough for f32 resolution.
            let eps = 1e-3_f32;
            let orig = p.data[i];
            p.data[i] = orig + eps;
            let up = loss(&p, &f, &mut act, None);
            p.data[i] = orig - eps;
            let down = loss(&p, &f, &mut act, None);
            p.data[i] = orig;
            let numeric = (up - down) / (2.0 * f64::from(eps));
            let analytic = f64::from(g.data[i]);
            let scale = analytic.abs().max(numeric.abs()) + 1e-5;
            let rel = (numeric - analytic).abs() / scale;
            assert!(
                rel <= 0.25,
                "{arch} {}: param {} analytic {analytic:e} numeric {numeric:e}",
                spec.name,
                i - off
            );
            if rel <= 0.05 {
                close += 1;
            }
        }
        assert!(
            close >= 3,
            "{arch} {}: only {close} of 4 entries within 5 %",
            spec.name
        );
    }
}
