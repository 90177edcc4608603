//! Camera streams to mp4 through the ffmpeg command line: one `ffmpeg` process per camera
//! reading raw RGB frames on its stdin, fed by one named writer thread per episode so that the
//! recording loop never waits for an encoder.

use std::fs::File;
use std::io::{Read as _, Write as _};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;

use crate::error::{IoContext as _, LeRobotError, Result};
use crate::spec::{CameraFeature, VideoCodec};

/// One frame of every camera, in the spec's camera order.
pub(crate) type FrameSet = Vec<Arc<Vec<u8>>>;

/// Encoder settings written into `info.json` next to each camera.
pub(crate) const GOP: u32 = 2;
pub(crate) const PIX_FMT: &str = "yuv420p";

fn ffmpeg_args(camera: &CameraFeature, fps: u32, codec: VideoCodec, out: &Path) -> Vec<String> {
    let mut args: Vec<String> = [
        "-hide_banner",
        "-loglevel",
        "error",
        "-y",
        "-f",
        "rawvideo",
        "-pix_fmt",
        "rgb24",
        "-s",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.push(format!("{}x{}", camera.width, camera.height));
    args.extend(["-r".into(), fps.to_string(), "-i".into(), "-".into()]);
    args.extend(encoder_args(codec));
    args.push(out.display().to_string());
    args
}

/// The recorder's encoder settings for `codec` (codec, quality, key-frame interval, pixel
/// format, mp4), which every re-encoding of a recorded video uses too.
pub(crate) fn encoder_args(codec: VideoCodec) -> Vec<String> {
    let mut args: Vec<String> = match codec {
        VideoCodec::H264 => ["-c:v", "libx264", "-preset", "veryfast", "-crf", "23"],
        VideoCodec::Av1 => ["-c:v", "libsvtav1", "-preset", "10", "-crf", "30"],
    }
    .map(String::from)
    .to_vec();
    args.extend([
        "-g".into(),
        GOP.to_string(),
        "-pix_fmt".into(),
        PIX_FMT.into(),
        "-f".into(),
        "mp4".into(),
    ]);
    args
}

struct Encoder {
    child: Child,
    out: PathBuf,
    log: PathBuf,
}

/// The videos of one episode being recorded.
pub(crate) struct VideoSink {
    encoders: Vec<Encoder>,
    frames: Option<SyncSender<FrameSet>>,
    writer: Option<JoinHandle<std::io::Result<u64>>>,
}

impl VideoSink {
    /// Starts one ffmpeg per camera writing `outs[i]` (logs next to them), and the writer
    /// thread with room for `queue_frames` frame sets.
    pub fn start(
        cameras: &[CameraFeature],
        fps: u32,
        codec: VideoCodec,
        outs: &[PathBuf],
        queue_frames: usize,
    ) -> Result<Self> {
        let mut encoders = Vec::with_capacity(cameras.len());
        let mut stdins = Vec::with_capacity(cameras.len());
        for (camera, out) in cameras.iter().zip(outs) {
            let log = out.with_extension("ffmpeg.log");
            let log_file = File::create(&log).at(&log)?;
            let mut child = Command::new("ffmpeg")
                .args(ffmpeg_args(camera, fps, codec, out))
                .stdin(Stdio::piped())
                .stdout(Stdio::null())
                .stderr(log_file)
                .spawn()
                .map_err(|source| LeRobotError::FfmpegMissing { source })?;
            let stdin = child.stdin.take().ok_or_else(|| LeRobotError::Ffmpeg {
                path: out.clone(),
                message: "no stdin pipe".into(),
            })?;
            stdins.push(stdin);
            encoders.push(Encoder {
                child,
                out: out.clone(),
                log,
            });
        }
        let (tx, rx) = sync_channel(queue_frames.max(1));
        let writer = std::thread::Builder::new()
            .name("pfp-video-writer".into())
            .spawn(move || write_frames(rx, stdins))
            .map_err(|source| LeRobotError::Io {
                path: outs.first().cloned().unwrap_or_default(),
                source,
            })?;
        Ok(Self {
            encoders,
            frames: Some(tx),
            writer: Some(writer),
        })
    }

    /// Queues one frame set without waiting. `Ok(false)`: the queue is full (the encoders are
    /// behind), the frame set was not taken.
    pub fn try_push(&self, frames: FrameSet) -> Result<bool> {
        let Some(tx) = &self.frames else {
            return Ok(false);
        };
        match tx.try_send(frames) {
            Ok(()) => Ok(true),
            Err(TrySendError::Full(_)) => Ok(false),
            Err(TrySendError::Disconnected(_)) => Err(self.failure("the video writer stopped")),
        }
    }

    /// Waits for every queued frame to be encoded and every ffmpeg to exit cleanly; returns the
    /// number of frame sets written.
    pub fn finish(mut self) -> Result<u64> {
        drop(self.frames.take());
        let written = match self.writer.take().map(JoinHandle::join) {
            Some(Ok(Ok(n))) => n,
            Some(Ok(Err(e))) => return Err(self.failure(&format!("writing frames: {e}"))),
            Some(Err(_)) | None => return Err(self.failure("the video writer panicked")),
        };
        for enc in std::mem::take(&mut self.encoders) {
            let mut enc = enc;
            let status = enc.child.wait().at(&enc.out)?;
            if !status.success() {
                return Err(LeRobotError::Ffmpeg {
                    message: format!("exit status {status}: {}", read_log(&enc.log)),
                    path: enc.out,
                });
            }
            File::open(&enc.out)
                .and_then(|f| f.sync_all())
                .at(&enc.out)?;
            let _ = std::fs::remove_file(&enc.log);
        }
        Ok(written)
    }

    fn failure(&self, what: &str) -> LeRobotError {
        let enc = self.encoders.first();
        LeRobotError::Ffmpeg {
            path: enc.map(|e| e.out.clone()).unwrap_or_default(),
            message: format!(
                "{what}: {}",
                enc.map(|e| read_log(&e.log)).unwrap_or_default()
            ),
        }
    }
}

impl Drop for VideoSink {
    /// An episode dropped without `finish` (discarded, or an error): stop the encoders.
    fn drop(&mut self) {
        drop(self.frames.take());
        for enc in &mut self.encoders {
            let _ = enc.child.kill();
            let _ = enc.child.wait();
        }
        if let Some(w) = self.writer.take() {
            let _ = w.join();
        }
    }
}

fn write_frames(rx: Receiver<FrameSet>, mut stdins: Vec<ChildStdin>) -> std::io::Result<u64> {
    let mut n = 0;
    for set in rx {
        for (stdin, frame) in stdins.iter_mut().zip(&set) {
            stdin.write_all(frame)?;
        }
        n += 1;
    }
    for mut stdin in stdins {
        stdin.flush()?;
    }
    Ok(n)
}

fn read_log(path: &Path) -> String {
    std::fs::read_to_string(path)
        .map(|s| s.trim().lines().last().unwrap_or("").to_string())
        .unwrap_or_default()
}

/// Video frames (packets) of the first video stream, counted by `ffprobe` without decoding.
pub fn count_video_frames(path: &Path) -> Result<u64> {
    let out = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-select_streams",
            "v:0",
            "-count_packets",
            "-show_entries",
            "stream=nb_read_packets",
            "-of",
            "csv=p=0",
        ])
        .arg(path)
        .output()
        .map_err(|source| LeRobotError::FfmpegMissing { source })?;
    let text = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        return Err(LeRobotError::Ffmpeg {
            path: path.to_path_buf(),
            message: format!("ffprobe: {}", String::from_utf8_lossy(&out.stderr).trim()),
        });
    }
    text.trim().parse().map_err(|_| LeRobotError::Ffmpeg {
        path: path.to_path_buf(),
        message: format!("ffprobe printed `{}`", text.trim()),
    })
}

/// Decodes `frames` frames of `video` from `from_s` seconds (an episode's span) as 8-bit RGB,
/// top row first, at `width × height` (ffmpeg scales when that is not the video's size), and
/// hands each to `each`. Returns how many were decoded (fewer where the video ends sooner);
/// ffmpeg failing is an error.
pub fn decode_frames(
    video: &Path,
    from_s: f64,
    frames: u64,
    size: (u32, u32),
    mut each: impl FnMut(&[u8]),
) -> Result<u64> {
    decode_frames_while(video, from_s, frames, size, |f| {
        each(f);
        true
    })
}

/// As [`decode_frames`], but `each` may end the decoding early by returning false (ffmpeg is
/// stopped; what was decoded so far is counted, and that is no error).
pub fn decode_frames_while(
    video: &Path,
    from_s: f64,
    frames: u64,
    (width, height): (u32, u32),
    mut each: impl FnMut(&[u8]) -> bool,
) -> Result<u64> {
    let mut child = Command::new("ffmpeg")
        .args([
            "-hide_banner",
            "-loglevel",
            "error",
            "-ss",
            &format!("{from_s:.6}"),
            "-i",
        ])
        .arg(video)
        .args(["-frames:v", &frames.to_string()])
        .args(["-vf", &format!("scale={width}:{height}")])
        .args(["-f", "rawvideo", "-pix_fmt", "rgb24", "-"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|source| LeRobotError::FfmpegMissing { source })?;
    let mut frame = vec![0u8; (width * height * 3) as usize];
    let mut decoded = 0u64;
    if let Some(out) = child.stdout.as_mut() {
        while decoded < frames && out.read_exact(&mut frame).is_ok() {
            decoded += 1;
            if !each(&frame) {
                // Asked to stop: ffmpeg's exit status no longer says anything.
                child.kill().ok();
                child.wait().at(video)?;
                return Ok(decoded);
            }
        }
        // Drain what is left so that ffmpeg can exit.
        std::io::copy(out, &mut std::io::sink()).at(video)?;
    }
    let output = child.wait_with_output().at(video)?;
    if !output.status.success() || decoded != frames {
        return Err(LeRobotError::Ffmpeg {
            path: video.to_path_buf(),
            message: format!(
                "decoded {decoded} of {frames} frames{}",
                String::from_utf8_lossy(&output.stderr)
                    .trim()
                    .lines()
                    .last()
                    .map(|l| format!(": {l}"))
                    .unwrap_or_default()
            ),
        });
    }
    Ok(decoded)
}
