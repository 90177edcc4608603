//! `pfp export`: a trained model (safetensors) to an fp32 ONNX file with the normalisation
//! folded in.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// A model.safetensors written by `pfp train` or `pfp dagger`.
    #[arg(long)]
    pub model: PathBuf,
    /// The ONNX file to write.
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: ExportArgs) -> anyhow::Result<()> {
    let model = pfp_net::Model::load(&args.model)?;
    let bytes = pfp_onnx::export(&model);
    std::fs::write(&args.out, &bytes).with_context(|| format!("writing {}", args.out.display()))?;
    println!(
        "exported {} ({} network, {} parameters) to {}: {} bytes",
        args.model.display(),
        model.arch(),
        model.arch().param_count(),
        args.out.display(),
        bytes.len()
    );
    Ok(())
}
