//! Cameras behind one small trait, [`Camera`], and a capture thread, [`CaptureThread`], that
//! keeps the latest frame with its capture time so a control loop never waits for a camera.
//!
//! Cameras are chosen at run time from a spec string ([`CameraSpec::parse`]):
//!
//! | spec | camera |
//! |---|---|
//! | `pattern[:WxH][@FPS]` | a synthetic moving test pattern (default 640x480 @ 30) |
//! | `images:DIR[@FPS]` | the PNG files of a folder in name order, looping (default 30 fps) |
//! | `usb:N[:WxH][@FPS]` | USB camera `N` through `nokhwa` (default 640x480 @ 30, or the closest) |
//!
//! The synthetic ones pace themselves like a real camera: `grab` blocks until the next frame
//! is due.

mod capture;
mod pacer;
mod pattern;
mod resize;
mod sequence;
mod usb;

use std::path::PathBuf;

pub use capture::{CameraStats, CaptureThread, CapturedFrame};
pub use pattern::TestPattern;
pub use resize::{centre_square, resize_rgb};
pub use sequence::ImageSequence;
pub use usb::UsbCamera;

/// One RGB8 image, top row first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbFrame {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CameraError {
    #[error("camera spec `{spec}`: {why}")]
    Spec { spec: String, why: String },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: not a readable 8-bit RGB/RGBA PNG: {why}")]
    Image { path: PathBuf, why: String },
    #[error("{path}: no PNG files")]
    Empty { path: PathBuf },
    #[error("{path} is {got_w}x{got_h}; the sequence is {want_w}x{want_h}")]
    SizeChanged {
        path: PathBuf,
        got_w: u32,
        got_h: u32,
        want_w: u32,
        want_h: u32,
    },
    #[error("the camera stopped: {0}")]
    Stopped(String),
}

/// A camera that yields frames. Synchronous and object-safe; used on one thread only.
pub trait Camera {
    /// A short description ("test pattern 640x480 @ 30 fps").
    fn describe(&self) -> String;
    /// Frame size, pixels.
    fn size(&self) -> (u32, u32);
    /// Blocks until the next frame and returns it.
    fn grab(&mut self) -> Result<RgbFrame, CameraError>;
}

/// A camera chosen by a spec string.
#[derive(Debug, Clone, PartialEq)]
pub enum CameraSpec {
    Pattern {
        width: u32,
        height: u32,
        fps: f64,
    },
    Images {
        dir: PathBuf,
        fps: f64,
    },
    Usb {
        index: u32,
        width: u32,
        height: u32,
        fps: f64,
    },
}

impl CameraSpec {
    pub fn parse(spec: &str) -> Result<Self, CameraError> {
        let bad = |why: &str| CameraError::Spec {
            spec: spec.to_string(),
            why: why.to_string(),
        };
        let (body, fps) = match spec.rsplit_once('@') {
            Some((b, f)) => {
                let fps: f64 = f
                    .parse()
                    .map_err(|_| bad("the rate after @ is not a number"))?;
                if !(fps > 0.0 && fps <= 1000.0) {
                    return Err(bad("the rate must be in (0, 1000] fps"));
                }
                (b, fps)
            }
            None => (spec, 30.0),
        };
        if let Some(dir) = body.strip_prefix("images:") {
            if dir.is_empty() {
                return Err(bad("give a folder after images:"));
            }
            return Ok(Self::Images {
                dir: PathBuf::from(dir),
                fps,
            });
        }
        let size = |text: Option<&str>| -> Result<(u32, u32), CameraError> {
            let (width, height) = match text {
                None => (640, 480),
                Some(size) => {
                    let (w, h) = size.split_once('x').ok_or_else(|| bad("size is WxH"))?;
                    let w: u32 = w.parse().map_err(|_| bad("width is not a number"))?;
                    let h: u32 = h.parse().map_err(|_| bad("height is not a number"))?;
                    (w, h)
                }
            };
            if !(2..=8192).contains(&width) || !(2..=8192).contains(&height) {
                return Err(bad("width and height must be in 2..=8192"));
            }
            Ok((width, height))
        };
        if body == "pattern" || body.starts_with("pattern:") {
            let (width, height) = size(body.strip_prefix("pattern:"))?;
            return Ok(Self::Pattern { width, height, fps });
        }
        if let Some(rest) = body.strip_prefix("usb:") {
            let (index, dims) = match rest.split_once(':') {
                Some((i, d)) => (i, Some(d)),
                None => (rest, None),
            };
            let index: u32 = index
                .parse()
                .map_err(|_| bad("usb:N needs a camera number"))?;
            let (width, height) = size(dims)?;
            return Ok(Self::Usb {
                index,
                width,
                height,
                fps,
            });
        }
        Err(bad(
            "use pattern[:WxH][@FPS], images:DIR[@FPS] or usb:N[:WxH][@FPS]",
        ))
    }

    /// The camera's short name, as `--camera-map` names it: `usb:N`, `pattern` or `images`.
    pub fn name(&self) -> String {
        match self {
            Self::Pattern { .. } => "pattern".into(),
            Self::Images { .. } => "images".into(),
            Self::Usb { index, .. } => format!("usb:{index}"),
        }
    }

    /// Opens the camera (call on the thread that will use it).
    pub fn open(&self) -> Result<Box<dyn Camera>, CameraError> {
        Ok(match self {
            Self::Pattern { width, height, fps } => {
                Box::new(TestPattern::new(*width, *height, *fps))
            }
            Self::Images { dir, fps } => Box::new(ImageSequence::open(dir, *fps)?),
            Self::Usb {
                index,
                width,
                height,
                fps,
            } => Box::new(UsbCamera::open(
                *index,
                *width,
                *height,
                fps.round() as u32,
            )?),
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_or_say_why_not() {
        assert_eq!(
            CameraSpec::parse("pattern").unwrap(),
            CameraSpec::Pattern {
                width: 640,
                height: 480,
                fps: 30.0
            }
        );
        assert_eq!(
            CameraSpec::parse("pattern:320x240@60").unwrap(),
            CameraSpec::Pattern {
                width: 320,
                height: 240,
                fps: 60.0
            }
        );
        assert_eq!(
            CameraSpec::parse("images:/data/run@15").unwrap(),
            CameraSpec::Images {
                dir: "/data/run".into(),
                fps: 15.0
            }
        );
        assert_eq!(
            CameraSpec::parse("usb:1:1280x720@60").unwrap(),
            CameraSpec::Usb {
                index: 1,
                width: 1280,
                height: 720,
                fps: 60.0
            }
        );
        for bad in [
            "",
            "usb",
            "usb:x",
            "pattern:32",
            "pattern@0",
            "pattern:1x1",
            "images:",
        ] {
            assert!(CameraSpec::parse(bad).is_err(), "{bad}");
        }
    }
}
