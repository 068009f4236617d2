//! A character ready to imitate and draw: the one place where a character file
//! becomes an imitator and a drawing, for 2D strokes and 3D meshes alike. Every
//! binary, GUI and the Python module makes its characters here (through
//! [`crate::load::load_character`]), so they check, orient and draw them the same.
//!
//! **Axis convention** (SPEC.md, "character"): 2D characters are in image
//! conventions (x right, y down); a 3D character's mesh is y-up in its file, like
//! the mesh formats it comes from. [`LoadedCharacter::from_character`] flips y
//! once, here, so that every shape it hands out, the head pose transfer (rolls
//! clockwise, moves down) and the drawing are all y-down.
//!
//! Typical use, per frame:
//!
//! ```no_run
//! # use mimic_tracker::character_view::LoadedCharacter;
//! # fn demo(model: &mimic_formats::ExpressionModel, result: &mimic_tracker::pipeline::FrameResult) -> Result<(), String> {
//! let params = mimic_tracker::pipeline::TrackerParams::default();
//! let mut character = mimic_tracker::load::load_character("cat.json".as_ref(), model)?; // once
//! character.update(result, &params);
//! let panel = character.render(character.shape(), 640, 480, 10.0);
//! # Ok(()) }
//! ```

use std::path::{Path, PathBuf};

use mimic_formats::{Character, ExpressionModel};

use crate::convert;
use crate::imitate::Imitator;
use crate::model::imitation::FacePose;
use crate::pipeline::{FrameResult, TrackerParams};
use crate::render::{draw_character, Canvas, CharacterStrokes, Rgba, Transform2D};
use crate::render3d::{draw_mesh, MeshDrawing};

/// A mesh's colour when no stroke of the file has a fill.
const SKIN: Rgba = Rgba::rgb(235, 190, 150);

/// What a character is drawn as.
enum Drawing {
    Strokes,
    Mesh(MeshDrawing),
}

/// A checked character with its imitator (see the module documentation).
pub struct LoadedCharacter {
    /// The file it came from (for messages; any name for one made in memory).
    pub path: PathBuf,
    pub name: String,
    /// 2 (line sketch) or 3 (mesh).
    pub dims: usize,
    /// The file's `canvas`: character pixels (2D) or the render viewport (3D).
    pub canvas: [f64; 2],
    imitator: Imitator,
    strokes: CharacterStrokes,
    drawing: Drawing,
}

impl LoadedCharacter {
    /// Checks `character` against the face's expression model and makes it ready.
    /// Errors are one line naming `path`, the field and what was expected: `m`
    /// differs from the model's, no imitation yet, a stroke names a landmark the
    /// imitation lacks, a 3D character without a mesh, a triangle names a vertex
    /// out of range, a colour is not `#rrggbb[aa]`.
    pub fn from_character(
        character: Character,
        path: &Path,
        model: &ExpressionModel,
    ) -> Result<LoadedCharacter, String> {
        let at = path.display();
        if character.model.m != model.m() {
            return Err(format!(
                "{at}: model.m: drawn for a model with m = {}, but the expression model has m = {}",
                character.model.m,
                model.m()
            ));
        }
        let dims = character.dims as usize;
        if dims != 2 && dims != 3 {
            return Err(format!("{at}: dims: expected 2 or 3, found {dims}"));
        }
        let strokes =
            CharacterStrokes::from_character(&character).map_err(|e| format!("{at}: {e}"))?;
        let mut oriented = character;
        if dims == 3 {
            flip_y(&mut oriented);
        }
        let imitation =
            convert::imitation(&oriented).map_err(|e| format!("{at}: imitation: {e}"))?;
        let l = imitation.l();
        if let Some((i, s)) = oriented
            .strokes
            .iter()
            .enumerate()
            .find(|(_, s)| s.points.iter().any(|&p| p >= l))
        {
            let bad = s
                .points
                .iter()
                .find(|&&p| p >= l)
                .copied()
                .unwrap_or_default();
            return Err(format!(
                "{at}: strokes[{i}].points: expected landmark indices in 0..{}, found {bad} (the imitation has {l} landmarks)",
                l.saturating_sub(1)
            ));
        }
        let (drawing, canvas_for_pose) = if dims == 3 {
            let faces = oriented.mesh.clone().ok_or_else(|| {
                format!("{at}: mesh: expected the triangles of a 3D character, found none")
            })?;
            if faces.is_empty() {
                return Err(format!(
                    "{at}: mesh.faces: expected at least one triangle (dims is 3)"
                ));
            }
            for (k, f) in faces.iter().enumerate() {
                if let Some(j) = (0..3).find(|&j| f[j] >= l) {
                    return Err(format!(
                        "{at}: mesh.faces[{k}][{j}]: expected a vertex index in 0..{}, found {} (the imitation has {l} vertices)",
                        l.saturating_sub(1),
                        f[j]
                    ));
                }
            }
            let colour = strokes
                .strokes()
                .iter()
                .find_map(|s| s.fill)
                .unwrap_or(SKIN);
            let mesh = MeshDrawing::new(faces, colour, imitation.mean());
            // The imitator turns and moves the head about its canvas's centre: for a
            // mesh, the rest shape's centroid.
            let canvas = [2.0 * mesh.pivot[0], 2.0 * mesh.pivot[1]];
            (Drawing::Mesh(mesh), canvas)
        } else {
            (Drawing::Strokes, oriented.canvas)
        };
        let imitator = Imitator::new(imitation, model.sigmas(), canvas_for_pose);
        Ok(LoadedCharacter {
            path: path.to_path_buf(),
            name: oriented.name,
            dims,
            canvas: oriented.canvas,
            imitator,
            strokes,
            drawing,
        })
    }

    /// One tracked frame into the character; a lost frame keeps the last shape.
    /// The first tracked frame is the reference pose (the character at rest).
    /// Returns the shape (l·dims, y down).
    pub fn update(&mut self, result: &FrameResult, params: &TrackerParams) -> &[f64] {
        self.imitator.update(result, params)
    }

    /// The current shape: the last [`LoadedCharacter::update`]'s, else the rest shape.
    pub fn shape(&self) -> &[f64] {
        let (s, has) = self.imitator.shape();
        if has {
            s
        } else {
            self.imitator.rest_shape()
        }
    }

    /// The shape for expression `e` (the face model's units), with the head moved
    /// from `reference` to `current` (none: the rest pose); stateless.
    pub fn shape_for(&self, e: &[f64], pose: Option<(&FacePose, &FacePose)>) -> Vec<f64> {
        self.imitator.shape_for(e, pose)
    }

    /// The character at rest (e = 0, no pose change).
    pub fn rest_shape(&self) -> &[f64] {
        self.imitator.rest_shape()
    }

    /// The next tracked frame becomes the reference pose again.
    pub fn reset_pose(&mut self) {
        self.imitator.reset_pose();
    }

    /// Carry the head's roll, scale and position into the character (default on).
    pub fn set_follow_pose(&mut self, on: bool) {
        self.imitator.follow_pose = on;
    }

    pub fn follow_pose(&self) -> bool {
        self.imitator.follow_pose
    }

    /// The transform [`LoadedCharacter::draw`] wants to fill the rectangle
    /// `[x, y, w, h]` of a canvas, less `margin` pixels on every side: 2D, the
    /// character's canvas fitted in; 3D, the rest mesh centred, with room to move.
    pub fn fit(&self, target: [f64; 4], margin: f64) -> Transform2D {
        match &self.drawing {
            Drawing::Strokes => Transform2D::fit(self.strokes.canvas(), target, margin),
            Drawing::Mesh(mesh) => mesh.fit(target, margin),
        }
    }

    /// Draws `shape` (e.g. from [`LoadedCharacter::update`]): 2D, the strokes as
    /// smooth curves; 3D, the shaded mesh. `transform` maps the character's
    /// (x, y) — for 3D after the fixed view's turn — to canvas pixels, e.g. from
    /// [`LoadedCharacter::fit`].
    pub fn draw(&self, canvas: &mut Canvas, shape: &[f64], transform: &Transform2D) {
        match &self.drawing {
            Drawing::Strokes => draw_character(canvas, &self.strokes, shape, self.dims, transform),
            Drawing::Mesh(mesh) => draw_mesh(canvas, mesh, shape, transform),
        }
    }

    /// A new white `width × height` panel with `shape` drawn, fitted with `margin`.
    /// A shape in the file's axes (flat, `dims` a landmark; y-up for a mesh) in
    /// the axes [`LoadedCharacter::draw`] and [`LoadedCharacter::render`] take.
    pub fn from_file_axes(&self, shape: &mut [f64]) {
        if self.dims == 3 {
            shape.chunks_exact_mut(3).for_each(turn_over);
        }
    }

    pub fn render(&self, shape: &[f64], width: u32, height: u32, margin: f64) -> Canvas {
        let mut c = Canvas::new(width, height);
        c.clear(Rgba::WHITE);
        let t = self.fit([0.0, 0.0, c.width() as f64, c.height() as f64], margin);
        self.draw(&mut c, shape, &t);
        c
    }
}

/// Meshes are y-up in files; the tracker is y-down (SPEC.md, "character"). The
/// one place the convention is applied: to a point, its own inverse.
fn turn_over(p: &mut [f64]) {
    p[1] = -p[1];
}

fn flip_y(character: &mut Character) {
    let flip = |pts: &mut Vec<[f64; 3]>| pts.iter_mut().for_each(|p| turn_over(p));
    if let Some(imi) = character.imitation.as_mut() {
        flip(&mut imi.mean);
        imi.modes.iter_mut().for_each(flip);
        if let Some(neg) = imi.modes_negative.as_mut() {
            neg.iter_mut().for_each(flip);
        }
    }
    for s in &mut character.sketches {
        flip(&mut s.landmarks);
    }
}
