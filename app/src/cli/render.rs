use std::path::PathBuf;

use anyhow::Context as _;

#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// Domain name from assets/domains.toml (`train` or `target`), or a domain file (`.toml`).
    #[arg(long, default_value = "train")]
    domain: String,
    /// Episode seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output PNG file.
    #[arg(long)]
    out: PathBuf,
    /// Image side in pixels (the policy sees 96).
    #[arg(long, default_value_t = 96, value_parser = clap::value_parser!(u32).range(16..=640))]
    size: u32,
}

pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    let mut env = pfp_sim::Env::new(&pfp_sim::SimPaths::under(&crate::paths::repo_root()))?;
    env.reset(args.seed, &args.domain)?;
    let rgb = env.render_overview(args.size)?;
    crate::image::write_png(&args.out, args.size, args.size, &rgb)
        .with_context(|| format!("writing {}", args.out.display()))?;
    println!(
        "wrote {} ({}×{} px, domain {}, seed {})",
        args.out.display(),
        args.size,
        args.size,
        args.domain,
        args.seed
    );
    Ok(())
}
