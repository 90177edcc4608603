//! Which engine runs a PFP-family ONNX file, chosen at start-up (`--engine`): ONNX Runtime on
//! the file as it is, ONNX Runtime's integer kernels on the file rewritten to integer
//! operators, or pfp-net's native int8 engine on one of its kernels. `auto` times the
//! engines this CPU runs on a few steps and takes the fastest.

use std::fmt;
use std::path::Path;
use std::str::FromStr;
use std::time::Instant;

use anyhow::Context as _;

use pfp_api::{IMAGE_SIDE, Observation, PROPRIO_DIM};
use pfp_net::Int8Kernel;

use crate::policy::{PolicyChoice, load_policy};

/// Steps timed per engine by `auto`, after [`WARMUP`] untimed ones.
const TIMED: usize = 15;
const WARMUP: usize = 5;

/// `--engine`: which engine runs an ONNX model file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Engine {
    /// A quantized file: time ONNX Runtime and the native int8 engine (its fastest kernel on
    /// this CPU) on a few steps and take the faster. An fp32 file: ONNX Runtime.
    #[default]
    Auto,
    /// ONNX Runtime on the file as it is (a weight-only int8 file is dequantized at load and
    /// runs on fp32 kernels).
    Ort,
    /// ONNX Runtime's integer kernels, on the quantized file rewritten to `ConvInteger` and
    /// `MatMulInteger` at load.
    OrtInteger,
    /// pfp-net's native int8 engine: the fastest kernel this CPU runs, or the one named.
    Native(Option<Int8Kernel>),
}

impl FromStr for Engine {
    type Err = anyhow::Error;

    fn from_str(s: &str) -> anyhow::Result<Self> {
        Ok(match s {
            "auto" => Self::Auto,
            "ort" => Self::Ort,
            "ort-integer" => Self::OrtInteger,
            "native" => Self::Native(None),
            _ => match s.strip_prefix("native-") {
                Some(k) => Self::Native(Some(k.parse()?)),
                None => anyhow::bail!(
                    "unknown engine `{s}`: give auto, ort, ort-integer, native or native-KERNEL \
                     (portable, avx2, avx-vnni, avx512-vnni, neon-dot)"
                ),
            },
        })
    }
}

impl fmt::Display for Engine {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Auto => f.write_str("auto"),
            Self::Ort => f.write_str("ort"),
            Self::OrtInteger => f.write_str("ort-integer"),
            Self::Native(None) => f.write_str("native"),
            Self::Native(Some(k)) => write!(f, "native-{k}"),
        }
    }
}

/// The `--engine` option of the commands that run a policy.
#[derive(Debug, Clone, clap::Args)]
pub struct EngineArgs {
    /// Which engine runs an ONNX model file: `auto` (a quantized file: the faster of ONNX
    /// Runtime and the native int8 engine, timed on a few steps at start-up; an fp32 file:
    /// ONNX Runtime), `ort`, `ort-integer` (ONNX Runtime's integer kernels), `native` (the
    /// fastest int8 kernel this CPU has) or `native-KERNEL` (portable, avx2, avx-vnni,
    /// avx512-vnni, neon-dot). Every int8 kernel gives the same results.
    #[arg(long, default_value = "auto")]
    pub engine: Engine,
}

/// What [`choose`] decided, for the log and the evaluation summary.
#[derive(Debug, Clone, PartialEq)]
pub struct Chosen {
    /// `ort`, `ort-integer` or `native-KERNEL`.
    pub engine: String,
    /// One line: the engine, its kernel, and for `auto` the timings it chose by.
    pub why: String,
}

fn quantized(path: &Path) -> anyhow::Result<bool> {
    let bytes =
        std::fs::read(path).with_context(|| format!("reading model file {}", path.display()))?;
    Ok(pfp_onnx::quant_net(&bytes).is_ok())
}

/// An engine that runs only quantized files refuses an fp32 one.
fn require_quantized(path: &Path, engine: Engine) -> anyhow::Result<()> {
    anyhow::ensure!(
        quantized(path)?,
        "--engine {engine} runs quantized models; {} is not one (quantize it with \
         `pfp quantize --model FILE --bits 8 --out FILE`, or use --engine ort)",
        path.display()
    );
    Ok(())
}

/// Resolves `engine` for `choice`: an ONNX file (`.onnx`, or `native:FILE`) becomes the
/// choice that runs it on the engine picked; any other policy is returned as it is (and
/// `--engine` other than `auto` is then an error).
pub fn choose(
    choice: PolicyChoice,
    engine: Engine,
) -> anyhow::Result<(PolicyChoice, Option<Chosen>)> {
    let (path, native_asked) = match &choice {
        PolicyChoice::Onnx(p) | PolicyChoice::OrtInteger(p) => (p.clone(), false),
        PolicyChoice::Native(p, _) => (p.clone(), true),
        _ => {
            anyhow::ensure!(
                engine == Engine::Auto,
                "--engine {engine} applies to ONNX model files only"
            );
            return Ok((choice, None));
        }
    };
    if !path.is_file() {
        // Leave a missing file to the loader, whose error names it as every command does.
        return Ok((choice, None));
    }
    let engine = match (engine, native_asked) {
        (Engine::Auto, true) => Engine::Native(None),
        (e, _) => e,
    };
    let named = |c: PolicyChoice, why: String| -> anyhow::Result<_> {
        let engine = label(&c);
        Ok((c, Some(Chosen { engine, why })))
    };
    match engine {
        Engine::Ort => named(
            PolicyChoice::Onnx(path.clone()),
            format!(
                "ONNX Runtime (CPU execution provider, fp32 kernels) on {}",
                path.display()
            ),
        ),
        Engine::OrtInteger => {
            require_quantized(&path, engine)?;
            named(
                PolicyChoice::OrtInteger(path.clone()),
                format!(
                    "ONNX Runtime's integer kernels (ConvInteger, MatMulInteger) on {}",
                    path.display()
                ),
            )
        }
        Engine::Native(k) => {
            require_quantized(&path, engine)?;
            let kernel = match k {
                Some(k) => {
                    anyhow::ensure!(
                        k.usable(),
                        "this CPU cannot run the {k} int8 kernel (it needs {}; it has {})",
                        k.needs(),
                        pfp_net::cpu_features()
                    );
                    k
                }
                None => Int8Kernel::detect(),
            };
            named(
                PolicyChoice::Native(path.clone(), Some(kernel)),
                format!("native int8 engine, {kernel} kernel, on {}", path.display()),
            )
        }
        Engine::Auto => {
            if !quantized(&path)? {
                return named(
                    PolicyChoice::Onnx(path.clone()),
                    format!("ONNX Runtime on {} (an fp32 model)", path.display()),
                );
            }
            let kernel = Int8Kernel::detect();
            let candidates = [
                PolicyChoice::Onnx(path.clone()),
                PolicyChoice::Native(path.clone(), Some(kernel)),
            ];
            let mut timed = Vec::new();
            for c in candidates {
                let ms = time_steps(&c)?;
                timed.push((c, ms));
            }
            timed.sort_by(|a, b| a.1.total_cmp(&b.1));
            let times = timed
                .iter()
                .map(|(c, ms)| format!("{} {ms:.2} ms", label(c)))
                .collect::<Vec<_>>()
                .join(", ");
            let (best, _) = timed.swap_remove(0);
            let why = format!(
                "{} on {} (auto: fastest per step here, median of {TIMED}: {times}; cpu {})",
                label(&best),
                path.display(),
                pfp_net::cpu_features()
            );
            named(best, why)
        }
    }
}

/// `ort`, `ort-integer` or `native-KERNEL`.
fn label(c: &PolicyChoice) -> String {
    match c {
        PolicyChoice::Onnx(_) => "ort".into(),
        PolicyChoice::OrtInteger(_) => "ort-integer".into(),
        PolicyChoice::Native(_, k) => format!("native-{}", k.unwrap_or_else(Int8Kernel::detect)),
        _ => "policy".into(),
    }
}

/// Median milliseconds per step of `choice` on a mid-grey observation (the cost does not
/// depend on the pixels).
fn time_steps(choice: &PolicyChoice) -> anyhow::Result<f64> {
    let mut policy = load_policy(choice)?.context("not a learned policy")?;
    let obs = Observation {
        image: vec![128; IMAGE_SIDE * IMAGE_SIDE * 3],
        proprio: [0.0; PROPRIO_DIM],
    };
    let mut ms = Vec::with_capacity(TIMED);
    for i in 0..WARMUP + TIMED {
        let t0 = Instant::now();
        std::hint::black_box(policy.act(&obs)?);
        if i >= WARMUP {
            ms.push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    ms.sort_by(f64::total_cmp);
    Ok(ms[ms.len() / 2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn engine_names_parse_back_and_bad_ones_are_refused() {
        for e in [
            Engine::Auto,
            Engine::Ort,
            Engine::OrtInteger,
            Engine::Native(None),
            Engine::Native(Some(Int8Kernel::Avx2)),
            Engine::Native(Some(Int8Kernel::Portable)),
        ] {
            assert_eq!(e.to_string().parse::<Engine>().ok(), Some(e));
        }
        assert!("native-sse2".parse::<Engine>().is_err());
        assert!("tensorrt".parse::<Engine>().is_err());
    }
}
