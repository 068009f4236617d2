//! Enroll mode: click a person's feature points on one image, save the points
//! and the enrollment (jets by `mimic_tracker::pipeline::enroll_jets`).
//!
//! Opening an image without saved (or autosaved) points pre-fills them with the
//! person-independent fit (`mimic_tracker::face::finder::FaceFinder`, the same
//! calls as `tracker fit`): the user only drags what is off.

use std::path::{Path, PathBuf};

use egui::{
    Align2, Color32, FontId, Key, Modifiers, PointerButton, Pos2, Rect, Sense, Stroke, Vec2,
};
use mimic_formats::{Enrollment, EnrollmentView, ImageRef, Points, Scheme};
use mimic_tracker::distinctiveness::jet_distinctiveness;
use mimic_tracker::face::finder::{FaceFinder, FacePick};
use mimic_tracker::gabor::GaborParams;
use mimic_tracker::image::GrayImage;
use mimic_tracker::pipeline::{enroll_jets, FrameView, TrackerParams};
use mimic_tracker::source::Frame;
use serde_json::{json, Value};

use crate::common;
use crate::editing::{self, Autosave, Editor, Keys};
use crate::view::{Geom, ZoomPan};

/// The shortcuts of this mode, for the help panel.
pub const SHORTCUTS: &[(&str, &str)] = &[
    (
        "click / right-click",
        "place the next point (on a point: select it)",
    ),
    ("drag a point", "move it"),
    ("arrows", "nudge the selected point 1 px (shift: 10 px)"),
    ("j / k", "select the next / previous point"),
    ("Delete", "remove the selected point"),
    ("a", "Auto: detect and fit the face, place every point"),
    ("e", "pre-fill: click both eye centres"),
    ("b", "pre-fill: drag the face box"),
    ("n", "show / hide point names"),
    ("d", "show / hide jet distinctiveness"),
    ("Escape", "cancel the pre-fill, deselect"),
    ("wheel, + / - / 0", "zoom about the pointer, in / out / fit"),
    ("middle-drag, space+drag", "pan"),
    ("ctrl+z / ctrl+shift+z", "undo / redo (ctrl+y too)"),
    ("ctrl+s", "save points and enrollment"),
    ("F1 or ?", "this help"),
];

/// A point whose distinctiveness is below this fraction of the median of the
/// placed points lies on a flat patch: the tracker will not find it again reliably.
pub const FLAT_RATIO: f32 = 0.3;

/// What one undo step restores.
#[derive(Debug, Clone, PartialEq)]
pub struct Doc {
    pub points: Vec<Option<[f64; 2]>>,
}

/// How clicks on the image are read.
#[derive(Debug, Clone, PartialEq)]
pub enum Tool {
    /// Each click places the next point.
    Place,
    /// Two clicks on the eye centres place the mean shape.
    Eyes(Vec<[f64; 2]>),
    /// A drag of the face box places the mean shape.
    FaceBox,
}

#[derive(Debug, Clone)]
struct Drag {
    index: usize,
    before: Doc,
    /// Image offset from the pointer to the point when the drag began.
    grab: [f64; 2],
}

pub struct EnrollMode {
    pub scheme: Scheme,
    pub image_path: PathBuf,
    pub frame_index: Option<u64>,
    /// Where Save writes (the toolbar's "Save into" field edits it).
    pub out_dir: PathBuf,
    /// The "Save into" field's text.
    pub out_dir_text: String,
    pub frame: Frame,
    gray: Option<GrayImage>,
    texture: Option<egui::TextureHandle>,
    /// The points: their history, autosave and status line.
    pub ed: Editor<Doc>,
    pub selected: Option<usize>,
    pub show_names: bool,
    pub show_jets: bool,
    /// Jet distinctiveness per point, and the points it was computed for.
    pub distinct: Option<(Doc, Vec<Option<f32>>)>,
    pub tool: Tool,
    pub write_pts: bool,
    pub person: String,
    pub view: ZoomPan,
    drag: Option<Drag>,
    box_drag: Option<([f64; 2], [f64; 2])>,
    pub help_open: bool,
    /// The scheme's mean shape (any scale, y down), from the default expression model.
    pub mean_shape: Option<Vec<[f64; 2]>>,
    /// The last rectangle the image was drawn in (tests use it to click).
    pub last_geom: Option<Geom>,
    /// Another landmark map than the default one, for the Auto pre-fill.
    pub fit_map: Option<PathBuf>,
    /// The person-independent fit, loaded on the first Auto.
    finder: Option<FaceFinder>,
    /// Run Auto when the image has no saved or autosaved points.
    auto_on_open: bool,
}

/// How an enroll session starts.
#[derive(Debug, Clone)]
pub struct EnrollOptions {
    /// Pre-fill with Auto when the image has no saved or autosaved points.
    pub auto: bool,
    /// Another landmark map than `assets/default/fit.npz`.
    pub fit_map: Option<PathBuf>,
}

impl Default for EnrollOptions {
    fn default() -> Self {
        EnrollOptions {
            auto: true,
            fit_map: None,
        }
    }
}

/// What the person-independent fit found in the image.
#[derive(Debug, Clone, PartialEq)]
pub enum AutoOutcome {
    /// The scheme's points, and the fit's face-presence score.
    Face {
        points: Vec<[f64; 2]>,
        presence: f32,
    },
    /// No face: nothing detected (None), or a fit whose face-presence score is too low.
    NoFace(Option<f32>),
}

/// The scheme's mean face (model-frame units, y down), for the eye and face-box
/// pre-fills and the diagram: the mean of the scheme's default expression model
/// (`mimic_tracker::assets::default_model`, the one rule the tracker uses too), or,
/// for another scheme with iBUG-68 correspondences, the default iBUG-68 model's
/// mean converted through them. None when no default model fits (or none is found).
pub fn scheme_mean(scheme: &Scheme) -> Option<Vec<[f64; 2]>> {
    let read = |name: &str| {
        let path = mimic_tracker::assets::default_model(Some(name))?;
        mimic_formats::ExpressionModel::read(&path, None).ok()
    };
    if let Some(model) = read(&scheme.name) {
        if model.scheme.name == scheme.name
            && model.scheme.len() == scheme.len()
            && model.mean.len() == scheme.len()
        {
            return Some(model.mean);
        }
    }
    let ibug = read("ibug68").filter(|m| m.scheme.name == "ibug68" && m.mean.len() == 68)?;
    scheme.from_ibug68(&ibug.mean).ok()
}

/// The subject's right (image left) and left eye centres of a shape in `scheme`:
/// the centroids of the eye-group points named `_r`/`_l`.
pub fn eye_centres(scheme: &Scheme, shape: &[[f64; 2]]) -> Option<([f64; 2], [f64; 2])> {
    let side = |name: &str, s: char| {
        let mid = format!("_{s}_");
        let end = format!("_{s}");
        (name.contains("eye") || name.contains("pupil"))
            && (name.contains(&mid) || name.ends_with(&end))
    };
    let centroid = |s: char| {
        let pts: Vec<[f64; 2]> = scheme
            .points
            .iter()
            .zip(shape)
            .filter(|(p, _)| side(&p.name, s))
            .map(|(_, q)| *q)
            .collect();
        if pts.is_empty() {
            None
        } else {
            let n = pts.len() as f64;
            Some([
                pts.iter().map(|p| p[0]).sum::<f64>() / n,
                pts.iter().map(|p| p[1]).sum::<f64>() / n,
            ])
        }
    };
    Some((centroid('r')?, centroid('l')?))
}

impl EnrollMode {
    /// A fresh session on `frame` (already loaded), with Auto on opening: see
    /// [`EnrollMode::with_options`].
    pub fn new(
        scheme: Scheme,
        image_path: PathBuf,
        frame_index: Option<u64>,
        out_dir: PathBuf,
        frame: Frame,
    ) -> EnrollMode {
        EnrollMode::with_options(
            scheme,
            image_path,
            frame_index,
            out_dir,
            frame,
            EnrollOptions::default(),
        )
    }

    /// A fresh session on `frame` (already loaded); reads back earlier saved
    /// points from the output folder, and looks for an autosave. With neither,
    /// and `options.auto`, the points are pre-filled by Auto (one undo step).
    pub fn with_options(
        scheme: Scheme,
        image_path: PathBuf,
        frame_index: Option<u64>,
        out_dir: PathBuf,
        frame: Frame,
        options: EnrollOptions,
    ) -> EnrollMode {
        let key = format!(
            "enroll:{}:{}",
            common::relative_to(&image_path, &out_dir),
            frame_index.map(|f| f.to_string()).unwrap_or_default()
        );
        let autosave = Autosave::new(&out_dir, "enroll", &key);
        let n = scheme.len();
        let mut m = EnrollMode {
            mean_shape: scheme_mean(&scheme),
            scheme,
            image_path,
            frame_index,
            out_dir_text: out_dir.display().to_string(),
            out_dir,
            frame,
            gray: None,
            texture: None,
            ed: Editor::new(
                Doc {
                    points: vec![None; n],
                },
                autosave,
                doc_to_json,
            ),
            selected: None,
            show_names: false,
            show_jets: false,
            distinct: None,
            tool: Tool::Place,
            write_pts: false,
            person: String::new(),
            view: ZoomPan::default(),
            drag: None,
            box_drag: None,
            help_open: false,
            last_geom: None,
            fit_map: options.fit_map,
            finder: None,
            auto_on_open: options.auto,
        };
        let pts = m.points_path();
        let saved = pts.exists();
        if saved {
            match Points::read(&pts, Some(&m.scheme)) {
                Ok(p) => {
                    m.ed.doc.points = p.points;
                    m.ed.status
                        .info(format!("read the saved points of {}", pts.display()));
                }
                Err(e) => m.ed.status.error(format!("{e} (starting with no points)")),
            }
        } else {
            m.ed.status.info(m.click_hint());
        }
        // What the autosave check has to say, kept beside Auto's status.
        let note = m.ed.check_autosave(
            |v| doc_from_json(v, n),
            &format!("an enroll autosave of {n} points"),
        );
        // Auto never replaces saved points or an autosave waiting for an answer.
        if m.auto_on_open && !saved && m.ed.restore_offer.is_none() {
            m.auto_prefill_on_open();
            if let Some((text, error)) = note {
                let both = format!("{} — {text}", m.ed.status.text);
                if error || m.ed.status.error {
                    m.ed.status.error(both);
                } else {
                    m.ed.status.info(both);
                }
            }
        }
        m
    }

    fn click_hint(&self) -> String {
        format!(
            "click the {} points of {} in order, or pre-fill them (a: Auto, e: eyes, b: face box)",
            self.scheme.len(),
            self.scheme.name
        )
    }

    /// Runs the person-independent fit on the image (detector, face mesh, the
    /// landmark map; `FaceFinder::find` as `tracker fit` calls it) and converts its
    /// iBUG-68 points to the scheme. Loads the fit's files on first use.
    pub fn auto_fit(&mut self) -> Result<AutoOutcome, String> {
        if self.finder.is_none() {
            let finder = mimic_tracker::assets::face_finder(self.fit_map.as_deref())
                .map_err(|e| format!("the fit's files are missing or unreadable: {e}"))?;
            self.finder = Some(finder);
        }
        let finder = self.finder.as_ref().expect("loaded above");
        let view = FrameView::Rgb {
            width: self.frame.width as usize,
            height: self.frame.height as usize,
            data: &self.frame.rgb,
        };
        let fit = finder
            .find(&view, FacePick::Largest, None)
            .map_err(|e| format!("{}: the fit failed: {e}", self.image_path.display()))?;
        let min_presence = mimic_tracker::auto::AutoParams::default().min_presence;
        match fit {
            None => Ok(AutoOutcome::NoFace(None)),
            Some(f) if f.mesh.presence.is_nan() || f.mesh.presence < min_presence => {
                Ok(AutoOutcome::NoFace(Some(f.mesh.presence)))
            }
            Some(f) => {
                let points = self.scheme.from_ibug68(&f.points68).map_err(|e| {
                    format!(
                        "scheme {} cannot take the fit's points: {e}",
                        self.scheme.name
                    )
                })?;
                if points.len() != self.scheme.len()
                    || points
                        .iter()
                        .any(|p| !p[0].is_finite() || !p[1].is_finite())
                {
                    return Err(format!(
                        "the fit gave {} points for the {} of scheme {}",
                        points.len(),
                        self.scheme.len(),
                        self.scheme.name
                    ));
                }
                Ok(AutoOutcome::Face {
                    points,
                    presence: f.mesh.presence,
                })
            }
        }
    }

    /// Auto: places every point where the fit puts it, as one undoable edit (the
    /// Auto button and `a`). Without a face, or without the fit's files, nothing
    /// changes and the status line says why. Returns true when points were placed.
    pub fn auto_prefill(&mut self) -> bool {
        self.auto_apply(false)
    }

    /// Auto on opening: undoable too, but not autosaved (nothing the user did yet).
    fn auto_prefill_on_open(&mut self) -> bool {
        self.auto_apply(true)
    }

    fn auto_apply(&mut self, on_open: bool) -> bool {
        match self.auto_fit() {
            Ok(AutoOutcome::Face { points, presence }) => {
                let shape: Vec<Option<[f64; 2]>> =
                    points.into_iter().map(|p| Some(self.clamp(p))).collect();
                if on_open {
                    self.ed.replace_unsaved(Doc { points: shape });
                } else {
                    self.edit(|d| d.points = shape);
                }
                self.tool = Tool::Place;
                self.selected = None;
                self.ed.status.info(format!(
                    "Auto: the fit placed all {} points (face presence {presence:.2}): drag the ones that are off; ctrl+z undoes",
                    self.scheme.len()
                ));
                true
            }
            Ok(AutoOutcome::NoFace(presence)) => {
                let why = match presence {
                    Some(p) => format!(" (the fit's face-presence score is {p:.2})"),
                    None => String::new(),
                };
                self.ed.status.error(format!(
                    "Auto: no face found in this image{why}; {}",
                    self.click_hint()
                ));
                false
            }
            Err(e) => {
                self.ed
                    .status
                    .error(format!("Auto unavailable: {e}; {}", self.click_hint()));
                false
            }
        }
    }

    fn base_name(&self) -> String {
        let s = common::stem(&self.image_path);
        match self.frame_index {
            Some(f) => format!("{s}_frame{f}"),
            None => s,
        }
    }

    pub fn points_path(&self) -> PathBuf {
        self.out_dir
            .join(format!("{}.points.json", self.base_name()))
    }

    pub fn pts_path(&self) -> PathBuf {
        self.out_dir.join(format!("{}.pts", self.base_name()))
    }

    pub fn enrollment_path(&self) -> PathBuf {
        self.out_dir
            .join(format!("{}.enrollment.npz", self.base_name()))
    }

    fn gray(&mut self) -> &GrayImage {
        if self.gray.is_none() {
            self.gray = Some(GrayImage::from_rgb8(
                self.frame.width as usize,
                self.frame.height as usize,
                &self.frame.rgb,
            ));
        }
        self.gray.as_ref().unwrap()
    }

    /// The point the next click places: the selected one if it is not placed
    /// yet, else the first unplaced one.
    pub fn next_index(&self) -> Option<usize> {
        match self.selected {
            Some(i) if self.ed.doc.points[i].is_none() => Some(i),
            _ => self.ed.doc.points.iter().position(Option::is_none),
        }
    }

    pub fn placed_count(&self) -> usize {
        self.ed.doc.points.iter().filter(|p| p.is_some()).count()
    }

    /// Applies an edit as one undo step, then autosaves.
    pub fn edit(&mut self, f: impl FnOnce(&mut Doc)) {
        self.ed.edit(f);
    }

    fn clamp(&self, p: [f64; 2]) -> [f64; 2] {
        [
            p[0].clamp(0.0, self.frame.width as f64 - 1.0),
            p[1].clamp(0.0, self.frame.height as f64 - 1.0),
        ]
    }

    /// Places the next point at `p` (image pixels); returns its index.
    pub fn place_next(&mut self, p: [f64; 2]) -> Option<usize> {
        let i = self.next_index()?;
        let p = self.clamp(p);
        self.edit(|d| d.points[i] = Some(p));
        self.selected = Some(i);
        // Advance: the next click places the following unplaced point.
        if let Some(n) = self.ed.doc.points.iter().position(Option::is_none) {
            self.selected = if n != i { Some(i) } else { None };
        }
        self.ed.status.info(match self.next_index() {
            Some(n) => format!(
                "placed {}; next: {}",
                self.scheme.points[i].name, self.scheme.points[n].name
            ),
            None => format!(
                "placed {}; all {} points placed — drag to correct, ctrl+s to save",
                self.scheme.points[i].name,
                self.scheme.len()
            ),
        });
        Some(i)
    }

    pub fn move_point(&mut self, i: usize, p: [f64; 2]) {
        let p = self.clamp(p);
        self.edit(|d| d.points[i] = Some(p));
    }

    pub fn nudge(&mut self, dx: f64, dy: f64) {
        if let Some(i) = self.selected {
            if let Some(p) = self.ed.doc.points[i] {
                self.move_point(i, [p[0] + dx, p[1] + dy]);
            }
        }
    }

    pub fn remove_selected(&mut self) {
        if let Some(i) = self.selected {
            self.edit(|d| d.points[i] = None);
        }
    }

    pub fn select_step(&mut self, forward: bool) {
        let n = self.scheme.len();
        self.selected = Some(match (self.selected, forward) {
            (None, true) => 0,
            (None, false) => n - 1,
            (Some(i), true) => (i + 1) % n,
            (Some(i), false) => (i + n - 1) % n,
        });
        let i = self.selected.unwrap();
        self.ed
            .status
            .info(format!("selected {} ({i})", self.scheme.points[i].name));
    }

    /// Places the whole mean shape by the similarity that takes its eye centres
    /// onto the two clicked ones (the one further left is the subject's right).
    pub fn prefill_from_eyes(&mut self, a: [f64; 2], b: [f64; 2]) -> Result<(), String> {
        let mean = self.mean_shape.clone().ok_or_else(|| {
            format!(
                "scheme {} has no iBUG-68 mean shape to pre-fill with",
                self.scheme.name
            )
        })?;
        let (mr, ml) = eye_centres(&self.scheme, &mean).ok_or_else(|| {
            format!(
                "scheme {} names no right and left eye points",
                self.scheme.name
            )
        })?;
        let (r, l) = if a[0] <= b[0] { (a, b) } else { (b, a) };
        let t = mimic_tracker::align::align(&[mr, ml], &[r, l])
            .map_err(|e| format!("the eye clicks cannot be used: {e}"))?;
        self.place_shape(t.apply_all(&mean));
        Ok(())
    }

    /// Places the mean shape so that its bounding box fills the dragged box
    /// (least-squares similarity of the box corners).
    pub fn prefill_from_box(&mut self, a: [f64; 2], b: [f64; 2]) -> Result<(), String> {
        let mean = self.mean_shape.clone().ok_or_else(|| {
            format!(
                "scheme {} has no iBUG-68 mean shape to pre-fill with",
                self.scheme.name
            )
        })?;
        let (x0, x1) = (a[0].min(b[0]), a[0].max(b[0]));
        let (y0, y1) = (a[1].min(b[1]), a[1].max(b[1]));
        if x1 - x0 < 4.0 || y1 - y0 < 4.0 {
            return Err("the face box is too small; drag over the whole face".into());
        }
        let mx0 = mean.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
        let mx1 = mean.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
        let my0 = mean.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
        let my1 = mean.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
        let from = [[mx0, my0], [mx1, my0], [mx1, my1], [mx0, my1]];
        let to = [[x0, y0], [x1, y0], [x1, y1], [x0, y1]];
        let t = mimic_tracker::align::align(&from, &to)
            .map_err(|e| format!("the face box cannot be used: {e}"))?;
        self.place_shape(t.apply_all(&mean));
        Ok(())
    }

    fn place_shape(&mut self, shape: Vec<[f64; 2]>) {
        let shape: Vec<Option<[f64; 2]>> = shape.into_iter().map(|p| Some(self.clamp(p))).collect();
        self.edit(|d| d.points = shape);
        self.tool = Tool::Place;
        self.selected = None;
        self.ed
            .status
            .info("pre-filled the mean shape: drag the points that are off (ctrl+z undoes)");
    }

    /// Recomputes the jet distinctiveness if the points changed.
    pub fn update_distinctiveness(&mut self) -> &[Option<f32>] {
        let fresh = matches!(&self.distinct, Some((d, _)) if *d == self.ed.doc);
        if !fresh {
            let pts = self.ed.doc.points.clone();
            let v = distinctiveness(self.gray(), &pts);
            self.distinct = Some((self.ed.doc.clone(), v));
        }
        &self.distinct.as_ref().unwrap().1
    }

    /// Indices of placed points whose jets barely change within a few pixels.
    pub fn flat_points(&mut self) -> Vec<usize> {
        let d = self.update_distinctiveness().to_vec();
        let limit = flat_limit(&d);
        d.iter()
            .enumerate()
            .filter(|(_, v)| matches!(v, Some(v) if *v < limit))
            .map(|(i, _)| i)
            .collect()
    }

    /// Writes the points (and `.pts` when asked) and, when every point is
    /// placed, the enrollment. Returns the files written.
    pub fn save(&mut self) -> Result<Vec<PathBuf>, String> {
        if !self.out_dir.exists() {
            std::fs::create_dir_all(&self.out_dir).map_err(|e| {
                format!("{}: cannot create the folder: {e}", self.out_dir.display())
            })?;
        }
        let mut written = Vec::new();
        let image = ImageRef {
            path: common::relative_to(&self.image_path, &self.out_dir)
                + &self
                    .frame_index
                    .map(|f| format!("#frame={f}"))
                    .unwrap_or_default(),
            width: self.frame.width,
            height: self.frame.height,
        };
        let points = Points {
            scheme: self.scheme.clone(),
            image: Some(image),
            points: self.ed.doc.points.clone(),
        };
        let path = self.points_path();
        points.write(&path).map_err(|e| e.to_string())?;
        written.push(path);
        let missing: Vec<String> = self
            .ed
            .doc
            .points
            .iter()
            .zip(&self.scheme.points)
            .filter(|(p, _)| p.is_none())
            .map(|(_, s)| s.name.clone())
            .collect();
        if missing.is_empty() {
            if self.write_pts {
                let p = self.pts_path();
                points.write_pts(&p).map_err(|e| e.to_string())?;
                written.push(p);
            }
            let placed = points.placed().expect("all placed");
            let (w, h) = (self.frame.width, self.frame.height);
            let person = self.person.clone();
            let source = match self.frame_index {
                Some(n) => format!("{}#frame={n}", self.image_path.display()),
                None => self.image_path.display().to_string(),
            };
            let (jets, pose) = enroll_jets(
                self.gray(),
                &placed,
                &TrackerParams::default(),
                &GaborParams::default(),
            )
            .map_err(|e| e.to_string())?;
            let view = EnrollmentView {
                jets: jets.iter().map(|j| j.0).collect(),
                points: placed,
                image_size: [w, h],
                jet_scale: 1.0 / pose.scale(),
                source,
                person,
            };
            let e = Enrollment::new(self.scheme.clone(), vec![view]);
            let p = self.enrollment_path();
            e.write(&p).map_err(|e| e.to_string())?;
            written.push(p);
        }
        self.ed.saved();
        let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
        if missing.is_empty() {
            self.ed.status.info(format!("saved {}", names.join(", ")));
        } else {
            self.ed.status.info(format!(
                "saved {}; no enrollment yet: {} of {} points not placed (next: {})",
                names.join(", "),
                missing.len(),
                self.scheme.len(),
                missing[0]
            ));
        }
        Ok(written)
    }

    /// The placed point within `radius` screen points of `pos`, nearest first.
    fn hit_within(&self, geom: &Geom, pos: Pos2, radius: f32) -> Option<usize> {
        let mut best = None;
        let mut best_d = radius;
        for (i, p) in self.ed.doc.points.iter().enumerate() {
            if let Some(p) = p {
                let d = geom.to_screen(*p).distance(pos);
                if d < best_d {
                    best_d = d;
                    best = Some(i);
                }
            }
        }
        best
    }

    /// Drags grab a point within 9 screen points.
    fn hit(&self, geom: &Geom, pos: Pos2) -> Option<usize> {
        self.hit_within(geom, pos, 9.0)
    }

    pub fn restore(&mut self, yes: bool) {
        // Nothing saved and the autosave gone: start as a fresh image does.
        if self.ed.restore(yes) == Some(false)
            && self.auto_on_open
            && !self.points_path().exists()
            && self.placed_count() == 0
        {
            self.auto_prefill_on_open();
        }
    }

    pub fn ui(&mut self, ui: &mut egui::Ui) {
        if self.ed.restore_offer.is_some() {
            let what = format!("the points of {}", self.image_path.display());
            if let Some(answer) = common::restore_prompt(ui, &what) {
                self.restore(answer);
            }
        }
        self.handle_keys(ui);
        egui::Panel::top("enroll_top").show(ui, |ui| self.toolbar(ui));
        egui::Panel::bottom("enroll_status").show(ui, |ui| self.ed.status.ui(ui));
        egui::Panel::right("enroll_diagram")
            .default_size(300.0)
            .show(ui, |ui| self.diagram(ui));
        egui::CentralPanel::default().show(ui, |ui| self.canvas(ui));
        common::help_window(ui.ctx(), &mut self.help_open, "enroll", SHORTCUTS);
    }

    fn toolbar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.strong("Enroll");
            ui.label(format!(
                "{} — {} of {} points",
                self.image_path.display(),
                self.placed_count(),
                self.scheme.len()
            ));
            ui.separator();
            self.ed.undo_redo_buttons(ui);
            ui.separator();
            if ui
                .button("Auto")
                .on_hover_text("a: detect and fit the face, place every point (ctrl+z undoes)")
                .clicked()
            {
                self.auto_prefill();
            }
            if ui
                .selectable_label(matches!(self.tool, Tool::Eyes(_)), "Pre-fill: eyes")
                .on_hover_text("e")
                .clicked()
            {
                self.tool = Tool::Eyes(Vec::new());
                self.ed.status.info(
                    "click the centre of the subject's right eye (image left), then the left one",
                );
            }
            if ui
                .selectable_label(self.tool == Tool::FaceBox, "Pre-fill: face box")
                .on_hover_text("b")
                .clicked()
            {
                self.tool = Tool::FaceBox;
                self.ed
                    .status
                    .info("drag a box from the top of the brows to the chin, cheek to cheek");
            }
            ui.separator();
            ui.checkbox(&mut self.show_names, "Names");
            ui.checkbox(&mut self.show_jets, "Jet check");
            ui.checkbox(&mut self.write_pts, ".pts too");
            ui.label("Person:");
            ui.add(egui::TextEdit::singleline(&mut self.person).desired_width(80.0))
                .on_hover_text("who the image shows");
            ui.separator();
            self.save_controls(ui);
            if ui.button("Help").on_hover_text("F1").clicked() {
                self.help_open = !self.help_open;
            }
        });
    }

    /// "Save into" (the output folder, in plain sight and editable: the
    /// default is the working folder, never the image's own) and Save.
    fn save_controls(&mut self, ui: &mut egui::Ui) {
        ui.label("Save into:");
        let field = ui
            .add(
                egui::TextEdit::singleline(&mut self.out_dir_text)
                    .desired_width(180.0)
                    .hint_text("folder"),
            )
            .on_hover_text(
                "the folder Save writes the points and the enrollment into \
                 (default: the working folder; created on Save)",
            );
        if field.changed() {
            let t = self.out_dir_text.trim();
            self.out_dir = PathBuf::from(if t.is_empty() { "." } else { t });
        }
        let label = if self.ed.dirty { "Save*" } else { "Save" };
        let names = format!(
            "ctrl+s: {} and {}",
            self.points_path().display(),
            self.enrollment_path().display()
        );
        if ui.button(label).on_hover_text(names).clicked() {
            self.save_reporting();
        }
    }

    /// The scheme diagram: the mean shape with its lines, placed points filled,
    /// the next one highlighted and named. Clicking a point selects it.
    fn diagram(&mut self, ui: &mut egui::Ui) {
        let next = self.next_index();
        match next {
            Some(i) => {
                ui.heading(format!("Next: {}", self.scheme.points[i].name));
                ui.label(format!(
                    "point {} of {}, group {}",
                    i + 1,
                    self.scheme.len(),
                    self.scheme.points[i].group
                ));
            }
            None => {
                ui.heading("All points placed");
            }
        }
        let Some(mean) = self.mean_shape.clone() else {
            ui.label("(this scheme has no iBUG-68 mean shape to draw)");
            return;
        };
        let size = Vec2::new(ui.available_width(), ui.available_width() * 1.1);
        let (response, painter) = ui.allocate_painter(size, Sense::click());
        let rect = response.rect.shrink(16.0);
        let (x0, x1, y0, y1) = bounds(&mean);
        let s = (rect.width() / (x1 - x0) as f32).min(rect.height() / (y1 - y0) as f32);
        let to = |p: [f64; 2]| {
            rect.center()
                + Vec2::new(
                    (p[0] - (x0 + x1) / 2.0) as f32 * s,
                    (p[1] - (y0 + y1) / 2.0) as f32 * s,
                )
        };
        painter.rect_filled(response.rect, 4.0, ui.visuals().extreme_bg_color);
        for line in &self.scheme.lines {
            let mut pts: Vec<Pos2> = line.points.iter().map(|&i| to(mean[i])).collect();
            if line.closed {
                pts.push(pts[0]);
            }
            painter.add(egui::Shape::line(pts, Stroke::new(1.0, Color32::GRAY)));
        }
        for (i, p) in mean.iter().enumerate() {
            let c = to(*p);
            let placed = self.ed.doc.points[i].is_some();
            if Some(i) == next {
                painter.circle_stroke(c, 8.0, Stroke::new(2.0, Color32::YELLOW));
                painter.text(
                    c + Vec2::new(10.0, -10.0),
                    Align2::LEFT_BOTTOM,
                    &self.scheme.points[i].name,
                    FontId::proportional(13.0),
                    Color32::YELLOW,
                );
            }
            if Some(i) == self.selected {
                painter.circle_stroke(c, 6.0, Stroke::new(1.5, Color32::LIGHT_BLUE));
            }
            if placed {
                painter.circle_filled(c, 3.5, Color32::from_rgb(80, 200, 120));
            } else {
                painter.circle_stroke(c, 3.5, Stroke::new(1.0, Color32::LIGHT_GRAY));
            }
        }
        if response.clicked() {
            if let Some(pos) = response.interact_pointer_pos() {
                let hit = mean
                    .iter()
                    .enumerate()
                    .map(|(i, p)| (i, to(*p).distance(pos)))
                    .filter(|(_, d)| *d < 10.0)
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                if let Some((i, _)) = hit {
                    self.selected = Some(i);
                    self.ed
                        .status
                        .info(format!("selected {}", self.scheme.points[i].name));
                }
            }
        }
        if self.show_jets {
            ui.separator();
            let flat = self.flat_points();
            if flat.is_empty() {
                ui.label("Jet check: every placed point has a distinctive jet.");
            } else {
                ui.colored_label(
                    Color32::from_rgb(240, 160, 40),
                    "Flat (indistinct jet) points:",
                );
                for i in flat {
                    ui.label(format!("  {} ({i})", self.scheme.points[i].name));
                }
            }
        }
    }

    fn canvas(&mut self, ui: &mut egui::Ui) {
        if self.texture.is_none() {
            self.texture = Some(common::rgb_texture(
                ui.ctx(),
                "enroll_image",
                self.frame.width as usize,
                self.frame.height as usize,
                &self.frame.rgb,
            ));
        }
        let (response, painter) = ui.allocate_painter(ui.available_size(), Sense::click_and_drag());
        let size = [self.frame.width as f32, self.frame.height as f32];
        let keys = common::keys_free(ui);
        self.view.handle_input(ui, &response, keys);
        let geom = self.view.geom(response.rect, size);
        self.last_geom = Some(geom);
        let painter = painter.with_clip_rect(response.rect);
        painter.image(
            self.texture.as_ref().unwrap().id(),
            geom.image_rect(size),
            Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
            Color32::WHITE,
        );
        let panning = ui.input(|i| i.key_down(Key::Space));
        self.pointer(ui, &response, &geom, panning);
        self.draw_points(&painter, &geom);
    }

    fn pointer(&mut self, ui: &egui::Ui, response: &egui::Response, geom: &Geom, panning: bool) {
        if panning {
            return;
        }
        let press = ui.input(|i| i.pointer.press_origin());
        if response.drag_started_by(PointerButton::Primary) {
            if let Some(origin) = press {
                let img = geom.to_image(origin);
                if self.tool == Tool::FaceBox {
                    self.box_drag = Some((img, img));
                } else if let Some(i) = self.hit(geom, origin) {
                    let p = self.ed.doc.points[i].unwrap();
                    self.selected = Some(i);
                    self.drag = Some(Drag {
                        index: i,
                        before: self.ed.doc.clone(),
                        grab: [p[0] - img[0], p[1] - img[1]],
                    });
                }
            }
        }
        if response.dragged_by(PointerButton::Primary) {
            if let Some(pos) = response.interact_pointer_pos() {
                let img = geom.to_image(pos);
                if let Some((_, b)) = &mut self.box_drag {
                    *b = img;
                } else if let Some(d) = &self.drag {
                    let p = self.clamp([img[0] + d.grab[0], img[1] + d.grab[1]]);
                    self.ed.doc.points[d.index] = Some(p);
                }
            }
        }
        if response.drag_stopped() {
            if let Some((a, b)) = self.box_drag.take() {
                if let Err(e) = self.prefill_from_box(a, b) {
                    self.ed.status.error(e);
                }
            }
            if let Some(d) = self.drag.take() {
                if self.ed.commit(d.before) {
                    self.ed
                        .status
                        .info(format!("moved {}", self.scheme.points[d.index].name));
                }
            }
        }
        let click = if response.clicked_by(PointerButton::Primary) {
            Some(false)
        } else if response.clicked_by(PointerButton::Secondary) {
            Some(true)
        } else {
            None
        };
        if let (Some(secondary), Some(pos)) = (click, response.interact_pointer_pos()) {
            let img = geom.to_image(pos);
            match &mut self.tool {
                Tool::Eyes(clicks) => {
                    clicks.push(img);
                    if clicks.len() == 2 {
                        let (a, b) = (clicks[0], clicks[1]);
                        if let Err(e) = self.prefill_from_eyes(a, b) {
                            self.ed.status.error(e);
                            self.tool = Tool::Place;
                        }
                    } else {
                        self.ed.status.info("now the centre of the other eye");
                    }
                }
                Tool::FaceBox => {}
                Tool::Place => {
                    // Only a click right on a point selects it, so that rapid entry can place
                    // points close to others; a right click always places.
                    let hit = if secondary {
                        None
                    } else {
                        self.hit_within(geom, pos, 4.5)
                    };
                    match hit {
                        Some(i) => {
                            self.selected = Some(i);
                            self.ed.status.info(format!(
                                "selected {} (arrows nudge, Delete removes)",
                                self.scheme.points[i].name
                            ));
                        }
                        None => {
                            if self.place_next(img).is_none() {
                                self.selected = None;
                                self.ed.status.info("all points are placed: drag one to move it, or select it and press Delete");
                            }
                        }
                    }
                }
            }
        }
    }

    fn draw_points(&mut self, painter: &egui::Painter, geom: &Geom) {
        for line in &self.scheme.lines {
            let pts: Vec<Pos2> = line
                .points
                .iter()
                .filter_map(|&i| self.ed.doc.points[i])
                .map(|p| geom.to_screen(p))
                .collect();
            if pts.len() == line.points.len() {
                let mut pts = pts;
                if line.closed {
                    pts.push(pts[0]);
                }
                painter.add(egui::Shape::line(
                    pts,
                    Stroke::new(1.0, Color32::from_rgba_unmultiplied(120, 220, 255, 140)),
                ));
            }
        }
        let distinct: Option<Vec<Option<f32>>> = if self.show_jets {
            Some(self.update_distinctiveness().to_vec())
        } else {
            None
        };
        let limit = distinct.as_deref().map(flat_limit).unwrap_or(0.0);
        for (i, p) in self.ed.doc.points.iter().enumerate() {
            let Some(p) = p else { continue };
            let c = geom.to_screen(*p);
            let flat = distinct
                .as_ref()
                .and_then(|d| d[i])
                .map(|v| v < limit)
                .unwrap_or(false);
            let fill = if flat {
                Color32::from_rgb(255, 150, 30)
            } else {
                Color32::from_rgb(80, 230, 120)
            };
            painter.circle_filled(c, 3.5, fill);
            painter.circle_stroke(c, 3.5, Stroke::new(1.0, Color32::BLACK));
            if Some(i) == self.selected {
                painter.circle_stroke(c, 7.0, Stroke::new(2.0, Color32::LIGHT_BLUE));
            }
            if self.show_names || Some(i) == self.selected {
                painter.text(
                    c + Vec2::new(6.0, -6.0),
                    Align2::LEFT_BOTTOM,
                    &self.scheme.points[i].name,
                    FontId::proportional(12.0),
                    Color32::WHITE,
                );
            }
            if let Some(Some(v)) = distinct.as_ref().map(|d| d[i]) {
                painter.text(
                    c + Vec2::new(6.0, 6.0),
                    Align2::LEFT_TOP,
                    format!("{:.0}", 1000.0 * v),
                    FontId::monospace(10.0),
                    fill,
                );
            }
        }
        if let Some((a, b)) = self.box_drag {
            painter.rect_stroke(
                Rect::from_two_pos(geom.to_screen(a), geom.to_screen(b)),
                0.0,
                Stroke::new(1.5, Color32::YELLOW),
                egui::StrokeKind::Middle,
            );
        }
        if let Tool::Eyes(clicks) = &self.tool {
            for c in clicks {
                painter.circle_stroke(geom.to_screen(*c), 6.0, Stroke::new(2.0, Color32::YELLOW));
            }
        }
    }
}

/// What a key press does in enroll mode (SHORTCUTS), besides the editing
/// shortcuts of [`editing::edit_command`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    /// Move the selected point by this many image pixels.
    Nudge(f64, f64),
    Next,
    Prev,
    Remove,
    Names,
    Jets,
    Auto,
    Eyes,
    FaceBox,
    Cancel,
    Help,
}

impl Action {
    /// The action of a key with these modifiers: none with command, ctrl or
    /// alt; shift counts (shift+arrow nudges 10 px), but not for `?`.
    pub fn of(key: Key, m: Modifiers) -> Option<Action> {
        if !editing::plain(m) {
            return None;
        }
        let step = if m.shift { 10.0 } else { 1.0 };
        Some(match (m.shift, key) {
            (_, Key::ArrowLeft) => Action::Nudge(-step, 0.0),
            (_, Key::ArrowRight) => Action::Nudge(step, 0.0),
            (_, Key::ArrowUp) => Action::Nudge(0.0, -step),
            (_, Key::ArrowDown) => Action::Nudge(0.0, step),
            (_, Key::Questionmark) | (false, Key::F1) => Action::Help,
            (true, _) => return None,
            (false, Key::J) => Action::Next,
            (false, Key::K) => Action::Prev,
            (false, Key::Delete | Key::Backspace) => Action::Remove,
            (false, Key::N) => Action::Names,
            (false, Key::D) => Action::Jets,
            (false, Key::A) => Action::Auto,
            (false, Key::E) => Action::Eyes,
            (false, Key::B) => Action::FaceBox,
            (false, Key::Escape) => Action::Cancel,
            _ => return None,
        })
    }
}

/// Jet distinctiveness of each placed point, near 0 on a flat patch
/// (`mimic_tracker::distinctiveness::jet_distinctiveness`).
pub fn distinctiveness(gray: &GrayImage, points: &[Option<[f64; 2]>]) -> Vec<Option<f32>> {
    jet_distinctiveness(gray, points)
}

/// The distinctiveness below which this mode marks a point as flat: [`FLAT_RATIO`]
/// of the median over the placed points.
pub fn flat_limit(d: &[Option<f32>]) -> f32 {
    mimic_tracker::distinctiveness::flat_limit(d, FLAT_RATIO)
}

fn bounds(pts: &[[f64; 2]]) -> (f64, f64, f64, f64) {
    let x0 = pts.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let x1 = pts.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
    let y0 = pts.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let y1 = pts.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
    (x0, x1.max(x0 + 1e-9), y0, y1.max(y0 + 1e-9))
}

pub fn doc_to_json(d: &Doc) -> Value {
    json!({"points": d.points.iter().map(|p| match p { Some(p) => json!([p[0], p[1]]), None => json!([null, null]) }).collect::<Vec<_>>()})
}

pub fn doc_from_json(v: &Value, n: usize) -> Option<Doc> {
    let arr = v.get("points")?.as_array()?;
    if arr.len() != n {
        return None;
    }
    let mut points = Vec::with_capacity(n);
    for p in arr {
        let xy = p.as_array()?;
        if xy.len() != 2 {
            return None;
        }
        match (xy[0].as_f64(), xy[1].as_f64()) {
            (Some(x), Some(y)) if x.is_finite() && y.is_finite() => points.push(Some([x, y])),
            _ if xy[0].is_null() && xy[1].is_null() => points.push(None),
            _ => return None,
        }
    }
    Some(Doc { points })
}

/// The output folder when `--output` is not given: the working folder, shown
/// (and changeable) in the toolbar. Never the image's folder, whatever
/// `_image` is: images often sit in a data folder that is not the user's to
/// write into, and outputs appearing there unasked were a surprise. (The
/// argument is kept for the callers.)
pub fn default_out_dir(_image: &Path) -> PathBuf {
    std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."))
}

crate::editing::reads_through!(EnrollMode, Doc);

/// Every key press of a frame, in order (the editing core's keys).
impl Keys<Doc> for EnrollMode {
    type Action = Action;
    fn action(&self, key: Key, m: Modifiers) -> Option<Action> {
        Action::of(key, m)
    }
    fn save_reporting(&mut self) {
        let saved = self.save();
        self.ed.report_save(saved);
    }
    fn apply(&mut self, action: Action) {
        match action {
            Action::Nudge(dx, dy) => self.nudge(dx, dy),
            Action::Next => self.select_step(true),
            Action::Prev => self.select_step(false),
            Action::Remove => self.remove_selected(),
            Action::Names => self.show_names = !self.show_names,
            Action::Jets => self.show_jets = !self.show_jets,
            Action::Auto => {
                self.auto_prefill();
            }
            Action::Eyes => {
                self.tool = Tool::Eyes(Vec::new());
                self.ed.status.info(
                    "click the centre of the subject's right eye (image left), then the left one",
                );
            }
            Action::FaceBox => {
                self.tool = Tool::FaceBox;
                self.ed
                    .status
                    .info("drag a box from the top of the brows to the chin, cheek to cheek");
            }
            Action::Cancel => {
                self.tool = Tool::Place;
                self.selected = None;
                self.box_drag = None;
            }
            Action::Help => self.help_open = !self.help_open,
        }
    }
}
