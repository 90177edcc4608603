//! A camera that plays the PNG files of a folder in name order, looping, at a fixed rate.

use crate::pacer::Pacer;
use crate::{Camera, CameraError, RgbFrame};
use std::path::{Path, PathBuf};

pub struct ImageSequence {
    dir: PathBuf,
    files: Vec<PathBuf>,
    width: u32,
    height: u32,
    pacer: Pacer,
    index: usize,
}

impl ImageSequence {
    /// Lists the folder's `.png` files and reads the first to learn the size.
    pub fn open(dir: &Path, fps: f64) -> Result<Self, CameraError> {
        let io = |source| CameraError::Io {
            path: dir.to_path_buf(),
            source,
        };
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(io)?
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")))
            .collect();
        files.sort();
        let first = files.first().ok_or_else(|| CameraError::Empty {
            path: dir.to_path_buf(),
        })?;
        let image = read_png(first)?;
        Ok(Self {
            dir: dir.to_path_buf(),
            width: image.width,
            height: image.height,
            files,
            pacer: Pacer::new(fps),
            index: 0,
        })
    }
}

impl Camera for ImageSequence {
    fn describe(&self) -> String {
        format!(
            "{} images from {} ({}x{} @ {:.0} fps)",
            self.files.len(),
            self.dir.display(),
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
        let path = &self.files[self.index % self.files.len()];
        self.index += 1;
        let image = read_png(path)?;
        if (image.width, image.height) != (self.width, self.height) {
            return Err(CameraError::SizeChanged {
                path: path.clone(),
                got_w: image.width,
                got_h: image.height,
                want_w: self.width,
                want_h: self.height,
            });
        }
        Ok(image)
    }
}

/// Reads an 8-bit RGB or RGBA PNG as RGB.
pub fn read_png(path: &Path) -> Result<RgbFrame, CameraError> {
    let bad = |why: String| CameraError::Image {
        path: path.to_path_buf(),
        why,
    };
    let file = std::fs::File::open(path).map_err(|source| CameraError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .map_err(|e| bad(e.to_string()))?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| bad("image too large".into()))?;
    let mut buf = vec![0; size];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| bad(e.to_string()))?;
    if info.bit_depth != png::BitDepth::Eight {
        return Err(bad(format!("bit depth {:?}", info.bit_depth)));
    }
    let rgb = match info.color_type {
        png::ColorType::Rgb => buf[..info.buffer_size()].to_vec(),
        png::ColorType::Rgba => buf[..info.buffer_size()]
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect(),
        other => return Err(bad(format!("colour type {other:?}"))),
    };
    Ok(RgbFrame {
        width: info.width,
        height: info.height,
        rgb,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn write_png(path: &Path, w: u32, h: u32, value: u8) {
        let file = std::fs::File::create(path).unwrap();
        let mut enc = png::Encoder::new(file, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().unwrap();
        writer
            .write_image_data(&vec![value; (w * h * 3) as usize])
            .unwrap();
    }

    #[test]
    fn plays_the_folder_in_order_and_loops() {
        let dir = tempfile::tempdir().unwrap();
        write_png(&dir.path().join("b.png"), 4, 2, 20);
        write_png(&dir.path().join("a.png"), 4, 2, 10);
        std::fs::write(dir.path().join("notes.txt"), "not an image").unwrap();
        let mut cam = ImageSequence::open(dir.path(), 1000.0).unwrap();
        assert_eq!(cam.size(), (4, 2));
        let firsts: Vec<u8> = (0..3).map(|_| cam.grab().unwrap().rgb[0]).collect();
        assert_eq!(firsts, [10, 20, 10]);
        write_png(&dir.path().join("a.png"), 2, 2, 10);
        assert!(cam.grab().is_ok());
        assert!(matches!(cam.grab(), Err(CameraError::SizeChanged { .. })));
        let empty = tempfile::tempdir().unwrap();
        assert!(matches!(
            ImageSequence::open(empty.path(), 30.0),
            Err(CameraError::Empty { .. })
        ));
    }
}
