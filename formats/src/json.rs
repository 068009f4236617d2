//! JSON plumbing shared by the JSON formats: parsing that keeps NaN/Infinity
//! visible (so that the error names the field instead of "invalid JSON"), and
//! typed accessors that build [`FormatError`]s with field paths (SPEC.md,
//! "Conventions": errors, numbers, unknown keys).

use serde_json::{Map, Value};

use crate::error::{idx, join, Ctx, FormatError, Result, FILE_FIELD};

/// Marker put in place of the non-standard tokens `NaN`, `Infinity`,
/// `-Infinity` (which Python's `json` writes) so that they parse as strings and
/// the accessor for a number can report "found NaN" at the right field.
const NONFINITE: &str = "\u{1}nonfinite:";

fn replace_nonfinite(text: &str) -> String {
    let bytes = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let mut in_str = false;
    let mut start = 0;
    while i < bytes.len() {
        let b = bytes[i];
        if in_str {
            if b == b'\\' {
                i += 2;
                continue;
            }
            if b == b'"' {
                in_str = false;
            }
            i += 1;
            continue;
        }
        if b == b'"' {
            in_str = true;
            i += 1;
            continue;
        }
        let rest = &text[i..];
        let tok = ["-Infinity", "Infinity", "NaN"]
            .into_iter()
            .find(|t| rest.starts_with(t));
        if let Some(t) = tok {
            out.push_str(&text[start..i]);
            // The marker, JSON-escaped (a raw control character is not valid JSON).
            out.push_str("\"\\u0001nonfinite:");
            out.push_str(t);
            out.push('"');
            i += t.len();
            start = i;
            continue;
        }
        i += 1;
    }
    out.push_str(&text[start..]);
    out
}

/// Parses JSON bytes into a [`Value`], with NaN/Infinity kept as markers.
pub(crate) fn parse(ctx: &Ctx, bytes: &[u8]) -> Result<Value> {
    let text = std::str::from_utf8(bytes).map_err(|e| ctx.err(FILE_FIELD, "UTF-8 JSON text", e))?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let text = if text.contains("NaN") || text.contains("Infinity") {
        replace_nonfinite(text)
    } else {
        text.to_string()
    };
    serde_json::from_str(&text).map_err(|e| ctx.err(FILE_FIELD, "valid JSON", e))
}

/// Serializes a value as pretty JSON with a final newline.
pub(crate) fn to_bytes(v: &Value) -> Vec<u8> {
    let mut out = serde_json::to_vec_pretty(v).unwrap_or_default();
    out.push(b'\n');
    out
}

/// A short description of what a value is, for `found`.
pub(crate) fn describe(v: &Value) -> String {
    match v {
        Value::Null => "null".into(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => n.to_string(),
        Value::String(s) => {
            if let Some(t) = s.strip_prefix(NONFINITE) {
                return t.to_string();
            }
            let short: String = s.chars().take(40).collect();
            if short.len() < s.len() {
                format!("\"{short}…\"")
            } else {
                format!("\"{s}\"")
            }
        }
        Value::Array(a) => format!("a list of {} items", a.len()),
        Value::Object(_) => "an object".into(),
    }
}

/// Typed access to JSON values, naming the field on every error.
pub(crate) struct J<'c> {
    pub ctx: &'c Ctx,
}

impl<'c> J<'c> {
    pub fn new(ctx: &'c Ctx) -> Self {
        J { ctx }
    }

    pub fn err(
        &self,
        field: &str,
        expected: impl std::fmt::Display,
        found: impl std::fmt::Display,
    ) -> FormatError {
        self.ctx.err(field, expected, found)
    }

    pub fn obj<'v>(&self, v: &'v Value, field: &str) -> Result<&'v Map<String, Value>> {
        v.as_object().ok_or_else(|| {
            self.err(
                if field.is_empty() { FILE_FIELD } else { field },
                "an object",
                describe(v),
            )
        })
    }

    /// A required key of an object; `field` is the object's own path.
    pub fn get<'v>(&self, o: &'v Map<String, Value>, field: &str, key: &str) -> Result<&'v Value> {
        o.get(key)
            .ok_or_else(|| self.err(&join(field, key), "a value", "nothing (missing)"))
    }

    /// An optional key: absent and `null` both give `None`.
    pub fn opt<'v>(&self, o: &'v Map<String, Value>, key: &str) -> Option<&'v Value> {
        match o.get(key) {
            None | Some(Value::Null) => None,
            Some(v) => Some(v),
        }
    }

    pub fn str<'v>(&self, v: &'v Value, field: &str) -> Result<&'v str> {
        match v {
            Value::String(s) if !s.starts_with(NONFINITE) => Ok(s),
            _ => Err(self.err(field, "a string", describe(v))),
        }
    }

    pub fn bool(&self, v: &Value, field: &str) -> Result<bool> {
        v.as_bool()
            .ok_or_else(|| self.err(field, "true or false", describe(v)))
    }

    /// A finite number.
    pub fn f64(&self, v: &Value, field: &str) -> Result<f64> {
        match v.as_f64() {
            Some(x) if x.is_finite() => Ok(x),
            _ => Err(self.err(field, "a finite number", describe(v))),
        }
    }

    /// An integer (a JSON number without fraction; `3.0` is accepted too, as
    /// some writers make every number a float).
    pub fn i64(&self, v: &Value, field: &str) -> Result<i64> {
        if let Some(i) = v.as_i64() {
            return Ok(i);
        }
        if let Some(x) = v.as_f64() {
            if x.is_finite() && x.fract() == 0.0 && x.abs() < 9.0e15 {
                return Ok(x as i64);
            }
        }
        Err(self.err(field, "an integer", describe(v)))
    }

    /// A non-negative integer that fits an index.
    pub fn usize(&self, v: &Value, field: &str) -> Result<usize> {
        let i = self.i64(v, field)?;
        usize::try_from(i).map_err(|_| self.err(field, "a non-negative integer", i))
    }

    pub fn arr<'v>(&self, v: &'v Value, field: &str) -> Result<&'v Vec<Value>> {
        v.as_array()
            .ok_or_else(|| self.err(field, "a list", describe(v)))
    }

    /// A list of exactly `n` items.
    pub fn arr_n<'v>(&self, v: &'v Value, field: &str, n: usize) -> Result<&'v Vec<Value>> {
        let a = self.arr(v, field)?;
        if a.len() != n {
            return Err(self.err(field, format!("a list of {n} items"), describe(v)));
        }
        Ok(a)
    }

    /// `[x, y]` with finite numbers.
    pub fn point2(&self, v: &Value, field: &str) -> Result<[f64; 2]> {
        let a = self.arr_n(v, field, 2)?;
        Ok([
            self.f64(&a[0], &idx(field, 0))?,
            self.f64(&a[1], &idx(field, 1))?,
        ])
    }

    /// A list of `[x, y]`, with `n` items when given.
    pub fn points2(&self, v: &Value, field: &str, n: Option<usize>) -> Result<Vec<[f64; 2]>> {
        let a = match n {
            Some(n) => self.arr_n(v, field, n)?,
            None => self.arr(v, field)?,
        };
        a.iter()
            .enumerate()
            .map(|(i, p)| self.point2(p, &idx(field, i)))
            .collect()
    }

    /// A list of finite numbers, with `n` items when given.
    pub fn f64s(&self, v: &Value, field: &str, n: Option<usize>) -> Result<Vec<f64>> {
        let a = match n {
            Some(n) => self.arr_n(v, field, n)?,
            None => self.arr(v, field)?,
        };
        a.iter()
            .enumerate()
            .map(|(i, x)| self.f64(x, &idx(field, i)))
            .collect()
    }

    /// The `format` and `version` keys every JSON file starts with.
    pub fn header(&self, o: &Map<String, Value>, format: &str) -> Result<()> {
        let f = self.get(o, "", "format")?;
        let fs = self.str(f, "format")?;
        if fs != format {
            return Err(self.err("format", format!("\"{format}\""), describe(f)));
        }
        let v = self.get(o, "", "version")?;
        match v.as_i64() {
            Some(1) => Ok(()),
            _ => Err(self.err("version", "1", describe(v))),
        }
    }
}

/// A finite f64 as a JSON number (callers validate finiteness before writing).
pub(crate) fn num(x: f64) -> Value {
    serde_json::Number::from_f64(x)
        .map(Value::Number)
        .unwrap_or(Value::Null)
}

pub(crate) fn pt2(p: &[f64; 2]) -> Value {
    Value::Array(vec![num(p[0]), num(p[1])])
}

pub(crate) fn pts2(ps: &[[f64; 2]]) -> Value {
    Value::Array(ps.iter().map(pt2).collect())
}

pub(crate) fn nums(xs: &[f64]) -> Value {
    Value::Array(xs.iter().map(|&x| num(x)).collect())
}
