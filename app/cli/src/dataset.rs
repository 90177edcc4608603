//! `pfp dataset …`: looking at a recorded LeRobot data set, deleting episodes from it.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::{Args, Subcommand};

#[derive(Debug, Args)]
pub struct DatasetArgs {
    #[command(subcommand)]
    pub command: DatasetCommand,
}

#[derive(Debug, Subcommand)]
pub enum DatasetCommand {
    /// Episodes, frames, fps, features and size of a data set.
    Info(InfoArgs),
    /// Deletes episodes; the rest are renumbered from 0 (crash-safe: a kill leaves the old
    /// set or the new one).
    DeleteEpisodes(DeleteArgs),
}

#[derive(Debug, Args)]
pub struct DeleteArgs {
    /// The data set folder.
    pub dir: PathBuf,
    /// Episodes to delete, e.g. `3,7`.
    #[arg(long, value_delimiter = ',', required = true)]
    pub episodes: Vec<u64>,
}

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The data set folder.
    pub dir: PathBuf,
    /// Print the summary as JSON instead.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: DatasetArgs) -> anyhow::Result<()> {
    match args.command {
        DatasetCommand::Info(a) => info(a),
        DatasetCommand::DeleteEpisodes(a) => delete(a),
    }
}

fn delete(args: DeleteArgs) -> anyhow::Result<()> {
    let mut episodes = args.episodes.clone();
    episodes.sort_unstable();
    episodes.dedup();
    let r = pfp_lerobot::delete_episodes(&args.dir, &episodes)
        .with_context(|| format!("deleting episodes from {}", args.dir.display()))?;
    println!(
        "{}: deleted {} episodes ({:?}); {} episodes, {} frames remain, numbered from 0",
        args.dir.display(),
        r.deleted,
        episodes,
        r.kept,
        r.frames
    );
    Ok(())
}

fn info(args: InfoArgs) -> anyhow::Result<()> {
    let s = pfp_lerobot::summarize(&args.dir)
        .with_context(|| format!("reading the data set {}", args.dir.display()))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
        return Ok(());
    }
    println!(
        "{}: LeRobot {} data set, robot {}, {} episodes, {} frames at {} fps ({:.1} s), {:.1} MB",
        args.dir.display(),
        s.codebase_version,
        s.robot_type,
        s.total_episodes,
        s.total_frames,
        s.fps,
        s.total_frames as f64 / s.fps.max(1e-9),
        s.bytes as f64 / 1e6
    );
    println!("features:");
    for f in &s.features {
        println!("  {:<34} {:<8} {:?}", f.key, f.dtype, f.shape);
    }
    println!("episodes:");
    for e in &s.episodes {
        println!(
            "  {:>5}  {:>6} frames  {:>7.1} s  {}",
            e.episode,
            e.frames,
            e.frames as f64 / s.fps.max(1e-9),
            e.tasks.join("; ")
        );
    }
    Ok(())
}
