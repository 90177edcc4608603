//! Single-thread latency of one policy step, with the CPU's features and the kernel each
//! engine runs: ONNX Runtime on the fp32 model, on the weight-only int8 model (fp32 kernels
//! after `DequantizeLinear`) and on the same weights rewritten to integer operators
//! (`ConvInteger`/`MatMulInteger`: ONNX Runtime's integer kernels); pfp-net's native int8
//! engine on every kernel this CPU can run; and pfp-net's fp32 Rust forward pass for
//! reference. Calls are interleaved so that all see the same machine state; median and p99
//! over 3000 calls each after a warm-up. Then each engine alone, 3000 calls back to back (a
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

/// One engine under test: its row name, the kernel it runs, where its model came from, and
/// one step.
struct Engine<'a> {
    name: String,
    kernel: String,
    src: &'static str,
    step: Step<'a>,
}

/// One policy step of an engine under test.
type Step<'a> = Box<dyn FnMut(&Observation) -> Result<(), Box<dyn Error>> + 'a>;

/// The op types of an ONNX file's graph, with counts, for the kernel column.
fn op_types(bytes: &[u8]) -> Result<String, Box<dyn Error>> {
    let model = pfp_onnx::decode(bytes)?;
    let mut counts = std::collections::BTreeMap::<String, usize>::new();
    for n in model.graph.iter().flat_map(|g| &g.node) {
        *counts
            .entry(n.op_type.clone().unwrap_or_default())
            .or_default() += 1;
    }
    let heavy = [
        "Conv",
        "Gemm",
        "ConvInteger",
        "MatMulInteger",
        "DequantizeLinear",
    ];
    Ok(counts
        .iter()
        .filter(|(op, _)| heavy.contains(&op.as_str()))
        .map(|(op, n)| format!("{n} {op}"))
        .collect::<Vec<_>>()
        .join(", "))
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
    let int8_bytes = std::fs::read(&int8_path)?;
    // Candidate (a): the same int8 weights on ONNX Runtime's integer kernels.
    let (ops_bytes, _) = pfp_onnx::integer_ops(&int8_bytes, pfp_onnx::MIN_INTEGER_WEIGHTS)?;
    let ops_path = std::env::temp_dir().join(format!("pfp-bench-{}-ops.onnx", std::process::id()));
    std::fs::write(&ops_path, &ops_bytes)?;
    let config = RuntimeConfig::under(&root);
    println!("cpu: {}", pfp_net::cpu_features());
    println!(
        "onnx runtime: CPU execution provider, {} intra-op thread(s); int8 kernels this build \
         can run here: {}",
        config.intra_threads,
        pfp_net::Int8Kernel::available()
            .iter()
            .map(|k| k.name())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let mut fp32 = OrtPolicy::load(&fp32_path, &config)?;
    let mut int8 = OrtPolicy::load(&int8_path, &config)?;
    let mut ops = OrtPolicy::load(&ops_path, &config)?;
    let mut net = NetPolicy::new(reference);
    let base = pfp_onnx::quant_net(&int8_bytes)?;
    let obs = observations(&root)?;
    let mut natives = Vec::new();
    for kernel in pfp_net::Int8Kernel::available() {
        let mut q = base.clone();
        q.set_kernel(kernel)?;
        natives.push(q);
    }

    let mut engines: Vec<Engine> = vec![
        Engine {
            name: "ort fp32".into(),
            kernel: format!("ort fp32: {}", op_types(&std::fs::read(&fp32_path)?)?),
            src: fp32_src,
            step: Box::new(|o| {
                std::hint::black_box(fp32.infer(o)?);
                Ok(())
            }),
        },
        Engine {
            name: "ort int8 weight-only".into(),
            kernel: format!("ort fp32 after DQ: {}", op_types(&int8_bytes)?),
            src: int8_src,
            step: Box::new(|o| {
                std::hint::black_box(int8.infer(o)?);
                Ok(())
            }),
        },
        Engine {
            name: "ort int8 integer ops".into(),
            kernel: format!("ort MLAS integer: {}", op_types(&ops_bytes)?),
            src: int8_src,
            step: Box::new(|o| {
                std::hint::black_box(ops.infer(o)?);
                Ok(())
            }),
        },
    ];
    for q in natives.iter_mut() {
        let kernel = q.kernel();
        engines.push(Engine {
            name: format!("native int8 {kernel}"),
            kernel: format!("native-{kernel} ({})", kernel.needs()),
            src: int8_src,
            step: Box::new(move |o| {
                std::hint::black_box(q.infer(&o.image, &o.proprio));
                Ok(())
            }),
        });
    }
    engines.push(Engine {
        name: "pfp-net Rust fp32".into(),
        kernel: "gemm crate fp32".into(),
        src: RANDOM_WEIGHTS,
        step: Box::new(|o| {
            std::hint::black_box(net.infer(o)?);
            Ok(())
        }),
    });

    let mut times: Vec<Vec<Duration>> = engines.iter().map(|_| Vec::with_capacity(CALLS)).collect();
    for i in 0..WARMUP + CALLS {
        let o = &obs[i % obs.len()];
        for (e, t) in engines.iter_mut().zip(&mut times) {
            let t0 = Instant::now();
            (e.step)(o)?;
            if i >= WARMUP {
                t.push(t0.elapsed());
            }
        }
    }
    println!(
        "single-thread latency per step, {CALLS} interleaved calls each after {WARMUP} warm-up"
    );
    header();
    let mut medians = Vec::new();
    for (e, t) in engines.iter().zip(times) {
        let (median, p99, mean) = stats(t);
        medians.push(median);
        println!(
            "{:<26} {median:>10.3} {p99:>10.3} {mean:>10.3}  {:<15} {}",
            e.name, e.src, e.kernel
        );
    }
    // Each engine alone, back to back: its weights stay in the caches that the other
    // engines' calls flush in the interleaved loop above.
    println!("each alone, {CALLS} calls back to back after {WARMUP} warm-up");
    header();
    let mut alone_ms = Vec::new();
    for e in engines
        .iter_mut()
        .filter(|e| !e.name.starts_with("pfp-net"))
    {
        alone_ms.push((e.name.clone(), alone(&obs, e)?));
    }
    let ort = alone_ms.first().map_or(f64::NAN, |(_, m)| *m);
    if let Some((name, best)) = alone_ms.iter().skip(1).min_by(|a, b| a.1.total_cmp(&b.1)) {
        println!(
            "alone, the fastest int8 engine ({name}) is {:.2}x faster than ort fp32",
            ort / best
        );
    }
    let native_median = engines
        .iter()
        .zip(&medians)
        .find(|(e, _)| e.name.starts_with("native int8"))
        .map_or(f64::NAN, |(_, m)| *m);
    drop(engines);
    act_latency(native_median, &config)?;
    // Remove only the files this bench wrote itself, never a shipped model (a checkout may
    // itself lie under the temp directory).
    std::fs::remove_file(&ops_path).ok();
    for (p, src) in [(&fp32_path, fp32_src), (&int8_path, int8_src)] {
        if src == RANDOM_WEIGHTS {
            std::fs::remove_file(p).ok();
        }
    }
    Ok(())
}

fn header() {
    println!(
        "{:<26} {:>10} {:>10} {:>10}  {:<15} kernel",
        "policy", "median ms", "p99 ms", "mean ms", "model"
    );
}

/// `CALLS` calls of one engine back to back after a warm-up; prints the row, returns the
/// median.
fn alone(obs: &[Observation], e: &mut Engine) -> Result<f64, Box<dyn Error>> {
    let mut t = Vec::with_capacity(CALLS);
    for i in 0..WARMUP + CALLS {
        let o = &obs[i % obs.len()];
        let t0 = Instant::now();
        (e.step)(o)?;
        if i >= WARMUP {
            t.push(t0.elapsed());
        }
    }
    let (median, p99, mean) = stats(t);
    println!(
        "{:<26} {median:>10.3} {p99:>10.3} {mean:>10.3}  {:<15} {}",
        e.name, e.src, e.kernel
    );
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
