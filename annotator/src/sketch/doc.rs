//! The sketch document (what one undo step restores), its autosave form and
//! the character file it becomes.

use mimic_formats::character::Correspondence;
use mimic_formats::{Character, Imitation, Scheme, Slot, Stroke};
use serde_json::{json, Value};

/// The imitation model of the last Build, and the sketches it was built from
/// (it is current while the document's sketches are still these).
#[derive(Debug, Clone, PartialEq)]
pub struct Built {
    pub imitation: Imitation,
    pub landmarks: usize,
    pub shapes: Vec<Vec<[f64; 2]>>,
}

/// What one undo step restores.
#[derive(Debug, Clone, PartialEq)]
pub struct Doc {
    pub landmarks: Vec<String>,
    pub strokes: Vec<Stroke>,
    /// Per slot (in `slots` order), one position per landmark.
    pub shapes: Vec<Vec<[f64; 2]>>,
    pub backgrounds: Vec<Option<String>>,
    /// Per slot: a person changed this slot by hand (pre-fill leaves it alone).
    pub edited: Vec<bool>,
    /// Per landmark: the face point (index in the model's scheme) it is tied to.
    pub ties: Vec<Option<usize>>,
    /// The last Build's imitation model.
    pub built: Option<Built>,
}

impl Doc {
    pub fn empty(slots: usize) -> Doc {
        Doc {
            landmarks: vec![],
            strokes: vec![],
            shapes: vec![vec![]; slots],
            backgrounds: vec![None; slots],
            edited: vec![false; slots],
            ties: vec![],
            built: None,
        }
    }

    /// The built imitation when it was built from exactly these sketches.
    pub fn current_imitation(&self) -> Option<&Imitation> {
        self.built
            .as_ref()
            .filter(|b| b.shapes == self.shapes && b.landmarks == self.landmarks.len())
            .map(|b| &b.imitation)
    }

    /// The ties as name pairs (character landmark, face point).
    pub fn tie_pairs(&self, scheme: &Scheme) -> Vec<(String, String)> {
        self.ties
            .iter()
            .enumerate()
            .filter_map(|(i, t)| {
                let p = scheme.points.get((*t)?)?;
                Some((self.landmarks[i].clone(), p.name.clone()))
            })
            .collect()
    }

    /// The first free name `l<k>`.
    pub fn fresh_name(&self) -> String {
        let mut k = self.landmarks.len();
        while self.landmarks.iter().any(|n| *n == format!("l{k}")) {
            k += 1;
        }
        format!("l{k}")
    }

    /// Appends a landmark at `p` to every sketch.
    pub fn push_landmark(&mut self, name: String, p: [f64; 2]) {
        self.landmarks.push(name);
        self.ties.push(None);
        for s in &mut self.shapes {
            s.push(p);
        }
    }

    pub fn remove_landmark(&mut self, i: usize) {
        self.landmarks.remove(i);
        self.ties.remove(i);
        for s in &mut self.shapes {
            s.remove(i);
        }
        self.strokes.retain(|s| !s.points.contains(&i));
        for s in &mut self.strokes {
            for p in &mut s.points {
                if *p > i {
                    *p -= 1;
                }
            }
        }
    }
}

fn xy(points: &[[f64; 3]]) -> Vec<[f64; 2]> {
    points.iter().map(|p| [p[0], p[1]]).collect()
}

/// The document of a character file: its sketches in `slots` order, the
/// edited flags (`Character::is_edited`), the ties (face points by name in
/// `scheme`; unknown names are reported) and a current imitation.
pub fn doc_from_character(
    c: &Character,
    slots: &[Slot],
    scheme: &Scheme,
) -> Result<(Doc, Vec<String>), String> {
    let mut doc = Doc::empty(0);
    for s in slots {
        let sk = c
            .sketch(*s)
            .ok_or_else(|| format!("character '{}' has no sketch for slot {s}", c.name))?;
        doc.shapes.push(xy(&sk.landmarks));
        doc.backgrounds.push(sk.background.clone());
        doc.edited.push(c.is_edited(*s));
    }
    doc.landmarks = c.landmarks.clone();
    doc.strokes = c.strokes.clone();
    doc.ties = vec![None; c.landmarks.len()];
    let mut unknown = vec![];
    for (l, f) in c.correspondence.iter().flat_map(|c| &c.pairs) {
        match (c.landmarks.iter().position(|n| n == l), scheme.index_of(f)) {
            (Some(i), Some(k)) => doc.ties[i] = Some(k),
            _ => unknown.push(format!("{l} → {f}")),
        }
    }
    if let Some(im) = &c.imitation {
        doc.built = Some(Built {
            imitation: im.clone(),
            landmarks: doc.landmarks.len(),
            shapes: doc.shapes.clone(),
        });
    }
    Ok((doc, unknown))
}

/// The character's sketches, ties and (current) imitation from the document;
/// `base` gives the rest (name, canvas, model reference).
pub fn write_doc_into(base: &mut Character, d: &Doc, slots: &[Slot], scheme: &Scheme) {
    base.landmarks = d.landmarks.clone();
    base.strokes = d.strokes.clone();
    base.sketches = slots
        .iter()
        .enumerate()
        .map(|(k, s)| mimic_formats::Sketch {
            slot: *s,
            landmarks: d.shapes[k].iter().map(|p| [p[0], p[1], 0.0]).collect(),
            background: d.backgrounds[k].clone(),
            edited: (*s != Slot::Mean).then_some(d.edited[k]),
        })
        .collect();
    let pairs = d.tie_pairs(scheme);
    base.correspondence = (!pairs.is_empty()).then_some(Correspondence { pairs });
    base.imitation = d.current_imitation().cloned();
}

pub fn doc_to_json(d: &Doc) -> Value {
    json!({
        "landmarks": d.landmarks,
        "strokes": d.strokes.iter().map(|s| json!({"points": s.points, "closed": s.closed, "width": s.width, "color": s.color, "fill": s.fill})).collect::<Vec<_>>(),
        "shapes": d.shapes,
        "backgrounds": d.backgrounds,
        "edited": d.edited,
        "ties": d.ties,
    })
}

/// The autosaved document (`doc_to_json`); an older autosave without
/// `edited` and `ties` reads with none. The imitation is not autosaved (Build
/// makes it again).
pub fn doc_from_json(v: &Value, slots: usize) -> Option<Doc> {
    let landmarks: Vec<String> = serde_json::from_value(v.get("landmarks")?.clone()).ok()?;
    let shapes: Vec<Vec<[f64; 2]>> = serde_json::from_value(v.get("shapes")?.clone()).ok()?;
    let backgrounds: Vec<Option<String>> =
        serde_json::from_value(v.get("backgrounds")?.clone()).ok()?;
    let l = landmarks.len();
    let edited: Vec<bool> = match v.get("edited") {
        Some(e) => serde_json::from_value(e.clone()).ok()?,
        None => vec![false; slots],
    };
    let ties: Vec<Option<usize>> = match v.get("ties") {
        Some(t) => serde_json::from_value(t.clone()).ok()?,
        None => vec![None; l],
    };
    if shapes.len() != slots
        || backgrounds.len() != slots
        || edited.len() != slots
        || ties.len() != l
        || shapes.iter().any(|s| s.len() != l)
    {
        return None;
    }
    let mut strokes = Vec::new();
    for s in v.get("strokes")?.as_array()? {
        let points: Vec<usize> = serde_json::from_value(s.get("points")?.clone()).ok()?;
        if points.iter().any(|&i| i >= l) {
            return None;
        }
        strokes.push(Stroke {
            points,
            closed: s.get("closed")?.as_bool()?,
            width: s.get("width")?.as_f64()?,
            color: s.get("color")?.as_str()?.to_string(),
            fill: s.get("fill").and_then(Value::as_str).map(String::from),
        });
    }
    Some(Doc {
        landmarks,
        strokes,
        shapes,
        backgrounds,
        edited,
        ties,
        built: None,
    })
}
