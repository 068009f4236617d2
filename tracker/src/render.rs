//! Drawing into pixel buffers: a character's strokes, tracked points, frames side
//! by side. Pure: no files, no windows (the video writer is [`crate::sink`]).
//!
//! Coordinates follow SPEC.md: pixels, x right, y down, 0-based pixel centres (the
//! centre of the top-left pixel is (0, 0)). Anti-aliased paths by `tiny-skia`.
//!
//! Typical use, per frame:
//!
//! ```no_run
//! # use mimic_tracker::render::*;
//! # fn demo(character: &mimic_formats::Character, frame: &mimic_tracker::source::Frame,
//! #         points: &[[f64; 2]], conf: &[f64], char_shape: &[f64]) -> Result<(), RenderError> {
//! let strokes = CharacterStrokes::from_character(character)?; // once
//! let mut left = Canvas::from_rgb(&frame.rgb, frame.width, frame.height)?;
//! draw_points(&mut left, points, conf, false, None, &Transform2D::IDENTITY, &PointStyle::default());
//! let mut right = Canvas::new(frame.width, frame.height);
//! right.clear(Rgba::WHITE);
//! let fit = Transform2D::fit(strokes.canvas(), [0.0, 0.0, frame.width as f64, frame.height as f64], 8.0);
//! draw_character(&mut right, &strokes, char_shape, character.dims as usize, &fit);
//! let both = side_by_side(&left, &right);
//! let rgb = both.to_rgb();
//! # Ok(()) }
//! ```

use std::fmt;

use mimic_formats::{Character, Line, Stroke};
use tiny_skia::{FillRule, LineCap, LineJoin, Paint, PathBuilder, Pixmap, PixmapPaint, Transform};

// ---------------------------------------------------------------------------
// Errors and colours

/// Bad input to a drawing call that is checked once (colours, buffer sizes).
#[derive(Clone, Debug, PartialEq)]
pub struct RenderError {
    pub message: String,
}

impl fmt::Display for RenderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for RenderError {}

fn err(message: impl Into<String>) -> RenderError {
    RenderError {
        message: message.into(),
    }
}

/// An 8-bit colour with straight (not premultiplied) alpha.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rgba {
    pub r: u8,
    pub g: u8,
    pub b: u8,
    pub a: u8,
}

impl Rgba {
    pub const WHITE: Rgba = Rgba::rgb(255, 255, 255);
    pub const BLACK: Rgba = Rgba::rgb(0, 0, 0);
    pub const TRANSPARENT: Rgba = Rgba {
        r: 0,
        g: 0,
        b: 0,
        a: 0,
    };

    pub const fn rgb(r: u8, g: u8, b: u8) -> Rgba {
        Rgba { r, g, b, a: 255 }
    }

    pub const fn new(r: u8, g: u8, b: u8, a: u8) -> Rgba {
        Rgba { r, g, b, a }
    }

    /// `#rrggbb` or `#rrggbbaa` (SPEC.md, "character"), any case.
    pub fn parse_hex(s: &str) -> Option<Rgba> {
        let h = s.strip_prefix('#')?;
        if !(h.len() == 6 || h.len() == 8) || !h.bytes().all(|b| b.is_ascii_hexdigit()) {
            return None;
        }
        let byte = |i: usize| u8::from_str_radix(&h[i..i + 2], 16).ok();
        let a = if h.len() == 8 { byte(6)? } else { 255 };
        Some(Rgba {
            r: byte(0)?,
            g: byte(2)?,
            b: byte(4)?,
            a,
        })
    }

    /// Linear mix: `t = 0` gives `self`, `t = 1` gives `other`.
    pub fn lerp(self, other: Rgba, t: f64) -> Rgba {
        let t = if t.is_finite() {
            t.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let m = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * t).round() as u8;
        Rgba {
            r: m(self.r, other.r),
            g: m(self.g, other.g),
            b: m(self.b, other.b),
            a: m(self.a, other.a),
        }
    }

    fn paint(self) -> Paint<'static> {
        let mut p = Paint::default();
        p.set_color_rgba8(self.r, self.g, self.b, self.a);
        p.anti_alias = true;
        p
    }
}

// ---------------------------------------------------------------------------
// Transforms

/// An affine map of the plane, `x' = a·x + c·y + tx`, `y' = b·x + d·y + ty`, in
/// pixel-centre coordinates on both sides. Draw calls use it to map their input
/// (character pixels, frame pixels) to canvas pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform2D {
    pub a: f64,
    pub b: f64,
    pub c: f64,
    pub d: f64,
    pub tx: f64,
    pub ty: f64,
}

impl Default for Transform2D {
    fn default() -> Self {
        Transform2D::IDENTITY
    }
}

impl Transform2D {
    pub const IDENTITY: Transform2D = Transform2D {
        a: 1.0,
        b: 0.0,
        c: 0.0,
        d: 1.0,
        tx: 0.0,
        ty: 0.0,
    };

    /// Uniform scale `s` then translation.
    pub fn scale_translate(s: f64, tx: f64, ty: f64) -> Transform2D {
        Transform2D {
            a: s,
            b: 0.0,
            c: 0.0,
            d: s,
            tx,
            ty,
        }
    }

    pub fn translate(tx: f64, ty: f64) -> Transform2D {
        Transform2D::scale_translate(1.0, tx, ty)
    }

    /// Fits a `[width, height]` area (e.g. a character's `canvas`; the area whose
    /// pixel centres run from 0 to width−1) into the rectangle `[x, y, w, h]` of the
    /// target (same convention: its top-left pixel centre is (x, y)), less `margin`
    /// pixels on every side, keeping the aspect ratio and centring the leftover.
    /// A degenerate source or target gives a transform that draws nothing visible
    /// rather than NaNs.
    pub fn fit(source: [f64; 2], target: [f64; 4], margin: f64) -> Transform2D {
        let [sw, sh] = source;
        let [x, y, w, h] = target;
        let margin = if margin.is_finite() {
            margin.max(0.0)
        } else {
            0.0
        };
        let (aw, ah) = ((w - 2.0 * margin).max(0.0), (h - 2.0 * margin).max(0.0));
        if !(sw > 0.0 && sh > 0.0 && aw.is_finite() && ah.is_finite()) {
            return Transform2D::scale_translate(0.0, x, y);
        }
        let s = (aw / sw).min(ah / sh);
        // Edges: source [-0.5, sw - 0.5] → target [x - 0.5 + margin + pad, …].
        let ox = x - 0.5 + margin + 0.5 * (aw - s * sw);
        let oy = y - 0.5 + margin + 0.5 * (ah - s * sh);
        Transform2D::scale_translate(s, ox + 0.5 * s, oy + 0.5 * s)
    }

    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        [
            self.a * p[0] + self.c * p[1] + self.tx,
            self.b * p[0] + self.d * p[1] + self.ty,
        ]
    }

    /// `self` after `first`: `(self ∘ first)(p) = self(first(p))`.
    pub fn after(&self, first: &Transform2D) -> Transform2D {
        let t = self;
        let f = first;
        Transform2D {
            a: t.a * f.a + t.c * f.b,
            b: t.b * f.a + t.d * f.b,
            c: t.a * f.c + t.c * f.d,
            d: t.b * f.c + t.d * f.d,
            tx: t.a * f.tx + t.c * f.ty + t.tx,
            ty: t.b * f.tx + t.d * f.ty + t.ty,
        }
    }

    /// The mean linear scale factor, `√|det|`.
    pub fn scale(&self) -> f64 {
        (self.a * self.d - self.b * self.c).abs().sqrt()
    }

    /// The tiny-skia transform: its pixel centres sit at +0.5.
    fn skia(&self) -> Transform {
        Transform::from_row(
            self.a as f32,
            self.b as f32,
            self.c as f32,
            self.d as f32,
            (self.tx + 0.5) as f32,
            (self.ty + 0.5) as f32,
        )
    }
}

// ---------------------------------------------------------------------------
// Canvas

/// An RGBA pixmap (premultiplied alpha inside) to draw on.
#[derive(Clone, Debug, PartialEq)]
pub struct Canvas {
    pixmap: Pixmap,
}

impl Canvas {
    /// A transparent canvas; a zero size is raised to 1 pixel.
    pub fn new(width: u32, height: u32) -> Canvas {
        let pixmap = Pixmap::new(width.max(1), height.max(1)).expect("a 1×1-or-larger pixmap");
        Canvas { pixmap }
    }

    /// A canvas holding an 8-bit RGB image (rows top to bottom, no padding).
    pub fn from_rgb(rgb: &[u8], width: u32, height: u32) -> Result<Canvas, RenderError> {
        check_rgb(rgb, width, height)?;
        let mut c = Canvas::new(width, height);
        for (dst, src) in c
            .pixmap
            .data_mut()
            .chunks_exact_mut(4)
            .zip(rgb.chunks_exact(3))
        {
            dst.copy_from_slice(&[src[0], src[1], src[2], 255]);
        }
        Ok(c)
    }

    pub fn width(&self) -> u32 {
        self.pixmap.width()
    }

    pub fn height(&self) -> u32 {
        self.pixmap.height()
    }

    /// Fills the whole canvas with a colour (replacing, not blending).
    pub fn clear(&mut self, colour: Rgba) {
        self.pixmap.fill(tiny_skia::Color::from_rgba8(
            colour.r, colour.g, colour.b, colour.a,
        ));
    }

    /// 8-bit RGB, rows top to bottom, no padding; transparent parts come out as if
    /// over black (clear the canvas to an opaque colour first to avoid that).
    pub fn to_rgb(&self) -> Vec<u8> {
        let mut out = Vec::new();
        self.write_rgb_into(&mut out);
        out
    }

    /// [`Canvas::to_rgb`] into a reused buffer (resized to width·height·3).
    pub fn write_rgb_into(&self, out: &mut Vec<u8>) {
        out.clear();
        out.reserve(self.width() as usize * self.height() as usize * 3);
        for px in self.pixmap.data().chunks_exact(4) {
            out.extend_from_slice(&px[..3]);
        }
    }

    /// 8-bit RGBA with straight alpha (e.g. egui's `ColorImage::from_rgba_unmultiplied`).
    pub fn to_rgba(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.pixmap.data().len());
        for px in self.pixmap.pixels() {
            let c = px.demultiply();
            out.extend_from_slice(&[c.red(), c.green(), c.blue(), c.alpha()]);
        }
        out
    }

    /// The colour of one pixel as RGB over black, `None` outside.
    pub fn pixel_rgb(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        let p = self.pixmap.pixel(x, y)?;
        Some([p.red(), p.green(), p.blue()])
    }

    /// The underlying tiny-skia pixmap, for drawing not covered here.
    pub fn pixmap(&self) -> &Pixmap {
        &self.pixmap
    }

    pub fn pixmap_mut(&mut self) -> &mut Pixmap {
        &mut self.pixmap
    }
}

fn check_rgb(rgb: &[u8], width: u32, height: u32) -> Result<(), RenderError> {
    let want = width as usize * height as usize * 3;
    if width == 0 || height == 0 {
        return Err(err(format!(
            "an RGB image of {width}×{height} pixels is empty"
        )));
    }
    if rgb.len() != want {
        return Err(err(format!(
            "an RGB image of {width}×{height} pixels needs {want} bytes, got {}",
            rgb.len()
        )));
    }
    Ok(())
}

/// Copies an 8-bit RGB image onto the canvas with its top-left pixel at `at`
/// (canvas pixels; may be negative or hang over the edge: clipped). Opaque copy,
/// no blending or scaling.
pub fn blit_frame(
    canvas: &mut Canvas,
    rgb: &[u8],
    width: u32,
    height: u32,
    at: [i32; 2],
) -> Result<(), RenderError> {
    check_rgb(rgb, width, height)?;
    let (cw, ch) = (canvas.width() as i64, canvas.height() as i64);
    let (x0, y0) = (at[0] as i64, at[1] as i64);
    let xs = x0.max(0);
    let xe = (x0 + width as i64).min(cw);
    if xs >= xe {
        return Ok(());
    }
    let data = canvas.pixmap.data_mut();
    for sy in 0..height as i64 {
        let y = y0 + sy;
        if y < 0 || y >= ch {
            continue;
        }
        let src_row = &rgb[(sy as usize * width as usize) * 3..][..width as usize * 3];
        let dst_row = &mut data[(y * cw) as usize * 4..][..cw as usize * 4];
        for x in xs..xe {
            let s = &src_row[(x - x0) as usize * 3..][..3];
            dst_row[x as usize * 4..][..4].copy_from_slice(&[s[0], s[1], s[2], 255]);
        }
    }
    Ok(())
}

/// Draws `src` onto `dst` through `transform` (src pixels → dst pixels), blended,
/// with bilinear filtering when scaled: e.g. a frame shrunk into a panel.
pub fn draw_canvas(dst: &mut Canvas, src: &Canvas, transform: &Transform2D) {
    // tiny-skia maps pixel *edges*; shift so that pixel centres map as documented.
    let t = transform.after(&Transform2D::translate(-0.5, -0.5));
    let paint = PixmapPaint {
        quality: tiny_skia::FilterQuality::Bilinear,
        ..PixmapPaint::default()
    };
    dst.pixmap
        .draw_pixmap(0, 0, src.pixmap.as_ref(), &paint, t.skia(), None);
}

/// The two canvases next to each other, `left | right`, on a white background; a
/// shorter one is centred vertically. (Frame with points | imitation.)
pub fn side_by_side(left: &Canvas, right: &Canvas) -> Canvas {
    let h = left.height().max(right.height());
    let mut out = Canvas::new(left.width() + right.width(), h);
    out.clear(Rgba::WHITE);
    let paint = PixmapPaint::default();
    let ly = ((h - left.height()) / 2) as i32;
    let ry = ((h - right.height()) / 2) as i32;
    out.pixmap.draw_pixmap(
        0,
        ly,
        left.pixmap.as_ref(),
        &paint,
        Transform::identity(),
        None,
    );
    out.pixmap.draw_pixmap(
        left.width() as i32,
        ry,
        right.pixmap.as_ref(),
        &paint,
        Transform::identity(),
        None,
    );
    out
}

// ---------------------------------------------------------------------------
// Characters

/// One stroke ready to draw: colours parsed, width in character pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderStroke {
    pub points: Vec<usize>,
    pub closed: bool,
    pub width: f64,
    pub colour: Rgba,
    pub fill: Option<Rgba>,
}

impl RenderStroke {
    /// From a stroke of a character file; `i` only names it in errors.
    pub fn from_stroke(s: &Stroke, i: usize) -> Result<RenderStroke, RenderError> {
        let colour = Rgba::parse_hex(&s.color).ok_or_else(|| {
            err(format!(
                "strokes[{i}].color: expected #rrggbb or #rrggbbaa, found {:?}",
                s.color
            ))
        })?;
        let fill = match &s.fill {
            None => None,
            Some(f) => Some(Rgba::parse_hex(f).ok_or_else(|| {
                err(format!(
                    "strokes[{i}].fill: expected #rrggbb or #rrggbbaa, found {f:?}"
                ))
            })?),
        };
        if !(s.width > 0.0 && s.width.is_finite()) {
            return Err(err(format!(
                "strokes[{i}].width: expected a number > 0, found {}",
                s.width
            )));
        }
        if s.points.is_empty() {
            return Err(err(format!(
                "strokes[{i}].points: expected at least one landmark index"
            )));
        }
        Ok(RenderStroke {
            points: s.points.clone(),
            closed: s.closed,
            width: s.width,
            colour,
            fill,
        })
    }
}

/// A character's strokes, parsed once, plus the size of its canvas.
#[derive(Clone, Debug, PartialEq)]
pub struct CharacterStrokes {
    strokes: Vec<RenderStroke>,
    canvas: [f64; 2],
    min_landmarks: usize,
}

impl CharacterStrokes {
    /// `canvas`: the character's `[width, height]`, for [`Transform2D::fit`].
    pub fn new(strokes: Vec<RenderStroke>, canvas: [f64; 2]) -> CharacterStrokes {
        let min_landmarks = strokes
            .iter()
            .flat_map(|s| s.points.iter())
            .map(|&i| i + 1)
            .max()
            .unwrap_or(0);
        CharacterStrokes {
            strokes,
            canvas,
            min_landmarks,
        }
    }

    pub fn from_strokes(
        strokes: &[Stroke],
        canvas: [f64; 2],
    ) -> Result<CharacterStrokes, RenderError> {
        let v = strokes
            .iter()
            .enumerate()
            .map(|(i, s)| RenderStroke::from_stroke(s, i))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(CharacterStrokes::new(v, canvas))
    }

    pub fn from_character(c: &Character) -> Result<CharacterStrokes, RenderError> {
        CharacterStrokes::from_strokes(&c.strokes, c.canvas)
            .map_err(|e| err(format!("character {:?}: {}", c.name, e.message)))
    }

    pub fn strokes(&self) -> &[RenderStroke] {
        &self.strokes
    }

    /// The character's `[width, height]`.
    pub fn canvas(&self) -> [f64; 2] {
        self.canvas
    }

    /// One more than the highest landmark index any stroke uses.
    pub fn min_landmarks(&self) -> usize {
        self.min_landmarks
    }
}

/// Draws a character: each stroke a smooth curve through its landmarks
/// (centripetal Catmull-Rom as cubic Béziers; closed strokes closed smoothly), its
/// fill (if any) under its line, strokes in file order. `shape` is flat, `dims`
/// numbers per landmark (2, or 3 with z ignored), e.g. the output of
/// `Imitation::character_shape`; `transform` maps character pixels to canvas
/// pixels and scales the widths with it. A stroke that names a landmark beyond
/// `shape` or one with a non-finite coordinate is skipped.
pub fn draw_character(
    canvas: &mut Canvas,
    strokes: &CharacterStrokes,
    shape: &[f64],
    dims: usize,
    transform: &Transform2D,
) {
    if dims < 2 {
        return;
    }
    let l = shape.len() / dims;
    let ts = transform.skia();
    let mut pts: Vec<[f64; 2]> = Vec::with_capacity(16);
    let mut pb = PathBuilder::with_capacity(64, 192);
    for s in &strokes.strokes {
        pts.clear();
        let mut ok = true;
        for &i in &s.points {
            if i >= l {
                ok = false;
                break;
            }
            let p = [shape[i * dims], shape[i * dims + 1]];
            if !(p[0].is_finite() && p[1].is_finite()) {
                ok = false;
                break;
            }
            // Repeated points would give zero-length Catmull-Rom segments.
            if !matches!(pts.last(), Some(q) if dist(*q, p) <= 1e-9) {
                pts.push(p);
            }
        }
        if !ok || pts.is_empty() {
            continue;
        }
        let mut closed = s.closed;
        if closed && pts.len() > 1 && dist(pts[0], pts[pts.len() - 1]) <= 1e-9 {
            pts.pop();
        }
        if pts.len() < 3 {
            closed = false;
        }
        if pts.len() == 1 {
            // A stroke collapsed to a point: a round dot of its width.
            let r = (s.width * 0.5) as f32;
            if let Some(path) = PathBuilder::from_circle(pts[0][0] as f32, pts[0][1] as f32, r) {
                canvas
                    .pixmap
                    .fill_path(&path, &s.colour.paint(), FillRule::Winding, ts, None);
            }
            continue;
        }
        smooth_path(&mut pb, &pts, closed);
        let Some(path) = std::mem::take(&mut pb).finish() else {
            continue;
        };
        if let Some(fill) = s.fill {
            canvas
                .pixmap
                .fill_path(&path, &fill.paint(), FillRule::Winding, ts, None);
        }
        canvas
            .pixmap
            .stroke_path(&path, &s.colour.paint(), &round_stroke(s.width), ts, None);
        pb = path.clear();
    }
}

/// A stroke of `width` pixels with round caps and joins: how every line is drawn.
fn round_stroke(width: f64) -> tiny_skia::Stroke {
    tiny_skia::Stroke {
        width: width as f32,
        line_cap: LineCap::Round,
        line_join: LineJoin::Round,
        ..tiny_skia::Stroke::default()
    }
}

/// [`draw_character`] for a shape as `[x, y]` pairs.
pub fn draw_character_xy(
    canvas: &mut Canvas,
    strokes: &CharacterStrokes,
    shape: &[[f64; 2]],
    transform: &Transform2D,
) {
    draw_character(canvas, strokes, shape.as_flattened(), 2, transform);
}

/// A new canvas of the given size, white, with the character fitted into it
/// (`margin` pixels clear on every side): the imitation panel.
pub fn render_character(
    strokes: &CharacterStrokes,
    shape: &[f64],
    dims: usize,
    width: u32,
    height: u32,
    margin: f64,
) -> Canvas {
    let mut c = Canvas::new(width, height);
    c.clear(Rgba::WHITE);
    let t = Transform2D::fit(
        strokes.canvas,
        [0.0, 0.0, c.width() as f64, c.height() as f64],
        margin,
    );
    draw_character(&mut c, strokes, shape, dims, &t);
    c
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// The two inner Bézier control points of the centripetal Catmull-Rom segment
/// p1 → p2 with neighbours p0, p3 (Yuksel, Schaefer & Keyser 2011, α = ½).
pub fn catmull_rom_controls(
    p0: [f64; 2],
    p1: [f64; 2],
    p2: [f64; 2],
    p3: [f64; 2],
) -> ([f64; 2], [f64; 2]) {
    // d_i = |P_i − P_{i−1}|^α with α = ½.
    let d1 = dist(p0, p1).sqrt();
    let d2 = dist(p1, p2).sqrt();
    let d3 = dist(p2, p3).sqrt();
    let mut b1 = [0.0; 2];
    let mut b2 = [0.0; 2];
    for k in 0..2 {
        b1[k] = if d1 > 1e-12 && d2 > 1e-12 {
            (d1 * d1 * p2[k] - d2 * d2 * p0[k] + (2.0 * d1 * d1 + 3.0 * d1 * d2 + d2 * d2) * p1[k])
                / (3.0 * d1 * (d1 + d2))
        } else {
            p1[k] + (p2[k] - p1[k]) / 3.0
        };
        b2[k] = if d3 > 1e-12 && d2 > 1e-12 {
            (d3 * d3 * p1[k] - d2 * d2 * p3[k] + (2.0 * d3 * d3 + 3.0 * d3 * d2 + d2 * d2) * p2[k])
                / (3.0 * d3 * (d3 + d2))
        } else {
            p2[k] + (p1[k] - p2[k]) / 3.0
        };
    }
    (b1, b2)
}

/// A smooth path through `pts` (≥ 2, no repeats) into `pb`. Open ends use a
/// phantom point mirrored through the end (the end tangent follows the chord);
/// closed paths wrap around.
fn smooth_path(pb: &mut PathBuilder, pts: &[[f64; 2]], closed: bool) {
    let n = pts.len();
    pb.move_to(pts[0][0] as f32, pts[0][1] as f32);
    if n == 2 {
        pb.line_to(pts[1][0] as f32, pts[1][1] as f32);
        return;
    }
    let mirror = |a: [f64; 2], b: [f64; 2]| [2.0 * a[0] - b[0], 2.0 * a[1] - b[1]];
    let get = |i: isize| -> [f64; 2] {
        if closed {
            pts[i.rem_euclid(n as isize) as usize]
        } else if i < 0 {
            mirror(pts[0], pts[1])
        } else if i as usize >= n {
            mirror(pts[n - 1], pts[n - 2])
        } else {
            pts[i as usize]
        }
    };
    let segments = if closed { n } else { n - 1 };
    for i in 0..segments as isize {
        let (p0, p1, p2, p3) = (get(i - 1), get(i), get(i + 1), get(i + 2));
        let (b1, b2) = catmull_rom_controls(p0, p1, p2, p3);
        pb.cubic_to(
            b1[0] as f32,
            b1[1] as f32,
            b2[0] as f32,
            b2[1] as f32,
            p2[0] as f32,
            p2[1] as f32,
        );
    }
    if closed {
        pb.close();
    }
}

// ---------------------------------------------------------------------------
// Tracked points

/// How [`draw_points`] draws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointStyle {
    /// Marker radius, canvas pixels (not scaled by the transform).
    pub radius: f64,
    /// Width of the scheme's lines, canvas pixels.
    pub line_width: f64,
    pub line_colour: Rgba,
    /// Markers and lines while the face is lost.
    pub lost_colour: Rgba,
}

impl Default for PointStyle {
    fn default() -> Self {
        PointStyle {
            radius: 2.5,
            line_width: 1.0,
            line_colour: Rgba::new(0, 200, 255, 170),
            lost_colour: Rgba::rgb(150, 150, 150),
        }
    }
}

/// Green (1) → yellow (0.5) → red (0); NaN is red.
pub fn confidence_colour(c: f64) -> Rgba {
    const RED: Rgba = Rgba::rgb(230, 30, 30);
    const YELLOW: Rgba = Rgba::rgb(240, 220, 0);
    const GREEN: Rgba = Rgba::rgb(30, 210, 60);
    let c = if c.is_finite() {
        c.clamp(0.0, 1.0)
    } else {
        0.0
    };
    if c < 0.5 {
        RED.lerp(YELLOW, c * 2.0)
    } else {
        YELLOW.lerp(GREEN, (c - 0.5) * 2.0)
    }
}

/// Draws tracked points: filled circles coloured by confidence with a thin dark
/// rim, or, when `lost`, hollow grey circles. `confidence` is per point; a slice of
/// one value applies to all, an empty one means "confident". `lines` (a scheme's
/// `lines`) are drawn under the markers as thin lines; ones naming a missing point
/// are skipped, as are non-finite points. `transform` maps the points' pixels
/// (e.g. frame pixels) to canvas pixels; marker sizes do not scale.
pub fn draw_points(
    canvas: &mut Canvas,
    points: &[[f64; 2]],
    confidence: &[f64],
    lost: bool,
    lines: Option<&[Line]>,
    transform: &Transform2D,
    style: &PointStyle,
) {
    let finite = |p: &[f64; 2]| p[0].is_finite() && p[1].is_finite();
    let mut pb = PathBuilder::with_capacity(64, 128);
    if let Some(lines) = lines {
        for line in lines {
            if line.points.len() < 2
                || !line
                    .points
                    .iter()
                    .all(|&i| points.get(i).is_some_and(finite))
            {
                continue;
            }
            for (k, &i) in line.points.iter().enumerate() {
                let p = transform.apply(points[i]);
                if k == 0 {
                    pb.move_to(p[0] as f32 + 0.5, p[1] as f32 + 0.5);
                } else {
                    pb.line_to(p[0] as f32 + 0.5, p[1] as f32 + 0.5);
                }
            }
            if line.closed && line.points.len() > 2 {
                pb.close();
            }
        }
        if let Some(path) = std::mem::take(&mut pb).finish() {
            let colour = if lost {
                style.lost_colour
            } else {
                style.line_colour
            };
            canvas.pixmap.stroke_path(
                &path,
                &colour.paint(),
                &round_stroke(style.line_width),
                Transform::identity(),
                None,
            );
            pb = path.clear();
        }
    }
    let r = style.radius.max(0.5) as f32;
    if lost {
        for p in points.iter().filter(|p| finite(p)) {
            let q = transform.apply(*p);
            pb.push_circle(q[0] as f32 + 0.5, q[1] as f32 + 0.5, r);
        }
        if let Some(path) = pb.finish() {
            let stroke = tiny_skia::Stroke {
                width: (r * 0.5).clamp(1.0, 2.0),
                ..tiny_skia::Stroke::default()
            };
            canvas.pixmap.stroke_path(
                &path,
                &style.lost_colour.paint(),
                &stroke,
                Transform::identity(),
                None,
            );
        }
        return;
    }
    let rim = tiny_skia::Stroke {
        width: 1.0,
        ..tiny_skia::Stroke::default()
    };
    let rim_paint = Rgba::new(0, 0, 0, 150).paint();
    for (i, p) in points.iter().enumerate() {
        if !finite(p) {
            continue;
        }
        let c = match confidence.len() {
            0 => 1.0,
            1 => confidence[0],
            _ => confidence.get(i).copied().unwrap_or(f64::NAN),
        };
        let q = transform.apply(*p);
        if let Some(path) = PathBuilder::from_circle(q[0] as f32 + 0.5, q[1] as f32 + 0.5, r) {
            canvas.pixmap.fill_path(
                &path,
                &confidence_colour(c).paint(),
                FillRule::Winding,
                Transform::identity(),
                None,
            );
            canvas
                .pixmap
                .stroke_path(&path, &rim_paint, &rim, Transform::identity(), None);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stroke(
        points: Vec<usize>,
        closed: bool,
        width: f64,
        color: &str,
        fill: Option<&str>,
    ) -> Stroke {
        Stroke {
            points,
            closed,
            width,
            color: color.into(),
            fill: fill.map(|s| s.into()),
        }
    }

    fn count(c: &Canvas, pred: impl Fn([u8; 3]) -> bool) -> usize {
        c.to_rgb()
            .chunks_exact(3)
            .filter(|p| pred([p[0], p[1], p[2]]))
            .count()
    }

    #[test]
    fn colours_parse() {
        assert_eq!(Rgba::parse_hex("#ff8000"), Some(Rgba::rgb(255, 128, 0)));
        assert_eq!(
            Rgba::parse_hex("#FF800040"),
            Some(Rgba::new(255, 128, 0, 64))
        );
        for bad in ["ff8000", "#ff80", "#ff80001", "#gg8000", "", "#ff8000ff00"] {
            assert_eq!(Rgba::parse_hex(bad), None, "{bad}");
        }
        let e = CharacterStrokes::from_strokes(
            &[stroke(vec![0, 1], false, 1.0, "red", None)],
            [10.0, 10.0],
        )
        .unwrap_err();
        assert!(e.message.contains("strokes[0].color"), "{e}");
        let e = CharacterStrokes::from_strokes(
            &[stroke(vec![0, 1], true, 1.0, "#000000", Some("#12"))],
            [10.0, 10.0],
        )
        .unwrap_err();
        assert!(e.message.contains("strokes[0].fill"), "{e}");
    }

    #[test]
    fn confidence_ramp() {
        assert_eq!(confidence_colour(1.0).g, 210);
        assert!(confidence_colour(1.0).r < 50);
        let y = confidence_colour(0.5);
        assert!(y.r > 200 && y.g > 200 && y.b < 20);
        let r = confidence_colour(0.0);
        assert!(r.r > 200 && r.g < 50);
        assert_eq!(confidence_colour(f64::NAN), r);
    }

    #[test]
    fn fit_keeps_aspect_and_centres() {
        // A 200×100 character into a 100×100 target: scale 0.5, centred vertically.
        let t = Transform2D::fit([200.0, 100.0], [0.0, 0.0, 100.0, 100.0], 0.0);
        assert!((t.a - 0.5).abs() < 1e-12 && (t.d - 0.5).abs() < 1e-12);
        // Edges map to edges: left edge −0.5 → −0.5, right edge 199.5 → 99.5.
        let l = t.apply([-0.5, -0.5]);
        let r = t.apply([199.5, 99.5]);
        assert!((l[0] + 0.5).abs() < 1e-9 && (r[0] - 99.5).abs() < 1e-9);
        assert!((l[1] - 24.5).abs() < 1e-9 && (r[1] - 74.5).abs() < 1e-9);
        // Into the right panel of a side-by-side, with a margin.
        let t = Transform2D::fit([100.0, 100.0], [50.0, 0.0, 50.0, 50.0], 5.0);
        let c = t.apply([49.5, 49.5]);
        assert!(
            (c[0] - 74.5).abs() < 1e-9 && (c[1] - 24.5).abs() < 1e-9,
            "{c:?}"
        );
        assert!((t.a - 0.4).abs() < 1e-12);
        // Degenerate input: finite, no NaN.
        let t = Transform2D::fit([0.0, 10.0], [0.0, 0.0, 10.0, 10.0], 0.0);
        assert!(t.apply([3.0, 4.0]).iter().all(|v| v.is_finite()));
    }

    #[test]
    fn catmull_rom_passes_through_and_is_c1() {
        // Controls of consecutive segments are collinear with the shared point
        // (the curve's tangent is continuous) for an uneven spacing.
        let p = [[0.0, 0.0], [1.0, 2.0], [5.0, 2.5], [6.0, -1.0], [9.0, 0.0]];
        let (_, b2) = catmull_rom_controls(p[0], p[1], p[2], p[3]);
        let (c1, _) = catmull_rom_controls(p[1], p[2], p[3], p[4]);
        let u = [p[2][0] - b2[0], p[2][1] - b2[1]];
        let v = [c1[0] - p[2][0], c1[1] - p[2][1]];
        let cross = u[0] * v[1] - u[1] * v[0];
        assert!(
            cross.abs() < 1e-9 * (u[0].hypot(u[1]) * v[0].hypot(v[1])),
            "cross {cross}"
        );
        assert!(u[0] * v[0] + u[1] * v[1] > 0.0);
        // Evenly spaced collinear points give a straight line with thirds.
        let (b1, b2) = catmull_rom_controls([0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]);
        assert!((b1[0] - 4.0 / 3.0).abs() < 1e-12 && (b2[0] - 5.0 / 3.0).abs() < 1e-12);
        assert!(b1[1].abs() < 1e-12 && b2[1].abs() < 1e-12);
    }

    #[test]
    fn closed_filled_stroke_covers_its_inside() {
        // A circle-ish closed stroke of 8 points, radius 30, filled red, black line.
        let shape: Vec<[f64; 2]> = (0..8)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 8.0;
                [50.0 + 30.0 * a.cos(), 50.0 + 30.0 * a.sin()]
            })
            .collect();
        let strokes = CharacterStrokes::from_strokes(
            &[stroke(
                (0..8).collect(),
                true,
                3.0,
                "#000000",
                Some("#ff0000"),
            )],
            [100.0, 100.0],
        )
        .unwrap();
        let mut c = Canvas::new(100, 100);
        c.clear(Rgba::WHITE);
        draw_character_xy(&mut c, &strokes, &shape, &Transform2D::IDENTITY);
        assert_eq!(c.pixel_rgb(50, 50), Some([255, 0, 0]));
        assert_eq!(c.pixel_rgb(2, 2), Some([255, 255, 255]));
        // The line passes through every landmark, including the closing segment's
        // midpoint region (no gap between the last and first point).
        for p in &shape {
            let px = c
                .pixel_rgb(p[0].round() as u32, p[1].round() as u32)
                .unwrap();
            assert!(
                px.iter().all(|&v| v < 80),
                "landmark {p:?} not on the line: {px:?}"
            );
        }
        let mid = [
            (shape[7][0] + shape[0][0]) / 2.0,
            (shape[7][1] + shape[0][1]) / 2.0,
        ];
        // The smooth curve bulges out of the chord by ≲ 1.5 px at this radius.
        let near_dark = (-2..=3).any(|dx| {
            c.pixel_rgb((mid[0] + dx as f64).round() as u32, mid[1].round() as u32)
                .unwrap()
                .iter()
                .all(|&v| v < 100)
        });
        assert!(near_dark, "gap at the closing segment");
        // Round, smooth: the radius at 22.5° (between landmarks) is close to 30.
        let a = std::f64::consts::TAU / 16.0;
        let (x, y) = (50.0 + 30.0 * a.cos(), 50.0 + 30.0 * a.sin());
        let px = c.pixel_rgb(x.round() as u32, y.round() as u32).unwrap();
        assert!(
            px.iter().all(|&v| v < 120),
            "curve off the circle between landmarks: {px:?}"
        );
    }

    #[test]
    fn widths_scale_with_the_transform() {
        let shape = [[10.0, 50.0], [90.0, 50.0]];
        let strokes = CharacterStrokes::from_strokes(
            &[stroke(vec![0, 1], false, 8.0, "#000000", None)],
            [100.0, 100.0],
        )
        .unwrap();
        let dark = |c: &Canvas| count(c, |p| p[0] < 128);
        let mut c = Canvas::new(100, 100);
        c.clear(Rgba::WHITE);
        draw_character_xy(&mut c, &strokes, &shape, &Transform2D::IDENTITY);
        let n1 = dark(&c);
        // 80 long + round caps (π·4²≈50) ≈ 690 dark pixels at width 8.
        assert!((600..780).contains(&n1), "{n1}");
        // Column 50 is covered by 8 pixels' worth of ink, centred on row 50
        // (rows 47..=53 full, 46 and 54 half: the line's edges are at 46 and 54).
        let ink: Vec<f64> = (0..100)
            .map(|y| 1.0 - c.pixel_rgb(50, y).unwrap()[0] as f64 / 255.0)
            .collect();
        let total: f64 = ink.iter().sum();
        assert!((total - 8.0).abs() < 0.1, "{total}");
        assert!(ink[47..=53].iter().all(|&v| v > 0.99), "{:?}", &ink[44..57]);
        assert!(
            (ink[46] - 0.5).abs() < 0.1 && (ink[54] - 0.5).abs() < 0.1,
            "{:?}",
            &ink[44..57]
        );
        let mut c2 = Canvas::new(100, 100);
        c2.clear(Rgba::WHITE);
        draw_character_xy(
            &mut c2,
            &strokes,
            &shape,
            &Transform2D::scale_translate(0.5, 0.0, 0.0),
        );
        let n2 = dark(&c2);
        assert!((n1 as f64 / n2 as f64 - 4.0).abs() < 0.6, "{n1} vs {n2}");
    }

    #[test]
    fn bad_strokes_are_skipped_not_panicking() {
        let strokes = CharacterStrokes::from_strokes(
            &[
                stroke(vec![0, 5], false, 2.0, "#000000", None),
                stroke(vec![0, 1, 2], true, 2.0, "#000000", None),
                stroke(vec![3, 3, 3], false, 6.0, "#0000ff", None),
            ],
            [20.0, 20.0],
        )
        .unwrap();
        assert_eq!(strokes.min_landmarks(), 6);
        let shape = [[1.0, 1.0], [f64::NAN, 3.0], [5.0, 5.0], [10.0, 10.0]];
        let mut c = Canvas::new(20, 20);
        c.clear(Rgba::WHITE);
        draw_character_xy(&mut c, &strokes, &shape, &Transform2D::IDENTITY);
        // Only the dot of stroke 2 is drawn.
        assert_eq!(c.pixel_rgb(10, 10), Some([0, 0, 255]));
        assert_eq!(c.pixel_rgb(1, 1), Some([255, 255, 255]));
        draw_character(&mut c, &strokes, &[], 2, &Transform2D::IDENTITY);
        draw_character(&mut c, &strokes, &[1.0; 7], 0, &Transform2D::IDENTITY);
    }

    #[test]
    fn blit_clips_and_side_by_side_stacks() {
        let rgb: Vec<u8> = (0..4 * 3 * 3).map(|i| i as u8 * 5).collect();
        let mut c = Canvas::new(5, 5);
        c.clear(Rgba::BLACK);
        blit_frame(&mut c, &rgb, 4, 3, [-1, 3]).unwrap();
        // Source pixel (1, 0) lands at (0, 3); (3, 1) at (2, 4); row 2 is off.
        assert_eq!(c.pixel_rgb(0, 3), Some([15, 20, 25]));
        assert_eq!(c.pixel_rgb(2, 4), Some([105, 110, 115]));
        assert_eq!(c.pixel_rgb(3, 3), Some([0, 0, 0]));
        assert!(blit_frame(&mut c, &rgb[1..], 4, 3, [0, 0]).is_err());
        blit_frame(&mut c, &rgb, 4, 3, [100, 100]).unwrap();

        let left = Canvas::from_rgb(&rgb, 4, 3).unwrap();
        let mut right = Canvas::new(2, 5);
        right.clear(Rgba::rgb(9, 9, 9));
        let both = side_by_side(&left, &right);
        assert_eq!((both.width(), both.height()), (6, 5));
        assert_eq!(both.pixel_rgb(0, 0), Some([255, 255, 255]));
        assert_eq!(both.pixel_rgb(0, 1), Some([0, 5, 10]));
        assert_eq!(both.pixel_rgb(5, 4), Some([9, 9, 9]));
        assert_eq!(both.to_rgb().len(), 6 * 5 * 3);
        assert_eq!(both.to_rgba().len(), 6 * 5 * 4);
    }

    #[test]
    fn draw_canvas_maps_pixel_centres() {
        let mut src = Canvas::new(10, 10);
        src.clear(Rgba::rgb(200, 0, 0));
        let mut dst = Canvas::new(40, 40);
        dst.clear(Rgba::WHITE);
        // Scale 2 about the origin's edge, then shift by 10 px.
        let t = Transform2D::scale_translate(2.0, 0.5 + 10.0, 0.5 + 10.0);
        draw_canvas(&mut dst, &src, &t);
        assert_eq!(dst.pixel_rgb(10, 10), Some([200, 0, 0]));
        assert_eq!(dst.pixel_rgb(29, 29), Some([200, 0, 0]));
        assert_eq!(dst.pixel_rgb(9, 15), Some([255, 255, 255]));
        assert_eq!(dst.pixel_rgb(30, 15), Some([255, 255, 255]));
    }

    #[test]
    fn points_by_confidence_and_lost() {
        let pts = [[10.0, 10.0], [30.0, 10.0], [f64::NAN, 0.0]];
        let lines = [
            Line {
                points: vec![0, 1],
                closed: false,
            },
            Line {
                points: vec![0, 2],
                closed: false,
            },
        ];
        let style = PointStyle {
            radius: 3.0,
            ..PointStyle::default()
        };
        let mut c = Canvas::new(40, 20);
        c.clear(Rgba::BLACK);
        draw_points(
            &mut c,
            &pts,
            &[1.0, 0.0, 0.5],
            false,
            Some(&lines),
            &Transform2D::IDENTITY,
            &style,
        );
        let g = c.pixel_rgb(10, 10).unwrap();
        assert!(g[1] > 150 && g[0] < 80, "{g:?}");
        let r = c.pixel_rgb(30, 10).unwrap();
        assert!(r[0] > 150 && r[1] < 80, "{r:?}");
        // The line between them.
        let l = c.pixel_rgb(20, 10).unwrap();
        assert!(l[2] > 80, "{l:?}");

        let mut c = Canvas::new(40, 20);
        c.clear(Rgba::BLACK);
        draw_points(
            &mut c,
            &pts,
            &[],
            true,
            None,
            &Transform2D::translate(1.0, 0.0),
            &style,
        );
        // Hollow: the centre stays black, the rim is grey.
        assert_eq!(c.pixel_rgb(11, 10), Some([0, 0, 0]));
        let rim = c.pixel_rgb(14, 10).unwrap();
        assert!(
            rim[0] > 60 && rim[0] == rim[1] && rim[1] == rim[2],
            "{rim:?}"
        );
    }
}
