//! Ticks placed between a free-running camera's frames. A camera at the loop's own rate
//! delivers each frame at some fixed phase of the loop's ticks; where that phase is near a
//! tick, the scheduling jitter of a busy machine makes some ticks take the frame before (a
//! frame a whole camera period older than the next tick's). Before the first tick the loop
//! places its deadlines half a camera period after a frame, then nudges them a little each
//! tick, at most half a period from the wall clock's grid in all.

use std::time::{Duration, Instant};

/// Share of the phase error taken back each tick, and the most one tick moves, seconds.
const GAIN: f64 = 0.05;
const MAX_STEP_S: f64 = 0.000_5;

#[derive(Debug)]
pub(super) struct PhaseLock {
    /// The deadlines' shift from the wall clock's grid, and its bound, seconds.
    shift_s: f64,
    limit_s: f64,
}

impl PhaseLock {
    pub fn new(period: Duration) -> Self {
        Self {
            shift_s: 0.0,
            limit_s: period.as_secs_f64() / 2.0,
        }
    }

    /// Before the first tick, at `now`, with the camera's latest frame captured at
    /// `captured_at`: the signed shift of the first deadline that puts it half a camera period
    /// after a frame, seconds.
    pub fn acquire(&mut self, now: Instant, captured_at: Instant, camera: Duration) -> f64 {
        self.step(now, captured_at, camera, 1.0, f64::INFINITY)
    }

    /// A tick that started at `tick_start` used a frame captured at `captured_at` from a
    /// camera of period `camera`: the signed change to the next deadline, seconds.
    pub fn nudge(&mut self, tick_start: Instant, captured_at: Instant, camera: Duration) -> f64 {
        self.step(tick_start, captured_at, camera, GAIN, MAX_STEP_S)
    }

    fn step(
        &mut self,
        at: Instant,
        captured_at: Instant,
        camera: Duration,
        gain: f64,
        most: f64,
    ) -> f64 {
        let tc = camera.as_secs_f64();
        if tc <= 0.0 {
            return 0.0;
        }
        let age = at.saturating_duration_since(captured_at).as_secs_f64();
        // The error from half a camera period, wrapped into one camera period around zero.
        let error = ((age / tc).rem_euclid(1.0) - 0.5) * tc;
        let step = (-gain * error).clamp(-most, most);
        let shift = (self.shift_s + step).clamp(-self.limit_s, self.limit_s);
        let applied = shift - self.shift_s;
        self.shift_s = shift;
        applied
    }
}

impl super::ControlLoop {
    /// Where the source's camera captures on its own clock: from its latest frame, the first
    /// deadline's shift that places the ticks between its frames.
    pub(super) fn acquire_phase(&mut self, phase: &mut PhaseLock) -> Option<f64> {
        let camera = self.source.camera_period()?;
        let sample = self.source.observe().ok()?;
        Some(phase.acquire(Instant::now(), sample.frame.captured_at, camera))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ticks of 1/30 s against a camera at 30 fps whose frames come 1 ms before each tick:
    /// the ticks move later, until they come half a camera period after a frame.
    #[test]
    fn ticks_settle_half_a_camera_period_after_the_frames() {
        let period = Duration::from_secs_f64(1.0 / 30.0);
        let mut lock = PhaseLock::new(period);
        let t0 = Instant::now() + Duration::from_secs(1);
        let mut offset = 0.0_f64; // tick time minus the grid's, seconds
        let mut age = 0.0;
        for k in 0..400u32 {
            let frame = t0 + period * k - Duration::from_millis(1);
            let tick = t0 + period * k + Duration::from_secs_f64(offset.max(0.0));
            offset += lock.nudge(tick, frame, period);
            age = (tick - frame).as_secs_f64();
        }
        assert!(
            (age - period.as_secs_f64() / 2.0).abs() < 0.002,
            "age {age}"
        );
        // A camera of another rate, whose frames come at every phase of the ticks in turn:
        // the ticks stay where they are, on average.
        let mut lock = PhaseLock::new(period);
        let tc = Duration::from_secs_f64(1.0 / 25.0);
        let total: f64 = (0..400u32)
            .map(|k| {
                let tick = t0 + period * k;
                let age = tc.as_secs_f64() * (f64::from(k % 8) + 0.5) / 8.0;
                lock.nudge(tick, tick - Duration::from_secs_f64(age), tc)
            })
            .sum();
        assert!(total.abs() < 0.001, "{total}");
    }
}
