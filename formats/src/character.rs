//! A drawn (2D) or meshed (3D) character and its imitation model (SPEC.md,
//! "character"; the paper's section 3.3).

use std::collections::HashSet;
use std::fmt;
use std::path::Path;

use serde_json::{json, Map, Value};

use crate::atomic::write_checked;
use crate::error::{idx, join, read_with, Ctx, Result};
use crate::json::{self, describe, num, nums, J};

/// Tolerance of the unit-norm check of imitation modes.
pub const TOLERANCE: f64 = 1e-6;

/// Which expression a sketch shows: `e = 0`, or `e_k = ±3σ_k` (k is 1-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Slot {
    Mean,
    Plus(usize),
    Minus(usize),
}

impl Slot {
    /// Parses `mean`, `+k`, `-k` (k ≥ 1, no leading zeros or spaces).
    pub fn parse(s: &str) -> Option<Slot> {
        if s == "mean" {
            return Some(Slot::Mean);
        }
        let (sign, rest) = s.split_at_checked(1)?;
        let k: usize = rest.parse().ok()?;
        if k == 0 || k.to_string() != rest {
            return None;
        }
        match sign {
            "+" => Some(Slot::Plus(k)),
            "-" => Some(Slot::Minus(k)),
            _ => None,
        }
    }

    /// The 2m+1 slots of a model with m modes: mean, +1, -1, …, +m, -m.
    pub fn all(m: usize) -> Vec<Slot> {
        let mut v = vec![Slot::Mean];
        for k in 1..=m {
            v.push(Slot::Plus(k));
            v.push(Slot::Minus(k));
        }
        v
    }
}

impl fmt::Display for Slot {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Slot::Mean => write!(f, "mean"),
            Slot::Plus(k) => write!(f, "+{k}"),
            Slot::Minus(k) => write!(f, "-{k}"),
        }
    }
}

/// The expression model a character was drawn against.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelRef {
    /// Relative to the character file's folder, or absolute.
    pub path: String,
    pub m: usize,
    pub scheme: String,
    /// `λ_1 … λ_m`, to check the pairing with the model.
    pub eigenvalues: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Stroke {
    /// Landmark indices, ≥ 2.
    pub points: Vec<usize>,
    pub closed: bool,
    /// Character pixels, > 0.
    pub width: f64,
    /// `#rrggbb` or `#rrggbbaa`.
    pub color: String,
    pub fill: Option<String>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Sketch {
    pub slot: Slot,
    /// l landmarks; `z` is 0 and not written when `dims` is 2.
    pub landmarks: Vec<[f64; 3]>,
    /// An image to show under the sketch, relative path.
    pub background: Option<String>,
    /// `Some(true)`: a person changed this slot by hand; `Some(false)`: a tool
    /// filled it (`modeler prefill`). `None` (files from before the flag):
    /// see [`Character::is_edited`]. Not written when `None`.
    pub edited: Option<bool>,
}

/// Ties of character landmarks to face points, kept in the character
/// (SPEC.md, "character", `correspondence`; the same pairs as a
/// correspondence file).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Correspondence {
    /// `(character landmark name, face point name)`, each landmark at most once.
    pub pairs: Vec<(String, String)>,
}

/// The imitation model derived from the sketches (eq. 11–12).
#[derive(Debug, Clone, PartialEq)]
pub struct Imitation {
    /// `ū = x⁰`, l landmarks.
    pub mean: Vec<[f64; 3]>,
    /// `ũ_i`, m × l, unit norm.
    pub modes: Vec<Vec<[f64; 3]>>,
    /// `σ_i ≥ 0`.
    pub sigma: Vec<f64>,
    /// Asymmetric model: modes and sigmas used for `e_i < 0`.
    pub modes_negative: Option<Vec<Vec<[f64; 3]>>>,
    pub sigma_negative: Option<Vec<f64>>,
}

/// A character (SPEC.md, "character").
#[derive(Debug, Clone, PartialEq)]
pub struct Character {
    pub name: String,
    /// 2 (line sketch) or 3 (mesh).
    pub dims: u8,
    pub canvas: [f64; 2],
    pub model: ModelRef,
    pub landmarks: Vec<String>,
    pub strokes: Vec<Stroke>,
    pub sketches: Vec<Sketch>,
    /// Triangles over landmark indices; required when `dims` is 3.
    pub mesh: Option<Vec<[usize; 3]>>,
    pub imitation: Option<Imitation>,
    /// Landmark-to-face-point ties for pre-filling; not written when `None`.
    pub correspondence: Option<Correspondence>,
}

/// A ± sketch without an `edited` flag counts as edited when some coordinate
/// differs from the mean sketch's by more than this (character units): GUIs
/// hold positions in f32, so an untouched copy of the mean can be off by far
/// less than this, while no hand edit is that small.
pub const EDIT_TOLERANCE: f64 = 1e-3;

fn is_color(s: &str) -> bool {
    let Some(h) = s.strip_prefix('#') else {
        return false;
    };
    (h.len() == 6 || h.len() == 8) && h.bytes().all(|b| b.is_ascii_hexdigit())
}

impl Character {
    /// The sketch of a slot.
    pub fn sketch(&self, slot: Slot) -> Option<&Sketch> {
        self.sketches.iter().find(|s| s.slot == slot)
    }

    /// Whether a person changed this slot by hand: its `edited` flag, or
    /// without one (files from before the flag) whether a ± slot differs from
    /// the mean sketch by more than [`EDIT_TOLERANCE`]. The mean, which is
    /// always drawn and never pre-filled, counts only by its flag. A slot the
    /// character lacks is not edited.
    pub fn is_edited(&self, slot: Slot) -> bool {
        let Some(s) = self.sketch(slot) else {
            return false;
        };
        if let Some(e) = s.edited {
            return e;
        }
        match (slot, self.sketch(Slot::Mean)) {
            (Slot::Mean, _) | (_, None) => false,
            (_, Some(mean)) => {
                s.landmarks.len() != mean.landmarks.len()
                    || s.landmarks
                        .iter()
                        .zip(&mean.landmarks)
                        .any(|(p, q)| p.iter().zip(q).any(|(a, b)| (a - b).abs() > EDIT_TOLERANCE))
            }
        }
    }

    pub fn read(path: impl AsRef<Path>) -> Result<Character> {
        read_with(path.as_ref(), Character::from_bytes)
    }

    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Character> {
        let ctx = Ctx::new(name);
        let j = J::new(&ctx);
        let v = json::parse(&ctx, bytes)?;
        let o = j.obj(&v, "")?;
        j.header(o, "mimic.character")?;
        let cname = j.str(j.get(o, "", "name")?, "name")?.to_string();
        let dv = j.get(o, "", "dims")?;
        let dims = match j.i64(dv, "dims")? {
            2 => 2u8,
            3 => 3u8,
            _ => return Err(j.err("dims", "2 or 3", describe(dv))),
        };
        let canvas = read_canvas(&j, o)?;
        let model = read_model_ref(&j, o)?;
        let landmarks = read_landmarks(&j, o)?;
        let r = Reader {
            j: &j,
            l: landmarks.len(),
            d: dims as usize,
            m: model.m,
        };
        let strokes = j
            .arr(j.get(o, "", "strokes")?, "strokes")?
            .iter()
            .enumerate()
            .map(|(i, s)| r.stroke(s, &idx("strokes", i)))
            .collect::<Result<Vec<_>>>()?;
        let sketches = r.sketches(j.get(o, "", "sketches")?)?;
        let mesh = r.mesh(j.opt(o, "mesh"))?;
        let imitation = match j.opt(o, "imitation") {
            None => None,
            Some(iv) => Some(r.imitation(iv)?),
        };
        let correspondence = match j.opt(o, "correspondence") {
            None => None,
            Some(cv) => Some(read_correspondence(&j, cv, &landmarks)?),
        };
        Ok(Character {
            name: cname,
            dims,
            canvas,
            model,
            landmarks,
            strokes,
            sketches,
            mesh,
            imitation,
            correspondence,
        })
    }

    pub fn to_value(&self) -> Value {
        let d = if self.dims == 3 { 3 } else { 2 };
        let pt = |p: &[f64; 3]| Value::Array(p[..d].iter().map(|&x| num(x)).collect());
        let shape = |v: &[[f64; 3]]| Value::Array(v.iter().map(pt).collect());
        let modes = |v: &[Vec<[f64; 3]>]| Value::Array(v.iter().map(|s| shape(s)).collect());
        let strokes: Vec<Value> = self
            .strokes
            .iter()
            .map(|s| {
                json!({"points": s.points, "closed": s.closed, "width": num(s.width),
                            "color": s.color, "fill": s.fill})
            })
            .collect();
        let sketches: Vec<Value> = self
            .sketches
            .iter()
            .map(|s| {
                let mut v = json!({"slot": s.slot.to_string(), "landmarks": shape(&s.landmarks),
                            "background": s.background});
                if let (Some(e), Some(o)) = (s.edited, v.as_object_mut()) {
                    o.insert("edited".into(), json!(e));
                }
                v
            })
            .collect();
        let mut o = Map::new();
        o.insert("format".into(), json!("mimic.character"));
        o.insert("version".into(), json!(1));
        o.insert("name".into(), json!(self.name));
        o.insert("dims".into(), json!(self.dims));
        o.insert(
            "canvas".into(),
            json!({"width": num(self.canvas[0]), "height": num(self.canvas[1])}),
        );
        o.insert(
            "model".into(),
            json!({"path": self.model.path, "m": self.model.m, "scheme": self.model.scheme,
                   "eigenvalues": nums(&self.model.eigenvalues)}),
        );
        o.insert("landmarks".into(), json!(self.landmarks));
        o.insert("strokes".into(), Value::Array(strokes));
        o.insert("sketches".into(), Value::Array(sketches));
        o.insert(
            "mesh".into(),
            match &self.mesh {
                Some(f) => json!({"faces": f}),
                None => Value::Null,
            },
        );
        o.insert(
            "imitation".into(),
            match &self.imitation {
                None => Value::Null,
                Some(im) => {
                    let mut io = Map::new();
                    io.insert("mean".into(), shape(&im.mean));
                    io.insert("modes".into(), modes(&im.modes));
                    io.insert("sigma".into(), nums(&im.sigma));
                    // Written separately, so that a half-given asymmetric model
                    // fails the read-back check instead of being dropped.
                    if let Some(mn) = &im.modes_negative {
                        io.insert("modes_negative".into(), modes(mn));
                    }
                    if let Some(sn) = &im.sigma_negative {
                        io.insert("sigma_negative".into(), nums(sn));
                    }
                    Value::Object(io)
                }
            },
        );
        if let Some(c) = &self.correspondence {
            let pairs: Vec<Value> = c.pairs.iter().map(|(a, b)| json!([a, b])).collect();
            o.insert("correspondence".into(), json!({ "pairs": pairs }));
        }
        Value::Object(o)
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        json::to_bytes(&self.to_value())
    }

    /// Writes atomically, after checking that the bytes read back.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        write_checked(
            path.as_ref(),
            |_| Ok(self.to_bytes()),
            Character::from_bytes,
        )
    }
}

/// Modes have unit norm, except that a mode whose sigma is 0 (the `+` and `-`
/// sketches coincide) may be all zeros.
fn check_unit(j: &J<'_>, modes: &[Vec<[f64; 3]>], sigma: &[f64], field: &str) -> Result<()> {
    for (i, md) in modes.iter().enumerate() {
        let norm = md
            .iter()
            .flat_map(|p| p.iter())
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt();
        let zero_ok = sigma.get(i).copied() == Some(0.0) && norm == 0.0;
        if !zero_ok && (norm - 1.0).abs() > TOLERANCE {
            return Err(j.err(&idx(field, i), "unit norm", format!("norm {norm}")));
        }
    }
    Ok(())
}

/// `canvas`: width and height > 0.
fn read_canvas(j: &J<'_>, o: &Map<String, Value>) -> Result<[f64; 2]> {
    let co = j.obj(j.get(o, "", "canvas")?, "canvas")?;
    let mut canvas = [0.0; 2];
    for (k, key) in ["width", "height"].into_iter().enumerate() {
        let f = join("canvas", key);
        let x = j.f64(j.get(co, "canvas", key)?, &f)?;
        if x <= 0.0 {
            return Err(j.err(&f, "a number > 0", x));
        }
        canvas[k] = x;
    }
    Ok(canvas)
}

/// `model`: path, m, scheme and m eigenvalues > 0.
fn read_model_ref(j: &J<'_>, o: &Map<String, Value>) -> Result<ModelRef> {
    let mo = j.obj(j.get(o, "", "model")?, "model")?;
    let path = j
        .str(j.get(mo, "model", "path")?, "model.path")?
        .to_string();
    let m = j.usize(j.get(mo, "model", "m")?, "model.m")?;
    let scheme = j
        .str(j.get(mo, "model", "scheme")?, "model.scheme")?
        .to_string();
    let eigenvalues = j.f64s(
        j.get(mo, "model", "eigenvalues")?,
        "model.eigenvalues",
        Some(m),
    )?;
    if let Some(i) = eigenvalues.iter().position(|&x| x <= 0.0) {
        return Err(j.err(
            &idx("model.eigenvalues", i),
            "an eigenvalue > 0",
            eigenvalues[i],
        ));
    }
    Ok(ModelRef {
        path,
        m,
        scheme,
        eigenvalues,
    })
}

/// `landmarks`: at least one, unique names.
fn read_landmarks(j: &J<'_>, o: &Map<String, Value>) -> Result<Vec<String>> {
    let la = j.arr(j.get(o, "", "landmarks")?, "landmarks")?;
    if la.is_empty() {
        return Err(j.err("landmarks", "at least one landmark", "an empty list"));
    }
    let mut landmarks = Vec::with_capacity(la.len());
    let mut seen = HashSet::new();
    for (i, x) in la.iter().enumerate() {
        let s = j.str(x, &idx("landmarks", i))?.to_string();
        if !seen.insert(s.clone()) {
            return Err(j.err(&idx("landmarks", i), "a unique landmark name", describe(x)));
        }
        landmarks.push(s);
    }
    Ok(landmarks)
}

/// `correspondence`: `{"pairs": [[character_landmark, face_point], …]}`, each
/// of the character's landmarks at most once. The face point is not checked
/// here: its scheme comes with the model, which the user of the ties reads.
fn read_correspondence(j: &J<'_>, v: &Value, landmarks: &[String]) -> Result<Correspondence> {
    let f = "correspondence";
    let co = j.obj(v, f)?;
    let fp = join(f, "pairs");
    let pa = j.arr(j.get(co, f, "pairs")?, &fp)?;
    let mut seen = HashSet::new();
    let mut pairs = Vec::with_capacity(pa.len());
    for (i, p) in pa.iter().enumerate() {
        let fi = idx(&fp, i);
        let a = p
            .as_array()
            .filter(|a| a.len() == 2)
            .ok_or_else(|| j.err(&fi, "a pair [character_landmark, face_point]", describe(p)))?;
        let (fc, ff) = (idx(&fi, 0), idx(&fi, 1));
        let c = j.str(&a[0], &fc)?;
        if !landmarks.iter().any(|l| l == c) {
            return Err(j.err(&fc, "one of the character's landmarks", describe(&a[0])));
        }
        if !seen.insert(c) {
            return Err(j.err(&fc, "each landmark once", format!("\"{c}\" again")));
        }
        let face = j.str(&a[1], &ff)?;
        if face.is_empty() {
            return Err(j.err(&ff, "a face point name", "an empty string"));
        }
        pairs.push((c.to_string(), face.to_string()));
    }
    Ok(Correspondence { pairs })
}

/// The parts of a character that depend on its size: l landmarks of d
/// coordinates, m modes.
struct Reader<'a, 'c> {
    j: &'a J<'c>,
    l: usize,
    d: usize,
    m: usize,
}

impl Reader<'_, '_> {
    fn landmark_index(&self, x: &Value, f: &str) -> Result<usize> {
        let v = self.j.i64(x, f)?;
        if v < 0 || v as usize >= self.l {
            return Err(self
                .j
                .err(f, format!("a landmark index in 0..{}", self.l - 1), v));
        }
        Ok(v as usize)
    }

    /// l points of d coordinates.
    fn coords(&self, v: &Value, f: &str) -> Result<Vec<[f64; 3]>> {
        let j = self.j;
        let a = j.arr_n(v, f, self.l)?;
        let mut out = Vec::with_capacity(self.l);
        for (i, p) in a.iter().enumerate() {
            let fi = idx(f, i);
            let c = j.arr_n(p, &fi, self.d)?;
            let mut q = [0.0; 3];
            for (k, x) in c.iter().enumerate() {
                q[k] = j.f64(x, &idx(&fi, k))?;
            }
            out.push(q);
        }
        Ok(out)
    }

    fn color(&self, v: &Value, f: &str, expected: &str) -> Result<String> {
        let s = self.j.str(v, f)?;
        if !is_color(s) {
            return Err(self.j.err(f, expected, describe(v)));
        }
        Ok(s.to_string())
    }

    fn stroke(&self, s: &Value, f: &str) -> Result<Stroke> {
        let j = self.j;
        let so = j.obj(s, f)?;
        let fp = join(f, "points");
        let pa = j.arr(j.get(so, f, "points")?, &fp)?;
        if pa.len() < 2 {
            return Err(j.err(&fp, "at least 2 landmark indices", pa.len()));
        }
        let points = pa
            .iter()
            .enumerate()
            .map(|(k, x)| self.landmark_index(x, &idx(&fp, k)))
            .collect::<Result<Vec<_>>>()?;
        let closed = j.bool(j.get(so, f, "closed")?, &join(f, "closed"))?;
        let fw = join(f, "width");
        let width = j.f64(j.get(so, f, "width")?, &fw)?;
        if width <= 0.0 {
            return Err(j.err(&fw, "a width > 0", width));
        }
        let color = self.color(
            j.get(so, f, "color")?,
            &join(f, "color"),
            "a colour \"#rrggbb\" or \"#rrggbbaa\"",
        )?;
        let fill = match j.opt(so, "fill") {
            None => None,
            Some(fv) => Some(self.color(
                fv,
                &join(f, "fill"),
                "a colour \"#rrggbb\" or \"#rrggbbaa\", or null",
            )?),
        };
        Ok(Stroke {
            points,
            closed,
            width,
            color,
            fill,
        })
    }

    /// `sketches`: exactly 2m+1, each slot once.
    fn sketches(&self, sv: &Value) -> Result<Vec<Sketch>> {
        let (j, m) = (self.j, self.m);
        let sa = j.arr(sv, "sketches")?;
        if sa.len() != 2 * m + 1 {
            return Err(j.err(
                "sketches",
                format!("2m+1 = {} sketches (m = {m})", 2 * m + 1),
                describe(sv),
            ));
        }
        let mut sketches = Vec::with_capacity(sa.len());
        let mut slots = HashSet::new();
        for (i, s) in sa.iter().enumerate() {
            let sk = self.sketch(s, &idx("sketches", i))?;
            if !slots.insert(sk.slot) {
                return Err(j.err(
                    &join(&idx("sketches", i), "slot"),
                    "each slot once",
                    format!("\"{}\" again", sk.slot),
                ));
            }
            sketches.push(sk);
        }
        Ok(sketches)
    }

    fn sketch(&self, s: &Value, f: &str) -> Result<Sketch> {
        let (j, m) = (self.j, self.m);
        let so = j.obj(s, f)?;
        let fs = join(f, "slot");
        let slv = j.get(so, f, "slot")?;
        let slot = Slot::parse(j.str(slv, &fs)?)
            .filter(|s| match s {
                Slot::Mean => true,
                Slot::Plus(k) | Slot::Minus(k) => *k <= m,
            })
            .ok_or_else(|| {
                j.err(
                    &fs,
                    format!("\"mean\", \"+k\" or \"-k\" with k in 1..{m}"),
                    describe(slv),
                )
            })?;
        let landmarks = self.coords(j.get(so, f, "landmarks")?, &join(f, "landmarks"))?;
        let background = match j.opt(so, "background") {
            Some(b) => Some(j.str(b, &join(f, "background"))?.to_string()),
            None => None,
        };
        let edited = match j.opt(so, "edited") {
            Some(e) => Some(j.bool(e, &join(f, "edited"))?),
            None => None,
        };
        Ok(Sketch {
            slot,
            landmarks,
            background,
            edited,
        })
    }

    /// `mesh`: triangles over landmark indices, required (and not empty) in 3D.
    fn mesh(&self, mv: Option<&Value>) -> Result<Option<Vec<[usize; 3]>>> {
        let j = self.j;
        let three = self.d == 3;
        let Some(mv) = mv else {
            if three {
                return Err(j.err(
                    "mesh",
                    "a mesh {\"faces\": [[i, j, k], …]} (dims is 3)",
                    "null",
                ));
            }
            return Ok(None);
        };
        let mo = j.obj(mv, "mesh")?;
        let fa = j.arr(j.get(mo, "mesh", "faces")?, "mesh.faces")?;
        let mut faces = Vec::with_capacity(fa.len());
        for (i, t) in fa.iter().enumerate() {
            let f = idx("mesh.faces", i);
            let a = j.arr_n(t, &f, 3)?;
            faces.push([
                self.landmark_index(&a[0], &idx(&f, 0))?,
                self.landmark_index(&a[1], &idx(&f, 1))?,
                self.landmark_index(&a[2], &idx(&f, 2))?,
            ]);
        }
        if three && faces.is_empty() {
            return Err(j.err(
                "mesh.faces",
                "at least one triangle (dims is 3)",
                "an empty list",
            ));
        }
        Ok(Some(faces))
    }

    /// m modes of l points under `imitation.<key>`.
    fn modes(&self, io: &Map<String, Value>, key: &str) -> Result<Vec<Vec<[f64; 3]>>> {
        let f = join("imitation", key);
        let a = self
            .j
            .arr_n(self.j.get(io, "imitation", key)?, &f, self.m)?;
        a.iter()
            .enumerate()
            .map(|(i, x)| self.coords(x, &idx(&f, i)))
            .collect()
    }

    /// m sigmas ≥ 0 under `imitation.<key>`.
    fn sigma(&self, io: &Map<String, Value>, key: &str) -> Result<Vec<f64>> {
        let f = join("imitation", key);
        let s = self
            .j
            .f64s(self.j.get(io, "imitation", key)?, &f, Some(self.m))?;
        if let Some(i) = s.iter().position(|&x| x < 0.0) {
            return Err(self.j.err(&idx(&f, i), "a sigma ≥ 0", s[i]));
        }
        Ok(s)
    }

    fn imitation(&self, iv: &Value) -> Result<Imitation> {
        let j = self.j;
        let io = j.obj(iv, "imitation")?;
        let mean = self.coords(j.get(io, "imitation", "mean")?, "imitation.mean")?;
        let modes = self.modes(io, "modes")?;
        let sigma = self.sigma(io, "sigma")?;
        check_unit(j, &modes, &sigma, "imitation.modes")?;
        let (modes_negative, sigma_negative) = match (
            j.opt(io, "modes_negative").is_some(),
            j.opt(io, "sigma_negative").is_some(),
        ) {
            (false, false) => (None, None),
            (true, true) => {
                let mn = self.modes(io, "modes_negative")?;
                let sn = self.sigma(io, "sigma_negative")?;
                check_unit(j, &mn, &sn, "imitation.modes_negative")?;
                (Some(mn), Some(sn))
            }
            (true, false) => {
                return Err(j.err(
                    "imitation.sigma_negative",
                    "a list (modes_negative is given)",
                    "nothing (missing)",
                ))
            }
            (false, true) => {
                return Err(j.err(
                    "imitation.modes_negative",
                    "a list (sigma_negative is given)",
                    "nothing (missing)",
                ))
            }
        };
        Ok(Imitation {
            mean,
            modes,
            sigma,
            modes_negative,
            sigma_negative,
        })
    }
}
