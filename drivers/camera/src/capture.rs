//! The capture thread: opens a camera on its own named thread, grabs continuously and keeps
//! only the latest frame, stamped with its capture time, plus the achieved rate.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::{Camera, CameraError};

/// The latest frame.
#[derive(Debug, Clone)]
pub struct CapturedFrame {
    pub rgb: Arc<Vec<u8>>,
    pub width: u32,
    pub height: u32,
    pub captured_at: Instant,
    /// Frames captured before this one.
    pub sequence: u64,
}

/// What the camera has done so far.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CameraStats {
    pub description: String,
    pub frames: u64,
    pub errors: u64,
    /// Frames per second over about the last two seconds.
    pub achieved_fps: Option<f64>,
    pub last_error: Option<String>,
}

#[derive(Default)]
struct Shared {
    latest: Mutex<Option<CapturedFrame>>,
    stats: Mutex<CameraStats>,
    quit: AtomicBool,
}

/// A camera running on its own thread. Dropping it stops the thread.
pub struct CaptureThread {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for CaptureThread {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CaptureThread").finish_non_exhaustive()
    }
}

/// Consecutive grab errors after which the thread gives up.
const MAX_ERRORS_IN_A_ROW: u32 = 30;

impl CaptureThread {
    /// Opens the camera with `open` on a new `pfp-camera` thread and waits for the first frame
    /// (up to `first_frame_timeout`).
    pub fn spawn(
        open: impl FnOnce() -> Result<Box<dyn Camera>, CameraError> + Send + 'static,
        first_frame_timeout: Duration,
    ) -> Result<Self, CameraError> {
        let shared = Arc::new(Shared::default());
        let (ready_tx, ready_rx) = std::sync::mpsc::sync_channel::<Result<(), CameraError>>(1);
        let s = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("pfp-camera".into())
            .spawn(move || match open() {
                Ok(camera) => capture(camera, &s, &ready_tx),
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                }
            })
            .map_err(|e| CameraError::Stopped(format!("starting the capture thread: {e}")))?;
        let mut me = Self {
            shared,
            thread: Some(thread),
        };
        match ready_rx.recv_timeout(first_frame_timeout) {
            Ok(Ok(())) => Ok(me),
            Ok(Err(e)) => {
                me.stop();
                Err(e)
            }
            Err(_) => {
                me.stop();
                Err(CameraError::Stopped(format!(
                    "no frame within {:.1} s",
                    first_frame_timeout.as_secs_f64()
                )))
            }
        }
    }

    /// The latest frame (there is always one after `spawn`).
    pub fn latest(&self) -> Option<CapturedFrame> {
        self.shared
            .latest
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    pub fn stats(&self) -> CameraStats {
        self.shared
            .stats
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// Whether the thread still captures.
    pub fn is_alive(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }

    fn stop(&mut self) {
        self.shared.quit.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for CaptureThread {
    fn drop(&mut self) {
        self.stop();
    }
}

fn capture(
    mut camera: Box<dyn Camera>,
    shared: &Shared,
    ready: &std::sync::mpsc::SyncSender<Result<(), CameraError>>,
) {
    let mut times: VecDeque<Instant> = VecDeque::new();
    let mut in_a_row = 0;
    let mut sequence = 0;
    let mut first = true;
    let describe = camera.describe();
    lock(&shared.stats).description = describe;
    while !shared.quit.load(Ordering::Acquire) {
        match camera.grab() {
            Ok(frame) => {
                let now = Instant::now();
                in_a_row = 0;
                *lock(&shared.latest) = Some(CapturedFrame {
                    rgb: Arc::new(frame.rgb),
                    width: frame.width,
                    height: frame.height,
                    captured_at: now,
                    sequence,
                });
                sequence += 1;
                times.push_back(now);
                while times
                    .front()
                    .is_some_and(|t| now - *t > Duration::from_secs(2))
                {
                    times.pop_front();
                }
                let mut stats = lock(&shared.stats);
                stats.frames += 1;
                if let (Some(a), true) = (times.front(), times.len() > 1) {
                    let span = (now - *a).as_secs_f64();
                    stats.achieved_fps = (span > 0.0).then(|| (times.len() - 1) as f64 / span);
                }
                drop(stats);
                if std::mem::take(&mut first) {
                    let _ = ready.send(Ok(()));
                }
            }
            Err(e) => {
                in_a_row += 1;
                tracing::debug!("camera grab failed: {e}");
                let mut stats = lock(&shared.stats);
                stats.errors += 1;
                stats.last_error = Some(e.to_string());
                drop(stats);
                if first || in_a_row >= MAX_ERRORS_IN_A_ROW {
                    if first {
                        let _ = ready.send(Err(e));
                    }
                    return;
                }
            }
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::TestPattern;

    #[test]
    fn the_latest_frame_is_fresh_and_the_rate_is_measured() {
        let cam = CaptureThread::spawn(
            || Ok(Box::new(TestPattern::new(32, 16, 100.0)) as Box<dyn Camera>),
            Duration::from_secs(5),
        )
        .unwrap();
        std::thread::sleep(Duration::from_millis(300));
        let f = cam.latest().unwrap();
        assert_eq!((f.width, f.height, f.rgb.len()), (32, 16, 32 * 16 * 3));
        assert!(f.sequence > 5, "only {} frames", f.sequence);
        assert!(f.captured_at.elapsed() < Duration::from_millis(200));
        let s = cam.stats();
        assert!(s.achieved_fps.is_some_and(|fps| fps > 20.0), "{s:?}");
    }

    #[test]
    fn a_camera_that_fails_to_open_is_an_error() {
        let err = CaptureThread::spawn(
            || Err(CameraError::Stopped("unplugged".into())),
            Duration::from_secs(5),
        )
        .unwrap_err();
        assert!(err.to_string().contains("unplugged"));
    }
}
