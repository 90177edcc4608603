//! ACT training throughput: forward (with the CVAE encoder), backward and the AdamW step on
//! random batches of one 96×96 camera and a 6-D state and action, two shards on two
//! threads, as `pfp train --arch act` runs them. The same configurations as
//! `scripts/bench_act_train_torch.py` (LeRobot's ACTPolicy in PyTorch), so the figures
//! compare like for like when both run on one machine.
//!
//! `cargo bench -p pfp-act-train --bench act_train --profile dev -- [small|default] [batch]`

use std::time::Instant;

use pfp_act_train::{ActSpec, AdamW, Batch, Graph, calibrate_batch_norms, init};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn spec(size: &str) -> ActSpec {
    let mut s = ActSpec::lerobot_default([96, 96], 6, 6, 100);
    if size == "small" {
        s.chunk_size = 20;
        s.dim_model = 256;
        s.dim_feedforward = 1024;
    }
    s
}

fn batch(spec: &ActSpec, n: usize, rng: &mut ChaCha8Rng) -> Batch {
    let k = spec.chunk_size;
    Batch {
        n,
        images: (0..3 * n * 96 * 96)
            .map(|_| rng.random_range(-2.0..2.0))
            .collect(),
        state: (0..n * 6).map(|_| rng.random_range(-1.0..1.0)).collect(),
        actions: (0..n * k * 6)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect(),
        pad: vec![false; n * k],
    }
}

fn main() {
    // As `pfp train --arch act` runs.
    pfp_act_train::alloc::keep_large_buffers();
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let size = args.first().map_or("small", String::as_str);
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(8);
    let spec = spec(size);
    let mut p = spec.param_set();
    init(&mut p, 0);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let shards: Vec<Batch> = (0..2).map(|_| batch(&spec, n / 2, &mut rng)).collect();
    calibrate_batch_norms(&spec, &mut p, &shards[0]);
    let trained = p.trained_ranges();
    let mut adam = AdamW::new(p.data.len(), 1e-4);
    let mut grads: Vec<Vec<f32>> = vec![vec![0.0; p.data.len()]; 2];
    let (mut fwd, mut bwd, mut opt, mut total) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for step in 0..8 {
        let t0 = Instant::now();
        let times: Vec<(f64, f64)> = std::thread::scope(|s| {
            let hs: Vec<_> = shards
                .iter()
                .zip(grads.iter_mut())
                .enumerate()
                .map(|(k, (b, g))| {
                    let (spec, p) = (&spec, &p);
                    s.spawn(move || {
                        let mut rng = ChaCha8Rng::seed_from_u64((step * 2 + k) as u64);
                        g.fill(0.0);
                        let t = Instant::now();
                        let mut graph = Graph::new(spec, p, Some(&mut rng));
                        let out = graph.forward(b);
                        let f = t.elapsed().as_secs_f64();
                        let t = Instant::now();
                        if let Some((loss, _, _)) = out.loss {
                            graph.tape.backward(loss, g);
                        }
                        (f, t.elapsed().as_secs_f64())
                    })
                })
                .collect();
            hs.into_iter()
                .map(|h| h.join().unwrap_or((f64::NAN, f64::NAN)))
                .collect()
        });
        let t = Instant::now();
        let weighted: Vec<(&[f32], f32)> = grads.iter().map(|g| (g.as_slice(), 0.5)).collect();
        adam.update(&mut p.data, &weighted, 10.0, &trained, 1e-5, 2);
        opt.push(t.elapsed().as_secs_f64());
        fwd.push(times[0].0);
        bwd.push(times[0].1);
        total.push(t0.elapsed().as_secs_f64());
    }
    let med = |v: &mut Vec<f64>| {
        let mut w = v[2..].to_vec();
        w.sort_by(f64::total_cmp);
        w[w.len() / 2] * 1e3
    };
    let step = med(&mut total);
    println!(
        "ACT {size} ({:.1} M values, {:.1} M trained), batch {n} in 2 shards: {step:.0} ms per step \
         (forward {:.0}, backward {:.0}, optimizer {:.0}), {:.1} samples/s",
        p.data.len() as f64 / 1e6,
        p.trained_count() as f64 / 1e6,
        med(&mut fwd),
        med(&mut bwd),
        med(&mut opt),
        n as f64 / step * 1e3
    );
}
