//! Frame pacing for the synthetic cameras: frames come on the camera's own clock, and a late
//! grab does not make the next ones pile up.

use std::time::{Duration, Instant};

#[derive(Debug, Clone, Copy)]
pub(crate) struct Pacer {
    pub period: Duration,
    next: Option<Instant>,
}

impl Pacer {
    pub fn new(fps: f64) -> Self {
        Self {
            period: Duration::from_secs_f64(1.0 / fps),
            next: None,
        }
    }

    /// The rate, frames per second.
    pub fn fps(&self) -> f64 {
        1.0 / self.period.as_secs_f64()
    }

    /// Sleeps until the next frame is due.
    pub fn wait(&mut self) {
        let now = Instant::now();
        let due = *self.next.get_or_insert(now);
        if due > now {
            std::thread::sleep(due - now);
        }
        self.next = Some(due.max(now) + self.period);
    }
}
