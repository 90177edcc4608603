use std::path::PathBuf;

use anyhow::Context as _;

#[derive(Debug, clap::Args)]
pub struct SetupMeshesArgs {
    /// Folder with the official SO-101 STL meshes.
    #[arg(long)]
    from: PathBuf,
    /// Output folder for the decimated meshes (same file names).
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: SetupMeshesArgs) -> anyhow::Result<()> {
    let reports = pfp_sim::meshes::decimate_dir(&args.from, &args.out)
        .with_context(|| format!("decimating {}", args.from.display()))?;
    let (before, after): (usize, usize) = reports
        .iter()
        .fold((0, 0), |(b, a), r| (b + r.faces_before, a + r.faces_after));
    for r in &reports {
        println!(
            "{:<45} {:>7} -> {:>5} triangles",
            r.name, r.faces_before, r.faces_after
        );
    }
    println!("{} meshes: {before} -> {after} triangles", reports.len());
    Ok(())
}
