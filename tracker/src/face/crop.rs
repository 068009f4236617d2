//! Cutting a network's input out of a frame: a similarity warp of 8-bit RGB (or
//! grey) into an NCHW float tensor, black outside the frame.

use crate::image::SimilarityTransform;
use crate::pipeline::FrameView;

/// Warps `frame` into a `size`×`size` NCHW tensor: output pixel centre `(u, v)`
/// samples the frame at `t.apply(u, v)` (bilinear), and a value `x` in 0..=255 becomes
/// `x·gain + offset`. When an output pixel covers more than ~1.5 frame pixels, it
/// averages a few bilinear samples across its footprint, so that a large face
/// shrunk to the network's size does not alias.
pub fn warp_to_tensor(frame: &FrameView, t: &SimilarityTransform, size: usize, gain: f32, offset: f32) -> Vec<f32> {
    let (w, h) = frame.size();
    let plane = size * size;
    let mut out = vec![0.0f32; 3 * plane];
    let scale = t.scale();
    let taps = ((scale / 1.5).ceil() as usize).clamp(1, 4);
    let weight = 1.0 / (taps * taps) as f32;
    let sample = |x: f32, y: f32| -> Option<[f32; 3]> {
        if !(x > -1.0 && y > -1.0 && x < w as f32 && y < h as f32) {
            return None;
        }
        let x0 = x.floor();
        let y0 = y.floor();
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as isize, y0 as isize);
        let mut acc = [0.0f32; 3];
        for (dy, wy) in [(0isize, 1.0 - fy), (1, fy)] {
            for (dx, wx) in [(0isize, 1.0 - fx), (1, fx)] {
                let (xi, yi) = (x0 + dx, y0 + dy);
                if xi < 0 || yi < 0 || xi >= w as isize || yi >= h as isize {
                    continue;
                }
                let px = pixel(frame, xi as usize, yi as usize);
                let k = wx * wy;
                acc[0] += k * px[0];
                acc[1] += k * px[1];
                acc[2] += k * px[2];
            }
        }
        Some(acc)
    };
    for v in 0..size {
        for u in 0..size {
            let mut acc = [0.0f32; 3];
            let mut any = false;
            for sy in 0..taps {
                for sx in 0..taps {
                    let du = (sx as f32 + 0.5) / taps as f32 - 0.5;
                    let dv = (sy as f32 + 0.5) / taps as f32 - 0.5;
                    let (x, y) = t.apply(u as f32 + du, v as f32 + dv);
                    if let Some(p) = sample(x, y) {
                        any = true;
                        acc[0] += p[0];
                        acc[1] += p[1];
                        acc[2] += p[2];
                    }
                }
            }
            let i = v * size + u;
            for c in 0..3 {
                out[c * plane + i] = if any { acc[c] * weight * gain + offset } else { offset };
            }
        }
    }
    out
}

#[inline]
fn pixel(frame: &FrameView, x: usize, y: usize) -> [f32; 3] {
    match frame {
        FrameView::Rgb { width, data, .. } => {
            let i = 3 * (y * width + x);
            [data[i] as f32, data[i + 1] as f32, data[i + 2] as f32]
        }
        FrameView::Gray(g) => {
            let v = g.get(x, y);
            [v, v, v]
        }
    }
}
