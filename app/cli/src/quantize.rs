//! `pfp quantize`: post-training weight-only quantization of an ONNX model.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;

#[derive(Debug, Args)]
pub struct QuantizeArgs {
    /// The fp32 ONNX model (from `pfp export`).
    #[arg(long)]
    pub model: PathBuf,
    /// Bits per weight: 8, 6 or 4 (6 and 4 are stored in int8 containers).
    #[arg(long, default_value_t = 8)]
    pub bits: u8,
    /// The quantized ONNX file to write.
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: QuantizeArgs) -> anyhow::Result<()> {
    let bytes =
        std::fs::read(&args.model).with_context(|| format!("reading {}", args.model.display()))?;
    let (out, report) = pfp_onnx::quantize(&bytes, args.bits)
        .with_context(|| format!("quantizing {}", args.model.display()))?;
    std::fs::write(&args.out, &out).with_context(|| format!("writing {}", args.out.display()))?;
    println!(
        "{}-bit weight-only, per output channel: {} weight tensors; {} → {} bytes ({:.2} MB → {:.2} MB); largest weight error {:.2e}",
        report.bits,
        report.tensors,
        report.bytes_before,
        report.bytes_after,
        report.bytes_before as f64 / 1e6,
        report.bytes_after as f64 / 1e6,
        report.max_abs_error
    );
    Ok(())
}
