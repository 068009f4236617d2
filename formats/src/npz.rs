//! A small, defensive NPY/NPZ codec for the NPZ formats (SPEC.md, "enrollment",
//! "expression model", "landmark map").
//!
//! Why not read through `npyz`: its header parser is a general Python-literal
//! parser and its readers trust the declared shape when allocating; files here
//! are untrusted input, and every size must be checked before anything is
//! allocated. This codec parses only what numpy writes (`descr` as a simple type
//! string, `fortran_order`, `shape`), bounds every size by the bytes actually
//! present, and writes NPY 1.0 exactly as `np.save` does, inside a stored
//! (uncompressed) zip like `np.savez`. Deflated archives (`np.savez_compressed`)
//! are read as well.

use std::collections::BTreeMap;
use std::io::{Cursor, Read, Write};
use std::panic::{catch_unwind, AssertUnwindSafe};

use num_complex::{Complex32, Complex64};

use crate::error::{Ctx, FormatError, Result, FILE_FIELD};

/// No single array may be larger than this (an enrollment of thousands of views
/// is far smaller); it bounds decompression of hostile archives.
const MAX_ARRAY_BYTES: u64 = 1 << 31;

/// The element type of an array, as far as these formats care.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Data {
    Float(Vec<f64>),
    Int(Vec<i64>),
    Complex(Vec<Complex64>),
    Str(Vec<String>),
    Bool(Vec<bool>),
}

/// One array: its shape (C order), its data, and the dtype string it had.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Array {
    pub shape: Vec<usize>,
    pub data: Data,
    pub descr: String,
}

impl Array {
    pub fn shape_str(&self) -> String {
        shape_str(&self.shape)
    }
}

/// `(3, 2)`, `(5,)`, `()` as numpy prints shapes.
pub(crate) fn shape_str(shape: &[usize]) -> String {
    match shape {
        [] => "()".into(),
        [a] => format!("({a},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The arrays of an NPZ archive, by name.
pub(crate) struct Npz {
    pub arrays: BTreeMap<String, Array>,
}

fn zip_err(ctx: &Ctx, e: impl std::fmt::Display) -> FormatError {
    ctx.err(FILE_FIELD, "a valid NPZ (zip) archive", e)
}

/// Opens an NPZ archive from its bytes. Every `*.npy` member is decoded; a
/// member that is not valid NPY is an error naming it.
pub(crate) fn read_npz(ctx: &Ctx, bytes: &[u8]) -> Result<Npz> {
    // The zip crate is not hardened against every malformed archive (it may
    // overflow or index out of bounds); a panic inside it is turned into an
    // error so that no reader ever panics on bad input.
    let entries = catch_unwind(AssertUnwindSafe(|| read_zip_entries(ctx, bytes)))
        .unwrap_or_else(|_| Err(zip_err(ctx, "an archive the zip decoder cannot parse")))?;
    let mut arrays = BTreeMap::new();
    for (name, data) in entries {
        let arr = parse_npy(&data).map_err(|e| ctx.err(&name, "a valid .npy array", e))?;
        arrays.insert(name, arr);
    }
    Ok(Npz { arrays })
}

fn read_zip_entries(ctx: &Ctx, bytes: &[u8]) -> Result<Vec<(String, Vec<u8>)>> {
    let mut zip = zip::ZipArchive::new(Cursor::new(bytes)).map_err(|e| zip_err(ctx, e))?;
    let mut out = Vec::new();
    for i in 0..zip.len() {
        let mut f = zip.by_index(i).map_err(|e| zip_err(ctx, e))?;
        if f.is_dir() {
            continue;
        }
        let fname = f.name().to_string();
        let Some(name) = fname.strip_suffix(".npy") else {
            continue;
        };
        let name = name.to_string();
        let declared = f.size();
        if declared > MAX_ARRAY_BYTES {
            return Err(ctx.err(&name, format!("at most {MAX_ARRAY_BYTES} bytes"), declared));
        }
        let mut data = Vec::with_capacity(declared.min(bytes.len() as u64 * 4) as usize);
        (&mut f)
            .take(MAX_ARRAY_BYTES + 1)
            .read_to_end(&mut data)
            .map_err(|e| ctx.err(&name, "a complete, uncorrupted zip member", e))?;
        if data.len() as u64 > MAX_ARRAY_BYTES {
            return Err(ctx.err(&name, format!("at most {MAX_ARRAY_BYTES} bytes"), "more"));
        }
        out.push((name, data));
    }
    Ok(out)
}

/// Element kinds of a dtype string.
#[derive(Debug, Clone, Copy)]
enum Kind {
    Float,
    Int { signed: bool },
    Complex,
    Unicode,
    Bool,
}

struct Descr {
    kind: Kind,
    big_endian: bool,
    size: usize, // bytes per element
}

fn parse_descr(d: &str) -> std::result::Result<Descr, String> {
    let bad = || format!("unsupported dtype '{d}'");
    let mut chars = d.chars();
    let (big_endian, rest) = match chars.next() {
        Some('<') | Some('|') | Some('=') => (false, chars.as_str()),
        Some('>') => (true, chars.as_str()),
        _ => return Err(bad()),
    };
    let mut rc = rest.chars();
    let code = rc.next().ok_or_else(bad)?;
    let num: usize = rc.as_str().parse().map_err(|_| bad())?;
    let (kind, size) = match (code, num) {
        ('f', 4 | 8) => (Kind::Float, num),
        ('i', 1 | 2 | 4 | 8) => (Kind::Int { signed: true }, num),
        ('u', 1 | 2 | 4 | 8) => (Kind::Int { signed: false }, num),
        ('c', 8 | 16) => (Kind::Complex, num),
        ('b', 1) => (Kind::Bool, 1),
        ('U', n) if n <= 1 << 20 => (Kind::Unicode, n.checked_mul(4).ok_or_else(bad)?),
        _ => return Err(bad()),
    };
    Ok(Descr {
        kind,
        big_endian,
        size,
    })
}

/// Minimal parser for the header dict numpy writes:
/// `{'descr': '<f8', 'fortran_order': False, 'shape': (3, 2), }`.
fn parse_header(h: &str) -> std::result::Result<(String, bool, Vec<usize>), String> {
    let s = h.trim();
    let inner = s
        .strip_prefix('{')
        .and_then(|s| s.strip_suffix('}'))
        .ok_or("header is not a dict")?;
    let mut descr = None;
    let mut fortran = None;
    let mut shape = None;
    let mut rest = inner.trim_start();
    while !rest.is_empty() {
        let (key, r) = quoted(rest).ok_or("expected a quoted key")?;
        let r = r
            .trim_start()
            .strip_prefix(':')
            .ok_or("expected ':'")?
            .trim_start();
        let r = match key {
            "descr" => {
                let (v, r) = quoted(r).ok_or("descr must be a simple type string")?;
                descr = Some(v.to_string());
                r
            }
            "fortran_order" => {
                if let Some(r) = r.strip_prefix("True") {
                    fortran = Some(true);
                    r
                } else if let Some(r) = r.strip_prefix("False") {
                    fortran = Some(false);
                    r
                } else {
                    return Err("fortran_order must be True or False".into());
                }
            }
            "shape" => {
                let r = r.strip_prefix('(').ok_or("shape must be a tuple")?;
                let end = r.find(')').ok_or("shape tuple not closed")?;
                let mut dims = Vec::new();
                for part in r[..end].split(',') {
                    let p = part.trim();
                    if p.is_empty() {
                        continue;
                    }
                    let p = p.strip_suffix('L').unwrap_or(p);
                    dims.push(
                        p.parse::<usize>()
                            .map_err(|_| format!("bad dimension '{p}'"))?,
                    );
                }
                shape = Some(dims);
                &r[end + 1..]
            }
            _ => return Err(format!("unexpected key '{key}'")),
        };
        let r = r.trim_start();
        rest = match r.strip_prefix(',') {
            Some(r) => r.trim_start(),
            None if r.is_empty() => r,
            None => return Err("expected ','".into()),
        };
    }
    Ok((
        descr.ok_or("no 'descr'")?,
        fortran.ok_or("no 'fortran_order'")?,
        shape.ok_or("no 'shape'")?,
    ))
}

/// `'abc'rest` → (`abc`, `rest`), also with double quotes.
fn quoted(s: &str) -> Option<(&str, &str)> {
    let q = s.chars().next()?;
    if q != '\'' && q != '"' {
        return None;
    }
    let body = &s[1..];
    let end = body.find(q)?;
    Some((&body[..end], &body[end + 1..]))
}

/// Decodes one `.npy` file.
pub(crate) fn parse_npy(b: &[u8]) -> std::result::Result<Array, String> {
    if b.len() < 10 || &b[..6] != b"\x93NUMPY" {
        return Err("no NPY magic (truncated or not an .npy)".into());
    }
    let major = b[6];
    let (hlen, start): (usize, usize) = match major {
        1 => (u16::from_le_bytes([b[8], b[9]]) as usize, 10),
        2 | 3 => {
            if b.len() < 12 {
                return Err("truncated header".into());
            }
            (u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize, 12)
        }
        v => return Err(format!("unsupported NPY version {v}")),
    };
    let hend = start.checked_add(hlen).ok_or("bad header length")?;
    let hbytes = b.get(start..hend).ok_or("truncated header")?;
    let header: String = if major == 3 {
        std::str::from_utf8(hbytes)
            .map_err(|_| "header is not UTF-8")?
            .to_string()
    } else {
        hbytes.iter().map(|&c| c as char).collect()
    };
    let (descr_s, fortran, shape) = parse_header(&header)?;
    let descr = parse_descr(&descr_s)?;
    let count = shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or("shape too large")?;
    let nbytes = count.checked_mul(descr.size).ok_or("shape too large")?;
    let body = &b[hend..];
    if body.len() != nbytes {
        return Err(format!(
            "{} data bytes for shape {} of {}, found {}",
            nbytes,
            shape_str(&shape),
            descr_s,
            body.len()
        ));
    }
    let mut data = decode(&descr, body, count)?;
    if fortran && shape.len() > 1 {
        data = fortran_to_c(data, &shape);
    }
    Ok(Array {
        shape,
        data,
        descr: descr_s,
    })
}

fn chunk<const N: usize>(c: &[u8], big: bool) -> [u8; N] {
    let mut a = [0u8; N];
    a.copy_from_slice(&c[..N]);
    if big {
        a.reverse();
    }
    a
}

fn decode(d: &Descr, body: &[u8], count: usize) -> std::result::Result<Data, String> {
    let big = d.big_endian;
    let it = body.chunks_exact(d.size.max(1));
    Ok(match d.kind {
        Kind::Float => Data::Float(
            it.map(|c| match d.size {
                4 => f32::from_le_bytes(chunk::<4>(c, big)) as f64,
                _ => f64::from_le_bytes(chunk::<8>(c, big)),
            })
            .collect(),
        ),
        Kind::Int { signed } => {
            let mut v = Vec::with_capacity(count);
            for c in it {
                let x: i64 = match (d.size, signed) {
                    (1, true) => c[0] as i8 as i64,
                    (1, false) => c[0] as i64,
                    (2, true) => i16::from_le_bytes(chunk::<2>(c, big)) as i64,
                    (2, false) => u16::from_le_bytes(chunk::<2>(c, big)) as i64,
                    (4, true) => i32::from_le_bytes(chunk::<4>(c, big)) as i64,
                    (4, false) => u32::from_le_bytes(chunk::<4>(c, big)) as i64,
                    (_, true) => i64::from_le_bytes(chunk::<8>(c, big)),
                    (_, false) => {
                        let u = u64::from_le_bytes(chunk::<8>(c, big));
                        i64::try_from(u).map_err(|_| format!("integer {u} too large"))?
                    }
                };
                v.push(x);
            }
            Data::Int(v)
        }
        Kind::Complex => Data::Complex(
            it.map(|c| match d.size {
                8 => {
                    let re = f32::from_le_bytes(chunk::<4>(&c[0..4], big));
                    let im = f32::from_le_bytes(chunk::<4>(&c[4..8], big));
                    Complex64::new(re as f64, im as f64)
                }
                _ => {
                    let re = f64::from_le_bytes(chunk::<8>(&c[0..8], big));
                    let im = f64::from_le_bytes(chunk::<8>(&c[8..16], big));
                    Complex64::new(re, im)
                }
            })
            .collect(),
        ),
        Kind::Bool => Data::Bool(body.iter().map(|&x| x != 0).collect()),
        Kind::Unicode => {
            let mut v = Vec::with_capacity(count);
            if d.size == 0 {
                v.resize(count, String::new());
            }
            for c in it {
                let mut s = String::new();
                for cp in c.chunks_exact(4) {
                    let u = u32::from_le_bytes(chunk::<4>(cp, big));
                    let ch =
                        char::from_u32(u).ok_or_else(|| format!("invalid code point {u:#x}"))?;
                    s.push(ch);
                }
                // numpy strips trailing NULs of fixed-width strings.
                let t = s.trim_end_matches('\0').len();
                s.truncate(t);
                v.push(s);
            }
            Data::Str(v)
        }
    })
}

/// Reorders column-major data into row-major.
fn fortran_to_c(data: Data, shape: &[usize]) -> Data {
    let count: usize = shape.iter().product();
    // C index of every F-ordered element.
    let mut perm = vec![0usize; count];
    let nd = shape.len();
    let mut cstride = vec![1usize; nd];
    for k in (0..nd.saturating_sub(1)).rev() {
        cstride[k] = cstride[k + 1] * shape[k + 1];
    }
    let mut ix = vec![0usize; nd];
    for p in perm.iter_mut() {
        *p = ix.iter().zip(&cstride).map(|(a, b)| a * b).sum();
        for k in 0..nd {
            ix[k] += 1;
            if ix[k] < shape[k] {
                break;
            }
            ix[k] = 0;
        }
    }
    fn reorder<T: Clone + Default>(v: Vec<T>, perm: &[usize]) -> Vec<T> {
        let mut out = vec![T::default(); v.len()];
        for (x, &p) in v.into_iter().zip(perm) {
            if let Some(o) = out.get_mut(p) {
                *o = x;
            }
        }
        out
    }
    match data {
        Data::Float(v) => Data::Float(reorder(v, &perm)),
        Data::Int(v) => Data::Int(reorder(v, &perm)),
        Data::Complex(v) => Data::Complex(reorder(v, &perm)),
        Data::Str(v) => Data::Str(reorder(v, &perm)),
        Data::Bool(v) => Data::Bool(reorder(v, &perm)),
    }
}

// ---------------------------------------------------------------- writing

/// Data to write: numpy's dtypes for the formats.
pub(crate) enum Out<'a> {
    F64(&'a [f64]),
    I64(&'a [i64]),
    /// Written as float32 (the values are rounded).
    F32(&'a [f64]),
    C64(&'a [Complex32]),
    Str(&'a [String]),
}

/// Encodes one array as NPY 1.0, the way `np.save` does.
pub(crate) fn npy_bytes(shape: &[usize], data: Out<'_>) -> Vec<u8> {
    let (descr, body): (String, Vec<u8>) = match data {
        Out::F64(v) => (
            "<f8".into(),
            v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        ),
        Out::F32(v) => (
            "<f4".into(),
            v.iter().flat_map(|&x| (x as f32).to_le_bytes()).collect(),
        ),
        Out::I64(v) => (
            "<i8".into(),
            v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        ),
        Out::C64(v) => (
            "<c8".into(),
            v.iter()
                .flat_map(|c| c.re.to_le_bytes().into_iter().chain(c.im.to_le_bytes()))
                .collect(),
        ),
        Out::Str(v) => {
            let width = v
                .iter()
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
                .max(1);
            let mut body = Vec::with_capacity(v.len() * width * 4);
            for s in v {
                let mut k = 0;
                for ch in s.chars() {
                    body.extend_from_slice(&(ch as u32).to_le_bytes());
                    k += 1;
                }
                for _ in k..width {
                    body.extend_from_slice(&[0; 4]);
                }
            }
            (format!("<U{width}"), body)
        }
    };
    let mut header = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}",
        descr,
        shape_str(shape)
    );
    // Pad with spaces so that magic + header ends on a multiple of 64, then '\n'.
    let total = 10 + header.len() + 1;
    let pad = (64 - total % 64) % 64;
    header.push_str(&" ".repeat(pad));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + body.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(&body);
    out
}

/// Builds an NPZ archive (stored, like `np.savez`) from named NPY members.
pub(crate) fn npz_bytes(path_for_errors: &str, members: &[(&str, Vec<u8>)]) -> Result<Vec<u8>> {
    let ctx = Ctx::new(path_for_errors);
    let mut zw = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let opts = zip::write::FileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .large_file(false);
    for (name, bytes) in members {
        zw.start_file(format!("{name}.npy"), opts)
            .map_err(|e| ctx.err(FILE_FIELD, "an NPZ archive to be written", e))?;
        zw.write_all(bytes)
            .map_err(|e| ctx.err(FILE_FIELD, "an NPZ archive to be written", e))?;
    }
    let cur = zw
        .finish()
        .map_err(|e| ctx.err(FILE_FIELD, "an NPZ archive to be written", e))?;
    Ok(cur.into_inner())
}

// ---------------------------------------------------------------- typed access

/// Typed access to the arrays of one archive, naming the key on every error.
/// Dtypes are checked exactly as SPEC.md gives them (float64, int64,
/// complex64, unicode), in either byte order; shapes and finiteness too.
pub(crate) struct Arrays<'a> {
    pub ctx: &'a Ctx,
    pub npz: &'a Npz,
}

impl<'a> Arrays<'a> {
    pub fn get(&self, key: &str) -> Result<&'a Array> {
        self.npz
            .arrays
            .get(key)
            .ok_or_else(|| self.ctx.err(key, "an array", "nothing (missing)"))
    }

    pub fn has(&self, key: &str) -> bool {
        self.npz.arrays.contains_key(key)
    }

    fn check_shape(&self, key: &str, a: &Array, shape: &[Option<usize>]) -> Result<()> {
        let ok = a.shape.len() == shape.len()
            && a.shape
                .iter()
                .zip(shape)
                .all(|(s, e)| e.is_none_or(|e| e == *s));
        if !ok {
            let exp: Vec<String> = shape
                .iter()
                .map(|e| e.map(|x| x.to_string()).unwrap_or_else(|| "_".into()))
                .collect();
            let exp = match exp.len() {
                0 => "()".to_string(),
                1 => format!("({},)", exp[0]),
                _ => format!("({})", exp.join(", ")),
            };
            return Err(self.ctx.err(key, format!("shape {exp}"), a.shape_str()));
        }
        Ok(())
    }

    /// A float array of the given shape (`None`: any length), every value finite.
    pub fn floats(&self, key: &str, shape: &[Option<usize>]) -> Result<(&'a [f64], Vec<usize>)> {
        self.floats_of(key, shape, "f8", "dtype float64")
    }

    /// A float32 array (read as f64) of the given shape, every value finite:
    /// for large learnt weights, where float64 would double the file for nothing.
    pub fn floats32(&self, key: &str, shape: &[Option<usize>]) -> Result<(&'a [f64], Vec<usize>)> {
        self.floats_of(key, shape, "f4", "dtype float32")
    }

    fn floats_of(
        &self,
        key: &str,
        shape: &[Option<usize>],
        descr: &str,
        expected: &str,
    ) -> Result<(&'a [f64], Vec<usize>)> {
        let a = self.get(key)?;
        let (Data::Float(v), true) = (&a.data, a.descr.ends_with(descr)) else {
            return Err(self.ctx.err(key, expected, &a.descr));
        };
        self.check_shape(key, a, shape)?;
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(self
                .ctx
                .err(elem_field(key, &a.shape, i), "a finite number", v[i]));
        }
        Ok((v, a.shape.clone()))
    }

    /// A gradient-histogram layout (patch, cell, bins) under `keys`: sizes in
    /// 1..=4096, the cell dividing 2·patch.
    pub fn feature_layout(&self, keys: [&str; 3]) -> Result<(usize, usize, usize)> {
        let size = |key: &str| -> Result<usize> {
            let v = self.int0(key)?;
            usize::try_from(v)
                .ok()
                .filter(|&v| (1..=4096).contains(&v))
                .ok_or_else(|| self.ctx.err(key, "a size in 1..=4096", v))
        };
        let (patch, cell, bins) = (size(keys[0])?, size(keys[1])?, size(keys[2])?);
        if (2 * patch) % cell != 0 {
            return Err(self.ctx.err(
                keys[1],
                format!("a divisor of 2·{} = {}", keys[0], 2 * patch),
                cell,
            ));
        }
        Ok((patch, cell, bins))
    }

    pub fn float0(&self, key: &str) -> Result<f64> {
        let (v, _) = self.floats(key, &[])?;
        v.first()
            .copied()
            .ok_or_else(|| self.ctx.err(key, "a value", "none"))
    }

    pub fn ints(&self, key: &str, shape: &[Option<usize>]) -> Result<(&'a [i64], Vec<usize>)> {
        let a = self.get(key)?;
        let (Data::Int(v), true) = (&a.data, a.descr.ends_with("i8")) else {
            return Err(self.ctx.err(key, "dtype int64", &a.descr));
        };
        self.check_shape(key, a, shape)?;
        Ok((v, a.shape.clone()))
    }

    pub fn int0(&self, key: &str) -> Result<i64> {
        let (v, _) = self.ints(key, &[])?;
        v.first()
            .copied()
            .ok_or_else(|| self.ctx.err(key, "a value", "none"))
    }

    pub fn complex(
        &self,
        key: &str,
        shape: &[Option<usize>],
    ) -> Result<(&'a [Complex64], Vec<usize>)> {
        let a = self.get(key)?;
        let (Data::Complex(v), true) = (&a.data, a.descr.ends_with("c8")) else {
            return Err(self.ctx.err(key, "dtype complex64", &a.descr));
        };
        self.check_shape(key, a, shape)?;
        if let Some(i) = v
            .iter()
            .position(|x| !x.re.is_finite() || !x.im.is_finite())
        {
            return Err(self.ctx.err(
                elem_field(key, &a.shape, i),
                "a finite complex number",
                v[i],
            ));
        }
        Ok((v, a.shape.clone()))
    }

    pub fn strs(&self, key: &str, shape: &[Option<usize>]) -> Result<&'a [String]> {
        let a = self.get(key)?;
        let Data::Str(v) = &a.data else {
            return Err(self.ctx.err(key, "a numpy unicode string (<U)", &a.descr));
        };
        self.check_shape(key, a, shape)?;
        Ok(v)
    }

    pub fn str0(&self, key: &str) -> Result<&'a str> {
        let v = self.strs(key, &[])?;
        v.first()
            .map(|s| s.as_str())
            .ok_or_else(|| self.ctx.err(key, "a value", "none"))
    }

    /// The `format` and `version` arrays every NPZ file has.
    pub fn header(&self, format: &str) -> Result<()> {
        let f = self.str0("format")?;
        if f != format {
            return Err(self
                .ctx
                .err("format", format!("\"{format}\""), format!("\"{f}\"")));
        }
        let v = self.int0("version")?;
        if v != 1 {
            return Err(self.ctx.err("version", "1", v));
        }
        Ok(())
    }
}

/// `key[3][1]` for flat index `i` of an array of `shape`; `key` for a 0-d one.
pub(crate) fn elem_field(key: &str, shape: &[usize], i: usize) -> String {
    if shape.is_empty() {
        key.to_string()
    } else {
        format!("{key}[{}]", flat_index_str(shape, i))
    }
}

/// `3, 1, 0` for flat index `i` in `shape` (C order), for error field paths.
pub(crate) fn flat_index_str(shape: &[usize], mut i: usize) -> String {
    if shape.is_empty() {
        return String::new();
    }
    let mut ix = vec![0; shape.len()];
    for k in (0..shape.len()).rev() {
        let s = shape[k].max(1);
        ix[k] = i % s;
        i /= s;
    }
    ix.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join("][")
}

/// The `scheme` and `scheme_json` arrays of an NPZ file (SPEC.md, "Schemes in
/// files"): the embedded scheme, whose name must equal `scheme`, checked
/// against `expected`.
pub(crate) fn read_scheme(
    ar: &Arrays<'_>,
    expected: Option<&crate::Scheme>,
) -> Result<crate::Scheme> {
    let name = ar.str0("scheme")?;
    let text = ar.str0("scheme_json")?;
    let sc = crate::Scheme::from_bytes(text.as_bytes(), &ar.ctx.path)
        .map_err(|e| e.in_field("scheme_json"))?;
    if sc.name != name {
        return Err(ar.ctx.err(
            "scheme",
            format!("the name of scheme_json (\"{}\")", sc.name),
            format!("\"{name}\""),
        ));
    }
    crate::scheme::check_expected(ar.ctx, "scheme", &sc.name, sc.len(), expected)?;
    Ok(sc)
}

/// The `format` and `version` of a scheme-carrying NPZ, then its scheme (as
/// `read_scheme`): what every such reader checks first, in this order.
pub(crate) fn read_header_scheme(
    ar: &Arrays<'_>,
    format: &str,
    expected: Option<&crate::Scheme>,
) -> Result<crate::Scheme> {
    ar.header(format)?;
    read_scheme(ar, expected)
}

/// The `sample_count` member of a written NPZ, and `sample_ids` where the ids are known.
pub(crate) fn sample_members(
    count: u64,
    ids: &Option<Vec<String>>,
) -> Vec<(&'static str, Vec<u8>)> {
    let mut m = vec![(
        "sample_count",
        npy_bytes(&[], Out::I64(&[count.min(i64::MAX as u64) as i64])),
    )];
    if let Some(ids) = ids {
        m.push(("sample_ids", npy_bytes(&[ids.len()], Out::Str(ids))));
    }
    m
}

/// The `format`, `version`, `scheme`, `scheme_json` members of a written NPZ.
pub(crate) fn header_members(format: &str, scheme: &crate::Scheme) -> Vec<(&'static str, Vec<u8>)> {
    vec![
        ("format", npy_bytes(&[], Out::Str(&[format.to_string()]))),
        ("version", npy_bytes(&[], Out::I64(&[1]))),
        (
            "scheme",
            npy_bytes(&[], Out::Str(std::slice::from_ref(&scheme.name))),
        ),
        (
            "scheme_json",
            npy_bytes(&[], Out::Str(&[scheme.to_json_string()])),
        ),
    ]
}
