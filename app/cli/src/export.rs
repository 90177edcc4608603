//! `pfp export`: a trained model (safetensors) or an ACT checkpoint folder to an fp32 ONNX
//! file with the normalisation folded in.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// A model.safetensors written by `pfp train` or `pfp dagger`, or an ACT checkpoint
    /// folder (`pfp train --arch act` or LeRobot's): its graph takes each camera by its
    /// feature key (`uint8 [1, H, W, 3]`) and the state (`float [1, n]`, real units) and
    /// gives `action` (`float [chunk, A]`, real units).
    #[arg(long)]
    pub model: PathBuf,
    /// The ONNX file to write.
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: ExportArgs) -> anyhow::Result<()> {
    if args.model.is_dir() {
        let ck = pfp_act::Checkpoint::open(&args.model)?;
        let net = pfp_act::ActNet::load(&ck)?;
        let bytes = pfp_onnx::encode(&pfp_onnx::export_act(&net)?);
        std::fs::write(&args.out, &bytes)
            .with_context(|| format!("writing {}", args.out.display()))?;
        println!(
            "exported the ACT {} (chunks of {}) to {}: {} bytes",
            args.model.display(),
            ck.config.chunk_size,
            args.out.display(),
            bytes.len()
        );
        return Ok(());
    }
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
