//! The shared test vectors of `formats/testdata/` (SPEC.md, "Test vectors"):
//! every valid file reads (kind inferred), every MANIFEST entry fails with an
//! error naming the file and the field.

use std::path::{Path, PathBuf};

use mimic_formats::{AnyFile, Kind, Scheme};

fn testdata() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("testdata")
}

#[test]
fn every_valid_vector_reads() {
    let dir = testdata().join("valid");
    let entries = std::fs::read_dir(&dir).unwrap_or_else(|e| {
        panic!(
            "{} is missing ({e}): the shared test vectors must exist",
            dir.display()
        )
    });
    let mut count = 0;
    let mut failures = Vec::new();
    let mut files: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    for p in files {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with('.')
            || name.ends_with(".md")
            || name.ends_with(".py")
            || name == "MANIFEST.json"
        {
            continue;
        }
        // Scheme files other than the built-ins, used by other vectors, read as schemes.
        match AnyFile::read(&p, None, None) {
            Ok((_, f)) => {
                // A valid file also survives the Rust writer unchanged.
                let out = tempfile::tempdir().unwrap();
                let q = out.path().join(name);
                if let Err(e) = f.write(&q, None) {
                    failures.push(format!("{name}: rewrite failed: {e}"));
                } else {
                    match AnyFile::read(&q, None, None) {
                        Ok((_, g)) => {
                            if let Some(d) = mimic_formats::any::same_content(&f, &g) {
                                failures.push(format!("{name}: rewrite differs: {d}"));
                            }
                        }
                        Err(e) => failures.push(format!("{name}: rewrite unreadable: {e}")),
                    }
                }
            }
            Err(e) => failures.push(format!("{name}: {e}")),
        }
        count += 1;
    }
    assert!(
        failures.is_empty(),
        "valid vectors rejected:\n{}",
        failures.join("\n")
    );
    assert!(count > 0, "no valid vectors in {}", dir.display());
}

#[test]
fn every_invalid_vector_fails_naming_the_field() {
    let dir = testdata().join("invalid");
    let mpath = dir.join("MANIFEST.json");
    let text = std::fs::read_to_string(&mpath).unwrap_or_else(|e| {
        panic!(
            "{} is missing ({e}): the shared test vectors must exist",
            mpath.display()
        )
    });
    let manifest: serde_json::Value = serde_json::from_str(&text).expect("MANIFEST.json is JSON");
    let entries = manifest.as_array().expect("MANIFEST.json is a list");
    assert!(!entries.is_empty());
    let mut failures = Vec::new();
    for e in entries {
        let file = e["file"].as_str().expect("file");
        let kind_s = e["kind"].as_str().expect("kind");
        let field = e["field"].as_str().expect("field");
        let Some(kind) = Kind::parse(kind_s) else {
            failures.push(format!("{file}: unknown kind '{kind_s}'"));
            continue;
        };
        let p = dir.join(file);
        // An entry may name the scheme the reader expects.
        let scheme = match e.get("scheme").and_then(|s| s.as_str()) {
            Some(s) => match Scheme::from_name_or_path(s).or_else(|_| Scheme::read(dir.join(s))) {
                Ok(sc) => Some(sc),
                Err(err) => {
                    failures.push(format!("{file}: expected scheme '{s}' unreadable: {err}"));
                    continue;
                }
            },
            None => None,
        };
        match AnyFile::read(&p, Some(kind), scheme.as_ref()) {
            Ok(_) => failures.push(format!(
                "{file}: read as {kind_s} without error (expected field '{field}')"
            )),
            Err(err) => {
                let msg = err.to_string();
                if !msg.contains(file) || !err.field.contains(field) {
                    failures.push(format!(
                        "{file}: error should name '{file}' and field '{field}': {msg}"
                    ));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} invalid vectors:\n{}",
        failures.len(),
        entries.len(),
        failures.join("\n")
    );
}
