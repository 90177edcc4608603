//! Single-thread latency of one policy step: ONNX Runtime on the fp32 and the int8 model,
//! pfp-net's native int8 engine on the same int8 file, and pfp-net's fp32 Rust forward pass
//! for reference. Calls are interleaved (fp32, int8, native int8, Rust, fp32, …) so that all
//! see the same machine state; median and p99 over 3000 calls each after a warm-up. Then the
//! native engine alone, 3000 calls back to back, and ONNX Runtime fp32 alone likewise (a
//! deployment runs one engine, whose weights then stay as near the core as they fit).
//!
//! Last, ACT (random weights, written in LeRobot's checkpoint layout), natively and exported
//! to ONNX Runtime: per chunk, and per step with the whole chunk queued and with temporal
//! ensembling (a chunk every step). At LeRobot's default size (100 actions per chunk) for a
//! 96×96 and a 640×480 camera, and at the study's small size (20) for a 96×96 camera.
//!
//! Models come from `assets/models/pfp_fp32.onnx` and `pfp_int8.onnx` when they exist, else
//! from a random-weight model exported (and quantized) on the fly. The Rust reference always
//! runs random weights of the same architecture (its cost does not depend on the values).

use std::error::Error;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use pfp_api::Observation;
use pfp_net::{Model, NetPolicy, Normalizer, Params};
use pfp_runtime::{OrtPolicy, RuntimeConfig};
use pfp_sim::{Env, Oracle, SimPaths};

const WARMUP: usize = 200;
const CALLS: usize = 3000;
/// The source of a model file the bench wrote to the temp directory itself.
const RANDOM_WEIGHTS: &str = "random weights";

fn model_file(
    root: &Path,
    name: &str,
    make: impl FnOnce() -> Result<Vec<u8>, Box<dyn Error>>,
) -> Result<(PathBuf, &'static str), Box<dyn Error>> {
    let asset = root.join("assets/models").join(name);
    if asset.is_file() {
        return Ok((asset, "assets/models"));
    }
    let path = std::env::temp_dir().join(format!("pfp-bench-{}-{name}", std::process::id()));
    std::fs::write(&path, make()?)?;
    Ok((path, RANDOM_WEIGHTS))
}

fn observations(root: &Path) -> Result<Vec<Observation>, Box<dyn Error>> {
    let mut env = Env::new(&SimPaths::under(root))?;
    env.reset(7, "train")?;
    let mut out = Vec::new();
    for _ in 0..16 {
        out.push(env.observation()?);
        for _ in 0..4 {
            let a = Oracle.act(&env).0;
            env.step(a);
        }
    }
    Ok(out)
}

fn stats(mut t: Vec<Duration>) -> (f64, f64, f64) {
    t.sort_unstable();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let mean = t.iter().map(|&d| ms(d)).sum::<f64>() / t.len() as f64;
    let p99 = t[(t.len() * 99 / 100).min(t.len() - 1)];
    (ms(t[t.len() / 2]), ms(p99), mean)
}

fn main() -> Result<(), Box<dyn Error>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let reference = Model {
        params: Params::init(pfp_net::Arch::Pfp, 1),
        norm: Normalizer::identity(),
        info: "{\"note\":\"benchmark\"}".into(),
    };
    let fp32_bytes = pfp_onnx::export(&reference);
    let (fp32_path, fp32_src) = model_file(&root, "pfp_fp32.onnx", || Ok(fp32_bytes.clone()))?;
    let (int8_path, int8_src) = model_file(&root, "pfp_int8.onnx", || {
        Ok(pfp_onnx::quantize(&fp32_bytes, 8)?.0)
    })?;
    let config = RuntimeConfig::under(&root);
    let mut fp32 = OrtPolicy::load(&fp32_path, &config)?;
    let mut int8 = OrtPolicy::load(&int8_path, &config)?;
    let mut net = NetPolicy::new(reference);
    let mut native = pfp_onnx::quant_net(&std::fs::read(&int8_path)?)?;
    let obs = observations(&root)?;

    let mut times: [Vec<Duration>; 4] = std::array::from_fn(|_| Vec::with_capacity(CALLS));
    for i in 0..WARMUP + CALLS {
        let o = &obs[i % obs.len()];
        let t0 = Instant::now();
        std::hint::black_box(fp32.infer(o)?);
        let t1 = Instant::now();
        std::hint::black_box(int8.infer(o)?);
        let t2 = Instant::now();
        std::hint::black_box(native.infer(&o.image, &o.proprio));
        let t3 = Instant::now();
        std::hint::black_box(net.infer(o)?);
        let t4 = Instant::now();
        if i >= WARMUP {
            times[0].push(t1 - t0);
            times[1].push(t2 - t1);
            times[2].push(t3 - t2);
            times[3].push(t4 - t3);
        }
    }

    println!(
        "single-thread latency per step, {CALLS} interleaved calls each after {WARMUP} warm-up"
    );
    println!(
        "{:<22} {:>10} {:>10} {:>10}  model",
        "policy", "median ms", "p99 ms", "mean ms"
    );
    let rows = [
        ("ort fp32", fp32_src),
        ("ort int8 (8-bit)", int8_src),
        ("native int8", int8_src),
        ("pfp-net Rust fp32", RANDOM_WEIGHTS),
    ];
    let mut medians = Vec::new();
    for ((name, src), t) in rows.into_iter().zip(times) {
        let (median, p99, mean) = stats(t);
        medians.push(median);
        println!("{name:<22} {median:>10.3} {p99:>10.3} {mean:>10.3}  {src}");
    }
    println!(
        "native int8 is {:.2}x faster than ort fp32 (median)",
        medians[0] / medians[2]
    );
    // Each engine alone, back to back: its weights stay in the caches that the other
    // engines' calls flush in the interleaved loop above.
    let native_alone = alone(&obs, "native int8, alone", int8_src, |o| {
        std::hint::black_box(native.infer(&o.image, &o.proprio));
        Ok(())
    })?;
    let ort_alone = alone(&obs, "ort fp32, alone", fp32_src, |o| {
        std::hint::black_box(fp32.infer(o)?);
        Ok(())
    })?;
    println!(
        "alone, native int8 is {:.2}x faster than ort fp32 (median)",
        ort_alone / native_alone
    );
    act_latency(medians[2], &config)?;
    // Remove only the files this bench wrote itself, never a shipped model (a checkout may
    // itself lie under the temp directory).
    for (p, src) in [(&fp32_path, fp32_src), (&int8_path, int8_src)] {
        if src == RANDOM_WEIGHTS {
            std::fs::remove_file(p).ok();
        }
    }
    Ok(())
}

/// `CALLS` calls of `step` back to back after a warm-up; prints the row, returns the median.
fn alone(
    obs: &[Observation],
    name: &str,
    src: &str,
    mut step: impl FnMut(&Observation) -> Result<(), Box<dyn Error>>,
) -> Result<f64, Box<dyn Error>> {
    let mut t = Vec::with_capacity(CALLS);
    for i in 0..WARMUP + CALLS {
        let o = &obs[i % obs.len()];
        let t0 = Instant::now();
        step(o)?;
        if i >= WARMUP {
            t.push(t0.elapsed());
        }
    }
    let (median, p99, mean) = stats(t);
    println!("{name:<22} {median:>10.3} {p99:>10.3} {mean:>10.3}  {src}");
    Ok(median)
}

/// ACT at LeRobot's default size and at the study's small size, per chunk and per step,
/// beside the native PFP's median.
fn act_latency(pfp_ms: f64, config: &RuntimeConfig) -> Result<(), Box<dyn Error>> {
    use pfp_act::fixture::Fixture;
    println!(
        "ACT, one thread: LeRobot's default size (resnet18, dim 512, 4+1 layers, chunk 100) \
         and the study's small size (dim 256, feed-forward 1024, chunk 20)"
    );
    println!(
        "{:<22} {:>10} {:>10} {:>16} {:>18} {:>14}",
        "size, camera",
        "weights M",
        "chunk ms",
        "per step, queue",
        "per step, ensemble",
        "ORT chunk ms"
    );
    let sizes = [
        ("default", Fixture::lerobot_default(96, 96), 20usize),
        ("default", Fixture::lerobot_default(480, 640), 5),
        ("small", Fixture::small(96, 96), 40),
    ];
    for (name, fixture, calls) in sizes {
        let [h, w] = fixture.cameras[0].1;
        let dir = tempfile::tempdir()?;
        fixture.write(dir.path())?;
        let ck = pfp_act::Checkpoint::open(dir.path())?;
        let net = pfp_act::ActNet::load(&ck)?;
        let image: Vec<u8> = (0..h * w * 3).map(|i| (i * 31 % 251) as u8).collect();
        let state = [1.0f32, -2.0, 3.0, 0.5, 10.0, 40.0];
        let input = pfp_act::ActInput {
            images: vec![&image],
            state: Some(&state),
            env_state: None,
        };
        let mut t = Vec::with_capacity(calls);
        for i in 0..calls + 1 {
            let t0 = Instant::now();
            std::hint::black_box(net.predict_chunk(&input)?);
            if i > 0 {
                t.push(t0.elapsed());
            }
        }
        let (median, _, _) = stats(t);
        // The same checkpoint exported to ONNX and run by ONNX Runtime, one thread.
        let onnx = dir.path().join("act.onnx");
        std::fs::write(&onnx, pfp_onnx::encode(&pfp_onnx::export_act(&net)?))?;
        let mut ort = pfp_runtime::OrtAct::load(&onnx, config)?;
        let mut t = Vec::with_capacity(calls);
        for i in 0..calls + 1 {
            let t0 = Instant::now();
            std::hint::black_box(ort.predict_chunk(&[&image], &[&state])?);
            if i > 0 {
                t.push(t0.elapsed());
            }
        }
        let (ort_median, _, _) = stats(t);
        println!(
            "{:<22} {:>10.1} {median:>10.1} {:>16.3} {median:>18.1} {ort_median:>14.1}",
            format!("{name}, {w}x{h}"),
            ck.parameters as f64 / 1e6,
            median / fixture.n_action_steps as f64
        );
    }
    println!("native int8 PFP, same run: {pfp_ms:.3} ms per step");
    Ok(())
}
