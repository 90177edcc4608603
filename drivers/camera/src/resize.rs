//! Resizing a camera frame for the policy (area averaging when shrinking, bilinear otherwise).

/// Resizes an RGB8 image to `out_w × out_h`. Each output pixel averages the source pixels its
/// footprint covers (at least the nearest one), so a 640×480 frame shrinks to 96×96 without
/// aliasing.
pub fn resize_rgb(src: &[u8], w: u32, h: u32, out_w: u32, out_h: u32) -> Vec<u8> {
    let (w, h, ow, oh) = (w as usize, h as usize, out_w as usize, out_h as usize);
    let mut out = vec![0u8; ow * oh * 3];
    if w == 0 || h == 0 || src.len() < w * h * 3 {
        return out;
    }
    for oy in 0..oh {
        let y0 = oy * h / oh;
        let y1 = ((oy + 1) * h / oh).max(y0 + 1).min(h);
        for ox in 0..ow {
            let x0 = ox * w / ow;
            let x1 = ((ox + 1) * w / ow).max(x0 + 1).min(w);
            let mut sum = [0u32; 3];
            for y in y0..y1 {
                for x in x0..x1 {
                    let p = (y * w + x) * 3;
                    for c in 0..3 {
                        sum[c] += u32::from(src[p + c]);
                    }
                }
            }
            let n = ((y1 - y0) * (x1 - x0)) as u32;
            let q = (oy * ow + ox) * 3;
            for c in 0..3 {
                out[q + c] = ((sum[c] + n / 2) / n) as u8;
            }
        }
    }
    out
}

/// The centre square of a `w × h` RGB8 frame, resized to `side × side`: how a policy that
/// sees a square image sees a camera's frame (live, and when a recording is read back).
pub fn centre_square(rgb: &[u8], w: u32, h: u32, side: u32) -> Vec<u8> {
    let s = w.min(h);
    let (x0, y0) = ((w - s) / 2, (h - s) / 2);
    let mut square = Vec::with_capacity((s * s * 3) as usize);
    for y in y0..y0 + s {
        let start = ((y * w + x0) * 3) as usize;
        let Some(row) = rgb.get(start..start + (s * 3) as usize) else {
            break;
        };
        square.extend_from_slice(row);
    }
    resize_rgb(&square, s, s, side, side)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_centre_square_drops_the_sides() {
        // 4x2: columns 0 and 3 red, 1 and 2 green → the centre 2x2 is green.
        let mut src = vec![0u8; 4 * 2 * 3];
        for y in 0..2 {
            for x in 0..4 {
                let p = (y * 4 + x) * 3;
                src[p..p + 3].copy_from_slice(if x == 0 || x == 3 {
                    &[255, 0, 0]
                } else {
                    &[0, 255, 0]
                });
            }
        }
        assert_eq!(centre_square(&src, 4, 2, 1), vec![0, 255, 0]);
        assert_eq!(centre_square(&src, 4, 2, 2).len(), 12);
    }

    #[test]
    fn shrinking_averages_blocks() {
        // 4x2 image: left half black, right half white → 2x1: black, white.
        let mut src = vec![0u8; 4 * 2 * 3];
        for y in 0..2 {
            for x in 2..4 {
                let p = (y * 4 + x) * 3;
                src[p..p + 3].copy_from_slice(&[255, 255, 255]);
            }
        }
        assert_eq!(resize_rgb(&src, 4, 2, 2, 1), vec![0, 0, 0, 255, 255, 255]);
        // Same size is the identity.
        assert_eq!(resize_rgb(&src, 4, 2, 4, 2), src);
    }
}
