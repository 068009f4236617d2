//! Cutting a network's input out of a frame: a similarity warp of 8-bit RGB (or
//! grey) into an NCHW float tensor, black outside the frame.

use crate::image::SimilarityTransform;
use crate::pipeline::FrameView;

/// Warps `frame` into a `size`×`size` NCHW tensor: output pixel centre `(u, v)`
/// samples the frame at `t.apply(u, v)` (bilinear), and a value `x` in 0..=255
/// becomes `x·gain + offset`. Where an output pixel covers k ≥ 2 frame pixels, the
/// part of the frame it looks at is first averaged over k×k blocks, so that a large
/// face shrunk to the network's size does not alias (and the warp stays cheap).
pub fn warp_to_tensor(
    frame: &FrameView,
    t: &SimilarityTransform,
    size: usize,
    gain: f32,
    offset: f32,
) -> Vec<f32> {
    let (w, h) = frame.size();
    let k = (t.scale().floor() as usize).max(1);
    // The frame region the output square covers, in whole pixels.
    let corners = [
        (-0.5, -0.5),
        (size as f32 - 0.5, -0.5),
        (-0.5, size as f32 - 0.5),
        (size as f32 - 0.5, size as f32 - 0.5),
    ];
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for (u, v) in corners {
        let (x, y) = t.apply(u, v);
        lo = [lo[0].min(x), lo[1].min(y)];
        hi = [hi[0].max(x), hi[1].max(y)];
    }
    let x0 = (lo[0].floor() as isize - k as isize).clamp(0, w as isize) as usize;
    let y0 = (lo[1].floor() as isize - k as isize).clamp(0, h as isize) as usize;
    let x1 = (hi[0].ceil() as isize + k as isize + 1).clamp(0, w as isize) as usize;
    let y1 = (hi[1].ceil() as isize + k as isize + 1).clamp(0, h as isize) as usize;
    let (dw, dh) = ((x1 - x0) / k, (y1 - y0) / k);
    let plane = size * size;
    let mut out = vec![offset; 3 * plane];
    if dw == 0 || dh == 0 {
        return out;
    }
    // k×k block means of the region, RGB, 0..255.
    let mut small = vec![0.0f32; 3 * dw * dh];
    let norm = 1.0 / (k * k) as f32;
    for yd in 0..dh {
        let row = &mut small[3 * yd * dw..3 * (yd + 1) * dw];
        for dy in 0..k {
            let y = y0 + yd * k + dy;
            match frame {
                FrameView::Rgb { width, data, .. } => {
                    let src = &data[3 * (y * width + x0)..3 * (y * width + x0 + dw * k)];
                    for xd in 0..dw {
                        let block = &src[3 * xd * k..3 * (xd + 1) * k];
                        let (mut r, mut g, mut b) = (0u32, 0u32, 0u32);
                        for px in block.chunks_exact(3) {
                            r += px[0] as u32;
                            g += px[1] as u32;
                            b += px[2] as u32;
                        }
                        row[3 * xd] += r as f32;
                        row[3 * xd + 1] += g as f32;
                        row[3 * xd + 2] += b as f32;
                    }
                }
                FrameView::Gray(img) => {
                    for xd in 0..dw {
                        let mut s = 0.0;
                        for dx in 0..k {
                            s += img.get(x0 + xd * k + dx, y);
                        }
                        row[3 * xd] += s;
                        row[3 * xd + 1] += s;
                        row[3 * xd + 2] += s;
                    }
                }
            }
        }
        row.iter_mut().for_each(|v| *v *= norm);
    }
    // Output pixel → block-image coordinates: block (i, j) is centred on frame
    // pixel x0 + k·i + (k − 1)/2.
    let c = (k as f32 - 1.0) / 2.0;
    let kf = k as f32;
    let st = SimilarityTransform {
        a: t.a / kf,
        b: t.b / kf,
        tx: (t.tx - x0 as f32 - c) / kf,
        ty: (t.ty - y0 as f32 - c) / kf,
    };
    for v in 0..size {
        for u in 0..size {
            let (x, y) = st.apply(u as f32, v as f32);
            if !(x > -1.0 && y > -1.0 && x < dw as f32 && y < dh as f32) {
                continue;
            }
            let (xf, yf) = (x.floor(), y.floor());
            let (fx, fy) = (x - xf, y - yf);
            let (xi, yi) = (xf as isize, yf as isize);
            let mut acc = [0.0f32; 3];
            for (dy, wy) in [(0isize, 1.0 - fy), (1, fy)] {
                let yy = yi + dy;
                if yy < 0 || yy >= dh as isize {
                    continue;
                }
                for (dx, wx) in [(0isize, 1.0 - fx), (1, fx)] {
                    let xx = xi + dx;
                    if xx < 0 || xx >= dw as isize {
                        continue;
                    }
                    let i = 3 * (yy as usize * dw + xx as usize);
                    let wgt = wx * wy;
                    acc[0] += wgt * small[i];
                    acc[1] += wgt * small[i + 1];
                    acc[2] += wgt * small[i + 2];
                }
            }
            let i = v * size + u;
            for ch in 0..3 {
                out[ch * plane + i] = acc[ch] * gain + offset;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_warp_copies_pixels_and_outside_is_black() {
        let (w, h) = (4usize, 3usize);
        let data: Vec<u8> = (0..w * h * 3).map(|i| (i * 7 % 251) as u8).collect();
        let f = FrameView::Rgb {
            width: w,
            height: h,
            data: &data,
        };
        let out = warp_to_tensor(&f, &SimilarityTransform::IDENTITY, 5, 1.0, -1.0);
        for y in 0..h {
            for x in 0..w {
                for c in 0..3 {
                    assert!(
                        (out[c * 25 + y * 5 + x] - (data[3 * (y * w + x) + c] as f32 - 1.0)).abs()
                            < 1e-4
                    );
                }
            }
        }
        // Column 4 and row 3 lie outside the 4×3 frame (beyond the last pixel's half).
        assert_eq!(out[4 * 5 + 4], -1.0);
    }

    #[test]
    fn a_shrink_averages_blocks() {
        // A 1-pixel checkerboard shrunk 4×: every output pixel is its mean grey.
        let (w, h) = (64usize, 64usize);
        let data: Vec<u8> = (0..w * h)
            .flat_map(|i| {
                let v = if (i % w + i / w) % 2 == 0 { 255 } else { 0 };
                [v, v, v]
            })
            .collect();
        let f = FrameView::Rgb {
            width: w,
            height: h,
            data: &data,
        };
        let t = SimilarityTransform {
            a: 4.0,
            b: 0.0,
            tx: 1.5,
            ty: 1.5,
        };
        let out = warp_to_tensor(&f, &t, 16, 1.0, 0.0);
        for v in &out[..16 * 15] {
            assert!((v - 127.5).abs() < 1.0, "{v}");
        }
    }
}
