//! Drawing a 3D character: its mesh seen a little from the side and above, flat
//! (Lambert) shaded, far triangles first (painter's algorithm), into a
//! [`Canvas`]. The one 3D renderer: the viewer, `tracker track --video-out` and
//! the Python module all draw meshes here.
//!
//! Shapes come in image conventions (x right, y down, z towards the viewer), the
//! character file's y-up having been flipped once by
//! [`crate::character_view::LoadedCharacter`] (SPEC.md, "character").

use tiny_skia::{FillRule, Paint, PathBuilder, Transform};

use crate::render::{Canvas, Rgba, Transform2D};

/// Where a mesh is seen from and how it is lit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshView {
    /// Turn about the vertical axis, radians: a face seen straight on shows no depth.
    pub yaw: f64,
    /// Tilt about the horizontal axis, radians (positive: seen from above).
    pub pitch: f64,
    /// Direction towards the light in view space (x right, y down, z towards the
    /// viewer); need not be unit length.
    pub light: [f64; 3],
    /// Brightness of a triangle edge-on to the light, 0–1.
    pub ambient: f64,
}

impl Default for MeshView {
    fn default() -> Self {
        MeshView {
            yaw: 0.35,
            pitch: 0.25,
            light: [0.3, -0.4, 1.0],
            ambient: 0.25,
        }
    }
}

/// A mesh ready to draw: its triangles, colour, and the point it is turned about.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshDrawing {
    /// Triangles over vertex indices.
    pub faces: Vec<[usize; 3]>,
    pub colour: Rgba,
    /// The centre of the view's rotation (the rest shape's centroid); it stays
    /// where it is in (x, y).
    pub pivot: [f64; 3],
    /// Half the larger (x, y) extent of the rest shape, for fitting it to a panel.
    pub radius: f64,
    pub view: MeshView,
}

/// Of the target's smaller side (less margins), how much the rest mesh's larger
/// extent takes: the rest leaves the head room to move and roll.
const FILL: f64 = 0.7;

impl MeshDrawing {
    /// From the rest shape (flat, x y z per vertex, image conventions).
    pub fn new(faces: Vec<[usize; 3]>, colour: Rgba, rest: &[f64]) -> MeshDrawing {
        let l = rest.len() / 3;
        let mut pivot = [0.0; 3];
        let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
        for p in rest.chunks_exact(3) {
            for k in 0..3 {
                pivot[k] += p[k] / l.max(1) as f64;
            }
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let radius = ((hi[0] - lo[0]).max(hi[1] - lo[1]) / 2.0).max(1e-9);
        MeshDrawing {
            faces,
            colour,
            pivot,
            radius,
            view: MeshView::default(),
        }
    }

    /// Maps view space (see [`MeshDrawing::project`]) into the rectangle
    /// `[x, y, w, h]` of a canvas (pixel centres), less `margin` on every side:
    /// the pivot at the centre, the rest mesh filling most of the smaller side.
    pub fn fit(&self, target: [f64; 4], margin: f64) -> Transform2D {
        let [x, y, w, h] = target;
        let margin = if margin.is_finite() {
            margin.max(0.0)
        } else {
            0.0
        };
        let side = (w - 2.0 * margin).min(h - 2.0 * margin).max(0.0);
        let s = if side.is_finite() {
            FILL * side / (2.0 * self.radius)
        } else {
            0.0
        };
        let (cx, cy) = (x + (w - 1.0) / 2.0, y + (h - 1.0) / 2.0);
        Transform2D::scale_translate(s, cx - s * self.pivot[0], cy - s * self.pivot[1])
    }

    /// The shape's vertices in view space: turned by the view about the pivot,
    /// in the shape's own units, x right, y down, z towards the viewer.
    pub fn project(&self, shape: &[f64]) -> Vec<[f64; 3]> {
        let (cy, sy) = (self.view.yaw.cos(), self.view.yaw.sin());
        let (cp, sp) = (self.view.pitch.cos(), self.view.pitch.sin());
        let c = self.pivot;
        shape
            .chunks_exact(3)
            .map(|p| {
                let (x, y, z) = (p[0] - c[0], p[1] - c[1], p[2] - c[2]);
                let (x1, z1) = (x * cy + z * sy, -x * sy + z * cy);
                // y down: a positive pitch moves near points down, as seen from above.
                let (y2, z2) = (y * cp + z1 * sp, -y * sp + z1 * cp);
                [c[0] + x1, c[1] + y2, z2]
            })
            .collect()
    }
}

/// Draws `shape` (flat, x y z per vertex, image conventions) as `mesh`'s shaded
/// triangles; `transform` maps view space (see [`MeshDrawing::project`]) to
/// canvas pixels, e.g. from [`MeshDrawing::fit`]. Triangles naming a vertex
/// beyond `shape`, with a non-finite coordinate, or of no area are skipped.
pub fn draw_mesh(canvas: &mut Canvas, mesh: &MeshDrawing, shape: &[f64], transform: &Transform2D) {
    let view = mesh.project(shape);
    let mut order: Vec<(f64, usize)> = mesh
        .faces
        .iter()
        .enumerate()
        .filter(|(_, f)| f.iter().all(|&i| i < view.len()))
        .map(|(k, f)| ((view[f[0]][2] + view[f[1]][2] + view[f[2]][2]) / 3.0, k))
        .filter(|(z, _)| z.is_finite())
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0));
    let light = {
        let l = mesh.view.light;
        let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt().max(1e-12);
        [l[0] / n, l[1] / n, l[2] / n]
    };
    let ambient = mesh.view.ambient.clamp(0.0, 1.0);
    let mut paint = Paint {
        anti_alias: true,
        ..Paint::default()
    };
    // A hairline of the triangle's own colour closes the anti-aliasing seams
    // between neighbours, which would otherwise show the background.
    let seam = tiny_skia::Stroke {
        width: 0.8,
        ..tiny_skia::Stroke::default()
    };
    for (_, k) in order {
        let f = mesh.faces[k];
        let (a, b, d) = (view[f[0]], view[f[1]], view[f[2]]);
        if !a.iter().chain(&b).chain(&d).all(|v| v.is_finite()) {
            continue;
        }
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [d[0] - a[0], d[1] - a[1], d[2] - a[2]];
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if len <= 1e-12 {
            continue;
        }
        // Two-sided (|n·l|), so the winding of the file does not matter.
        let lambert = ((n[0] * light[0] + n[1] * light[1] + n[2] * light[2]) / len).abs();
        let shade = ambient + (1.0 - ambient) * lambert;
        let col = mesh.colour;
        let s = |x: u8| (x as f64 * shade).round().clamp(0.0, 255.0) as u8;
        paint.set_color_rgba8(s(col.r), s(col.g), s(col.b), 255);
        let (pa, pb_, pd) = (
            transform.apply([a[0], a[1]]),
            transform.apply([b[0], b[1]]),
            transform.apply([d[0], d[1]]),
        );
        let mut pb = PathBuilder::new();
        // tiny-skia's pixel centres sit at +0.5.
        pb.move_to(pa[0] as f32 + 0.5, pa[1] as f32 + 0.5);
        pb.line_to(pb_[0] as f32 + 0.5, pb_[1] as f32 + 0.5);
        pb.line_to(pd[0] as f32 + 0.5, pd[1] as f32 + 0.5);
        pb.close();
        if let Some(path) = pb.finish() {
            canvas.pixmap_mut().fill_path(
                &path,
                &paint,
                FillRule::Winding,
                Transform::identity(),
                None,
            );
            canvas
                .pixmap_mut()
                .stroke_path(&path, &paint, &seam, Transform::identity(), None);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drawn_rows(c: &Canvas) -> Vec<(u32, u32)> {
        // (row, number of non-white pixels) for each row with any.
        (0..c.height())
            .filter_map(|y| {
                let n = (0..c.width())
                    .filter(|&x| {
                        c.pixel_rgb(x, y)
                            .is_some_and(|p| p.iter().any(|&v| v < 240))
                    })
                    .count() as u32;
                (n > 0).then_some((y, n))
            })
            .collect()
    }

    #[test]
    fn fit_centres_the_pivot_and_fills_most_of_the_panel() {
        let rest = [0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 1.0, 4.0, 0.0];
        let m = MeshDrawing::new(vec![[0, 1, 2]], Rgba::rgb(200, 100, 50), &rest);
        assert_eq!(m.radius, 2.0);
        let t = m.fit([0.0, 0.0, 101.0, 201.0], 0.0);
        let p = t.apply([m.pivot[0], m.pivot[1]]);
        assert!(
            (p[0] - 50.0).abs() < 1e-9 && (p[1] - 100.0).abs() < 1e-9,
            "{p:?}"
        );
        assert!((t.scale() - FILL * 101.0 / 4.0).abs() < 1e-9);
    }

    #[test]
    fn a_triangle_is_shaded_where_it_projects_and_keeps_its_orientation() {
        // Apex at the bottom (larger y, image conventions): rows widen upwards.
        let rest = [0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 1.0, 3.0, 0.0];
        let m = MeshDrawing::new(vec![[0, 1, 2]], Rgba::rgb(200, 100, 50), &rest);
        let mut c = Canvas::new(120, 120);
        c.clear(Rgba::WHITE);
        draw_mesh(&mut c, &m, &rest, &m.fit([0.0, 0.0, 120.0, 120.0], 0.0));
        let rows = drawn_rows(&c);
        assert!(rows.len() > 40, "{} rows drawn", rows.len());
        let (top, bottom) = (rows[2].1, rows[rows.len() - 3].1);
        assert!(top > 3 * bottom, "top row {top} px wide, bottom {bottom}");
        // Lambert: the colour is the mesh colour darkened, hue kept.
        let mid = rows[rows.len() / 2].0;
        let px = (0..120)
            .filter_map(|x| c.pixel_rgb(x, mid))
            .find(|p| p[0] < 240)
            .unwrap();
        assert!(px[0] > px[1] && px[1] > px[2], "{px:?}");
        // Bad input is skipped, not a panic.
        draw_mesh(&mut c, &m, &rest[..6], &Transform2D::IDENTITY);
        draw_mesh(&mut c, &m, &[f64::NAN; 9], &Transform2D::IDENTITY);
    }

    #[test]
    fn near_triangles_cover_far_ones() {
        // A near triangle (z = 1) facing the light, listed first, over a far one
        // (z ≈ -1) tilted away from it: the painter's order must keep the near one on top.
        let shape = [
            0.0, 0.0, -3.0, 4.0, 0.0, -1.0, 0.0, 4.0, -1.0, //
            1.0, 1.0, 1.0, 3.0, 1.0, 1.0, 1.0, 3.0, 1.0,
        ];
        let mut m = MeshDrawing::new(vec![[3, 4, 5], [0, 1, 2]], Rgba::rgb(255, 255, 255), &shape);
        m.view = MeshView {
            yaw: 0.0,
            pitch: 0.0,
            light: [0.0, 0.0, 1.0],
            ambient: 0.0,
        };
        let t = m.fit([0.0, 0.0, 100.0, 100.0], 0.0);
        let mut c = Canvas::new(100, 100);
        c.clear(Rgba::BLACK);
        draw_mesh(&mut c, &m, &shape, &t);
        let at = |p: [f64; 2]| {
            let q = t.apply(p);
            c.pixel_rgb(q[0].round() as u32, q[1].round() as u32)
                .unwrap()
        };
        assert!(
            at([1.5, 1.5]).iter().all(|&v| v > 250),
            "overlap {:?}",
            at([1.5, 1.5])
        );
        // Where only the far one is, it is darker (tilted away from the light).
        let far = at([0.4, 3.2]);
        assert!(far[0] > 150 && far[0] < 230, "far {far:?}");
    }
}
