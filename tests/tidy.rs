//! Tidy: the rules of `ARCHITECTURE.md` that a program can check, checked on the source
//! tree (rust-analyzer style). A rule broken names the file and the rule.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Every file below `folder` whose name ends with one of `endings`.
fn files(folder: &Path, endings: &[&str]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![folder.to_path_buf()];
    while let Some(path) = stack.pop() {
        if path.is_dir() {
            stack.extend(std::fs::read_dir(&path).unwrap().map(|e| e.unwrap().path()));
        } else if endings.iter().any(|e| path.to_string_lossy().ends_with(e)) {
            out.push(path);
        }
    }
    out.sort();
    out
}

/// The code of a file (comments after `//` dropped), line by line.
fn code_lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| l.split("//").next().unwrap_or("").to_string())
        .collect()
}

/// Which workspace folders may name a dependency, in code or in their manifest.
const WHO_MAY_NAME: &[(&str, &[&str], &[&str])] = &[
    // (dependency, how code names it, folders allowed)
    ("zenoh", &["zenoh::", "zenoh ="], &["bus"]),
    (
        "parquet",
        &["parquet::", "parquet."],
        &["service", "client", "tests"],
    ),
    (
        "arrow",
        &["arrow_", "arrow-"],
        &["tables", "service", "worker", "client", "tests"],
    ),
    ("rayon", &["rayon::", "rayon."], &["worker", "client"]),
    // The worker library is plain synchronous code; only its binary runs tokio.
    (
        "tokio",
        &["tokio::", "tokio."],
        &[
            "bus",
            "service",
            "client",
            "worker/src/bin",
            "worker/Cargo.toml",
            "tests",
        ],
    ),
];

#[test]
fn each_dependency_is_named_only_by_the_crates_allowed_to() {
    let root = root();
    let mut broken = Vec::new();
    for folder in [
        "schemas", "tables", "bus", "worker", "service", "client", "tests",
    ] {
        for path in files(&root.join(folder), &[".rs", "Cargo.toml"]) {
            let relative = path
                .strip_prefix(&root)
                .unwrap()
                .to_string_lossy()
                .into_owned();
            if relative == "tests/tidy.rs" {
                continue;
            }
            let lines = code_lines(&path);
            for (dependency, spellings, allowed) in WHO_MAY_NAME {
                let named = lines
                    .iter()
                    .any(|l| spellings.iter().any(|s| l.contains(s)));
                let may = allowed.iter().any(|a| relative.starts_with(a));
                if named && !may {
                    broken.push(format!(
                        "{relative} names {dependency} (allowed: {allowed:?})"
                    ));
                }
            }
        }
    }
    assert!(broken.is_empty(), "{}", broken.join("\n"));
}

#[test]
fn every_module_says_what_it_is_for_in_a_doc_comment() {
    let root = root();
    let mut undocumented = Vec::new();
    for folder in [
        "schemas", "tables", "bus", "worker", "service", "client", "tests",
    ] {
        for path in files(&root.join(folder), &[".rs"]) {
            let text = std::fs::read_to_string(&path).unwrap();
            let first = text
                .lines()
                .find(|l| !l.trim().is_empty() && !l.starts_with("#!["))
                .unwrap_or("");
            if !first.starts_with("//!") {
                undocumented.push(path.strip_prefix(&root).unwrap().display().to_string());
            }
        }
    }
    assert!(
        undocumented.is_empty(),
        "no //! doc at the top of: {undocumented:?}"
    );
}
