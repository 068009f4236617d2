//! The invariants of ARCHITECTURE.md that a test can check, checked on the source.

use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let p = entry.expect("directory entry").path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// The code of a file without its comments (a doc comment may name what the
/// code must not do).
fn code_of(p: &Path) -> String {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn relative(p: &Path) -> String {
    p.strip_prefix(root().join("src"))
        .unwrap_or(p)
        .to_string_lossy()
        .replace('\\', "/")
}

#[test]
fn only_the_io_edge_touches_the_file_system_or_the_network() {
    // The edge is a folder of its own (and the binary: main.rs, cli/).
    let mut files = vec![];
    rust_files(&root().join("src"), &mut files);
    assert!(files.len() > 20, "found only {} source files", files.len());
    let forbidden = [
        "std::fs",
        "fs::read",
        "fs::write",
        "File::open",
        "File::create",
        "OpenOptions",
        "std::net",
        "UdpSocket",
        "TcpStream",
    ];
    let mut offenders = vec![];
    for f in &files {
        let rel = relative(f);
        if rel == "main.rs" || rel.starts_with("io/") || rel.starts_with("cli/") {
            continue;
        }
        let code = code_of(f);
        for word in forbidden {
            if code.contains(word) {
                offenders.push(format!("{rel}: {word}"));
            }
        }
    }
    assert!(
        offenders.is_empty(),
        "the method's modules touch files or sockets: {offenders:?}"
    );
}

#[test]
fn only_face_net_knows_the_neural_runtime() {
    let mut files = vec![];
    rust_files(&root().join("src"), &mut files);
    let offenders: Vec<String> = files
        .iter()
        .filter(|f| relative(f) != "face/net.rs" && code_of(f).contains("tract_"))
        .map(|f| relative(f))
        .collect();
    assert!(
        offenders.is_empty(),
        "modules other than face/net.rs use tract: {offenders:?}"
    );
}

#[test]
fn no_gui_depends_on_test_support() {
    for gui in ["viewer", "annotator"] {
        let dir = root().join("..").join(gui).join("src");
        let mut files = vec![];
        rust_files(&dir, &mut files);
        assert!(!files.is_empty(), "{}: no sources", dir.display());
        let offenders: Vec<String> = files
            .iter()
            .filter(|f| code_of(f).contains("synthetic::"))
            .map(|f| f.display().to_string())
            .collect();
        assert!(
            offenders.is_empty(),
            "{gui} uses the synthetic faces (test support): {offenders:?}"
        );
    }
}

/// The lines of a Cargo manifest that name the synthetic faces outside a
/// `dev-dependencies` table (comments left out), with their table.
fn synthetic_outside_dev_dependencies(manifest: &str) -> Vec<String> {
    let mut table = String::new();
    let mut out = vec![];
    for line in manifest.lines() {
        let code = line.split('#').next().unwrap_or("").trim();
        if code.starts_with('[') {
            table = code.trim_matches(|c| c == '[' || c == ']').to_string();
        } else if code.contains("synthetic") && !table.ends_with("dev-dependencies") {
            out.push(format!("[{table}] {code}"));
        }
    }
    out
}

#[test]
fn no_gui_enables_test_support_outside_dev_dependencies() {
    for gui in ["viewer", "annotator"] {
        let path = root().join("..").join(gui).join("Cargo.toml");
        let manifest =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let offenders = synthetic_outside_dev_dependencies(&manifest);
        assert!(
            offenders.is_empty(),
            "{gui} builds the synthetic faces into its binary: {offenders:?}"
        );
    }
    // The finder itself finds one, and lets the tests have it.
    let toy = "[dependencies]\nmimic-tracker = { path = \"../tracker\", features = [\"synthetic\"] }\n\
               [dev-dependencies]\nmimic-tracker = { path = \"../tracker\", features = [\"synthetic\"] }\n";
    assert_eq!(synthetic_outside_dev_dependencies(toy).len(), 1);
}

#[test]
fn synthetic_faces_are_compiled_only_with_their_feature() {
    // lib.rs declares the module under the feature's cfg.
    let lib = code_of(&root().join("src/lib.rs"));
    let lines: Vec<&str> = lib
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    // Test support lives in testing/, and both its module and the re-export of the
    // synthetic faces sit under the feature's cfg.
    for item in ["pub mod testing;", "pub use testing::synthetic;"] {
        let decl = lines
            .iter()
            .position(|l| *l == item)
            .unwrap_or_else(|| panic!("lib.rs lacks `{item}`"));
        assert!(
            decl > 0 && lines[decl - 1] == "#[cfg(feature = \"synthetic\")]",
            "lib.rs has `{item}` without #[cfg(feature = \"synthetic\")]"
        );
    }
    // The feature is off unless asked for.
    let manifest = std::fs::read_to_string(root().join("Cargo.toml")).expect("tracker/Cargo.toml");
    let default = manifest
        .lines()
        .find(|l| l.trim_start().starts_with("default") && l.contains('='))
        .unwrap_or("");
    assert!(
        !default.contains("synthetic"),
        "the synthetic feature is on by default: {default}"
    );
    // No other module of the library uses it (it would not build without the feature).
    let mut files = vec![];
    rust_files(&root().join("src"), &mut files);
    let offenders: Vec<String> = files
        .iter()
        .filter(|f| relative(f) != "lib.rs" && !relative(f).starts_with("testing/"))
        .filter(|f| {
            let mut code = code_of(f);
            if let Some(i) = code.find("#[cfg(test)]") {
                code.truncate(i);
            }
            code.contains("synthetic::")
        })
        .map(|f| relative(f))
        .collect();
    assert!(
        offenders.is_empty(),
        "modules of the library use the synthetic faces: {offenders:?}"
    );
}

type Graph = std::collections::BTreeMap<String, std::collections::BTreeSet<String>>;

/// The top-level modules each top-level module of a crate's `src` names through
/// `crate::` (its tests and binaries left out). A module of a folder in
/// `flattened` is a node of its own (the tracker re-exports io/ and testing/ at
/// the top, and the rest of the crate names them there: `crate::sink`).
fn module_graph(src: &Path, flattened: &[&str]) -> Graph {
    let mut files = vec![];
    rust_files(src, &mut files);
    let mut edges = Graph::default();
    for f in &files {
        let rel = f
            .strip_prefix(src)
            .unwrap_or(f)
            .to_string_lossy()
            .replace('\\', "/");
        let mut parts = rel.split('/');
        let first = parts.next().unwrap_or("");
        let top = match (first, parts.next()) {
            (dir, Some("mod.rs")) if flattened.contains(&dir) => continue,
            (dir, Some(file)) if flattened.contains(&dir) => file,
            _ => first,
        }
        .trim_end_matches(".rs")
        .to_string();
        if top == "lib" || top == "main" || top == "bin" {
            continue;
        }
        let mut code = code_of(f);
        if let Some(i) = code.find("#[cfg(test)]") {
            code.truncate(i);
        }
        let entry = edges.entry(top.clone()).or_default();
        let mut add = |name: &str| {
            if name != top && !name.is_empty() {
                entry.insert(name.to_string());
            }
        };
        for (i, _) in code.match_indices("crate::") {
            let rest = &code[i + 7..];
            if let Some(stripped) = rest.strip_prefix('{') {
                // use crate::{a::X, b::{Y, Z}}: every first segment of the group.
                let group: String = stripped.chars().take_while(|&c| c != ';').collect();
                let mut depth = 0;
                let mut token = String::new();
                for c in group.chars() {
                    match c {
                        '{' => depth += 1,
                        '}' => depth -= 1,
                        _ => {}
                    }
                    if depth == 0 && (c.is_alphanumeric() || c == '_') {
                        token.push(c);
                    } else if depth == 0 && c == ':' && !token.is_empty() {
                        add(&token);
                        token.clear();
                    } else if c == ',' || c.is_whitespace() {
                        token.clear();
                    }
                }
            } else {
                let name: String = rest
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                add(&name);
            }
        }
    }
    edges
}

fn find_cycle(edges: &Graph) -> Option<Vec<String>> {
    fn visit(
        v: &str,
        edges: &Graph,
        path: &mut Vec<String>,
        done: &mut std::collections::BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|p| p == v) {
            let mut cycle = path[i..].to_vec();
            cycle.push(v.to_string());
            return Some(cycle);
        }
        if done.contains(v) {
            return None;
        }
        path.push(v.to_string());
        for w in edges.get(v).into_iter().flatten() {
            if let Some(c) = visit(w, edges, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(v.to_string());
        None
    }
    let mut done = Default::default();
    edges
        .keys()
        .find_map(|v| visit(v, edges, &mut vec![], &mut done))
}

#[test]
fn no_import_cycles_between_the_tracker_modules() {
    let edges = module_graph(&root().join("src"), &["io", "testing"]);
    assert!(edges.len() > 20, "found only {} modules", edges.len());
    assert!(
        edges["auto"].contains("pipeline"),
        "the graph misses auto -> pipeline: {:?}",
        edges["auto"]
    );
    assert_eq!(
        find_cycle(&edges),
        None,
        "an import cycle between the tracker's modules"
    );
    // The finder itself finds one.
    let mut toy = std::collections::BTreeMap::new();
    toy.insert("a".to_string(), ["b".to_string()].into_iter().collect());
    toy.insert("b".to_string(), ["a".to_string()].into_iter().collect());
    assert_eq!(
        find_cycle(&toy),
        Some(vec!["a".into(), "b".into(), "a".into()])
    );
}

#[test]
fn no_import_cycles_between_the_modules_of_the_other_crates() {
    // (crate, how many modules at least, an edge the graph must have)
    for (krate, at_least, (from, to)) in [
        ("formats", 15, ("enrollment", "npz")),
        ("viewer", 7, ("app", "worker")),
        ("annotator", 8, ("enroll", "editing")),
    ] {
        let edges = module_graph(&root().join("..").join(krate).join("src"), &[]);
        assert!(
            edges.len() >= at_least,
            "{krate}: found only {} modules",
            edges.len()
        );
        assert!(
            edges.get(from).is_some_and(|e| e.contains(to)),
            "{krate}: the graph misses {from} -> {to}: {:?}",
            edges.get(from)
        );
        assert_eq!(
            find_cycle(&edges),
            None,
            "an import cycle between {krate}'s modules"
        );
    }
}
