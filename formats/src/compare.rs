//! Content comparison of two files of the same kind, for `mimic-formats check
//! --same-as` and the cross-language tests: floats equal within 1e-6 relative,
//! f32 data (jets, packets) within 1e-5, NaN equal to NaN.

use serde_json::Value;

/// A file's content as a tree of plain values.
#[derive(Debug, Clone, PartialEq)]
pub enum Tree {
    /// A float64 value.
    F(f64),
    /// A float32 value (compared with the looser tolerance).
    F32(f64),
    I(i64),
    S(String),
    B(bool),
    Null,
    List(Vec<Tree>),
    Map(Vec<(String, Tree)>),
}

/// Relative tolerance for float64 values.
pub const F64_TOL: f64 = 1e-6;
/// Relative tolerance for float32 values.
pub const F32_TOL: f64 = 1e-5;

impl Tree {
    pub fn map(items: Vec<(&str, Tree)>) -> Tree {
        Tree::Map(items.into_iter().map(|(k, v)| (k.to_string(), v)).collect())
    }

    pub fn f64s(v: &[f64]) -> Tree {
        Tree::List(v.iter().map(|&x| Tree::F(x)).collect())
    }

    pub fn pts(v: &[[f64; 2]]) -> Tree {
        Tree::List(v.iter().map(|p| Tree::f64s(p)).collect())
    }

    pub fn opt_s(v: &Option<String>) -> Tree {
        v.as_ref().map(|s| Tree::S(s.clone())).unwrap_or(Tree::Null)
    }

    /// A JSON value as a tree (integers as `I`, other numbers as `F`).
    pub fn from_json(v: &Value) -> Tree {
        match v {
            Value::Null => Tree::Null,
            Value::Bool(b) => Tree::B(*b),
            Value::Number(n) => match n.as_i64() {
                Some(i) => Tree::I(i),
                None => Tree::F(n.as_f64().unwrap_or(f64::NAN)),
            },
            Value::String(s) => Tree::S(s.clone()),
            Value::Array(a) => Tree::List(a.iter().map(Tree::from_json).collect()),
            Value::Object(o) => Tree::Map(
                o.iter()
                    .map(|(k, v)| (k.clone(), Tree::from_json(v)))
                    .collect(),
            ),
        }
    }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    if a.is_nan() || b.is_nan() {
        return a.is_nan() && b.is_nan();
    }
    a == b || (a - b).abs() <= tol * a.abs().max(b.abs()) + 1e-12
}

fn show(t: &Tree) -> String {
    match t {
        Tree::F(x) | Tree::F32(x) => format!("{x}"),
        Tree::I(i) => i.to_string(),
        Tree::S(s) => format!("\"{s}\""),
        Tree::B(b) => b.to_string(),
        Tree::Null => "null".into(),
        Tree::List(l) => format!("a list of {}", l.len()),
        Tree::Map(_) => "an object".into(),
    }
}

/// The first difference between two trees: `Some("field: a vs b")`, or `None`.
pub fn diff(a: &Tree, b: &Tree) -> Option<String> {
    diff_at(a, b, "")
}

fn diff_at(a: &Tree, b: &Tree, path: &str) -> Option<String> {
    let here = || {
        if path.is_empty() {
            "(root)".to_string()
        } else {
            path.to_string()
        }
    };
    let num = |t: &Tree| match t {
        Tree::F(x) => Some((*x, F64_TOL)),
        Tree::F32(x) => Some((*x, F32_TOL)),
        Tree::I(i) => Some((*i as f64, F64_TOL)),
        _ => None,
    };
    if let (Some((x, t1)), Some((y, t2))) = (num(a), num(b)) {
        return if close(x, y, t1.max(t2)) {
            None
        } else {
            Some(format!("{}: {} vs {}", here(), show(a), show(b)))
        };
    }
    match (a, b) {
        (Tree::List(x), Tree::List(y)) => {
            if x.len() != y.len() {
                return Some(format!("{}: {} items vs {}", here(), x.len(), y.len()));
            }
            x.iter()
                .zip(y)
                .enumerate()
                .find_map(|(i, (p, q))| diff_at(p, q, &format!("{path}[{i}]")))
        }
        (Tree::Map(x), Tree::Map(y)) => {
            for (k, v) in x {
                let sub = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                match y.iter().find(|(k2, _)| k2 == k) {
                    Some((_, w)) => {
                        if let Some(d) = diff_at(v, w, &sub) {
                            return Some(d);
                        }
                    }
                    None => return Some(format!("{sub}: present vs missing")),
                }
            }
            for (k, _) in y {
                if !x.iter().any(|(k2, _)| k2 == k) {
                    let sub = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    return Some(format!("{sub}: missing vs present"));
                }
            }
            None
        }
        _ if a == b => None,
        _ => Some(format!("{}: {} vs {}", here(), show(a), show(b))),
    }
}
