//! Cutting the still frames off the start and end of episodes, crash-safe: `trim`.
//!
//! An episode's *still start* is the longest run of its first frames over which every entry of
//! its action spans less than the rule's range: the review's "still" rule, applied to a stretch
//! of an episode instead of the whole. Its *still end* is the same run counted back from the
//! last frame, among the frames after the still start. A run is cut when it lasts at least the
//! rule's minimum time; the run's frame next to the motion is kept, so that the kept part
//! starts and ends at rest. An episode still throughout is left whole (that one is for
//! `delete-episodes`, and the review flags it).
//!
//! A cut episode's frames are re-timed from 0 and its videos re-encoded with the recorder's
//! settings (a stream copy cannot start between key frames); its statistics are computed again
//! from the kept frames (vectors exactly, cameras from the decoded video, as `recompute-stats`
//! does). Every other episode is copied as it is. The set is rebuilt beside and swapped in as
//! [`crate::delete_episodes`] does: a kill leaves the old set or the new one.

use std::path::Path;

use crate::error::Result;
use crate::meta::video_file_path;
use crate::read::EpisodeVector;
use crate::rebuild::{Keep, Part, check_episodes, fresh_work_dir, own_tasks, read_set};
use crate::rebuild::{swap_in, write_subset};
use crate::stats::Stats;
use crate::tables::EpisodeRow;

/// When a stretch at an episode's start or end is still, and how long it must last to be cut.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrimRule {
    /// A stretch is still while every action entry spans less than this (the action's units).
    pub still_range: f32,
    /// A still start or end shorter than this is kept (seconds).
    pub min_still_s: f64,
}

/// What a trim cuts from one episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct EpisodeTrim {
    pub episode: u64,
    /// Its frames before the trim.
    pub frames: u64,
    /// Frames cut at the start.
    pub head: u64,
    /// Frames cut at the end.
    pub tail: u64,
    /// Still from its first frame to its last: left whole.
    pub still_throughout: bool,
}

impl EpisodeTrim {
    /// The frames it keeps.
    pub fn kept(&self) -> u64 {
        self.frames - self.head - self.tail
    }

    pub fn cut(&self) -> bool {
        self.head + self.tail > 0
    }
}

/// The length of the longest run of `frames` (in the order given) over which every entry
/// spans less than `range`.
fn still_run<'a>(frames: impl Iterator<Item = &'a Vec<f32>>, range: f32) -> u64 {
    let (mut lo, mut hi) = (Vec::<f32>::new(), Vec::<f32>::new());
    let mut run = 0u64;
    for f in frames {
        if lo.is_empty() {
            (lo, hi) = (f.clone(), f.clone());
        }
        for ((l, h), &v) in lo.iter_mut().zip(hi.iter_mut()).zip(f) {
            (*l, *h) = (l.min(v), h.max(v));
        }
        if lo.iter().zip(&hi).any(|(l, h)| h - l >= range) {
            break;
        }
        run += 1;
    }
    run
}

/// What `rule` cuts from episode `episode`, whose actions at `fps` are `actions`.
pub fn plan_episode(episode: u64, actions: &[Vec<f32>], fps: f64, rule: &TrimRule) -> EpisodeTrim {
    let n = actions.len() as u64;
    let min_frames = ((rule.min_still_s * fps).ceil() as u64).max(2);
    let head_run = still_run(actions.iter(), rule.still_range);
    let mut trim = EpisodeTrim {
        episode,
        frames: n,
        head: 0,
        tail: 0,
        still_throughout: n > 0 && head_run == n,
    };
    if trim.still_throughout || n == 0 {
        return trim;
    }
    let tail_run = still_run(actions[head_run as usize..].iter().rev(), rule.still_range);
    if head_run >= min_frames {
        trim.head = head_run - 1;
    }
    if tail_run >= min_frames {
        trim.tail = tail_run - 1;
    }
    trim
}

/// What `rule` would cut from each episode of the data set at `root` (all of them, or those
/// in `only`), in episode order.
pub fn plan_trim(root: &Path, rule: &TrimRule, only: Option<&[u64]>) -> Result<Vec<EpisodeTrim>> {
    let (spec, rows) = read_set(root)?;
    let actions = crate::read::read_all_episode_vectors(root, &["action"])?;
    plan_from(root, &rows, f64::from(spec.fps), &actions, rule, only)
}

/// The plan of [`plan_trim`] from the set's rows and its episodes' vectors (`action` among
/// them), read once by the caller.
fn plan_from(
    root: &Path,
    rows: &[EpisodeRow],
    fps: f64,
    episodes: &[(u64, Vec<EpisodeVector>)],
    rule: &TrimRule,
    only: Option<&[u64]>,
) -> Result<Vec<EpisodeTrim>> {
    if let Some(only) = only {
        check_episodes(root, rows, only)?;
    }
    Ok(episodes
        .iter()
        .filter(|(e, _)| only.is_none_or(|o| o.contains(e)))
        .map(|(e, vs)| {
            let action = vs.iter().find(|v| v.key == "action");
            let frames = action.map_or(&[][..], |a| a.frames.as_slice());
            plan_episode(*e, frames, fps, rule)
        })
        .collect())
}

/// Trims the data set at `root` by `rule` (all episodes, or those in `only`; see the module
/// docs) and returns what was cut from each. A set with nothing to cut is not rewritten.
pub fn trim_episodes(
    root: &Path,
    rule: &TrimRule,
    only: Option<&[u64]>,
) -> Result<Vec<EpisodeTrim>> {
    let (spec, rows) = read_set(root)?;
    let keys: Vec<&str> = spec.vectors.iter().map(|v| v.key.as_str()).collect();
    let vectors = crate::read::read_all_episode_vectors(root, &keys)?;
    let plan = plan_from(root, &rows, f64::from(spec.fps), &vectors, rule, only)?;
    if !plan.iter().any(EpisodeTrim::cut) {
        return Ok(plan);
    }
    let fps = f64::from(spec.fps);
    let mut new_rows: Vec<(EpisodeRow, Option<Keep>)> = Vec::with_capacity(rows.len());
    for row in &rows {
        let Some(t) = plan
            .iter()
            .find(|t| t.episode == row.episode_index && t.cut())
        else {
            new_rows.push((row.clone(), None));
            continue;
        };
        let keep = Keep {
            start: t.head,
            len: t.kept(),
        };
        let kept = keep.start as usize..(keep.start + keep.len) as usize;
        let own = vectors.iter().find(|(e, _)| *e == row.episode_index);
        let mut stats = row.stats.clone();
        for s in &mut stats {
            if let Some(v) = own.and_then(|(_, vs)| vs.iter().find(|v| v.key == s.key)) {
                let dim = v.names.len().max(1);
                let flat: Vec<f64> = v.frames[kept.clone()]
                    .iter()
                    .flatten()
                    .map(|&x| f64::from(x))
                    .collect();
                s.stats = Stats::of_rows(&flat, dim);
            } else if let Some(c) = spec.cameras.iter().position(|c| c.key == s.key) {
                let (camera, v) = (&spec.cameras[c], &row.videos[c]);
                let video = video_file_path(root, &camera.key, v.chunk, v.file);
                let from_s = v.from_s + keep.start as f64 / fps;
                let h = crate::restats::video_histograms(&video, from_s, keep.len, camera)?;
                s.stats = Stats::of_histograms(&h, keep.len);
            }
        }
        new_rows.push((
            EpisodeRow {
                stats,
                ..row.clone()
            },
            Some(keep),
        ));
    }
    let (tasks, same) = own_tasks(root)?;
    let parts: Vec<Part> = new_rows
        .iter()
        .map(|(row, keep)| Part {
            root,
            row,
            tasks: &same,
            keep: *keep,
        })
        .collect();
    let work = fresh_work_dir(root)?;
    write_subset(&parts, &tasks, &spec, &[], &work)?;
    swap_in(root, &work)?;
    Ok(plan)
}

#[cfg(test)]
mod tests {
    use super::*;

    const RULE: TrimRule = TrimRule {
        still_range: 2.0,
        min_still_s: 0.5,
    };

    /// `rest` still frames, a ramp of `moving` frames 1 unit apart, then `rest_end` still ones.
    fn episode(rest: usize, moving: usize, rest_end: usize) -> Vec<Vec<f32>> {
        let mut v = vec![vec![10.0, 50.0]; rest];
        v.extend((1..=moving).map(|t| vec![10.0 + t as f32, 50.0]));
        let last = 10.0 + moving as f32;
        v.extend(std::iter::repeat_n(vec![last, 50.0], rest_end));
        v
    }

    #[test]
    fn still_ends_are_cut_keeping_the_frame_next_to_the_motion() {
        let t = plan_episode(0, &episode(30, 40, 20), 30.0, &RULE);
        // The start's run ends where the ramp reaches 2 units; the end's run likewise.
        assert_eq!((t.head, t.tail, t.kept()), (30, 21, 39), "{t:?}");
        // The kept part starts at rest, within the range of the cut frames.
        let e = episode(30, 40, 20);
        assert!((e[t.head as usize][0] - e[0][0]).abs() < RULE.still_range);
        // Trimming the kept part again cuts nothing.
        let kept = &e[t.head as usize..(t.head + t.kept()) as usize];
        let again = plan_episode(0, kept, 30.0, &RULE);
        assert!(!again.cut(), "{again:?}");
    }

    #[test]
    fn short_still_ends_and_still_episodes_are_left_whole() {
        let t = plan_episode(0, &episode(10, 40, 5), 30.0, &RULE);
        assert!(!t.cut(), "under 0.5 s at each end: {t:?}");
        let t = plan_episode(0, &episode(10, 40, 5), 15.0, &RULE);
        assert_eq!(
            (t.head, t.tail),
            (10, 0),
            "at 15 fps 11 frames last 0.73 s: {t:?}"
        );
        let still = plan_episode(3, &episode(60, 0, 0), 30.0, &RULE);
        assert!(still.still_throughout && !still.cut(), "{still:?}");
        assert_eq!(plan_episode(4, &[], 30.0, &RULE).kept(), 0);
    }

    #[test]
    fn a_jump_between_two_still_stretches_keeps_both_sides_of_it() {
        let mut e = vec![vec![0.0]; 30];
        e.extend(vec![vec![20.0]; 30]);
        let t = plan_episode(0, &e, 30.0, &RULE);
        assert_eq!((t.head, t.tail, t.kept()), (29, 29, 2), "{t:?}");
    }
}
