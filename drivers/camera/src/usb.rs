//! A USB (UVC) camera through `nokhwa`'s native backend (V4L2 on Linux), asked for a size and
//! rate (the closest the device offers is used; `describe` says what it gave) and decoded to
//! RGB. `nokhwa::Camera` is not `Send`: open it on the capture thread (see
//! [`crate::CaptureThread::spawn`]).

use nokhwa::pixel_format::RgbFormat;
use nokhwa::utils::{
    CameraFormat, CameraIndex, FrameFormat, RequestedFormat, RequestedFormatType, Resolution,
};

use crate::{Camera, CameraError, RgbFrame};

pub struct UsbCamera {
    camera: nokhwa::Camera,
    index: u32,
    width: u32,
    height: u32,
    fps: u32,
}

fn stopped(what: &str, e: impl std::fmt::Display) -> CameraError {
    CameraError::Stopped(format!("{what}: {e}"))
}

impl UsbCamera {
    /// Opens camera `index` asking for `width × height` at `fps` (MJPEG preferred).
    pub fn open(index: u32, width: u32, height: u32, fps: u32) -> Result<Self, CameraError> {
        let wanted = CameraFormat::new(Resolution::new(width, height), FrameFormat::MJPEG, fps);
        let request = RequestedFormat::new::<RgbFormat>(RequestedFormatType::Closest(wanted));
        let mut camera = nokhwa::Camera::new(CameraIndex::Index(index), request).map_err(|e| {
            stopped(
                &format!("USB camera {index} (is it plugged in? `ls /dev/video*`)"),
                e,
            )
        })?;
        camera
            .open_stream()
            .map_err(|e| stopped(&format!("starting USB camera {index}"), e))?;
        let format = camera.camera_format();
        Ok(Self {
            index,
            width: format.resolution().width(),
            height: format.resolution().height(),
            fps: format.frame_rate(),
            camera,
        })
    }

    /// Cameras the system lists (index and name); empty without cameras.
    pub fn list() -> Vec<(u32, String)> {
        match nokhwa::query(nokhwa::utils::ApiBackend::Auto) {
            Ok(cams) => cams
                .iter()
                .filter_map(|c| match c.index() {
                    CameraIndex::Index(i) => Some((*i, c.human_name())),
                    CameraIndex::String(_) => None,
                })
                .collect(),
            Err(e) => {
                tracing::debug!("listing cameras failed: {e}");
                Vec::new()
            }
        }
    }
}

impl Camera for UsbCamera {
    fn describe(&self) -> String {
        format!(
            "USB camera {} {}x{} @ {} fps",
            self.index, self.width, self.height, self.fps
        )
    }

    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    fn grab(&mut self) -> Result<RgbFrame, CameraError> {
        let buffer = self
            .camera
            .frame()
            .map_err(|e| stopped("reading a frame", e))?;
        let image = buffer
            .decode_image::<RgbFormat>()
            .map_err(|e| stopped("decoding a frame", e))?;
        let (width, height) = (image.width(), image.height());
        Ok(RgbFrame {
            width,
            height,
            rgb: image.into_raw(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_usb_camera_is_an_error_not_a_panic() {
        // No machine of ours has a 100th camera; listing works without any.
        let _ = UsbCamera::list();
        match UsbCamera::open(99, 640, 480, 30) {
            Err(e) => assert!(e.to_string().contains("USB camera 99"), "{e}"),
            Ok(_) => panic!("camera 99 opened"),
        }
    }
}
