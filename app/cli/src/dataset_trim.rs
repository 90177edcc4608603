//! `pfp dataset trim`: cutting the still frames off the start and end of episodes, by the
//! review's "still" rule.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;

#[derive(Debug, Args)]
pub struct TrimArgs {
    /// The data set folder.
    pub dir: PathBuf,
    /// Only these episodes, e.g. `3,7` or `0-9` (default: every episode).
    #[arg(long)]
    pub episodes: Option<String>,
    /// A still start or end shorter than this is kept (seconds).
    #[arg(long, default_value_t = 0.5)]
    pub min_still_s: f64,
    /// Print what would be cut and change nothing.
    #[arg(long)]
    pub dry_run: bool,
}

pub fn run(args: TrimArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.min_still_s.is_finite() && args.min_still_s >= 0.0,
        "--min-still-s must be a time in seconds, 0 or more (got {})",
        args.min_still_s
    );
    let only = match &args.episodes {
        Some(list) => Some(crate::episode_list::episode_list(list)?),
        None => None,
    };
    let rule = pfp_lerobot::TrimRule {
        still_range: pfp_lab::review::STILL_RANGE_DEG,
        min_still_s: args.min_still_s,
    };
    println!(
        "still: every action entry spans less than {} (the review's still rule, in the set's \
         action units) for at least {:.2} s; the frame next to the motion is kept",
        rule.still_range, rule.min_still_s
    );
    let dir = &args.dir;
    let plan = if args.dry_run {
        pfp_lerobot::plan_trim(dir, &rule, only.as_deref())
    } else {
        pfp_lerobot::trim_episodes(dir, &rule, only.as_deref())
    }
    .with_context(|| format!("trimming {}", dir.display()))?;
    for t in &plan {
        if t.still_throughout {
            println!(
                "  episode {:>4}: still throughout ({} frames), left whole: \
                 `pfp dataset delete-episodes` removes it",
                t.episode, t.frames
            );
        } else if t.cut() {
            println!(
                "  episode {:>4}: {} frames cut at the start, {} at the end; {} of {} kept",
                t.episode,
                t.head,
                t.tail,
                t.kept(),
                t.frames
            );
        }
    }
    let cut: u64 = plan.iter().map(|t| t.head + t.tail).sum();
    let episodes = plan.iter().filter(|t| t.cut()).count();
    let verb = match (args.dry_run, cut) {
        (_, 0) => "nothing to cut; the set is unchanged",
        (true, _) => "would be cut (dry run: nothing changed)",
        (false, _) => "cut",
    };
    if cut == 0 {
        println!("{}: {verb}", dir.display());
    } else {
        println!(
            "{}: {cut} frames from {episodes} of {} episodes {verb}",
            dir.display(),
            plan.len()
        );
    }
    Ok(())
}
