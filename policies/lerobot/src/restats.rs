//! Recomputing a data set's statistics from its frames: LeRobot's `recompute_stats`.
//!
//! Each episode's statistics of its vector features are computed again from its data files,
//! and of its cameras from its decoded video (the pixels sampled as the recorder samples
//! them); the time columns keep theirs, the index columns get the new set's. `stats.json` is
//! aggregated from them. The set is rebuilt beside and swapped in as [`crate::delete_episodes`]
//! does: a kill leaves the old set or the new one.

use std::path::Path;

use crate::error::{LeRobotError, Result};
use crate::meta::video_file_path;
use crate::rebuild::{fresh_work_dir, own_tasks, parts_of, read_set, swap_in, write_subset};
use crate::spec::CameraFeature;
use crate::stats::Stats;
use crate::tables::EpisodeRow;

/// One histogram per channel of the frames `from_s .. + frames` of `video`, sampled as the
/// recorder samples.
pub(crate) fn video_histograms(
    video: &Path,
    from_s: f64,
    frames: u64,
    camera: &CameraFeature,
) -> Result<[[u64; 256]; 3]> {
    let mut h = [[0u64; 256]; 3];
    let size = (camera.width, camera.height);
    let decoded = crate::video::decode_frames(video, from_s, frames, size, |frame| {
        crate::episode::sample_histogram(&mut h, frame, camera.width, camera.height);
    })?;
    if decoded != frames {
        return Err(LeRobotError::FrameCount {
            path: video.to_path_buf(),
            video: decoded,
            rows: frames,
        });
    }
    Ok(h)
}

/// Recomputes the statistics of the data set at `root` (see the module docs). Returns the
/// number of episodes.
pub fn recompute_stats(root: &Path) -> Result<u64> {
    let (spec, rows) = read_set(root)?;
    let keys: Vec<&str> = spec.vectors.iter().map(|v| v.key.as_str()).collect();
    let vectors = crate::read::read_all_episode_vectors(root, &keys)?;
    let mut new_rows: Vec<EpisodeRow> = Vec::with_capacity(rows.len());
    for (row, (episode, vs)) in rows.iter().zip(&vectors) {
        if *episode != row.episode_index {
            return Err(LeRobotError::not_a_dataset(
                root,
                format!("episode {episode}'s frames do not follow its table"),
            ));
        }
        let mut stats = row.stats.clone();
        for s in &mut stats {
            if let Some(v) = vs.iter().find(|v| v.key == s.key) {
                let dim = v.names.len().max(1);
                let flat: Vec<f64> = v.frames.iter().flatten().map(|&x| f64::from(x)).collect();
                s.stats = Stats::of_rows(&flat, dim);
            } else if let Some((c, camera)) = spec
                .cameras
                .iter()
                .enumerate()
                .find(|(_, c)| c.key == s.key)
            {
                let v = &row.videos[c];
                let video = video_file_path(root, &camera.key, v.chunk, v.file);
                let h = video_histograms(&video, v.from_s, row.length, camera)?;
                s.stats = Stats::of_histograms(&h, row.length);
            }
        }
        new_rows.push(EpisodeRow {
            stats,
            ..row.clone()
        });
    }
    let (tasks, same) = own_tasks(root)?;
    let refs: Vec<&EpisodeRow> = new_rows.iter().collect();
    let parts = parts_of(root, &refs, &same);
    let work = fresh_work_dir(root)?;
    write_subset(&parts, &tasks, &spec, &[], &work)?;
    swap_in(root, &work)?;
    Ok(new_rows.len() as u64)
}
