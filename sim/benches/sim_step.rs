//! Benchmark (not a test): median time of one 96×96 render and of one control step, and
//! episodes per minute for the oracle with and without rendering a policy image every step.
//!
//! Run: `cargo bench -p pfp-sim --bench sim_step` (after scripts/setup.sh).

use std::path::Path;
use std::time::Instant;

use pfp_sim::{Env, Oracle, SimPaths};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn p99(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[(v.len() * 99) / 100]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut env = Env::new(&SimPaths::under(&root))?;
    let oracle = Oracle;

    // Render and control step, timed separately over oracle episodes.
    let (mut render_ms, mut step_ms, mut oracle_ms) = (Vec::new(), Vec::new(), Vec::new());
    for seed in 0..20 {
        let mut status = env.reset(seed, "train")?;
        while !status.done {
            let t = Instant::now();
            let obs = env.observation()?;
            render_ms.push(t.elapsed().as_secs_f64() * 1e3);
            std::hint::black_box(&obs);
            let t = Instant::now();
            let (a, _, _) = oracle.act(&env);
            oracle_ms.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            status = env.step(a);
            step_ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    println!(
        "render 96x96: median {:.3} ms, p99 {:.3} ms ({} frames)",
        median(render_ms.clone()),
        p99(render_ms),
        oracle_ms.len()
    );
    println!(
        "control step ({} physics substeps): median {:.3} ms, p99 {:.3} ms",
        pfp_sim::SUBSTEPS,
        median(step_ms.clone()),
        p99(step_ms)
    );
    println!("oracle action (IK): median {:.4} ms", median(oracle_ms));

    for render in [false, true] {
        let t = Instant::now();
        let (mut episodes, mut steps) = (0, 0u64);
        for seed in 100..140 {
            let mut status = env.reset(seed, "train")?;
            while !status.done {
                if render {
                    std::hint::black_box(env.observation()?);
                }
                status = env.step(oracle.act(&env).0);
            }
            episodes += 1;
            steps += u64::from(status.steps);
        }
        let s = t.elapsed().as_secs_f64();
        println!(
            "one core, {}: {:.0} episodes/min, {:.0} steps/s",
            if render {
                "rendering every step"
            } else {
                "no rendering"
            },
            episodes as f64 * 60.0 / s,
            steps as f64 / s
        );
    }
    Ok(())
}
