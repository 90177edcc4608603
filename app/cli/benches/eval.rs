//! Benchmark (not a test): `pfp eval`'s throughput side by side in one run, each
//! configuration a `pfp eval` process on all cores over the same episodes of both domains:
//! ONNX Runtime int8 with Mesa's rasterizer threads (the set-up before `pfp` rasterized on
//! its calling threads), ONNX Runtime int8, the native int8 engine unbatched and batched (4
//! episodes per worker in lockstep). It prints the wall time, steps/s and where a step's time
//! goes, and checks that the outcomes that must agree do.
//!
//! Run: `cargo bench -p pfp-cli --bench eval --profile dev`; `PFP_BENCH_EPISODES=600` gives
//! the full 600 + 600 figure (default 100 per domain).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

struct Config {
    name: &'static str,
    policy: String,
    batch: u32,
    mesa_threads: bool,
}

struct Outcome {
    wall_s: f64,
    steps: f64,
    successes: [u64; 2],
    per_step_ms: [f64; 3],
    results: Vec<serde_json::Value>,
}

fn run(config: &Config, episodes: u32, dir: &Path, cores: usize) -> Outcome {
    let mut outcome = Outcome {
        wall_s: 0.0,
        steps: 0.0,
        successes: [0; 2],
        per_step_ms: [0.0; 3],
        results: Vec::new(),
    };
    for (d, domain) in ["train", "target"].into_iter().enumerate() {
        let json = dir.join(format!("{}-{domain}.json", config.batch));
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_pfp"));
        cmd.args(["eval", "--policy", &config.policy, "--domain", domain])
            .args(["--episodes", &episodes.to_string(), "--seed", "0"])
            .args(["--batch", &config.batch.to_string()])
            .arg("--json")
            .arg(&json)
            .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("../.."));
        if config.mesa_threads {
            cmd.env("LP_NUM_THREADS", cores.to_string());
        } else {
            cmd.env_remove("LP_NUM_THREADS");
        }
        let status = cmd
            .stdout(std::process::Stdio::null())
            .status()
            .expect("running pfp eval");
        assert!(status.success(), "pfp eval failed for {}", config.name);
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        let steps = summary["mean_steps"].as_f64().unwrap() * f64::from(episodes);
        let wall_s = steps / summary["steps_per_s"].as_f64().unwrap();
        outcome.wall_s += wall_s;
        outcome.steps += steps;
        outcome.successes[d] = summary["successes"].as_u64().unwrap();
        for (k, part) in ["render", "policy", "physics"].into_iter().enumerate() {
            // Weighted by the domain's share of the steps.
            outcome.per_step_ms[k] += summary["time_per_step_ms"][part].as_f64().unwrap() * steps;
        }
        outcome
            .results
            .extend(summary["results"].as_array().unwrap().iter().cloned());
    }
    for v in &mut outcome.per_step_ms {
        *v /= outcome.steps;
    }
    outcome
}

fn main() {
    let episodes: u32 = std::env::var("PFP_BENCH_EPISODES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let model = PathBuf::from("assets/models/pfp_int8.onnx");
    let ort = model.display().to_string();
    let native = format!("native:{}", model.display());
    let configs = [
        Config {
            name: "ORT int8, Mesa threads",
            policy: ort.clone(),
            batch: 1,
            mesa_threads: true,
        },
        Config {
            name: "ORT int8",
            policy: ort,
            batch: 1,
            mesa_threads: false,
        },
        Config {
            name: "native int8",
            policy: native.clone(),
            batch: 1,
            mesa_threads: false,
        },
        Config {
            name: "native int8, batch 4",
            policy: native,
            batch: 4,
            mesa_threads: false,
        },
    ];
    println!("{episodes} + {episodes} episodes (train + target), seed 0, {cores} workers");
    println!(
        "{:<24} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9}",
        "configuration", "wall s", "steps/s", "render", "policy", "physics", "success"
    );
    let mut outcomes = Vec::new();
    for config in &configs {
        // Each configuration writes only into its own fresh folder, removed with it.
        let dir = tempfile::tempdir().unwrap();
        let o = run(config, episodes, dir.path(), cores);
        println!(
            "{:<24} {:>8.1} {:>8.0} {:>6.2} ms {:>6.2} ms {:>6.2} ms {:>4}/{:<4}",
            config.name,
            o.wall_s,
            o.steps / o.wall_s,
            o.per_step_ms[0],
            o.per_step_ms[1],
            o.per_step_ms[2],
            o.successes[0],
            o.successes[1]
        );
        outcomes.push(o);
    }
    let base = outcomes[0].wall_s;
    for (config, o) in configs.iter().zip(&outcomes).skip(1) {
        println!(
            "{:<24} {:.2}× the first row's speed",
            config.name,
            base / o.wall_s
        );
    }
    assert_eq!(
        outcomes[0].results, outcomes[1].results,
        "Mesa's threads must not change the pixels, so neither the outcomes"
    );
    assert_eq!(
        outcomes[2].results, outcomes[3].results,
        "batched evaluation must give the unbatched outcomes"
    );
    println!("outcomes: identical with and without Mesa's threads, batched and unbatched");
}
