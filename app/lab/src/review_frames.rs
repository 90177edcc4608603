//! An episode's camera frames for the review, streamed: decoded on their own thread into a
//! window of at most [`WINDOW_FRAMES`] around the frame being shown, never the whole episode.
//! Playing on reads the window as the decoder fills it ahead; a jump outside it starts the
//! decoder again from there (a little before it, so that stepping back a few frames is free).

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;

/// Frames held at most: 4 s at 30 fps (about 28 MB at 320 × 240).
pub const WINDOW_FRAMES: usize = 120;
/// Frames kept behind the one shown, and decoded before a jump's target.
pub const BEHIND_FRAMES: u64 = 15;

/// Where an episode's frames are, and how to decode them.
#[derive(Debug, Clone)]
pub struct FrameSource {
    pub video: PathBuf,
    /// The episode's first frame in the video, seconds.
    pub from_s: f64,
    pub fps: f64,
    /// The episode's frames.
    pub len: u64,
    /// The decoded size.
    pub width: u32,
    pub height: u32,
}

#[derive(Default)]
struct Window {
    /// The episode's frame number of `frames[0]`.
    first: u64,
    frames: VecDeque<Arc<Vec<u8>>>,
    /// The frame the window is to hold (the one shown).
    wanted: u64,
    stop: bool,
    error: Option<String>,
    /// The most frames held at once.
    peak: usize,
}

type Shared = Arc<(Mutex<Window>, Condvar)>;

fn lock(shared: &Shared) -> MutexGuard<'_, Window> {
    shared.0.lock().unwrap_or_else(PoisonError::into_inner)
}

/// One episode's frames, decoded a window at a time (see the module docs).
pub struct FrameStream {
    pub source: FrameSource,
    shared: Shared,
    decoder: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for FrameStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameStream")
            .field("source", &self.source)
            .field("held", &self.held())
            .finish()
    }
}

impl FrameStream {
    /// Starts decoding `source` from its first frame.
    pub fn open(source: FrameSource) -> Self {
        let shared: Shared = Arc::default();
        let (s, src) = (shared.clone(), source.clone());
        let decoder = std::thread::Builder::new()
            .name("pfp-review-frames".into())
            .spawn(move || decode(&src, &s))
            .map_err(|e| lock(&shared).error = Some(format!("no decoder thread: {e}")))
            .ok();
        Self {
            source,
            shared,
            decoder,
        }
    }

    /// Frame `k` if it is decoded; otherwise `None`, and the decoder goes there.
    pub fn get(&self, k: u64) -> Option<Arc<Vec<u8>>> {
        let mut w = lock(&self.shared);
        if w.wanted != k {
            w.wanted = k;
            self.shared.1.notify_all();
        }
        let i = usize::try_from(k.checked_sub(w.first)?).ok()?;
        w.frames.get(i).cloned()
    }

    /// Why decoding stopped, if it failed.
    pub fn error(&self) -> Option<String> {
        lock(&self.shared).error.clone()
    }

    /// Frames held now.
    pub fn held(&self) -> usize {
        lock(&self.shared).frames.len()
    }

    /// The most frames held at once so far.
    pub fn peak_held(&self) -> usize {
        lock(&self.shared).peak
    }
}

impl Drop for FrameStream {
    fn drop(&mut self) {
        lock(&self.shared).stop = true;
        self.shared.1.notify_all();
        if let Some(d) = self.decoder.take() {
            d.join().ok();
        }
    }
}

/// Whether the decoder, having decoded up to `next`, must start again for the wanted frame:
/// it lies before the window, or further ahead than a window's worth of frames.
fn must_restart(w: &Window, next: u64) -> bool {
    w.wanted < w.first || w.wanted >= next + WINDOW_FRAMES as u64
}

/// The decoder thread: decodes from a little before the wanted frame, keeps the window full
/// around it, and starts again where the wanted frame moves out of reach.
fn decode(src: &FrameSource, shared: &Shared) {
    loop {
        let start = {
            let mut w = lock(shared);
            if w.stop {
                return;
            }
            let start = w
                .wanted
                .min(src.len.saturating_sub(1))
                .saturating_sub(BEHIND_FRAMES);
            w.first = start;
            w.frames.clear();
            start
        };
        let mut next = start;
        let result = pfp_lerobot::decode_frames_while(
            &src.video,
            src.from_s + start as f64 / src.fps,
            src.len - start,
            (src.width, src.height),
            |frame| {
                let mut w = lock(shared);
                loop {
                    if w.stop || must_restart(&w, next) {
                        return false;
                    }
                    if w.frames.len() < WINDOW_FRAMES {
                        break;
                    }
                    if w.first + BEHIND_FRAMES < w.wanted {
                        w.frames.pop_front();
                        w.first += 1;
                        break;
                    }
                    w = shared.1.wait(w).unwrap_or_else(PoisonError::into_inner);
                }
                w.frames.push_back(Arc::new(frame.to_vec()));
                w.peak = w.peak.max(w.frames.len());
                next += 1;
                true
            },
        );
        let mut w = lock(shared);
        if let Err(e) = result {
            w.error = Some(e.to_string());
            return;
        }
        // At the end (or stopped early): wait until the wanted frame moves out of reach.
        while !w.stop && !must_restart(&w, next) {
            w = shared.1.wait(w).unwrap_or_else(PoisonError::into_inner);
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use std::io::Write as _;

    const SIDE: u32 = 16;
    const FRAMES: u64 = 300;

    /// The grey level of frame `t` of the test video.
    fn level(t: u64) -> f64 {
        (t * 13 % 256) as f64
    }

    /// A 10 s video at 30 fps whose frame `t` is grey at [`level`], encoded as the recorder
    /// encodes (a key frame every 2 frames).
    fn video(dir: &std::path::Path) -> PathBuf {
        let out = dir.join("v.mp4");
        let mut child = std::process::Command::new("ffmpeg")
            .args([
                "-v", "error", "-f", "rawvideo", "-pix_fmt", "gray", "-s", "16x16",
            ])
            .args([
                "-r", "30", "-i", "-", "-c:v", "libx264", "-g", "2", "-pix_fmt",
            ])
            .args(["yuv420p", "-y"])
            .arg(&out)
            .stdin(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut stdin = child.stdin.take().unwrap();
        for t in 0..FRAMES {
            stdin.write_all(&[level(t) as u8; 256]).unwrap();
        }
        drop(stdin);
        assert!(child.wait().unwrap().success());
        out
    }

    /// Frame `k`, waiting for the decoder (at most 20 s).
    fn frame(s: &FrameStream, k: u64) -> f64 {
        let t0 = std::time::Instant::now();
        loop {
            if let Some(f) = s.get(k) {
                return f.iter().map(|&v| f64::from(v)).sum::<f64>() / f.len() as f64;
            }
            assert!(s.error().is_none(), "{:?}", s.error());
            assert!(t0.elapsed().as_secs() < 20, "frame {k} never came");
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
    }

    #[test]
    fn frames_stream_through_a_bounded_window_and_jumps_land_on_their_frame() {
        let dir = tempfile::tempdir().unwrap();
        let stream = FrameStream::open(FrameSource {
            video: video(dir.path()),
            from_s: 0.0,
            fps: 30.0,
            len: FRAMES,
            width: SIDE,
            height: SIDE,
        });
        // Played on from the start, every frame is its own; the window never grows past
        // its bound.
        for k in 0..FRAMES {
            let got = frame(&stream, k);
            assert!((got - level(k)).abs() < 5.0, "frame {k}: {got:.1}");
        }
        // Jumps back and far ahead start the decoder again there.
        for k in [3, 290, 150, 149, 0] {
            let got = frame(&stream, k);
            assert!((got - level(k)).abs() < 5.0, "jump to {k}: {got:.1}");
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
        assert!(
            stream.peak_held() <= WINDOW_FRAMES,
            "{}",
            stream.peak_held()
        );
        assert!(
            stream.held() >= WINDOW_FRAMES / 2,
            "the decoder fills ahead"
        );
    }

    fn window(first: u64, wanted: u64) -> Window {
        Window {
            first,
            wanted,
            ..Window::default()
        }
    }

    #[test]
    fn the_decoder_starts_again_only_out_of_reach() {
        assert!(!must_restart(&window(10, 10), 40));
        assert!(
            !must_restart(&window(10, 100), 40),
            "ahead within a window: decode on"
        );
        assert!(must_restart(&window(10, 9), 40), "before the window");
        assert!(
            must_restart(&window(10, 40 + WINDOW_FRAMES as u64), 40),
            "too far ahead"
        );
    }
}
