//! The AdamW kernel over a flat vector of ACT's small size (18.7 M values, two summed
//! gradients, two threads), first with every value receiving a gradient, then in the state a
//! long ACT run reaches: a quarter of the values have had no gradient for hundreds of steps,
//! so their first moments decayed towards zero. At step 9 679 of the study's ACT run, 4.9 M of
//! 18.7 M first moments were subnormal floats, the slow path of x86's arithmetic.
//!
//! `cargo bench -p pfp-net --bench adamw --profile dev`

use std::time::Instant;

use pfp_net::adamw::{Coefficients, update_flat};

const LEN: usize = 18_732_806;
const STEPS: usize = 12;

fn run(label: &str, idle_every: usize) {
    let mut p = vec![0.01f32; LEN];
    let mut m = vec![0.0f32; LEN];
    let mut v = vec![1e-6f32; LEN];
    let mut g0 = vec![1e-3f32; LEN];
    let mut g1 = vec![-5e-4f32; LEN];
    if idle_every > 0 {
        // No gradient, and a first moment already on its way down, a few steps above the
        // subnormal range at β₁ = 0.9 (its step, lr · m / √v, is subnormal already).
        for i in (0..LEN).step_by(idle_every) {
            g0[i] = 0.0;
            g1[i] = 0.0;
            m[i] = 1e-37;
        }
    }
    let segments = [(0..LEN, 1.0 - 1e-5 * 1e-4)];
    let grads: [(&[f32], f32); 2] = [(&g0, 0.5), (&g1, 0.5)];
    let mut times = Vec::new();
    for step in 1..=STEPS {
        let k = Coefficients::new(0.9, 0.999, 1e-8, 1e-5, 10_000 + step as u64);
        let t = Instant::now();
        update_flat(&k, &mut p, (&mut m, &mut v), &segments, &grads, 1.0, 2);
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{label}: {:.1} ms per update (median of {STEPS}, fastest {:.1})",
        times[STEPS / 2],
        times[0]
    );
}

fn main() {
    run("every value with a gradient", 0);
    run("a quarter without a gradient", 4);
}
