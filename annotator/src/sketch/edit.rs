//! Edits of the sketch document: each one undoable and autosaved; the
//! modeler's results (pre-fill, build) come in as edits too.

use std::path::{Path, PathBuf};

use mimic_formats::{Character, Slot, Stroke};

use super::doc::Built;
use super::modeler::{self, JobKind};
use super::{Doc, SketchMode, Tool};
use crate::common;

impl SketchMode {
    /// Applies an edit as one undo step, then autosaves.
    pub fn edit(&mut self, f: impl FnOnce(&mut Doc)) {
        self.ed.edit(f);
    }

    /// Adds a landmark at `p` in every sketch; returns its index.
    pub fn add_landmark(&mut self, p: [f64; 2]) -> usize {
        let i = self.ed.doc.landmarks.len();
        let name = self.ed.doc.fresh_name();
        self.edit(|d| d.push_landmark(name, p));
        self.select(Some(i));
        i
    }

    /// Selects a landmark (its name goes into the name field).
    pub fn select(&mut self, i: Option<usize>) {
        self.selected = i;
        if let Some(n) = i.and_then(|i| self.ed.doc.landmarks.get(i)) {
            self.name_input = n.clone();
        }
    }

    /// Moves landmark `i` in the current slot; a ± slot becomes edited.
    pub fn move_landmark(&mut self, i: usize, p: [f64; 2]) {
        let slot = self.current;
        self.edit(|d| {
            d.shapes[slot][i] = p;
            if slot != 0 {
                d.edited[slot] = true;
            }
        });
    }

    pub fn delete_landmark(&mut self, i: usize) {
        self.edit(|d| d.remove_landmark(i));
        self.selected = None;
    }

    /// Renames landmark `i`; names are unique and not empty.
    pub fn rename_landmark(&mut self, i: usize, name: &str) -> Result<(), String> {
        let name = name.trim();
        if name.is_empty() {
            return Err("a landmark needs a name".into());
        }
        if self
            .ed
            .doc
            .landmarks
            .iter()
            .enumerate()
            .any(|(k, n)| k != i && n == name)
        {
            return Err(format!("another landmark is already named '{name}'"));
        }
        let name = name.to_string();
        self.edit(|d| d.landmarks[i] = name);
        Ok(())
    }

    /// Ties landmark `i` to face point `k` of the model's scheme (`None`: unties).
    pub fn tie(&mut self, i: usize, k: Option<usize>) {
        self.edit(|d| d.ties[i] = k);
        let lm = &self.ed.doc.landmarks[i];
        match k {
            Some(k) => {
                let p = &self.model.scheme.points[k].name;
                self.ed.status.info(format!(
                    "tied {lm} to the face's {p} ({} ties; pre-fill uses them from 3 on)",
                    self.ed.doc.ties.iter().flatten().count()
                ));
            }
            None => self.ed.status.info(format!("{lm} is no longer tied")),
        }
    }

    fn stroke_colour(&self) -> String {
        let c = self.stroke_color;
        format!("#{:02x}{:02x}{:02x}", c.r(), c.g(), c.b())
    }

    /// Adds a stroke through these landmarks.
    pub fn add_stroke(&mut self, points: Vec<usize>, closed: bool) -> Result<(), String> {
        if points.len() < 2 {
            return Err("a stroke needs at least 2 landmarks".into());
        }
        let st = Stroke {
            points,
            closed,
            width: self.stroke_width,
            color: self.stroke_colour(),
            fill: None,
        };
        self.edit(|d| d.strokes.push(st));
        Ok(())
    }

    /// Finishes the stroke being drawn.
    pub fn finish_stroke(&mut self) {
        match std::mem::replace(&mut self.tool, Tool::Landmark) {
            Tool::Connect(mut pts) => {
                let closed = pts.len() > 2 && pts.first() == pts.last();
                if closed {
                    pts.pop();
                }
                match self.add_stroke(pts, closed) {
                    Ok(()) => self.ed.status.info("stroke added"),
                    Err(e) => self.ed.status.error(e),
                }
                self.tool = Tool::Connect(vec![]);
            }
            Tool::Freehand(path) => {
                let simple = super::simplify(&path, 4.0);
                if simple.len() >= 2 {
                    let (width, color) = (self.stroke_width, self.stroke_colour());
                    self.edit(|d| {
                        let first = d.landmarks.len();
                        for p in &simple {
                            let n = d.fresh_name();
                            d.push_landmark(n, *p);
                        }
                        d.strokes.push(Stroke {
                            points: (first..first + simple.len()).collect(),
                            closed: false,
                            width,
                            color,
                            fill: None,
                        });
                    });
                    self.ed
                        .status
                        .info(format!("freehand stroke: {} landmarks", simple.len()));
                }
                self.tool = Tool::Freehand(vec![]);
            }
            t => self.tool = t,
        }
    }

    /// Copies the mean sketch into the current slot (it is untouched again).
    pub fn reset_to_mean(&mut self) {
        let slot = self.current;
        self.edit(|d| {
            d.shapes[slot] = d.shapes[0].clone();
            d.edited[slot] = false;
        });
    }

    /// Copies the pre-filled sketch (of `prefill.json`) into the current slot.
    pub fn reset_to_prefill(&mut self) {
        let slot = self.current;
        if let Some(p) = &self.prefill {
            let shape = p[slot].clone();
            if shape.len() == self.ed.doc.landmarks.len() {
                self.edit(|d| {
                    d.shapes[slot] = shape;
                    d.edited[slot] = false;
                });
            } else {
                self.ed
                    .status
                    .error("the pre-filled sketch has other landmarks than this character");
            }
        }
    }

    /// Imports an image as the current slot's background (path relative to the character folder).
    pub fn import_background(&mut self, path: &str) -> Result<(), String> {
        let p = if Path::new(path).is_absolute() {
            PathBuf::from(path)
        } else {
            self.dir.join(path)
        };
        mimic_tracker::source::read_image_rgb(&p).map_err(|e| e.to_string())?;
        let rel = common::relative_to(&p, &self.dir);
        let slot = self.current;
        self.edit(|d| d.backgrounds[slot] = Some(rel));
        Ok(())
    }

    /// Starts `modeler prefill` on the mean sketch and the ties. When it ends
    /// ([`SketchMode::poll_job`]) the untouched ± slots take its sketches (all
    /// of them with `replace_edited`), as one undoable edit.
    pub fn start_prefill(&mut self, replace_edited: bool) -> Result<(), String> {
        self.start_job(JobKind::Prefill { replace_edited })
    }

    /// Starts `modeler character` on the sketches: the imitation model, which
    /// Save writes into the character file.
    pub fn start_build(&mut self) -> Result<(), String> {
        self.start_job(JobKind::Build)
    }

    fn start_job(&mut self, kind: JobKind) -> Result<(), String> {
        if self.job.is_some() {
            return Err("the modeler is still running".into());
        }
        if self.ed.doc.landmarks.len() < 2 {
            return Err("draw the mean sketch first (at least 2 landmarks)".into());
        }
        let mut input = self.character();
        input.imitation = None;
        if let JobKind::Prefill { .. } = kind {
            // Only the mean matters to pre-fill: every ± slot goes in as an
            // untouched copy of it, so the modeler fills them all; which to take
            // is decided here, on the result.
            let mean = input.sketches[0].landmarks.clone();
            for s in input.sketches.iter_mut().skip(1) {
                s.landmarks = mean.clone();
                s.edited = Some(false);
            }
            input.correspondence = None;
        }
        let ties = self.ed.doc.tie_pairs(&self.model.scheme);
        let ties = if ties.len() >= 3 { ties } else { vec![] };
        let job = modeler::start(
            kind,
            &self.modeler,
            input,
            &self.model_path,
            &ties,
            self.ed.doc.clone(),
        )?;
        self.job = Some(job);
        self.ed.status.info(match kind {
            JobKind::Prefill { .. } if ties.is_empty() => {
                "pre-filling (no ties: landmarks named like face points, else the bounding box)..."
                    .to_string()
            }
            JobKind::Prefill { .. } => format!("pre-filling from {} ties...", ties.len()),
            JobKind::Build => "building the imitation model...".to_string(),
        });
        Ok(())
    }

    /// Takes the modeler's result when it has finished. Returns true while it runs.
    pub fn poll_job(&mut self, ctx: &egui::Context) -> bool {
        let Some(job) = &self.job else { return false };
        let Some(result) = job.poll() else {
            ctx.request_repaint_after(std::time::Duration::from_millis(50));
            return true;
        };
        let job = self.job.take().unwrap();
        match result {
            Err(e) => self.ed.status.error(e),
            Ok((c, warnings)) => {
                let r = match job.kind {
                    JobKind::Prefill { replace_edited } => {
                        self.apply_prefill(&c, &job.from, replace_edited)
                    }
                    JobKind::Build => self.apply_build(&c, &job.from),
                };
                match r {
                    Ok(msg) if warnings.is_empty() => self.ed.status.info(msg),
                    Ok(msg) => self
                        .ed
                        .status
                        .error(format!("{msg}; {}", warnings.join("; "))),
                    Err(e) => self.ed.status.error(e),
                }
            }
        }
        false
    }

    /// Waits for the modeler (tests and scripts).
    pub fn wait_job(&mut self, ctx: &egui::Context) {
        while self.poll_job(ctx) {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
    }

    fn result_shapes(&self, c: &Character) -> Result<Vec<Vec<[f64; 2]>>, String> {
        self.slots
            .iter()
            .map(|s| {
                let sk = c
                    .sketch(*s)
                    .ok_or_else(|| format!("the modeler wrote no sketch {s}"))?;
                if sk.landmarks.len() != self.ed.doc.landmarks.len() {
                    return Err(format!(
                        "the modeler's sketch {s} has {} landmarks, not {}",
                        sk.landmarks.len(),
                        self.ed.doc.landmarks.len()
                    ));
                }
                Ok(sk.landmarks.iter().map(|p| [p[0], p[1]]).collect())
            })
            .collect()
    }

    fn apply_prefill(
        &mut self,
        c: &Character,
        from: &Doc,
        replace_edited: bool,
    ) -> Result<String, String> {
        if from.shapes[0] != self.ed.doc.shapes[0]
            || from.landmarks.len() != self.ed.doc.landmarks.len()
        {
            return Err("the mean sketch changed while pre-filling: pre-fill again".into());
        }
        let shapes = self.result_shapes(c)?;
        let take: Vec<usize> = (1..self.slots.len())
            .filter(|&k| replace_edited || !self.ed.doc.edited[k])
            .collect();
        let kept: Vec<String> = (1..self.slots.len())
            .filter(|k| !take.contains(k))
            .map(|k| self.slots[k].to_string())
            .collect();
        let imitation = c.imitation.clone();
        self.edit(|d| {
            for &k in &take {
                d.shapes[k] = shapes[k].clone();
                d.edited[k] = false;
            }
            // The modeler's imitation fits its sketches: current when every slot was taken.
            if let Some(im) = imitation.filter(|_| d.shapes == shapes) {
                d.built = Some(Built {
                    imitation: im,
                    landmarks: d.landmarks.len(),
                    shapes: d.shapes.clone(),
                });
            }
        });
        let mut msg = format!("pre-filled {} slots (undo: ctrl+z)", take.len());
        if !kept.is_empty() {
            msg += &format!(
                "; kept the edited slots {} (Pre-fill all replaces them)",
                kept.join(", ")
            );
        }
        if self.ed.doc.current_imitation().is_none() {
            msg += "; press Build for the imitation model";
        }
        Ok(msg)
    }

    fn apply_build(&mut self, c: &Character, from: &Doc) -> Result<String, String> {
        let im = c
            .imitation
            .clone()
            .ok_or("the modeler wrote no imitation model")?;
        let built = Built {
            imitation: im.clone(),
            landmarks: from.landmarks.len(),
            shapes: from.shapes.clone(),
        };
        self.edit(|d| d.built = Some(built));
        let sig: Vec<String> = im.sigma.iter().map(|s| format!("{s:.3}")).collect();
        let still: Vec<String> = im
            .sigma
            .iter()
            .enumerate()
            .filter(|(_, s)| **s == 0.0)
            .map(|(i, _)| (i + 1).to_string())
            .collect();
        let mut msg = format!(
            "built the imitation model (σ = {}); Save writes it into the character",
            sig.join(" ")
        );
        if !still.is_empty() {
            msg += &format!("; it does not move for mode {}", still.join(", "));
        }
        if self.ed.doc.current_imitation().is_none() {
            msg += "; the sketches changed meanwhile: build again";
        }
        Ok(msg)
    }

    /// The slot index of `slot`.
    pub fn slot_index(&self, slot: Slot) -> usize {
        self.slots.iter().position(|s| *s == slot).unwrap_or(0)
    }
}
