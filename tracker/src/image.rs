//! Pixel buffers: grey-level frames for the Gabor transform, colour frames for the caller.
//!
//! Coordinates are in pixels with the centre of pixel `(i, j)` at `(x, y) = (i, j)`;
//! `x` grows to the right, `y` downwards. Row-major storage.

use crate::align::Similarity;

/// A grey-level image in `f32`, row-major, one value per pixel (any scale; 8-bit
/// sources are kept in 0..=255 so that errors and thresholds read in grey levels).
#[derive(Clone, Debug, PartialEq)]
pub struct GrayImage {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

/// An RGB image in `f32` (0..=255), row-major, interleaved `r, g, b`. Kept separately
/// from [`GrayImage`] because the tracker needs colour only locally (the mouth).
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
}

/// Luma weights of ITU-R BT.601 (0.299, 0.587, 0.114), the convention of 8-bit video
/// cameras, to 1/128: 38, 75 and 15 (sum 128) over 128. So the luma of 8-bit RGB is
/// exact in f32 in every path, and the warp's vector path takes it in two integer
/// multiply-adds ([`LUMA_X128`]).
const LUMA: [f32; 3] = [
    LUMA_X128[0] as f32 / 128.0,
    LUMA_X128[1] as f32 / 128.0,
    LUMA_X128[2] as f32 / 128.0,
];

/// [`LUMA`] × 128.
const LUMA_X128: [i8; 3] = [38, 75, 15];

/// A similarity transform from output (warped) coordinates `(u, v)` to source
/// coordinates: `x = a·u − b·v + tx`, `y = b·u + a·v + ty`, i.e. `a = s·cos θ`,
/// `b = s·sin θ`. The f32 form the warps step through; the math on similarities
/// (inverse, composition, parameters) is [`Similarity`]'s, in f64.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimilarityTransform {
    pub a: f32,
    pub b: f32,
    pub tx: f32,
    pub ty: f32,
}

impl From<Similarity> for SimilarityTransform {
    fn from(s: Similarity) -> Self {
        SimilarityTransform::of(&s)
    }
}

impl From<SimilarityTransform> for Similarity {
    fn from(t: SimilarityTransform) -> Self {
        Similarity {
            a: t.a as f64,
            b: t.b as f64,
            tx: t.tx as f64,
            ty: t.ty as f64,
        }
    }
}

impl SimilarityTransform {
    pub const IDENTITY: SimilarityTransform = SimilarityTransform::of(&Similarity::IDENTITY);

    /// `s` rounded to f32.
    pub const fn of(s: &Similarity) -> Self {
        SimilarityTransform {
            a: s.a as f32,
            b: s.b as f32,
            tx: s.tx as f32,
            ty: s.ty as f32,
        }
    }

    /// Scale `s`, rotation `theta` (radians, counter-clockwise in a y-down frame means
    /// clockwise on screen), then translation.
    pub fn new(scale: f32, theta: f32, tx: f32, ty: f32) -> Self {
        Similarity::from_params(scale as f64, theta as f64, tx as f64, ty as f64).into()
    }

    /// The transform that takes output point `dst_center` to source point `src_center`,
    /// with `scale` source pixels per output pixel and rotation `theta`: the usual way to
    /// cut a face-normalised region out of a frame.
    pub fn centered(
        src_center: (f32, f32),
        dst_center: (f32, f32),
        scale: f32,
        theta: f32,
    ) -> Self {
        let mut t = Similarity::from_params(scale as f64, theta as f64, 0.0, 0.0);
        let [x, y] = t.apply([dst_center.0 as f64, dst_center.1 as f64]);
        t.tx = src_center.0 as f64 - x;
        t.ty = src_center.1 as f64 - y;
        t.into()
    }

    #[inline]
    pub fn apply(&self, u: f32, v: f32) -> (f32, f32) {
        (
            self.a * u - self.b * v + self.tx,
            self.b * u + self.a * v + self.ty,
        )
    }

    /// Source pixels per output pixel.
    pub fn scale(&self) -> f32 {
        self.a.hypot(self.b)
    }
}

impl GrayImage {
    /// Values rounded and clamped to 8-bit luma.
    pub fn to_luma8(&self) -> Vec<u8> {
        self.data
            .iter()
            .map(|&v| v.round().clamp(0.0, 255.0) as u8)
            .collect()
    }

    pub fn new(width: usize, height: usize) -> Self {
        GrayImage {
            width,
            height,
            data: vec![0.0; width * height],
        }
    }

    pub fn from_fn(width: usize, height: usize, mut f: impl FnMut(usize, usize) -> f32) -> Self {
        let mut data = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                data.push(f(x, y));
            }
        }
        GrayImage {
            width,
            height,
            data,
        }
    }

    /// From a buffer of `width·height` values. Panics on a length mismatch.
    pub fn from_vec(width: usize, height: usize, data: Vec<f32>) -> Self {
        assert_eq!(
            data.len(),
            width * height,
            "GrayImage::from_vec: wrong buffer length"
        );
        GrayImage {
            width,
            height,
            data,
        }
    }

    /// From 8-bit luma, row-major, `stride` bytes per row (`stride >= width`).
    pub fn from_luma8(width: usize, height: usize, stride: usize, bytes: &[u8]) -> Self {
        assert!(
            stride >= width
                && bytes.len() >= stride * height.saturating_sub(1) + width * (height > 0) as usize
        );
        let mut data = Vec::with_capacity(width * height);
        for y in 0..height {
            data.extend(
                bytes[y * stride..y * stride + width]
                    .iter()
                    .map(|&b| b as f32),
            );
        }
        GrayImage {
            width,
            height,
            data,
        }
    }

    /// From packed 8-bit RGB (3 bytes a pixel, no row padding), BT.601 luma to 1/128 (38, 75 and 15 over 128).
    pub fn from_rgb8(width: usize, height: usize, bytes: &[u8]) -> Self {
        Self::from_interleaved(width, height, bytes, 3)
    }

    /// From packed 8-bit RGBA (4 bytes a pixel, alpha ignored), BT.601 luma to 1/128 (38, 75 and 15 over 128).
    pub fn from_rgba8(width: usize, height: usize, bytes: &[u8]) -> Self {
        Self::from_interleaved(width, height, bytes, 4)
    }

    fn from_interleaved(width: usize, height: usize, bytes: &[u8], channels: usize) -> Self {
        assert!(
            bytes.len() >= width * height * channels,
            "image buffer too short"
        );
        let data = bytes
            .chunks_exact(channels)
            .take(width * height)
            .map(|p| LUMA[0] * p[0] as f32 + LUMA[1] * p[1] as f32 + LUMA[2] * p[2] as f32)
            .collect();
        GrayImage {
            width,
            height,
            data,
        }
    }

    #[inline]
    pub fn get(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    #[inline]
    pub fn set(&mut self, x: usize, y: usize, v: f32) {
        self.data[y * self.width + x] = v;
    }

    pub fn mean(&self) -> f32 {
        (self.data.iter().map(|&v| v as f64).sum::<f64>() / self.data.len().max(1) as f64) as f32
    }

    /// Bilinear interpolation; outside the image the border pixels are repeated.
    #[inline]
    pub fn sample(&self, x: f32, y: f32) -> f32 {
        let (w, h) = (self.width, self.height);
        if w == 0 || h == 0 {
            return 0.0;
        }
        let xc = x.clamp(0.0, (w - 1) as f32);
        let yc = y.clamp(0.0, (h - 1) as f32);
        let x0 = (xc as usize).min(w.saturating_sub(2));
        let y0 = (yc as usize).min(h.saturating_sub(2));
        let fx = xc - x0 as f32;
        let fy = yc - y0 as f32;
        let x1 = (x0 + 1).min(w - 1);
        let y1 = (y0 + 1).min(h - 1);
        let r0 = &self.data[y0 * w..];
        let r1 = &self.data[y1 * w..];
        let top = r0[x0] + fx * (r0[x1] - r0[x0]);
        let bot = r1[x0] + fx * (r1[x1] - r1[x0]);
        top + fy * (bot - top)
    }

    /// Bilinear resampling through a similarity transform: `out(u, v) = self.sample(t(u, v))`
    /// for `0 ≤ u < out_w`, `0 ≤ v < out_h` (see [`SimilarityTransform`]); outside the
    /// source the border is repeated.
    pub fn warp_similarity(
        &self,
        t: &SimilarityTransform,
        out_w: usize,
        out_h: usize,
    ) -> GrayImage {
        let mut out = GrayImage::new(out_w, out_h);
        self.warp_similarity_into(t, &mut out);
        out
    }

    /// [`warp_similarity`](Self::warp_similarity) into an existing image (its size is the
    /// output size), so that a per-frame warp allocates nothing.
    pub fn warp_similarity_into(&self, t: &SimilarityTransform, out: &mut GrayImage) {
        let (ow, oh) = (out.width, out.height);
        if self.width == 0 || self.height == 0 {
            out.data.iter_mut().for_each(|v| *v = 0.0);
            return;
        }
        let (w, h) = (self.width, self.height);
        let xmax = (w - 1) as f32;
        let ymax = (h - 1) as f32;
        let src = &self.data;
        for v in 0..oh {
            let (rx, ry) = t.apply(0.0, v as f32);
            let row = &mut out.data[v * ow..(v + 1) * ow];
            // Incremental along the row (the map is affine): measured faster than computing
            // each position; the f32 drift stays below 1e-3 px over 1000 pixels.
            let (mut x, mut y) = (rx, ry);
            for o in row.iter_mut() {
                let (xc, yc) = (x, y);
                x += t.a;
                y += t.b;
                let (x, y) = (xc, yc);
                let inside = x >= 0.0 && y >= 0.0 && x < xmax && y < ymax;
                *o = if inside {
                    // Fast path without clamps: all four neighbours exist.
                    let x0 = x as usize;
                    let y0 = y as usize;
                    let fx = x - x0 as f32;
                    let fy = y - y0 as f32;
                    let i = y0 * w + x0;
                    let top = src[i] + fx * (src[i + 1] - src[i]);
                    let bot = src[i + w] + fx * (src[i + w + 1] - src[i + w]);
                    top + fy * (bot - top)
                } else {
                    self.sample(x, y)
                };
            }
        }
    }
}

/// Bilinear resampling of an 8-bit RGB frame (rows of `3·width` bytes) straight
/// into a grey region through `t` (region → frame, see [`SimilarityTransform`]):
/// the tracker's per-frame warp, whose cost is the region's size, not the frame's
/// (no whole-frame grey conversion). Outside the frame the border is repeated.
pub fn warp_rgb8_to_gray(
    rgb: &[u8],
    width: usize,
    height: usize,
    t: &SimilarityTransform,
    out: &mut GrayImage,
) {
    warp_rgb8_rows(rgb, width, height, t, out.width, 0, &mut out.data);
}

/// The rows `first..` of [`warp_rgb8_to_gray`]'s output (`ow` wide) into `rows`:
/// a band of the region, so that bands can be warped side by side.
pub(crate) fn warp_rgb8_rows(
    rgb: &[u8],
    width: usize,
    height: usize,
    t: &SimilarityTransform,
    ow: usize,
    first: usize,
    rows: &mut [f32],
) {
    if width == 0 || height == 0 || rgb.len() < 3 * width * height {
        rows.iter_mut().for_each(|v| *v = 0.0);
        return;
    }
    let oh = first + rows.len() / ow.max(1);
    #[cfg(target_arch = "x86_64")]
    {
        // The gather offsets are i32: frames up to ~700 Mpx.
        if width >= 3
            && height >= 2
            && 3 * width * height < (i32::MAX as usize) / 2
            && crate::cpu::has_avx2_fma()
        {
            for v in first..oh {
                if v + PREFETCH_ROWS < oh {
                    prefetch_source_row(rgb, width, height, t, v + PREFETCH_ROWS, ow);
                }
                let row = &mut rows[(v - first) * ow..(v - first + 1) * ow];
                // SAFETY: avx2 and fma are present (checked above); the row function keeps
                // every read inside `rgb` (see its bounds).
                unsafe { warp_rgb8_row_avx2(rgb, width, height, t, v, row) };
            }
            return;
        }
    }
    for v in first..oh {
        let row = &mut rows[(v - first) * ow..(v - first + 1) * ow];
        for (u, o) in row.iter_mut().enumerate() {
            *o = sample_rgb8_luma(rgb, width, height, t, u, v);
        }
    }
}

/// Output rows ahead of the one being warped whose source lines are prefetched.
const PREFETCH_ROWS: usize = 3;

/// Asks for the cache lines that output row `v` will read (its two source rows along
/// the row's segment in the frame). The gathers' scattered loads are invisible to the
/// hardware prefetcher, and a frame fresh from the decoder is seldom in L1/L2: without
/// this the warp waited on memory for most of its time.
#[inline]
fn prefetch_source_row(
    rgb: &[u8],
    width: usize,
    height: usize,
    t: &SimilarityTransform,
    v: usize,
    ow: usize,
) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let (x0, y0) = t.apply(0.0, v as f32);
        let (x1, y1) = t.apply(ow.saturating_sub(1) as f32, v as f32);
        let len = (x1 - x0).hypot(y1 - y0);
        if !len.is_finite() {
            return;
        }
        // One prefetch per 16 source pixels (48 bytes) along the segment.
        let steps = (len / 16.0).ceil() as usize + 1;
        let stride = 3 * width;
        let (dx, dy) = ((x1 - x0) / steps as f32, (y1 - y0) / steps as f32);
        let (xmax, ymax) = ((width - 1) as f32, (height - 1) as f32);
        for k in 0..=steps {
            let (fx, fy) = (x0 + k as f32 * dx, y0 + k as f32 * dy);
            let x = fx.clamp(0.0, xmax) as usize;
            let y = fy.clamp(0.0, ymax) as usize;
            for yy in [y, (y + 1).min(height - 1)] {
                let i = yy * stride + 3 * x;
                // SAFETY: `i` < rgb.len() (x, y clamped into the frame); a prefetch never
                // faults in any case.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(rgb.as_ptr().add(i) as *const i8) };
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (rgb, width, height, t, v, ow);
}

/// One output pixel of [`warp_rgb8_to_gray`], with clamps (the border path). The position
/// is computed directly (not incrementally) so that it matches the vector path's lanes.
#[inline]
fn sample_rgb8_luma(
    rgb: &[u8],
    width: usize,
    height: usize,
    t: &SimilarityTransform,
    u: usize,
    v: usize,
) -> f32 {
    let luma = |i: usize| {
        LUMA[0] * rgb[i] as f32 + LUMA[1] * rgb[i + 1] as f32 + LUMA[2] * rgb[i + 2] as f32
    };
    let (x, y) = t.apply(u as f32, v as f32);
    let (cx, cy) = (
        x.clamp(0.0, (width - 1) as f32),
        y.clamp(0.0, (height - 1) as f32),
    );
    let x0 = (cx as usize).min(width.saturating_sub(2));
    let y0 = (cy as usize).min(height.saturating_sub(2));
    let (x1, y1) = ((x0 + 1).min(width - 1), (y0 + 1).min(height - 1));
    let (fx, fy) = (cx - x0 as f32, cy - y0 as f32);
    let stride = 3 * width;
    let i00 = y0 * stride + 3 * x0;
    let i01 = y0 * stride + 3 * x1;
    let i10 = y1 * stride + 3 * x0;
    let i11 = y1 * stride + 3 * x1;
    let top = luma(i00) + fx * (luma(i01) - luma(i00));
    let bot = luma(i10) + fx * (luma(i11) - luma(i10));
    top + fy * (bot - top)
}

/// One output row, eight pixels at a time with gathers of the taps' RGB bytes, two
/// taps a gather ([`gather_pixel_pairs`]; the per-pixel scalar form with its clamps and
/// twelve byte loads was ~170 instructions a pixel, the largest single cost of a
/// tracked frame). A block goes the vector way when its first and last pixels are
/// interior (the positions along a row are affine, so then all eight are):
/// `0 ≤ x < W − 2`, `0 ≤ y < H − 1`, which keeps the 8-byte read at the bottom taps
/// (`x0`, `y0 + 1`) inside the buffer. Other pixels take the
/// clamped scalar path. Same arithmetic as the scalar path up to FMA rounding.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn warp_rgb8_row_avx2(
    rgb: &[u8],
    width: usize,
    height: usize,
    t: &SimilarityTransform,
    v: usize,
    row: &mut [f32],
) {
    use std::arch::x86_64::*;
    let ow = row.len();
    let (rx, ry) = t.apply(0.0, v as f32);
    // 0.01 px of slack: the lanes' positions round differently from `t.apply`.
    let xlim = (width - 2) as f32 - 0.01;
    let ylim = (height - 1) as f32 - 0.01;
    let inside = |u: usize| {
        let (x, y) = t.apply(u as f32, v as f32);
        x >= 0.01 && y >= 0.01 && x < xlim && y < ylim
    };
    let stride = (3 * width) as i32;
    let lanes = _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
    let (va, vb) = (_mm256_set1_ps(t.a), _mm256_set1_ps(t.b));
    let (vrx, vry) = (_mm256_set1_ps(rx), _mm256_set1_ps(ry));
    let vstride = _mm256_set1_epi32(stride);
    // Each lane's bytes r, g, b and the next pixel's first against the weights × 128
    // and 0: one multiply-add of byte pairs and one of word pairs give the luma × 128
    // as an exact integer (the bilinear steps run in that scale; the last multiply by
    // 1/128 is exact, so this is the scalar path's arithmetic up to FMA rounding).
    let [w0, w1, w2] = LUMA_X128;
    let weights = _mm256_set1_epi32(i32::from_le_bytes([w0 as u8, w1 as u8, w2 as u8, 0]));
    let ones = _mm256_set1_epi16(1);
    let luma = |g: __m256i| -> __m256 {
        _mm256_cvtepi32_ps(_mm256_madd_epi16(_mm256_maddubs_epi16(g, weights), ones))
    };
    let unscale = _mm256_set1_ps(1.0 / 128.0);
    let mut u = 0;
    while u < ow {
        if u + 8 <= ow && inside(u) && inside(u + 7) {
            let uu = _mm256_add_ps(_mm256_set1_ps(u as f32), lanes);
            // x = a·u − b·v + tx = a·u + rx; y = b·u + a·v + ty = b·u + ry.
            let x = _mm256_add_ps(_mm256_mul_ps(va, uu), vrx);
            let y = _mm256_add_ps(_mm256_mul_ps(vb, uu), vry);
            let (fx, fy, [g00, g01, g10, g11]) = bilinear_taps(rgb.as_ptr(), vstride, x, y);
            let (p00, p01) = (luma(g00), luma(g01));
            let (p10, p11) = (luma(g10), luma(g11));
            let top = _mm256_fmadd_ps(fx, _mm256_sub_ps(p01, p00), p00);
            let bot = _mm256_fmadd_ps(fx, _mm256_sub_ps(p11, p10), p10);
            let o = _mm256_fmadd_ps(fy, _mm256_sub_ps(bot, top), top);
            _mm256_storeu_ps(row.as_mut_ptr().add(u), _mm256_mul_ps(o, unscale));
            u += 8;
        } else {
            row[u] = sample_rgb8_luma(rgb, width, height, t, u, v);
            u += 1;
        }
    }
}

impl RgbImage {
    pub fn new(width: usize, height: usize) -> Self {
        RgbImage {
            width,
            height,
            data: vec![0.0; 3 * width * height],
        }
    }

    /// From packed 8-bit RGB (3 bytes a pixel).
    pub fn from_rgb8(width: usize, height: usize, bytes: &[u8]) -> Self {
        assert!(bytes.len() >= 3 * width * height, "image buffer too short");
        RgbImage {
            width,
            height,
            data: bytes[..3 * width * height]
                .iter()
                .map(|&b| b as f32)
                .collect(),
        }
    }

    /// From packed 8-bit RGBA (4 bytes a pixel, alpha dropped).
    pub fn from_rgba8(width: usize, height: usize, bytes: &[u8]) -> Self {
        assert!(bytes.len() >= 4 * width * height, "image buffer too short");
        let mut data = Vec::with_capacity(3 * width * height);
        for p in bytes.chunks_exact(4).take(width * height) {
            data.extend_from_slice(&[p[0] as f32, p[1] as f32, p[2] as f32]);
        }
        RgbImage {
            width,
            height,
            data,
        }
    }

    #[inline]
    pub fn get(&self, x: usize, y: usize) -> [f32; 3] {
        let i = 3 * (y * self.width + x);
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }

    /// Packed 8-bit RGB, rounded and clamped to 0..=255.
    pub fn to_rgb8(&self) -> Vec<u8> {
        self.data
            .iter()
            .map(|&v| v.round().clamp(0.0, 255.0) as u8)
            .collect()
    }

    /// BT.601 luma to 1/128 (38, 75 and 15 over 128).
    pub fn to_gray(&self) -> GrayImage {
        let data = self
            .data
            .chunks_exact(3)
            .map(|p| LUMA[0] * p[0] + LUMA[1] * p[1] + LUMA[2] * p[2])
            .collect();
        GrayImage {
            width: self.width,
            height: self.height,
            data,
        }
    }

    /// Bilinear interpolation per channel; outside the image the border is repeated.
    pub fn sample(&self, x: f32, y: f32) -> [f32; 3] {
        sample_colour(self, x, y)
    }

    /// Bilinear resampling through a similarity transform, like [`GrayImage::warp_similarity`].
    pub fn warp_similarity(&self, t: &SimilarityTransform, out_w: usize, out_h: usize) -> RgbImage {
        let mut out = RgbImage::new(out_w, out_h);
        for v in 0..out_h {
            for u in 0..out_w {
                let (x, y) = t.apply(u as f32, v as f32);
                let p = self.sample(x, y);
                let i = 3 * (v * out_w + u);
                out.data[i..i + 3].copy_from_slice(&p);
            }
        }
        out
    }
}

/// An RGB image that can be sampled (the mouth's lip fit): [`RgbImage`] (f32) or [`Rgb8`] (a borrowed
/// 8-bit frame, so that a tracker need not convert a whole frame to f32 for the mouth).
pub trait ColourSource {
    fn dims(&self) -> (usize, usize);
    /// The pixel at `(x, y)`, both in range.
    fn pixel(&self, x: usize, y: usize) -> [f32; 3];
    /// Adds `weight` × [`sample_colour`] at `(x0 + i·dx, y0 + i·dy)` to `acc[i]`, for
    /// every `i`: a line of samples (the mouth's sampling grid is made of them).
    fn accumulate_line(&self, start: [f32; 2], step: [f32; 2], weight: f32, acc: &mut [[f32; 3]]) {
        accumulate_line_scalar(self, start, step, weight, acc, 0);
    }
}

/// [`ColourSource::accumulate_line`] from sample `from` on, one sample at a time.
fn accumulate_line_scalar<S: ColourSource + ?Sized>(
    img: &S,
    start: [f32; 2],
    step: [f32; 2],
    weight: f32,
    acc: &mut [[f32; 3]],
    from: usize,
) {
    for (i, a) in acc.iter_mut().enumerate().skip(from) {
        let t = i as f32;
        let p = sample_colour(img, start[0] + t * step[0], start[1] + t * step[1]);
        for k in 0..3 {
            a[k] += weight * p[k];
        }
    }
}

/// [`ColourSource`] for a packed RGB image type with `width`, `height` and
/// `data` (3 samples a pixel, no padding) of any sample type that widens to f32.
/// Further methods of the impl may follow the type, after a `;`.
macro_rules! packed_rgb_source {
    ($t:ty $(; $($more:tt)*)?) => {
        impl ColourSource for $t {
            #[inline]
            fn dims(&self) -> (usize, usize) {
                (self.width, self.height)
            }
            #[inline]
            fn pixel(&self, x: usize, y: usize) -> [f32; 3] {
                let i = 3 * (y * self.width + x);
                [
                    self.data[i].into(),
                    self.data[i + 1].into(),
                    self.data[i + 2].into(),
                ]
            }
            $($($more)*)?
        }
    };
}

packed_rgb_source!(RgbImage);

/// A borrowed packed 8-bit RGB image (3 bytes a pixel, no padding), e.g. a
/// [`crate::source::Frame`]'s `rgb`.
#[derive(Clone, Copy, Debug)]
pub struct Rgb8<'a> {
    pub width: usize,
    pub height: usize,
    pub data: &'a [u8],
}

impl<'a> Rgb8<'a> {
    /// Panics when `data` is shorter than `3·width·height`.
    pub fn new(width: usize, height: usize, data: &'a [u8]) -> Self {
        assert!(data.len() >= 3 * width * height, "Rgb8: buffer too short");
        Rgb8 {
            width,
            height,
            data,
        }
    }
}

packed_rgb_source!(Rgb8<'_>;
    fn accumulate_line(&self, start: [f32; 2], step: [f32; 2], weight: f32, acc: &mut [[f32; 3]]) {
        #[cfg(target_arch = "x86_64")]
        {
            let (w, h) = (self.width, self.height);
            if w >= 3 && h >= 2 && 3 * w * h < (i32::MAX as usize) / 2 && crate::cpu::has_avx2_fma()
            {
                // SAFETY: avx2 and fma are present (checked above); the function reads
                // only inside `data` (see its bounds).
                let done = unsafe { accumulate_rgb8_line_avx2(self, start, step, weight, acc) };
                accumulate_line_scalar(self, start, step, weight, acc, done);
                return;
            }
        }
        accumulate_line_scalar(self, start, step, weight, acc, 0);
    }
);

/// The bilinear fractions and the four taps' RGB bytes (top left, top right, bottom
/// left, bottom right; see [`gather_pixel_pairs`]) of eight interior positions `(x, y)`
/// (≥ 0) of a packed RGB image whose rows are `stride` bytes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn bilinear_taps(
    base: *const u8,
    stride: std::arch::x86_64::__m256i,
    x: std::arch::x86_64::__m256,
    y: std::arch::x86_64::__m256,
) -> (
    std::arch::x86_64::__m256,
    std::arch::x86_64::__m256,
    [std::arch::x86_64::__m256i; 4],
) {
    use std::arch::x86_64::*;
    // Non-negative, so truncation is floor.
    let xi = _mm256_cvttps_epi32(x);
    let yi = _mm256_cvttps_epi32(y);
    let fx = _mm256_sub_ps(x, _mm256_cvtepi32_ps(xi));
    let fy = _mm256_sub_ps(y, _mm256_cvtepi32_ps(yi));
    let i00 = _mm256_add_epi32(
        _mm256_mullo_epi32(yi, stride),
        _mm256_mullo_epi32(xi, _mm256_set1_epi32(3)),
    );
    let (g00, g01) = gather_pixel_pairs(base, i00);
    let (g10, g11) = gather_pixel_pairs(base, _mm256_add_epi32(i00, stride));
    (fx, fy, [g00, g01, g10, g11])
}

/// The RGB bytes of the pixels at byte offsets `idx` (lanes 0–7) and of their right
/// neighbours, each as the low three bytes of a 32-bit lane (the fourth is the next
/// byte, to be masked off): one 8-byte gather per pixel pair, half the elements of
/// four-byte gathers of each pixel (the gathers' cost goes by the element on the
/// machines measured). Reads `[idx, idx + 8)`, which the caller keeps inside the image.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn gather_pixel_pairs(
    base: *const u8,
    idx: std::arch::x86_64::__m256i,
) -> (std::arch::x86_64::__m256i, std::arch::x86_64::__m256i) {
    use std::arch::x86_64::*;
    let base = base as *const i64;
    let lo = _mm256_i32gather_epi64::<1>(base, _mm256_castsi256_si128(idx));
    let hi = _mm256_i32gather_epi64::<1>(base, _mm256_extracti128_si256::<1>(idx));
    // Each 64-bit lane's low dword into lanes 0–3 (from `lo`) and 4–7 (from `hi`).
    let perm = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
    let low_dwords = |a: __m256i, b: __m256i| {
        _mm256_permute2x128_si256::<0x20>(
            _mm256_permutevar8x32_epi32(a, perm),
            _mm256_permutevar8x32_epi32(b, perm),
        )
    };
    let first = low_dwords(lo, hi);
    // The neighbour's bytes start three bytes in.
    let second = low_dwords(_mm256_srli_epi64::<24>(lo), _mm256_srli_epi64::<24>(hi));
    (first, second)
}

/// [`ColourSource::accumulate_line`] on 8-bit RGB, eight samples at a time with
/// gathers of the taps' bytes, two taps a gather (as [`warp_rgb8_row_avx2`]), while a block's
/// first and last samples are interior (`0 ≤ x < W − 2`, `0 ≤ y < H − 1`; the
/// positions are affine, so then all eight are). Returns how many leading samples it
/// did; the caller does the rest. The same arithmetic as [`sample_colour`] up to FMA
/// rounding.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn accumulate_rgb8_line_avx2(
    img: &Rgb8<'_>,
    start: [f32; 2],
    step: [f32; 2],
    weight: f32,
    acc: &mut [[f32; 3]],
) -> usize {
    use std::arch::x86_64::*;
    let (w, h) = (img.width, img.height);
    let xlim = (w - 2) as f32 - 0.01;
    let ylim = (h - 1) as f32 - 0.01;
    let inside = |i: usize| {
        let t = i as f32;
        let (x, y) = (start[0] + t * step[0], start[1] + t * step[1]);
        x >= 0.01 && y >= 0.01 && x < xlim && y < ylim
    };
    let lanes = _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
    let vstride = _mm256_set1_epi32((3 * w) as i32);
    let mask = _mm256_set1_epi32(0xff);
    let vw = _mm256_set1_ps(weight);
    let channel = |g: __m256i, k: i32| -> __m256 {
        let shifted = match k {
            0 => g,
            1 => _mm256_srli_epi32::<8>(g),
            _ => _mm256_srli_epi32::<16>(g),
        };
        _mm256_cvtepi32_ps(_mm256_and_si256(shifted, mask))
    };
    // The weighted samples i0 … i0 + 7, per channel.
    let block = |i0: usize| {
        let t = _mm256_add_ps(_mm256_set1_ps(i0 as f32), lanes);
        let x = _mm256_fmadd_ps(t, _mm256_set1_ps(step[0]), _mm256_set1_ps(start[0]));
        let y = _mm256_fmadd_ps(t, _mm256_set1_ps(step[1]), _mm256_set1_ps(start[1]));
        let (fx, fy, [g00, g01, g10, g11]) = bilinear_taps(img.data.as_ptr(), vstride, x, y);
        let mut out = [[0.0f32; 8]; 3];
        for (k, o) in out.iter_mut().enumerate() {
            let k = k as i32;
            let (a, b) = (channel(g00, k), channel(g01, k));
            let (c, d) = (channel(g10, k), channel(g11, k));
            let top = _mm256_fmadd_ps(fx, _mm256_sub_ps(b, a), a);
            let bot = _mm256_fmadd_ps(fx, _mm256_sub_ps(d, c), c);
            let v = _mm256_fmadd_ps(fy, _mm256_sub_ps(bot, top), top);
            _mm256_storeu_ps(o.as_mut_ptr(), _mm256_mul_ps(vw, v));
        }
        out
    };
    let n = acc.len();
    let mut i = 0;
    while i + 8 <= n && inside(i) && inside(i + 7) {
        let out = block(i);
        for (l, a) in acc[i..i + 8].iter_mut().enumerate() {
            for k in 0..3 {
                a[k] += out[k][l];
            }
        }
        i += 8;
    }
    // The last few: the last eight once more, adding only those not yet added (a
    // line's length is seldom a multiple of eight, and one at a time is ~10× slower).
    if i < n && n >= 8 && i + 8 > n && inside(n - 8) && inside(n - 1) {
        let i0 = n - 8;
        let out = block(i0);
        for (l, a) in acc[i0..].iter_mut().enumerate().skip(i - i0) {
            for k in 0..3 {
                a[k] += out[k][l];
            }
        }
        i = n;
    }
    i
}

/// Bilinear sample of any [`ColourSource`], per channel; outside the image the
/// border is repeated (0 for an empty image).
#[inline]
pub fn sample_colour<S: ColourSource + ?Sized>(img: &S, x: f32, y: f32) -> [f32; 3] {
    let (w, h) = img.dims();
    if w == 0 || h == 0 {
        return [0.0; 3];
    }
    if x >= 0.0 && y >= 0.0 && x < (w - 1) as f32 && y < (h - 1) as f32 {
        // Fast path: all four neighbours exist.
        let (x0, y0) = (x as usize, y as usize);
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let (a, b, c, d) = (
            img.pixel(x0, y0),
            img.pixel(x0 + 1, y0),
            img.pixel(x0, y0 + 1),
            img.pixel(x0 + 1, y0 + 1),
        );
        let mut out = [0.0; 3];
        for k in 0..3 {
            let top = a[k] + fx * (b[k] - a[k]);
            let bot = c[k] + fx * (d[k] - c[k]);
            out[k] = top + fy * (bot - top);
        }
        return out;
    }
    let xc = x.clamp(0.0, (w - 1) as f32);
    let yc = y.clamp(0.0, (h - 1) as f32);
    let x0 = (xc as usize).min(w.saturating_sub(2));
    let y0 = (yc as usize).min(h.saturating_sub(2));
    let (fx, fy) = (xc - x0 as f32, yc - y0 as f32);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (a, b, c, d) = (
        img.pixel(x0, y0),
        img.pixel(x1, y0),
        img.pixel(x0, y1),
        img.pixel(x1, y1),
    );
    let mut out = [0.0; 3];
    for k in 0..3 {
        let top = a[k] + fx * (b[k] - a[k]);
        let bot = c[k] + fx * (d[k] - c[k]);
        out[k] = top + fy * (bot - top);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_of_rgb8_samples_matches_sample_colour_inside_and_across_the_border() {
        let (w, h) = (37usize, 23usize);
        let data: Vec<u8> = (0..3 * w * h).map(|i| ((i * 7919) % 251) as u8).collect();
        let img = Rgb8::new(w, h, &data);
        // Lines inside, leaving the frame on each side, and steep ones.
        let lines = [
            ([2.3f32, 3.7f32], [0.61f32, 0.17f32]),
            ([30.2, 1.1], [0.9, 0.8]),
            ([-3.0, 12.4], [1.3, -0.05]),
            ([10.5, 21.6], [-0.2, 0.3]),
            ([5.0, 0.0], [0.0, 0.5]),
        ];
        for (start, step) in lines {
            let mut acc = vec![[1.0f32; 3]; 41];
            img.accumulate_line(start, step, 0.25, &mut acc);
            for (i, a) in acc.iter().enumerate() {
                let t = i as f32;
                let p = sample_colour(&img, start[0] + t * step[0], start[1] + t * step[1]);
                for k in 0..3 {
                    let want = 1.0 + 0.25 * p[k];
                    assert!(
                        (a[k] - want).abs() <= 1e-4 * want.abs().max(1.0),
                        "line {start:?} + {i}·{step:?}, channel {k}: {} vs {want}",
                        a[k]
                    );
                }
            }
        }
    }

    #[test]
    fn sample_reproduces_pixels_and_interpolates_linear_ramps() {
        let img = GrayImage::from_fn(7, 5, |x, y| 3.0 * x as f32 - 2.0 * y as f32 + 1.0);
        assert_eq!(img.sample(3.0, 2.0), img.get(3, 2));
        let v = img.sample(2.25, 3.5);
        assert!((v - (3.0 * 2.25 - 2.0 * 3.5 + 1.0)).abs() < 1e-5);
        // Border replication outside.
        assert_eq!(img.sample(-4.0, -1.0), img.get(0, 0));
        assert_eq!(img.sample(100.0, 100.0), img.get(6, 4));
        assert!((img.sample(6.0, 1.5) - (18.0 - 3.0 + 1.0)).abs() < 1e-5);
    }

    #[test]
    fn warp_similarity_matches_known_transform() {
        // A smooth quadratic: bilinear error is small and known; compare with the analytic
        // value at the mapped points.
        let f = |x: f32, y: f32| 0.01 * (x - 40.0) * (x - 40.0) + 0.5 * y + 0.02 * x * y;
        let src = GrayImage::from_fn(100, 80, |x, y| f(x as f32, y as f32));
        let t = SimilarityTransform::centered((50.0, 40.0), (16.0, 12.0), 1.7, 0.6);
        let out = src.warp_similarity(&t, 32, 24);
        let mut max_err = 0.0f32;
        for v in 0..24 {
            for u in 0..32 {
                let (x, y) = t.apply(u as f32, v as f32);
                assert!(x > 0.0 && y > 0.0 && x < 99.0 && y < 79.0);
                max_err = max_err.max((out.get(u, v) - f(x, y)).abs());
            }
        }
        // Bilinear error of a quadratic ≤ (h²/8)·max|f''| summed over both axes ≈ 0.01.
        assert!(max_err < 0.02, "max_err {max_err}");
        // Centre maps to centre, and the transform's parameters read back.
        let (cx, cy) = t.apply(16.0, 12.0);
        assert!((cx - 50.0).abs() < 1e-4 && (cy - 40.0).abs() < 1e-4);
        let back = Similarity::from_params(1.7, 0.6, 0.0, 0.0);
        assert!((t.a as f64 - back.a).abs() < 1e-6 && (t.b as f64 - back.b).abs() < 1e-6);
        // Identity warp is a copy.
        let id = src.warp_similarity(&SimilarityTransform::IDENTITY, 100, 80);
        assert_eq!(id, src);
    }

    /// The RGB warp's vector blocks (and the interior run that picks them) give what
    /// the per-pixel path gives, for rows inside the frame, leaving it on either side,
    /// steep and upside down.
    #[test]
    fn the_rgb_warp_matches_its_per_pixel_form_inside_and_across_the_border() {
        let (w, h) = (53usize, 41usize);
        let rgb: Vec<u8> = (0..3 * w * h)
            .map(|i| ((i * 7919 + 13) % 251) as u8)
            .collect();
        let (ow, oh) = (37usize, 29usize);
        for (scale, theta, tx, ty) in [
            (1.0f32, 0.0f32, 5.0f32, 4.0f32),
            (1.3, 0.2, 10.0, -6.0),
            (0.7, -0.5, -8.0, 12.0),
            (1.9, 1.2, 40.0, 2.0),
            (1.1, 3.0, 50.0, 45.0),
            (0.4, -1.57, 3.0, 30.0),
        ] {
            let t = SimilarityTransform::new(scale, theta, tx, ty);
            let mut out = GrayImage::new(ow, oh);
            warp_rgb8_to_gray(&rgb, w, h, &t, &mut out);
            for v in 0..oh {
                for u in 0..ow {
                    let want = sample_rgb8_luma(&rgb, w, h, &t, u, v);
                    let got = out.data[v * ow + u];
                    assert!(
                        (got - want).abs() <= 1e-3 * want.abs().max(1.0),
                        "{scale} {theta} {tx} {ty} at ({u}, {v}): {got} vs {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn warp_integer_shift_and_rotation_by_90_degrees_are_exact() {
        let src = GrayImage::from_fn(20, 10, |x, y| (x * 31 + y * 7) as f32);
        let t = SimilarityTransform::new(1.0, 0.0, 3.0, 2.0);
        let out = src.warp_similarity(&t, 10, 5);
        for v in 0..5 {
            for u in 0..10 {
                assert_eq!(out.get(u, v), src.get(u + 3, v + 2));
            }
        }
        // 90°: x = −v + 9, y = u.
        let r = SimilarityTransform::new(1.0, std::f32::consts::FRAC_PI_2, 9.0, 0.0);
        let out = src.warp_similarity(&r, 10, 10);
        for v in 0..10 {
            for u in 0..10 {
                assert!((out.get(u, v) - src.get(9 - v, u)).abs() < 1e-3);
            }
        }
    }

    #[test]
    fn colour_constructors() {
        let rgb = [255u8, 0, 0, 0, 255, 0, 0, 0, 255, 10, 10, 10];
        let g = GrayImage::from_rgb8(2, 2, &rgb);
        assert!((g.get(0, 0) - 0.299 * 255.0).abs() < 0.01 * 255.0);
        // BT.601 to 1/128, exact: (38·255 + 75·0 + 15·0) / 128.
        assert_eq!(g.get(0, 0), 38.0 * 255.0 / 128.0);
        assert!((g.get(1, 1) - 10.0).abs() < 1e-3);
        let rgba: Vec<u8> = rgb.chunks(3).flat_map(|p| [p[0], p[1], p[2], 7]).collect();
        assert_eq!(GrayImage::from_rgba8(2, 2, &rgba), g);
        let c = RgbImage::from_rgba8(2, 2, &rgba);
        assert_eq!(c.get(1, 0), [0.0, 255.0, 0.0]);
        assert_eq!(c.to_rgb8(), rgb.to_vec());
        assert_eq!(c.to_gray(), g);
        let l = GrayImage::from_luma8(2, 2, 3, &[1, 2, 99, 3, 4, 99]);
        assert_eq!(l.data, vec![1.0, 2.0, 3.0, 4.0]);
    }
}
