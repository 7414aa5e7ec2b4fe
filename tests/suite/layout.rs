//! The build layout's guards: a target whose test harness is switched off
//! (`test = false`, which saves compiling and linking an empty test binary)
//! must not hold tests that would then never run.

use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`, recursively.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("readable source folder") {
        let path = entry.expect("folder entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Whether Rust source declares a unit test or a test-only module.
fn declares_tests(source: &str) -> bool {
    source
        .lines()
        .map(str::trim_start)
        .any(|l| l.starts_with("#[test]") || l.starts_with("#[cfg(test)]"))
}

/// The targets of one manifest with `test = false`: `(section, path)` where
/// path is the target's root file (the default `src/lib.rs` / `src/main.rs`
/// when the section names none).
fn untested_targets(manifest: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut section = String::new();
    let mut path: Option<String> = None;
    let mut off = false;
    let mut flush = |section: &str, path: &mut Option<String>, off: &mut bool| {
        if *off && (section == "[lib]" || section == "[[bin]]") {
            let default = if section == "[lib]" {
                "src/lib.rs"
            } else {
                "src/main.rs"
            };
            out.push((
                section.to_string(),
                path.clone().unwrap_or_else(|| default.to_string()),
            ));
        }
        *path = None;
        *off = false;
    };
    for line in manifest.lines().map(str::trim) {
        if line.starts_with('[') {
            flush(&section, &mut path, &mut off);
            section = line.to_string();
        } else if let Some(v) = line.strip_prefix("path") {
            path = Some(
                v.trim_start_matches([' ', '='])
                    .trim_matches('"')
                    .to_string(),
            );
        } else if line.replace(' ', "") == "test=false" {
            off = true;
        }
    }
    flush(&section, &mut path, &mut off);
    out
}

#[test]
fn the_manifest_scan_sees_test_false() {
    let m = "[package]\nname = \"x\"\n\n[lib]\ntest = false\n\n[[bin]]\nname = \"y\"\npath = \"src/bin.rs\"\ntest = false\n\n[dependencies]\ntest = false\n";
    assert_eq!(
        untested_targets(m),
        vec![
            ("[lib]".to_string(), "src/lib.rs".to_string()),
            ("[[bin]]".to_string(), "src/bin.rs".to_string())
        ]
    );
    assert!(declares_tests(
        "mod a {\n    #[cfg(test)]\n    mod tests {}\n}"
    ));
    assert!(!declares_tests("// #[test] in a comment\nfn f() {}"));
}

#[test]
fn targets_without_a_test_harness_hold_no_tests() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut crates: Vec<PathBuf> = std::fs::read_dir(root.join("crates"))
        .expect("crates/")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.join("Cargo.toml").is_file())
        .collect();
    crates.push(root.to_path_buf());
    let mut checked = 0;
    for dir in crates {
        let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).expect("manifest");
        for (section, target) in untested_targets(&manifest) {
            // A lib's tests may live in any of its modules; a bin's in its root
            // file (a bin beside a lib here is a thin main).
            let mut files = Vec::new();
            if section == "[lib]" {
                rust_files(&dir.join("src"), &mut files);
                files.retain(|f| !f.ends_with("main.rs") && !f.starts_with(dir.join("src/bin")));
            } else {
                files.push(dir.join(&target));
            }
            for f in files {
                let source = std::fs::read_to_string(&f).expect("source file");
                assert!(
                    !declares_tests(&source),
                    "{} declares tests but {section} in {} has `test = false`: they would never run; remove `test = false`",
                    f.display(),
                    dir.join("Cargo.toml").display()
                );
            }
            checked += 1;
        }
    }
    assert!(
        checked >= 9,
        "expected the workspace's untested targets, found {checked}"
    );
}
