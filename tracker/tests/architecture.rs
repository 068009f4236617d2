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
    let edge = ["source.rs", "sink.rs", "assets.rs", "load.rs", "main.rs"];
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
        if edge.contains(&rel.as_str()) || rel.starts_with("cli/") {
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
