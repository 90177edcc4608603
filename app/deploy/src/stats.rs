//! The loop's timing statistics: every tick's period and inference time for the final
//! report, rolling windows for the live view.

use std::time::Instant;

use super::timing::{Percentiles, Window};

/// Ticks in the rolling windows of the live statistics (about 4 s at 30 Hz).
const WINDOW_TICKS: usize = 120;

pub(crate) struct LoopStats {
    nominal_ms: f64,
    inference_all_ms: Vec<f64>,
    periods_all_ms: Vec<f64>,
    inference_window: Window,
    period_window: Window,
    jitter_window: Window,
    last_tick: Option<Instant>,
    pub missed_deadlines: u64,
}

impl LoopStats {
    pub fn new(hz: f64) -> Self {
        Self {
            nominal_ms: 1e3 / hz,
            inference_all_ms: Vec::new(),
            periods_all_ms: Vec::new(),
            inference_window: Window::new(WINDOW_TICKS),
            period_window: Window::new(WINDOW_TICKS),
            jitter_window: Window::new(WINDOW_TICKS),
            last_tick: None,
            missed_deadlines: 0,
        }
    }

    /// A tick starts at `now`: the period since the last one is recorded.
    pub fn tick(&mut self, now: Instant) {
        if let Some(last) = self.last_tick {
            let ms = (now - last).as_secs_f64() * 1e3;
            self.periods_all_ms.push(ms);
            self.period_window.push(ms);
            self.jitter_window.push((ms - self.nominal_ms).abs());
        }
        self.last_tick = Some(now);
    }

    pub fn inference(&mut self, ms: f64) {
        self.inference_all_ms.push(ms);
        self.inference_window.push(ms);
    }

    pub fn inference_window(&self) -> Option<Percentiles> {
        self.inference_window.percentiles()
    }

    pub fn achieved_hz_window(&self) -> Option<f64> {
        self.period_window.mean().map(|ms| 1e3 / ms)
    }

    pub fn jitter_p99_window(&self) -> Option<f64> {
        self.jitter_window.percentiles().map(|p| p.p99)
    }

    /// Over the whole run: achieved rate, period, |period − nominal| and inference time.
    pub fn summary(
        &self,
    ) -> (
        f64,
        Option<Percentiles>,
        Option<Percentiles>,
        Option<Percentiles>,
    ) {
        let p = &self.periods_all_ms;
        let achieved = if p.is_empty() {
            0.0
        } else {
            1e3 * p.len() as f64 / p.iter().sum::<f64>()
        };
        (
            achieved,
            Percentiles::of(p.iter().copied()),
            Percentiles::of(p.iter().map(|x| (x - self.nominal_ms).abs())),
            Percentiles::of(self.inference_all_ms.iter().copied()),
        )
    }
}
