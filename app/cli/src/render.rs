use std::path::PathBuf;

use anyhow::Context as _;

#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// Domain name from assets/domains.toml (`train`, `target`, `real`), or a domain file
    /// (`.toml`). Repeated: one row of the image per domain.
    #[arg(long, default_value = "train")]
    domain: Vec<String>,
    /// Episodes per row, side by side: seeds `--seed`, `--seed + 1`, …
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=16))]
    count: u64,
    /// Episode seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output PNG file.
    #[arg(long)]
    out: PathBuf,
    /// Image side in pixels (the policy sees 96).
    #[arg(long, default_value_t = 96, value_parser = clap::value_parser!(u32).range(16..=640))]
    size: u32,
    /// Put the cube and the target at their nominal places (a desk snapshot for `pfp domain
    /// from-camera`).
    #[arg(long)]
    nominal: bool,
    /// Also write the calibration target's points (assets/calibration_points.toml) with their
    /// true pixels in this image, as a pairs file for `pfp camera-calibrate`; `--click-noise-px`
    /// adds a hand's error.
    #[arg(long)]
    pairs: Option<PathBuf>,
    /// Standard deviation of the error added to each pixel of `--pairs`, pixels.
    #[arg(long, default_value_t = 0.0)]
    click_noise_px: f64,
}

/// The known points' pixels through the simulator's camera, as a pairs file.
fn pairs_toml(env: &pfp_sim::Env, side: u32, noise_px: f64, seed: u64) -> anyhow::Result<String> {
    use rand::{Rng as _, SeedableRng as _};
    let root = pfp_deploy::paths::repo_root();
    let known = pfp_deploy::load_known_points(&root.join("assets/calibration_points.toml"))?;
    let (pos, xmat, fovy) = env.overview_camera_pose();
    let camera = pfp_deploy::PinholeCamera::from_mujoco(pos, xmat, fovy);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    // Box–Muller: one normal sample of standard deviation `noise_px`.
    let mut normal = move || {
        let (u1, u2): (f64, f64) = (1.0 - rng.random::<f64>(), rng.random::<f64>());
        noise_px.max(0.0) * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    let mut text = format!(
        "# The calibration target's points as the simulator's camera sees them.\nwidth = {side}\nheight = {side}\n"
    );
    for k in &known {
        let Some([u, v]) = camera.project(k.world, side, side) else {
            continue;
        };
        let (du, dv) = (normal(), normal());
        text.push_str(&format!(
            "\n[[pair]]\nworld = [{}, {}, {}]\npixel = [{:.3}, {:.3}]\n",
            k.world[0],
            k.world[1],
            k.world[2],
            u + du,
            v + dv
        ));
    }
    Ok(text)
}

pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    let mut env = pfp_sim::Env::new(&pfp_sim::SimPaths::under(&pfp_deploy::paths::repo_root()))?;
    let single = args.domain.len() == 1 && args.count == 1;
    anyhow::ensure!(
        single || args.pairs.is_none(),
        "--pairs is for one image: one --domain and --count 1"
    );
    let (side, cols) = (args.size as usize, args.count as usize);
    let width = side * cols;
    let mut grid = vec![0u8; width * side * args.domain.len() * 3];
    for (row, domain) in args.domain.iter().enumerate() {
        for col in 0..cols {
            let seed = args.seed + col as u64;
            env.reset(seed, domain)?;
            if args.nominal {
                env.place_nominal();
            }
            let rgb = env.render_overview(args.size)?;
            if let Some(path) = &args.pairs {
                let text = pairs_toml(&env, args.size, args.click_noise_px, seed)?;
                std::fs::write(path, text)
                    .with_context(|| format!("writing {}", path.display()))?;
            }
            for y in 0..side {
                let at = ((row * side + y) * width + col * side) * 3;
                grid[at..at + side * 3].copy_from_slice(&rgb[y * side * 3..(y + 1) * side * 3]);
            }
        }
    }
    let height = side * args.domain.len();
    pfp_lab::image::write_png(&args.out, width as u32, height as u32, &grid)
        .with_context(|| format!("writing {}", args.out.display()))?;
    println!(
        "wrote {} ({width}×{height} px, domain {}, seed {}{})",
        args.out.display(),
        args.domain.join(" / "),
        args.seed,
        if cols > 1 {
            format!("..{}", args.seed + args.count - 1)
        } else {
            String::new()
        }
    );
    Ok(())
}
