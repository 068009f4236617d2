//! What the two panels show, drawn into pixel buffers by `mimic_tracker::render`
//! (one renderer for the screen and for recordings): the frame with its tracked
//! points, and the character in the pose the imitation gives it.

use std::path::{Path, PathBuf};

use mimic_formats::{Character, ExpressionModel, Line};
use mimic_tracker::convert;
use mimic_tracker::imitate::Imitator;
use mimic_tracker::pipeline::{FrameResult, TrackerParams};
use mimic_tracker::render::{draw_character, draw_points, Canvas, CharacterStrokes, PointStyle, Rgba, Transform2D};
use tiny_skia::{FillRule, Paint, PathBuilder, Transform};

/// Which overlays the frame panel draws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Overlays {
    /// The tracked points (coloured by confidence; grey rings when lost).
    pub points: bool,
    /// The scheme's lines between the points.
    pub lines: bool,
}

impl Default for Overlays {
    fn default() -> Self {
        Overlays { points: true, lines: true }
    }
}

/// The frame panel: the video frame (or, in remote mode, a grey field of the
/// sender's frame size) with the tracked points drawn on it.
pub fn frame_canvas(
    rgb: Option<(&[u8], u32, u32)>,
    size: (u32, u32),
    result: Option<&FrameResult>,
    lines: &[Line],
    overlays: Overlays,
) -> Canvas {
    let mut canvas = match rgb.and_then(|(data, w, h)| Canvas::from_rgb(data, w, h).ok()) {
        Some(c) => c,
        None => {
            let mut c = Canvas::new(size.0.max(1), size.1.max(1));
            c.clear(Rgba::rgb(60, 60, 64));
            c
        }
    };
    if let Some(r) = result {
        if overlays.points && !r.points.is_empty() {
            let conf: Vec<f64> = r.point_confidence.iter().map(|&c| c as f64).collect();
            let lines = if overlays.lines && !lines.is_empty() { Some(lines) } else { None };
            let style = PointStyle { radius: 2.5, ..PointStyle::default() };
            draw_points(&mut canvas, &r.points, &conf, !r.success, lines, &Transform2D::IDENTITY, &style);
        }
    }
    canvas
}

/// A character ready to imitate and draw.
pub struct CharacterView {
    pub path: PathBuf,
    pub name: String,
    pub dims: usize,
    imitator: Imitator,
    strokes: CharacterStrokes,
    /// 3D: the triangles and the view fitted to the rest shape.
    mesh: Option<Mesh>,
}

struct Mesh {
    faces: Vec<[usize; 3]>,
    /// Rest shape's centroid (x, y, z), file units with y down.
    centre: [f64; 3],
    /// Half the larger extent of the rest shape in x, y.
    radius: f64,
    colour: Rgba,
}

impl CharacterView {
    /// Reads and prepares a character for the face model `model` (its m must match).
    pub fn load(path: &Path, model: &ExpressionModel) -> Result<CharacterView, String> {
        let character = Character::read(path).map_err(|e| e.to_string())?;
        CharacterView::new(character, path, model)
    }

    pub fn new(character: Character, path: &Path, model: &ExpressionModel) -> Result<CharacterView, String> {
        let at = path.display();
        if character.model.m != model.m() {
            return Err(format!(
                "{at}: drawn for a model with m = {}, but the model has m = {}",
                character.model.m,
                model.m()
            ));
        }
        let dims = character.dims as usize;
        let strokes = CharacterStrokes::from_character(&character).map_err(|e| format!("{at}: {e}"))?;
        let (imitation, mesh, canvas) = if dims == 3 {
            // Meshes are y-up (SPEC / modeler): flip y so that the pose transfer
            // (image conventions, y down) rolls and moves the head the right way.
            let mut flipped = character.clone();
            if let Some(imi) = flipped.imitation.as_mut() {
                let flip = |pts: &mut Vec<[f64; 3]>| pts.iter_mut().for_each(|p| p[1] = -p[1]);
                flip(&mut imi.mean);
                imi.modes.iter_mut().for_each(flip);
                if let Some(neg) = imi.modes_negative.as_mut() {
                    neg.iter_mut().for_each(flip);
                }
            }
            let imitation = convert::imitation(&flipped).map_err(|e| format!("{at}: {e}"))?;
            let faces = character.mesh.clone().ok_or_else(|| format!("{at}: a 3D character needs a mesh"))?;
            let rest = imitation.mean();
            let l = rest.len() / 3;
            if let Some(bad) = faces.iter().flatten().find(|&&i| i >= l) {
                return Err(format!("{at}: mesh.faces names vertex {bad}, but the character has {l}"));
            }
            let mut c = [0.0; 3];
            let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
            for p in rest.chunks_exact(3) {
                for k in 0..3 {
                    c[k] += p[k] / l as f64;
                }
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            let radius = ((hi[0] - lo[0]).max(hi[1] - lo[1]) / 2.0).max(1e-9);
            let colour = character
                .strokes
                .iter()
                .find_map(|s| s.fill.as_deref().and_then(Rgba::parse_hex))
                .unwrap_or(Rgba::rgb(235, 190, 150));
            // Pose transfer about the rest shape's centre (Imitator takes a canvas and uses its centre).
            let canvas = [2.0 * c[0], 2.0 * c[1]];
            (imitation, Some(Mesh { faces, centre: c, radius, colour }), canvas)
        } else {
            let imitation = convert::imitation(&character).map_err(|e| format!("{at}: {e}"))?;
            if strokes.min_landmarks() > imitation.l() {
                return Err(format!(
                    "{at}: the strokes use landmark {} but the imitation has {}",
                    strokes.min_landmarks() - 1,
                    imitation.l()
                ));
            }
            (imitation, None, character.canvas)
        };
        let imitator = Imitator::new(imitation, model.sigmas(), canvas);
        Ok(CharacterView { path: path.to_path_buf(), name: character.name.clone(), dims, imitator, strokes, mesh })
    }

    /// One frame's result into the character (a lost frame keeps the last shape).
    pub fn update(&mut self, result: &FrameResult, params: &TrackerParams) {
        self.imitator.update(result, params);
    }

    /// The next tracked frame becomes the reference pose again.
    pub fn reset_pose(&mut self) {
        self.imitator.reset_pose();
    }

    pub fn set_follow_pose(&mut self, on: bool) {
        self.imitator.follow_pose = on;
    }

    pub fn follow_pose(&self) -> bool {
        self.imitator.follow_pose
    }

    /// The current shape (the rest shape before any tracked frame).
    pub fn shape(&self) -> &[f64] {
        let (s, has) = self.imitator.shape();
        if has {
            s
        } else {
            self.imitator.rest_shape()
        }
    }

    /// The imitation panel, `width × height`, white.
    pub fn render(&self, width: u32, height: u32) -> Canvas {
        let mut c = Canvas::new(width.max(1), height.max(1));
        c.clear(Rgba::WHITE);
        match &self.mesh {
            None => {
                // A margin so that a head moving away from where it started stays in view.
                let margin = 0.08 * c.width().min(c.height()) as f64;
                let t = Transform2D::fit(self.strokes.canvas(), [0.0, 0.0, c.width() as f64, c.height() as f64], margin);
                draw_character(&mut c, &self.strokes, self.shape(), self.dims, &t);
            }
            Some(mesh) => draw_mesh(&mut c, mesh, self.shape()),
        }
        c
    }
}

/// Flat-shaded triangles, far to near (painter's algorithm), seen from slightly
/// to the side and above so that depth shows.
fn draw_mesh(canvas: &mut Canvas, mesh: &Mesh, shape: &[f64]) {
    const YAW: f64 = 0.35;
    const PITCH: f64 = 0.25;
    let (w, h) = (canvas.width() as f64, canvas.height() as f64);
    // The rest shape fills about 60% of the panel; room for the head to move.
    let scale = 0.6 * w.min(h) / (2.0 * mesh.radius);
    let (cy, sy, cp, sp) = (YAW.cos(), YAW.sin(), PITCH.cos(), PITCH.sin());
    let c = mesh.centre;
    // Screen-space vertices: x right, y down, z towards the viewer (mesh z; y was flipped).
    let view: Vec<[f64; 3]> = shape
        .chunks_exact(3)
        .map(|p| {
            let (x, y, z) = (p[0] - c[0], p[1] - c[1], p[2] - c[2]);
            let (x1, z1) = (x * cy + z * sy, -x * sy + z * cy);
            let (y2, z2) = (y * cp + z1 * sp, -y * sp + z1 * cp);
            [w / 2.0 + scale * x1, h / 2.0 + scale * y2, z2]
        })
        .collect();
    let mut order: Vec<(f64, usize)> = mesh
        .faces
        .iter()
        .enumerate()
        .filter(|(_, f)| f.iter().all(|&i| i < view.len()))
        .map(|(k, f)| ((view[f[0]][2] + view[f[1]][2] + view[f[2]][2]) / 3.0, k))
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0));
    let light = {
        let l: [f64; 3] = [0.3, -0.4, 1.0];
        let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        [l[0] / n, l[1] / n, l[2] / n]
    };
    let mut paint = Paint { anti_alias: true, ..Paint::default() };
    for (_, k) in order {
        let f = mesh.faces[k];
        let (a, b, d) = (view[f[0]], view[f[1]], view[f[2]]);
        if !a.iter().chain(&b).chain(&d).all(|v| v.is_finite()) {
            continue;
        }
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [d[0] - a[0], d[1] - a[1], d[2] - a[2]];
        // Normal in view space; x, y in pixels and z in file units: rescale z.
        let (u2, v2) = ([u[0], u[1], u[2] * scale], [v[0], v[1], v[2] * scale]);
        let n = [u2[1] * v2[2] - u2[2] * v2[1], u2[2] * v2[0] - u2[0] * v2[2], u2[0] * v2[1] - u2[1] * v2[0]];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if len <= 1e-12 {
            continue;
        }
        // Two-sided: |n·l|, so the winding of the file does not matter.
        let shade = 0.25 + 0.75 * ((n[0] * light[0] + n[1] * light[1] + n[2] * light[2]) / len).abs();
        let col = mesh.colour;
        let s = |x: u8| (x as f64 * shade).round().clamp(0.0, 255.0) as u8;
        paint.set_color_rgba8(s(col.r), s(col.g), s(col.b), 255);
        let mut pb = PathBuilder::new();
        pb.move_to(a[0] as f32, a[1] as f32);
        pb.line_to(b[0] as f32, b[1] as f32);
        pb.line_to(d[0] as f32, d[1] as f32);
        pb.close();
        if let Some(path) = pb.finish() {
            canvas.pixmap_mut().fill_path(&path, &paint, FillRule::Winding, Transform::identity(), None);
            // A hairline of the same colour closes the anti-aliasing seams between triangles.
            let stroke = tiny_skia::Stroke { width: 0.8, ..tiny_skia::Stroke::default() };
            canvas.pixmap_mut().stroke_path(&path, &paint, &stroke, Transform::identity(), None);
        }
    }
}
