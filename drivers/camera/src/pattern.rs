//! A synthetic camera: a moving colour gradient with a frame counter stripe, paced at its rate.

use crate::pacer::Pacer;
use crate::{Camera, CameraError, RgbFrame};

pub struct TestPattern {
    width: u32,
    height: u32,
    pacer: Pacer,
    frame: u64,
}

impl TestPattern {
    pub fn new(width: u32, height: u32, fps: f64) -> Self {
        Self {
            width,
            height,
            pacer: Pacer::new(fps),
            frame: 0,
        }
    }

    /// The image of frame `n` (deterministic).
    pub fn render(width: u32, height: u32, n: u64) -> RgbFrame {
        let (w, h) = (width as usize, height as usize);
        let mut rgb = vec![0u8; w * h * 3];
        let shift = (n * 4) as usize;
        for y in 0..h {
            for x in 0..w {
                let p = (y * w + x) * 3;
                rgb[p] = ((x + shift) * 255 / w.max(1)) as u8;
                rgb[p + 1] = (y * 255 / h.max(1)) as u8;
                // A bar that sweeps across once every 64 frames.
                let bar = (n as usize % 64) * w / 64;
                rgb[p + 2] = if x.abs_diff(bar) < w / 32 + 1 {
                    255
                } else {
                    40
                };
            }
        }
        RgbFrame { width, height, rgb }
    }
}

impl Camera for TestPattern {
    fn describe(&self) -> String {
        format!(
            "test pattern {}x{} @ {:.0} fps",
            self.width,
            self.height,
            self.pacer.fps()
        )
    }

    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    fn grab(&mut self) -> Result<RgbFrame, CameraError> {
        self.pacer.wait();
        self.frame += 1;
        Ok(Self::render(self.width, self.height, self.frame))
    }
}
