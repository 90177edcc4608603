//! `pfp camera-calibrate`: solves the camera's pose (and field of view) from known world points
//! and where they appear in the image, writes the camera pose file and prints how well each
//! point fits. The GUI's calibration tool does the same from clicks on the live image.

use std::path::PathBuf;

use anyhow::Context as _;

use pfp_deploy::{CameraPoseFile, PairsFile, solve_camera};

#[derive(Debug, clap::Args)]
pub struct CameraCalibrateArgs {
    /// TOML with `width`, `height` and `[[pair]]` entries of `world = [x, y, z]` (metres) and
    /// `pixel = [u, v]`; at least 4 pairs on the table (z = 0).
    #[arg(long)]
    pairs: PathBuf,
    /// The camera's vertical field of view from its data sheet, degrees (default: solved too).
    #[arg(long)]
    fovy_deg: Option<f64>,
    /// The camera pose file to write (`pfp run --camera-pose`, the GUI's Camera pose field).
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: CameraCalibrateArgs) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(&args.pairs)
        .with_context(|| format!("reading {}", args.pairs.display()))?;
    let pairs: PairsFile = toml::from_str(&text)
        .with_context(|| format!("{}: bad pairs file", args.pairs.display()))?;
    if let Some(f) = args.fovy_deg {
        anyhow::ensure!(f > 1.0 && f < 179.0, "--fovy-deg must be in (1, 179)");
    }
    let fit = solve_camera(
        &pairs.pair,
        pairs.width,
        pairs.height,
        args.fovy_deg.map(f64::to_radians),
    )?;
    for (p, e) in pairs.pair.iter().zip(&fit.errors_px) {
        println!("point {:?}: {e:.2} px off", p.world);
    }
    let file = CameraPoseFile::from_fit(&fit, pairs.width, pairs.height, &pairs.pair);
    file.save(&args.out)?;
    println!(
        "camera at {:.3?} m, field of view {:.1}°, reprojection error {:.2} px (rms); wrote {}",
        file.position_m,
        file.fovy_deg,
        fit.rms_px,
        args.out.display()
    );
    if fit.rms_px > 3.0 {
        println!("warning: over 3 px: check the point order and the clicks");
    }
    Ok(())
}
