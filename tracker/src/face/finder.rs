//! Detect → mesh → the scheme's points: a face found and fitted without knowing
//! who it is. Used for the first frame, after a loss, to verify a track, by
//! `tracker fit` and by the annotator's Auto pre-fill.

use super::blazeface::{BlazeFace, Detection, Range};
use super::map::LandmarkMap;
use super::mesh::{FaceMesh, MeshFit, Roi};
use super::refine::Refiner;
use crate::pipeline::FrameView;

/// Which face to take when a frame holds several.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FacePick {
    /// The largest (the person nearest the camera).
    #[default]
    Largest,
    /// The one nearest the frame's centre.
    Center,
}

impl std::str::FromStr for FacePick {
    type Err = String;
    fn from_str(s: &str) -> Result<FacePick, String> {
        match s {
            "largest" => Ok(FacePick::Largest),
            "center" | "centre" => Ok(FacePick::Center),
            _ => Err(format!("expected 'largest' or 'center', found '{s}'")),
        }
    }
}

/// The networks' files, as bytes (the caller reads them; see `assets`).
pub struct FinderFiles<'a> {
    pub detector_short: &'a [u8],
    pub detector_full: Option<&'a [u8]>,
    pub mesh: &'a [u8],
    pub map: LandmarkMap,
    /// The map's appearance refinement, where it has one.
    pub refiner: Option<Refiner>,
}

/// A face fitted in a frame.
#[derive(Clone, Debug)]
pub struct FaceFit {
    /// iBUG-68 points, frame pixels (the map's output, refined where the map
    /// has a refinement; convert with the scheme).
    pub points68: Vec<[f64; 2]>,
    /// The mesh they came from.
    pub mesh: MeshFit,
    /// The detection it started from, if it started from one.
    pub detection: Option<Detection>,
}

impl FaceFit {
    /// Outer-eye-corner distance of the fitted points, pixels.
    pub fn eye_distance(&self) -> f64 {
        let (a, b) = (self.points68[36], self.points68[45]);
        (a[0] - b[0]).hypot(a[1] - b[1])
    }
}

/// Detector(s), mesh network and the map to a scheme.
pub struct FaceFinder {
    short: BlazeFace,
    full: Option<BlazeFace>,
    mesh: FaceMesh,
    map: LandmarkMap,
    refiner: Option<Refiner>,
    /// Mesh passes per fit: every pass after the first re-cuts the region from the
    /// previous pass's vertices (a detection's box is looser than the mesh's own).
    pub passes: usize,
}

impl FaceFinder {
    pub fn new(files: FinderFiles) -> Result<FaceFinder, String> {
        Ok(FaceFinder {
            short: BlazeFace::new(files.detector_short, Range::Short)
                .map_err(|e| format!("short-range detector: {e}"))?,
            full: match files.detector_full {
                Some(b) => Some(
                    BlazeFace::new(b, Range::Full)
                        .map_err(|e| format!("full-range detector: {e}"))?,
                ),
                None => None,
            },
            mesh: FaceMesh::new(files.mesh).map_err(|e| format!("face mesh: {e}"))?,
            map: files.map,
            refiner: files.refiner,
            passes: 2,
        })
    }

    pub fn map(&self) -> &LandmarkMap {
        &self.map
    }

    pub fn refiner(&self) -> Option<&Refiner> {
        self.refiner.as_ref()
    }

    /// The 68 points of a mesh: the map's, then the refinement's correction
    /// (kept as the map gives them where the refinement cannot align them).
    pub fn points_of(&self, frame: &FrameView, mesh: &MeshFit) -> Vec<[f64; 2]> {
        let mapped = self.map.apply(&mesh.vertices);
        match &self.refiner {
            Some(r) => r.refine(frame, &mapped).unwrap_or(mapped),
            None => mapped,
        }
    }

    /// The faces to follow in a video frame, best first: the short-range
    /// detector, and the full-range one too when that finds nothing or only small
    /// faces (distant people); their detections merged. Fast: one graph mostly.
    pub fn detect(&self, frame: &FrameView) -> Result<Vec<Detection>, String> {
        let found = self.short.detect(frame)?;
        let (w, h) = frame.size();
        let small = found
            .iter()
            .all(|d| d.width().max(d.height()) < 0.2 * w.min(h) as f64);
        match &self.full {
            Some(full) if small => Ok(merge(found, full.detect(frame)?)),
            _ => Ok(found),
        }
    }

    /// Every face of a still, best first: both graphs, and on a large photo the
    /// full-range one on overlapping tiles too (the faces of a group photo are too
    /// small for either graph at the photo's scale). Slower: for stills.
    pub fn detect_all(&self, frame: &FrameView) -> Result<Vec<Detection>, String> {
        let found = self.short.detect(frame)?;
        let Some(full) = &self.full else {
            return Ok(found);
        };
        let mut more = full.detect(frame)?;
        let (w, h) = frame.size();
        let long = w.max(h) as f64;
        if long > 5.0 * full.input_size() as f64 {
            let side = 0.5 * long;
            let (nx, ny) = (
                (w as f64 / (0.75 * side)).ceil() as usize,
                (h as f64 / (0.75 * side)).ceil() as usize,
            );
            for j in 0..ny.max(1) {
                for i in 0..nx.max(1) {
                    let x = (i as f64 * 0.75 * side).min((w as f64 - side).max(0.0));
                    let y = (j as f64 * 0.75 * side).min((h as f64 - side).max(0.0));
                    more.extend(
                        full.detect_in(frame, [x, y, side.min(w as f64), side.min(h as f64)])?,
                    );
                }
            }
        }
        Ok(merge(found, more))
    }

    /// The face to follow among `detections`.
    pub fn pick(
        detections: &[Detection],
        pick: FacePick,
        frame_size: (usize, usize),
    ) -> Option<&Detection> {
        let c = [frame_size.0 as f64 / 2.0, frame_size.1 as f64 / 2.0];
        match pick {
            FacePick::Largest => detections
                .iter()
                .max_by(|a, b| a.area().total_cmp(&b.area())),
            FacePick::Center => detections.iter().min_by(|a, b| {
                let d = |d: &Detection| (d.center()[0] - c[0]).hypot(d.center()[1] - c[1]);
                d(a).total_cmp(&d(b))
            }),
        }
    }

    /// The mesh in `roi`, refined by re-cutting the region from its own vertices.
    pub fn mesh_at(&self, frame: &FrameView, roi: Roi) -> Result<MeshFit, String> {
        self.mesh_passes(frame, roi, self.passes)
    }

    /// `passes` passes of the mesh from `roi` (one: following a face from frame to frame).
    pub fn mesh_passes(
        &self,
        frame: &FrameView,
        roi: Roi,
        passes: usize,
    ) -> Result<MeshFit, String> {
        let mut fit = self.mesh.fit(frame, &roi)?;
        for _ in 1..passes {
            fit = self.mesh.fit(frame, &Roi::from_vertices(&fit.vertices))?;
        }
        Ok(fit)
    }

    /// The map (and refinement) applied to a mesh of `frame`.
    pub fn fit_from_mesh(
        &self,
        frame: &FrameView,
        mesh: MeshFit,
        detection: Option<Detection>,
    ) -> FaceFit {
        let points68 = self.points_of(frame, &mesh);
        FaceFit {
            points68,
            mesh,
            detection,
        }
    }

    /// A full fit from a region: the mesh, then the map.
    pub fn fit_roi(
        &self,
        frame: &FrameView,
        roi: Roi,
        detection: Option<Detection>,
    ) -> Result<FaceFit, String> {
        let mesh = self.mesh_at(frame, roi)?;
        let points68 = self.points_of(frame, &mesh);
        Ok(FaceFit {
            points68,
            mesh,
            detection,
        })
    }

    /// Detects (every face, as on a still), picks one and fits it; `None` when
    /// no face is found.
    /// `within`: only detections overlapping this box `[x0, y0, x1, y1]` count,
    /// and without one, the box itself is the region.
    pub fn find(
        &self,
        frame: &FrameView,
        pick: FacePick,
        within: Option<[f64; 4]>,
    ) -> Result<Option<FaceFit>, String> {
        let mut dets = self.detect_all(frame)?;
        if let Some(b) = within {
            dets.retain(|d| d.iou(&b) > 0.1);
            if dets.is_empty() {
                return self.fit_roi(frame, Roi::from_box(&b), None).map(Some);
            }
        }
        let Some(d) = Self::pick(&dets, pick, frame.size()) else {
            return Ok(None);
        };
        self.fit_roi(frame, Roi::from_detection(d), Some(d.clone()))
            .map(Some)
    }
}

/// `more` added to `found` where they do not overlap it (IoU < 0.3), best first.
fn merge(mut found: Vec<Detection>, mut more: Vec<Detection>) -> Vec<Detection> {
    more.sort_by(|a, b| b.score.total_cmp(&a.score));
    for d in more {
        if found.iter().all(|k| k.iou(&d.bbox) < 0.3) {
            found.push(d);
        }
    }
    found.sort_by(|a, b| b.score.total_cmp(&a.score));
    found
}
