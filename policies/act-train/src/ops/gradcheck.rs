//! Every operation's backward pass against central finite differences.

#![allow(clippy::unwrap_used)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::attention::AttnShape;
use super::conv::{Kernel, Map};
use crate::tape::{Id, Tape};

/// Checks `∂loss/∂p` for every parameter of `build`, which records a loss over `p`.
fn check(n_params: usize, build: impl for<'a> Fn(&mut Tape<'a>, &'a [f32]) -> Id) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut p: Vec<f32> = (0..n_params).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut g = vec![0.0f32; n_params];
    {
        let mut t = Tape::new();
        let loss = build(&mut t, &p);
        t.backward(loss, &mut g);
    }
    let eval = |p: &[f32]| {
        let mut t = Tape::new();
        let loss = build(&mut t, p);
        f64::from(t.value(loss)[0])
    };
    let h = 1e-3f32;
    let mut worst = 0.0f64;
    let mut scale = 1.0f64;
    for i in 0..n_params {
        let x = p[i];
        p[i] = x + h;
        let up = eval(&p);
        p[i] = x - h;
        let down = eval(&p);
        p[i] = x;
        let num = (up - down) / (2.0 * f64::from(h));
        scale = scale.max(num.abs());
        worst = worst.max((num - f64::from(g[i])).abs());
    }
    assert!(
        worst <= 1e-2 * scale,
        "gradient off by {worst} (scale {scale})"
    );
}

/// A fixed random projection of `y` to a scalar.
fn project(t: &mut Tape<'_>, y: Id) -> Id {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let n = t.len(y);
    let c = t.constant((0..n).map(|_| rng.random_range(-1.0..1.0)).collect());
    t.linear(y, 1, c, None, 1)
}

#[test]
fn dense_operations() {
    // x 3×4, w 5×4, b 5, gamma/beta 5, tile 5.
    check(12 + 20 + 5 + 5 + 5 + 5, |t, p| {
        let x = t.param(&p[0..12], 0);
        let w = t.param(&p[12..32], 12);
        let b = t.param(&p[32..37], 32);
        let gamma = t.param(&p[37..42], 37);
        let beta = t.param(&p[42..47], 42);
        let tile = t.param(&p[47..52], 47);
        let y = t.linear(x, 3, w, Some(b), 5);
        let y = t.add_tiled(y, tile);
        let r = t.relu(y);
        let y = t.add(y, r);
        let y = t.layer_norm(y, gamma, beta, 5);
        let y = t.scale(y, 1.5);
        let y = t.dropout(y, 0.3, &mut ChaCha8Rng::seed_from_u64(3));
        project(t, y)
    });
}

#[test]
fn attention_with_padding_and_dropout() {
    let s = AttnShape {
        n: 2,
        nq: 3,
        nk: 4,
        d: 4,
        heads: 2,
    };
    let (lq, lk) = (s.n * s.nq * s.d, s.n * s.nk * s.d);
    check(lq + 2 * lk, move |t, p| {
        let q = t.param(&p[..lq], 0);
        let k = t.param(&p[lq..lq + lk], lq);
        let v = t.param(&p[lq + lk..], lq + lk);
        let pad = [false, false, true, false, false, false, false, true];
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let y = t.attention((q, k, v), s, Some(&pad), 0.2, &mut rng);
        project(t, y)
    });
}

#[test]
fn backbone_operations() {
    let m = Map {
        c: 2,
        n: 2,
        h: 7,
        w: 6,
    };
    let (lx, lw) = (m.len(), 3 * 2 * 9);
    check(lx + lw, move |t, p| {
        let x = t.param(&p[..lx], 0);
        let w = t.param(&p[lx..], lx);
        let (y, ym) = t.conv(
            x,
            m,
            w,
            3,
            Kernel {
                k: 3,
                stride: 2,
                pad: 1,
            },
        );
        let y = t.channel_affine(y, ym, vec![0.5, -1.0, 2.0], &[0.1, 0.2, -0.3]);
        let (y, ym) = t.max_pool(y, ym);
        let y = t.to_rows(y, ym);
        project(t, y)
    });
}

#[test]
fn sequences_latent_and_losses() {
    // two parts (2 samples × 1 token, 2 samples × 2 tokens) of width 4, latent params 2×(2·2).
    check(8 + 16 + 8, |t, p| {
        let a = t.param(&p[0..8], 0);
        let b = t.param(&p[8..24], 8);
        let z = t.param(&p[24..32], 24);
        let seq = t.concat_tokens(&[(a, 1), (b, 2)], 2, 4);
        let first = t.take_token(seq, 3, 2, 4);
        let latent = t.reparam(z, 2, vec![0.3, -1.2, 0.7, 0.1]);
        let kl = t.kl(z, 2);
        let target = vec![0.25; 8];
        let weight = vec![1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0];
        let l1 = t.l1(first, target, weight);
        let s = project(t, seq);
        let l = project(t, latent);
        let y = t.add(l1, kl);
        let y = t.add(y, s);
        t.add(y, l)
    });
}
