//! Packing episodes many to a file, as LeRobot does.
//!
//! A file that grows is never written in place: the grown file is built beside the data set
//! (in `.recording/`) and renamed over the old one, so that at any instant the path holds
//! either the old file or the whole new one. A kill between that rename and the commit point
//! (`info.json`) leaves a file with one uncommitted episode at its end, which the next
//! `resume` cuts off again ([`committed_frames`], [`video_prefix`]).
//!
//! Videos are joined by ffmpeg's concat demuxer without re-encoding. Each episode is encoded
//! on its own, so it starts on a key frame and its packets follow the previous episode's; the
//! old file's length is given to the demuxer as exactly `frames / fps` (the container's own
//! duration is rounded, and LeRobot seeks episode `k` at `from_timestamp + t` with a tolerance
//! of 0.1 ms). The joined file's frame count is checked before it replaces the old one.

use std::path::{Path, PathBuf};
use std::process::Command;

use arrow_array::{BooleanArray, RecordBatch};

use crate::error::{IoContext as _, LeRobotError, Result};
use crate::resume::ints;
use crate::spec::VideoCodec;
use crate::tables::{read_parquet, write_parquet};
use crate::video::count_video_frames;

/// Writes to `out` the frames of `current` followed by those of `episode`.
pub(crate) fn appended_frames(current: &Path, episode: &RecordBatch, out: &Path) -> Result<()> {
    let old = read_parquet(current)?;
    let joined = arrow_select::concat::concat_batches(&episode.schema(), &[old, episode.clone()])?;
    write_parquet(out, &joined)
}

/// If the data file `path` holds frames of episodes numbered `committed` or later (an
/// interrupted commit's), writes the file without them to `out` and returns true.
pub(crate) fn committed_frames(path: &Path, committed: u64, out: &Path) -> Result<bool> {
    let batch = read_parquet(path)?;
    let episodes = ints(path, &batch, "episode_index")?;
    if episodes.iter().all(|&e| e < committed) {
        return Ok(false);
    }
    let keep = BooleanArray::from(episodes.iter().map(|&e| e < committed).collect::<Vec<_>>());
    let kept = arrow_select::filter::filter_record_batch(&batch, &keep)?;
    write_parquet(out, &kept)?;
    Ok(true)
}

/// `frames / fps` seconds, as the demuxer reads it (microseconds; the exact frame time rounds
/// to the same tick of any mp4 time base ffmpeg picks for that rate).
fn seconds(frames: u64, fps: u32) -> String {
    format!("{:.6}", frames as f64 / f64::from(fps))
}

/// ffmpeg with `args`, stream-copied into the mp4 `out`.
fn ffmpeg(args: &[String], out: &Path) -> Result<()> {
    let copy = ["-c", "copy", "-f", "mp4"].map(String::from);
    ffmpeg_to(args, &copy, out)
}

/// ffmpeg with the input `args` and the output options `output`, writing `out` (synced).
fn ffmpeg_to(args: &[String], output: &[String], out: &Path) -> Result<()> {
    let result = Command::new("ffmpeg")
        .args(["-hide_banner", "-loglevel", "error", "-y"])
        .args(args)
        .args(output)
        .arg(out)
        .output()
        .map_err(|source| LeRobotError::FfmpegMissing { source })?;
    if !result.status.success() {
        return Err(LeRobotError::Ffmpeg {
            path: out.to_path_buf(),
            message: String::from_utf8_lossy(&result.stderr).trim().to_string(),
        });
    }
    std::fs::File::open(out).and_then(|f| f.sync_all()).at(out)
}

fn check_frames(path: &Path, expected: u64) -> Result<()> {
    let video = count_video_frames(path)?;
    if video != expected {
        return Err(LeRobotError::FrameCount {
            path: path.to_path_buf(),
            video,
            rows: expected,
        });
    }
    Ok(())
}

fn absolute(path: &Path) -> Result<PathBuf> {
    std::path::absolute(path).at(path)
}

/// A concat-demuxer line naming `path` (quotes escaped as the demuxer wants them).
fn file_line(path: &Path) -> Result<String> {
    let text = absolute(path)?.display().to_string().replace('\'', r"'\''");
    Ok(format!("file '{text}'\n"))
}

/// Writes to `out` the videos `parts` (each a file and its frame count at `fps`) one after
/// another, without re-encoding.
pub(crate) fn joined_video(parts: &[(&Path, u64)], fps: u32, out: &Path) -> Result<()> {
    let list = out.with_extension("concat.txt");
    let mut text = String::from("ffconcat version 1.0\n");
    for (path, frames) in parts {
        text.push_str(&file_line(path)?);
        text.push_str(&format!("duration {}\n", seconds(*frames, fps)));
    }
    std::fs::write(&list, text).at(&list)?;
    let args: Vec<String> = ["-f", "concat", "-safe", "0", "-i"]
        .iter()
        .map(|s| s.to_string())
        .chain([list.display().to_string()])
        .collect();
    let result = ffmpeg(&args, out);
    let _ = std::fs::remove_file(&list);
    result?;
    check_frames(out, parts.iter().map(|(_, n)| n).sum())
}

/// ffmpeg's input options for frames `first .. first + frames` of the video `src` at `fps`.
fn cut_args(src: &Path, first: u64, frames: u64, fps: u32) -> Result<Vec<String>> {
    Ok(vec![
        "-ss".into(),
        seconds(first, fps),
        "-i".into(),
        absolute(src)?.display().to_string(),
        "-frames:v".into(),
        frames.to_string(),
        "-an".into(),
    ])
}

/// Writes to `out` frames `first .. first + frames` of the video `src` (at `fps`), without
/// re-encoding; `first` must be an episode's first frame (a key frame).
pub(crate) fn video_segment(
    src: &Path,
    first: u64,
    frames: u64,
    fps: u32,
    out: &Path,
) -> Result<()> {
    ffmpeg(&cut_args(src, first, frames, fps)?, out)?;
    check_frames(out, frames)
}

/// Writes to `out` frames `first .. first + frames` of the video `src` (at `fps`), decoded and
/// encoded again with the recorder's settings for `codec`: a cut that need not start on a key
/// frame. (A stream copy from such a frame starts at the key frame before it, behind an edit
/// list, which readers treat differently; a re-encoded cut starts exactly there.)
pub(crate) fn reencoded_segment(
    src: &Path,
    first: u64,
    frames: u64,
    fps: u32,
    codec: VideoCodec,
    out: &Path,
) -> Result<()> {
    let mut output = vec!["-r".to_string(), fps.to_string()];
    output.extend(crate::video::encoder_args(codec));
    ffmpeg_to(&cut_args(src, first, frames, fps)?, &output, out)?;
    check_frames(out, frames)
}

/// If the video `path` holds more than `frames` frames (an interrupted commit appended an
/// episode), writes its first `frames` frames to `out` and returns true; fewer is an error.
pub(crate) fn video_prefix(path: &Path, frames: u64, fps: u32, out: &Path) -> Result<bool> {
    let found = count_video_frames(path)?;
    if found == frames {
        return Ok(false);
    }
    if found < frames {
        return Err(LeRobotError::FrameCount {
            path: path.to_path_buf(),
            video: found,
            rows: frames,
        });
    }
    video_segment(path, 0, frames, fps, out)?;
    Ok(true)
}
