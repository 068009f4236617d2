//! A glTF 2.0 head (`.glb`, `.gltf`) as a 3D character (SPEC.md, "glTF
//! characters", "In"): the one place the Rust side reads glTF, with the `gltf`
//! crate, by the rules of the modeler's `modeler/gltf.py` (`read_morph_mesh`,
//! `resolve_slots`), so that both read a head into the same numbers.
//!
//! The file's one mesh with morph targets is the character: its primitives
//! (triangles) merged in order, placed by the first node that holds it (its world
//! transform at rest), vertices equal in the base and in every target merged
//! (exporters split them at UV seams). The base mesh is the `mean` sketch; a
//! target's shape (base + its `POSITION` displacement, sparse accessors read) is
//! the sketch of the slot it is named by in `mesh.extras.targetNames` (`+1`,
//! `-1`, … `+m`, `-m`; targets beyond the model's m are left out). Vertices are
//! kept y-up, as glTF and a 3D character file have them. The character has no
//! imitation model: the tracker makes it on load (eq. 11–12).

use std::collections::HashMap;
use std::path::Path;

use ::gltf::accessor::{DataType, Dimensions};
use ::gltf::buffer::Source;
use ::gltf::mesh::{Mode, Semantic};
use ::gltf::scene::Transform;

use crate::character::{Character, ModelRef, Sketch, Slot};
use crate::error::{Ctx, FormatError, Result, FILE_FIELD};

/// The most vertices a head may have (the modeler's `mesh3d.MAX_VERTICES`).
pub const MAX_VERTICES: usize = 5000;

/// The canvas (render viewport) of a character read from glTF.
pub const CANVAS: [f64; 2] = [640.0, 480.0];

/// Whether `path` names a glTF file (`.glb` or `.gltf`, any case).
pub fn is_gltf(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("glb") || e.eq_ignore_ascii_case("gltf"))
}

/// A mesh and its named morph targets, read from a glTF file.
#[derive(Debug, Clone, PartialEq)]
pub struct MorphMesh {
    /// The base mesh (weights 0), y-up.
    pub vertices: Vec<[f64; 3]>,
    pub faces: Vec<[usize; 3]>,
    pub target_names: Vec<String>,
    /// Each target's shape (base + displacement), one per name.
    pub targets: Vec<Vec<[f64; 3]>>,
}

/// Reads `path` and makes it a `dims = 3` character for the model `model`
/// (its `m` picks the slots; the reference is kept as given): sketches `mean`,
/// `+1`, `-1`, … `+m`, `-m`, landmarks `v0`, `v1`, …, `mesh` the triangles, no
/// strokes, canvas 640×480, no imitation. Errors name the file and what is
/// wrong: no morph targets, targets without names, a name that is not a slot,
/// a slot given twice, missing slots, a target whose vertex count differs from
/// the base's, more than [`MAX_VERTICES`] vertices, a broken accessor.
pub fn read_character(path: &Path, model: ModelRef) -> Result<Character> {
    let mm = read_morph_mesh(path)?;
    let at = path.display();
    if mm.vertices.len() > MAX_VERTICES {
        return Err(FormatError::new(
            &at,
            "meshes",
            format!("at most {MAX_VERTICES} vertices (decimate the head, shape keys and all, in the modelling tool)"),
            mm.vertices.len(),
        ));
    }
    let (plus, minus) = resolve_slots(&mm.target_names, model.m, &at.to_string())?;
    let sketch = |slot, landmarks: &Vec<[f64; 3]>| Sketch {
        slot,
        landmarks: landmarks.clone(),
        background: None,
        edited: None,
    };
    let mut sketches = vec![sketch(Slot::Mean, &mm.vertices)];
    for k in 0..model.m {
        sketches.push(sketch(Slot::Plus(k + 1), &mm.targets[plus[k]]));
        sketches.push(sketch(Slot::Minus(k + 1), &mm.targets[minus[k]]));
    }
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "head".into());
    Ok(Character {
        name,
        dims: 3,
        canvas: CANVAS,
        model,
        landmarks: (0..mm.vertices.len()).map(|i| format!("v{i}")).collect(),
        strokes: vec![],
        sketches,
        mesh: Some(mm.faces),
        imitation: None,
        correspondence: None,
    })
}

/// Which target is which slot: `(plus, minus)` with `plus[k-1]` the index of
/// slot `+k`'s target. Targets beyond `m` are left out.
pub fn resolve_slots(names: &[String], m: usize, source: &str) -> Result<(Vec<usize>, Vec<usize>)> {
    let mut slots: HashMap<Slot, usize> = HashMap::new();
    for (i, n) in names.iter().enumerate() {
        let slot = match Slot::parse(n.trim()) {
            Some(s @ (Slot::Plus(_) | Slot::Minus(_))) => s,
            _ => {
                return Err(FormatError::new(
                    source,
                    format!("mesh.extras.targetNames[{i}]"),
                    format!("a slot name (+1, -1, … +{m}, -{m})"),
                    format!("{n:?}"),
                ))
            }
        };
        let k = match slot {
            Slot::Plus(k) | Slot::Minus(k) => k,
            Slot::Mean => 0,
        };
        if k > m {
            continue;
        }
        if let Some(&j) = slots.get(&slot) {
            return Err(FormatError::new(
                source,
                format!("mesh.extras.targetNames[{i}]"),
                format!(
                    "each slot once (slot {slot} is also target {j}, {:?})",
                    names[j]
                ),
                format!("{n:?}"),
            ));
        }
        slots.insert(slot, i);
    }
    let missing: Vec<String> = Slot::all(m)
        .into_iter()
        .skip(1)
        .filter(|s| !slots.contains_key(s))
        .map(|s| s.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(FormatError::new(
            source,
            "mesh.extras.targetNames",
            format!(
                "the 2m = {} morph targets +1, -1, … +{m}, -{m} of a model with m = {m}",
                2 * m
            ),
            format!("{} missing", missing.join(", ")),
        ));
    }
    Ok((
        (1..=m).map(|k| slots[&Slot::Plus(k)]).collect(),
        (1..=m).map(|k| slots[&Slot::Minus(k)]).collect(),
    ))
}

/// The mesh with morph targets of a `.glb` or `.gltf` file (see the module
/// documentation).
pub fn read_morph_mesh(path: &Path) -> Result<MorphMesh> {
    let cx = Ctx::new(path.display());
    let bytes = std::fs::read(path).map_err(|e| FormatError::io(path, "a glTF file", &e))?;
    let g = ::gltf::Gltf::from_slice(&bytes)
        .map_err(|e| cx.err(FILE_FIELD, "a glTF 2.0 file (.glb or .gltf)", e))?;
    let bufs = buffers(&g, path)?;
    let doc = &g.document;
    let mesh = the_morphed_mesh(doc, &cx)?;
    let mi = mesh.index();
    let prims: Vec<::gltf::Primitive> = mesh.primitives().collect();
    let n_targets = prims[0].morph_targets().count();
    let names = target_names(&mesh, n_targets, &cx)?;
    let mut soup = Soup {
        verts: vec![],
        faces: vec![],
        targets: vec![vec![]; n_targets],
    };
    for (pi, prim) in prims.iter().enumerate() {
        let what = format!("meshes[{mi}].primitives[{pi}]");
        soup.add_primitive(prim, &what, &names, &bufs, &cx)?;
    }
    if let Some(node) = doc
        .nodes()
        .find(|n| n.mesh().is_some_and(|m| m.index() == mi))
    {
        soup.transform(&world_matrix(doc, node.index()));
    }
    if soup
        .verts
        .iter()
        .chain(soup.targets.iter().flatten())
        .flatten()
        .any(|x| !x.is_finite())
    {
        return Err(cx.err(
            "meshes",
            "finite vertex coordinates",
            "a NaN or an infinity",
        ));
    }
    Ok(soup.merged(names))
}

/// The file's one mesh with morph targets.
fn the_morphed_mesh<'a>(doc: &'a ::gltf::Document, cx: &Ctx) -> Result<::gltf::Mesh<'a>> {
    let mut with_targets: Vec<::gltf::Mesh> = doc
        .meshes()
        .filter(|m| m.primitives().any(|p| p.morph_targets().next().is_some()))
        .collect();
    match with_targets.len() {
        0 => Err(cx.err(
            "meshes",
            "a mesh with morph targets (primitives[].targets; export the head with its shape keys)",
            "none",
        )),
        1 => Ok(with_targets.remove(0)),
        n => {
            let names: Vec<String> = with_targets
                .iter()
                .map(|m| {
                    m.name()
                        .map_or_else(|| format!("meshes[{}]", m.index()), |n| format!("{n:?}"))
                })
                .collect();
            Err(cx.err(
                "meshes",
                "one mesh with morph targets (one head per file)",
                format!("{n} ({})", names.join(", ")),
            ))
        }
    }
}

/// The morph targets' names (Blender writes its shape keys' names to
/// `extras.targetNames`): one a target, or an error.
fn target_names(mesh: &::gltf::Mesh, n_targets: usize, cx: &Ctx) -> Result<Vec<String>> {
    let names: Option<Vec<String>> = mesh
        .extras()
        .as_ref()
        .and_then(|raw| serde_json::from_str::<serde_json::Value>(raw.get()).ok())
        .and_then(|v| {
            v.get("targetNames")?
                .as_array()?
                .iter()
                .map(|n| n.as_str().map(str::to_string))
                .collect()
        });
    match names {
        Some(n) if n.len() == n_targets => Ok(n),
        _ => Err(cx.err(
            format!("meshes[{}].extras.targetNames", mesh.index()),
            format!("the names of its {n_targets} morph targets (as Blender writes the shape keys' names: +1, -1, …)"),
            "none, or not one string per target",
        )),
    }
}

/// The mesh's primitives put together, before split vertices are merged.
struct Soup {
    verts: Vec<[f64; 3]>,
    faces: Vec<[usize; 3]>,
    /// Each target's absolute positions, vertex for vertex with `verts`.
    targets: Vec<Vec<[f64; 3]>>,
}

impl Soup {
    /// Appends one triangle primitive and its targets (`what` names it in errors).
    fn add_primitive(
        &mut self,
        prim: &::gltf::Primitive,
        what: &str,
        names: &[String],
        bufs: &[Vec<u8>],
        cx: &Ctx,
    ) -> Result<()> {
        let at = cx.path.as_str();
        if prim.mode() != Mode::Triangles {
            return Err(cx.err(
                format!("{what}.mode"),
                "triangles (4)",
                format!("{:?}", prim.mode()),
            ));
        }
        let pt: Vec<_> = prim.morph_targets().collect();
        if pt.len() != self.targets.len() {
            return Err(cx.err(
                format!("{what}.targets"),
                format!("{} morph targets, as primitives[0]", self.targets.len()),
                pt.len(),
            ));
        }
        let pos = prim
            .get(&Semantic::Positions)
            .ok_or_else(|| cx.err(format!("{what}.attributes"), "a POSITION", "none"))?;
        let field = format!("{what}.POSITION");
        let v = vec3(&accessor(&pos, bufs, at, &field)?, at, &field)?;
        let idx: Vec<i64> = match prim.indices() {
            None => (0..(v.len() - v.len() % 3) as i64).collect(),
            Some(a) => accessor(&a, bufs, at, &format!("{what}.indices"))?
                .iter()
                .map(|r| r[0] as i64)
                .collect(),
        };
        if idx.is_empty() || !idx.len().is_multiple_of(3) {
            return Err(cx.err(
                format!("{what}.indices"),
                "a whole number of triangles",
                format!("{} indices", idx.len()),
            ));
        }
        if let Some(&bad) = idx.iter().find(|&&i| i < 0 || i as usize >= v.len()) {
            return Err(cx.err(
                format!("{what}.indices"),
                format!("indices in 0..{}", v.len().saturating_sub(1)),
                bad,
            ));
        }
        for (ti, t) in pt.iter().enumerate() {
            let shape = match t.positions() {
                None => v.clone(),
                Some(a) => {
                    let f = format!("{what}.targets[{ti}] ({:?}).POSITION", names[ti]);
                    let d = vec3(&accessor(&a, bufs, at, &f)?, at, &f)?;
                    if d.len() != v.len() {
                        return Err(cx.err(
                            &f,
                            format!("{} vertices, as the base mesh", v.len()),
                            d.len(),
                        ));
                    }
                    v.iter()
                        .zip(&d)
                        .map(|(a, b)| [a[0] + b[0], a[1] + b[1], a[2] + b[2]])
                        .collect()
                }
            };
            self.targets[ti].extend(shape);
        }
        let base = self.verts.len();
        self.faces.extend(idx.chunks_exact(3).map(|c| {
            [
                base + c[0] as usize,
                base + c[1] as usize,
                base + c[2] as usize,
            ]
        }));
        self.verts.extend(v);
        Ok(())
    }

    /// Moves the base and every target by the node's world matrix.
    fn transform(&mut self, w: &Mat4) {
        let apply = |p: &mut [f64; 3]| {
            let q = *p;
            for r in 0..3 {
                p[r] = w[r][0] * q[0] + w[r][1] * q[1] + w[r][2] * q[2] + w[r][3];
            }
        };
        self.verts.iter_mut().for_each(apply);
        self.targets
            .iter_mut()
            .for_each(|t| t.iter_mut().for_each(apply));
    }

    /// Merges the vertices the exporter split (same place in the base and every
    /// target).
    fn merged(self, target_names: Vec<String>) -> MorphMesh {
        let Soup {
            verts,
            faces,
            targets,
        } = self;
        let mut first: HashMap<Vec<u64>, usize> = HashMap::new();
        let mut remap = vec![0usize; verts.len()];
        let mut keep = vec![];
        for i in 0..verts.len() {
            // `+ 0.0` makes −0 equal to 0, as numpy's comparison has them.
            let key: Vec<u64> = std::iter::once(&verts[i])
                .chain(targets.iter().map(|t| &t[i]))
                .flatten()
                .map(|x| (x + 0.0).to_bits())
                .collect();
            let next = keep.len();
            let j = *first.entry(key).or_insert(next);
            if j == next {
                keep.push(i);
            }
            remap[i] = j;
        }
        MorphMesh {
            vertices: keep.iter().map(|&i| verts[i]).collect(),
            faces: faces
                .iter()
                .map(|f| [remap[f[0]], remap[f[1]], remap[f[2]]])
                .collect(),
            target_names,
            targets: targets
                .iter()
                .map(|t| keep.iter().map(|&i| t[i]).collect())
                .collect(),
        }
    }
}

/// Every buffer's bytes: the GLB's binary chunk, a `data:` URI, or a file beside.
fn buffers(g: &::gltf::Gltf, path: &Path) -> Result<Vec<Vec<u8>>> {
    let at = path.display();
    let mut out = vec![];
    for b in g.document.buffers() {
        let field = format!("buffers[{}]", b.index());
        let data = match b.source() {
            Source::Bin => g.blob.clone().ok_or_else(|| {
                FormatError::new(&at, &field, "the binary chunk of a .glb", "no binary chunk")
            })?,
            Source::Uri(uri) if uri.starts_with("data:") => {
                let b64 = uri.split_once(',').map(|(_, d)| d).unwrap_or("");
                base64(b64).ok_or_else(|| {
                    FormatError::new(
                        &at,
                        format!("{field}.uri"),
                        "a base64 data URI",
                        "other text",
                    )
                })?
            }
            Source::Uri(uri) => {
                let f = path.parent().unwrap_or(Path::new(".")).join(uri);
                std::fs::read(&f).map_err(|e| {
                    FormatError::new(
                        &at,
                        format!("{field}.uri"),
                        format!("{uri} beside the file"),
                        e,
                    )
                })?
            }
        };
        if data.len() < b.length() {
            return Err(FormatError::new(
                &at,
                &field,
                format!("byteLength {} bytes", b.length()),
                format!("{} bytes", data.len()),
            ));
        }
        out.push(data);
    }
    Ok(out)
}

fn base64(text: &str) -> Option<Vec<u8>> {
    let val = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return None,
        } as u32)
    };
    let s: Vec<u8> = text
        .bytes()
        .filter(|c| !c.is_ascii_whitespace() && *c != b'=')
        .collect();
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    for chunk in s.chunks(4) {
        if chunk.len() == 1 {
            return None;
        }
        let mut n = 0u32;
        for (i, &c) in chunk.iter().enumerate() {
            n |= val(c)? << (18 - 6 * i);
        }
        let bytes = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&bytes[..chunk.len() - 1]);
    }
    Some(out)
}

fn width(d: Dimensions) -> usize {
    match d {
        Dimensions::Scalar => 1,
        Dimensions::Vec2 => 2,
        Dimensions::Vec3 => 3,
        Dimensions::Vec4 | Dimensions::Mat2 => 4,
        Dimensions::Mat3 => 9,
        Dimensions::Mat4 => 16,
    }
}

fn size(t: DataType) -> usize {
    match t {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    }
}

/// `count × width` elements of type `t` from a buffer view, bounds checked.
#[allow(clippy::too_many_arguments)]
fn view_array(
    view: &::gltf::buffer::View,
    offset: usize,
    count: usize,
    t: DataType,
    w: usize,
    bufs: &[Vec<u8>],
    at: &str,
    what: &str,
) -> Result<Vec<Vec<f64>>> {
    let data = &bufs[view.buffer().index()];
    let sz = size(t);
    let stride = view.stride().unwrap_or(sz * w);
    let start = view.offset() + offset;
    let need = if count > 0 {
        (count - 1) * stride + sz * w
    } else {
        0
    };
    if offset + need > view.length() || start + need > data.len() {
        return Err(FormatError::new(
            at,
            what,
            format!("{count} elements inside bufferViews[{}]", view.index()),
            "they run past its end",
        ));
    }
    let mut out = Vec::with_capacity(count);
    for i in 0..count {
        let row = (0..w)
            .map(|j| {
                let p = start + i * stride + j * sz;
                let b = &data[p..p + sz];
                match t {
                    DataType::I8 => b[0] as i8 as f64,
                    DataType::U8 => b[0] as f64,
                    DataType::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
                    DataType::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
                    DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                    DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                }
            })
            .collect();
        out.push(row);
    }
    Ok(out)
}

/// An accessor's elements (sparse accessors too; normalised integers scaled).
fn accessor(a: &::gltf::Accessor, bufs: &[Vec<u8>], at: &str, what: &str) -> Result<Vec<Vec<f64>>> {
    let w = width(a.dimensions());
    let t = a.data_type();
    let mut arr = match a.view() {
        None => vec![vec![0.0; w]; a.count()],
        Some(v) => view_array(&v, a.offset(), a.count(), t, w, bufs, at, what)?,
    };
    if let Some(s) = a.sparse() {
        let it = match s.indices().index_type() {
            ::gltf::accessor::sparse::IndexType::U8 => DataType::U8,
            ::gltf::accessor::sparse::IndexType::U16 => DataType::U16,
            ::gltf::accessor::sparse::IndexType::U32 => DataType::U32,
        };
        let idx = view_array(
            &s.indices().view(),
            s.indices().offset(),
            s.count(),
            it,
            1,
            bufs,
            at,
            what,
        )?;
        let val = view_array(
            &s.values().view(),
            s.values().offset(),
            s.count(),
            t,
            w,
            bufs,
            at,
            what,
        )?;
        for (i, v) in idx.iter().zip(val) {
            let i = i[0] as usize;
            if i >= arr.len() {
                return Err(FormatError::new(
                    at,
                    what,
                    format!("sparse indices in 0..{}", a.count().saturating_sub(1)),
                    i,
                ));
            }
            arr[i] = v;
        }
    }
    if a.normalized() {
        let d = match t {
            DataType::I8 => 127.0,
            DataType::U8 => 255.0,
            DataType::I16 => 32767.0,
            DataType::U16 => 65535.0,
            _ => 1.0,
        };
        if d != 1.0 {
            arr.iter_mut()
                .flatten()
                .for_each(|x| *x = (*x / d).max(-1.0));
        }
    }
    Ok(arr)
}

fn vec3(rows: &[Vec<f64>], at: &str, what: &str) -> Result<Vec<[f64; 3]>> {
    rows.iter()
        .map(|r| match r.as_slice() {
            [x, y, z] => Ok([*x, *y, *z]),
            _ => Err(FormatError::new(
                at,
                what,
                "VEC3",
                format!("{} components", r.len()),
            )),
        })
        .collect()
}

type Mat4 = [[f64; 4]; 4];

fn mul(a: &Mat4, b: &Mat4) -> Mat4 {
    let mut c = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            c[i][j] = (0..4).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

/// A node's own transform, row-major (`p' = M p`).
fn local(n: &::gltf::Node) -> Mat4 {
    match n.transform() {
        Transform::Matrix { matrix } => {
            let mut m = [[0.0; 4]; 4];
            for (c, col) in matrix.iter().enumerate() {
                for (r, v) in col.iter().enumerate() {
                    m[r][c] = *v as f64;
                }
            }
            m
        }
        Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => {
            let [x, y, z, w] = rotation.map(|v| v as f64);
            let r = [
                [
                    1.0 - 2.0 * (y * y + z * z),
                    2.0 * (x * y - z * w),
                    2.0 * (x * z + y * w),
                ],
                [
                    2.0 * (x * y + z * w),
                    1.0 - 2.0 * (x * x + z * z),
                    2.0 * (y * z - x * w),
                ],
                [
                    2.0 * (x * z - y * w),
                    2.0 * (y * z + x * w),
                    1.0 - 2.0 * (x * x + y * y),
                ],
            ];
            let mut m = [[0.0; 4]; 4];
            for i in 0..3 {
                for j in 0..3 {
                    m[i][j] = r[i][j] * scale[j] as f64;
                }
                m[i][3] = translation[i] as f64;
            }
            m[3][3] = 1.0;
            m
        }
    }
}

/// The world matrix of node `index`: its parents' transforms and its own.
fn world_matrix(doc: &::gltf::Document, index: usize) -> Mat4 {
    let mut parent: HashMap<usize, usize> = HashMap::new();
    for n in doc.nodes() {
        for c in n.children() {
            parent.insert(c.index(), n.index());
        }
    }
    let nodes: Vec<::gltf::Node> = doc.nodes().collect();
    let mut chain = vec![index];
    while let Some(&p) = parent.get(chain.last().unwrap_or(&index)) {
        if chain.len() > nodes.len() {
            break;
        }
        chain.push(p);
    }
    let mut m: Mat4 = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];
    for &k in chain.iter().rev() {
        m = mul(&m, &local(&nodes[k]));
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_decodes() {
        assert_eq!(base64("aGVsbG8=").unwrap(), b"hello");
        assert_eq!(base64("aGVsbG8hIQ==").unwrap(), b"hello!!");
        assert!(base64("a").is_none());
    }

    #[test]
    fn slots_resolve_like_the_modeler() {
        let n = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(
            resolve_slots(&n(&["-1", "+1", "+2", "-2"]), 1, "h.glb").unwrap(),
            (vec![1], vec![0])
        );
        let e = resolve_slots(&n(&["+1", "Smile"]), 1, "h.glb")
            .unwrap_err()
            .to_string();
        assert!(e.contains("h.glb") && e.contains("Smile"), "{e}");
        let e = resolve_slots(&n(&["+1", "+1", "-1"]), 1, "h.glb")
            .unwrap_err()
            .to_string();
        assert!(e.contains("once"), "{e}");
        let e = resolve_slots(&n(&["+1"]), 1, "h.glb")
            .unwrap_err()
            .to_string();
        assert!(e.contains("-1 missing"), "{e}");
        assert!(resolve_slots(&n(&["mean", "+1", "-1"]), 1, "h.glb").is_err());
    }
}
