//! `pfp domain …`: simulator domains made from a real camera view.

use std::path::PathBuf;

use clap::{Args, Subcommand};

use pfp_lab::desk::{self, SURFACES, Snapshot};

#[derive(Debug, Args)]
pub struct DomainArgs {
    #[command(subcommand)]
    pub command: DomainCommand,
}

#[derive(Debug, Subcommand)]
pub enum DomainCommand {
    /// A training domain from one calibrated camera view: the camera pose and field of view
    /// from the calibration (jitter sized from its error), the table, cube and target colours
    /// from a snapshot with the cube and the target at their nominal places, the cube's size
    /// and mass as measured (`--cube-edge-mm`, `--cube-mass-g`); the rest from `--base`.
    FromCamera(FromCameraArgs),
}

#[derive(Debug, Args)]
pub struct FromCameraArgs {
    /// The camera pose file (`pfp camera-calibrate` or the app's calibration tool).
    #[arg(long)]
    pub pose: PathBuf,
    /// A PNG snapshot of the desk from that camera, cube and target at their nominal places.
    #[arg(long)]
    pub snapshot: PathBuf,
    /// The domain every other knob comes from: a name from assets/domains.toml or a domain
    /// file.
    #[arg(long, default_value = "train")]
    pub base: String,
    /// The domain file to write (`.toml`).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the snapshot with the masks the colours were read from drawn over it.
    #[arg(long)]
    pub masks: Option<PathBuf>,
    /// Keep the base domain's camera instead of the calibration's (to measure what the
    /// calibration contributes).
    #[arg(long)]
    pub keep_base_camera: bool,
    /// Keep the base domain's colours instead of the snapshot's (to measure what the colour
    /// estimates contribute).
    #[arg(long)]
    pub keep_base_colours: bool,
    /// The cube's edge length as measured with a ruler, in millimetres (randomised by ±1 mm).
    /// Without it the cube's size is the base domain's.
    #[arg(long, value_name = "MM", allow_negative_numbers = true)]
    pub cube_edge_mm: Option<f64>,
    /// The cube's mass as weighed, in grams (randomised by ±10 %). Without it the mass is the
    /// base domain's.
    #[arg(long, value_name = "G", allow_negative_numbers = true)]
    pub cube_mass_g: Option<f64>,
    /// Put MIN to MAX of the simulator's distractor objects (a box, a mug, a ball, a pen) on
    /// the table of each episode, for a desk with other things on it (`2-4`; at most 4).
    /// Adapting to recordings of a cluttered desk needs them: see app/README.md.
    #[arg(long, value_name = "MIN-MAX", value_parser = parse_distractors)]
    pub distractors: Option<[u32; 2]>,
}

/// `MIN-MAX` (or one number) of distractors, at most 4.
fn parse_distractors(s: &str) -> Result<[u32; 2], String> {
    let bad = || format!("expected MIN-MAX with 0 ≤ MIN ≤ MAX ≤ 4, such as 2-4, not `{s}`");
    let (lo, hi) = s.split_once('-').unwrap_or((s, s));
    let [lo, hi] = [lo, hi].map(|n| n.trim().parse::<u32>().ok());
    match (lo, hi) {
        (Some(lo), Some(hi)) if lo <= hi && hi <= 4 => Ok([lo, hi]),
        _ => Err(bad()),
    }
}

pub fn run(args: DomainArgs) -> anyhow::Result<()> {
    match args.command {
        DomainCommand::FromCamera(a) => from_camera(a),
    }
}

fn from_camera(args: FromCameraArgs) -> anyhow::Result<()> {
    let snapshot = Snapshot::load_png(&args.snapshot)?;
    let options = desk::Options {
        keep_camera: args.keep_base_camera,
        keep_colours: args.keep_base_colours,
        cube: desk::MeasuredCube {
            edge_mm: args.cube_edge_mm,
            mass_g: args.cube_mass_g,
        },
        distractors: args.distractors,
    };
    let desk = desk::make_domain(&args.pose, &snapshot, &args.base, &args.out, options)?;
    let c = &desk.domain.camera;
    println!(
        "camera at [{:.3}, {:.3}, {:.3}] m looking at [{:.3}, {:.3}, 0] m, fovy {:.1}–{:.1}°, \
         position jitter {:.1} mm",
        c.pos_m[0],
        c.pos_m[1],
        c.pos_m[2],
        c.lookat_m[0],
        c.lookat_m[1],
        c.fovy_deg[0],
        c.fovy_deg[1],
        c.pos_jitter_m * 1e3
    );
    println!("{}", pfp_lab::desk_cube::summary(&desk.domain));
    for s in &desk.surfaces {
        println!("{s}");
    }
    if let Some(path) = &args.masks {
        let rgb = desk::draw_masks(&snapshot, &desk);
        pfp_lab::image::write_png(path, snapshot.width, snapshot.height, &rgb)?;
        println!(
            "masks ({}: yellow, magenta, cyan) drawn in {}",
            SURFACES.join(", "),
            path.display()
        );
    }
    println!("wrote {}", args.out.display());
    Ok(())
}
