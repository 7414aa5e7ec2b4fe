//! The crate's module graph, read from its sources: data flows
//! extract -> prepare -> node, so no stage names a later (or earlier) stage's
//! module, and no two modules name each other through any path.

use std::collections::{BTreeMap, BTreeSet};

/// `src/` modules (file stems, `lib` excluded: it is the crate root) and the
/// crate modules each one names (`crate::name`).
fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = BTreeMap::new();
    for entry in std::fs::read_dir(&src).expect("src/") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "rs") {
            let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
            if stem != "lib" {
                files.insert(stem, std::fs::read_to_string(&path).expect("read"));
            }
        }
    }
    let names: BTreeSet<String> = files.keys().cloned().collect();
    files
        .iter()
        .map(|(module, text)| {
            // `use crate::{a, b::C}` and `crate::a::f()` alike.
            let mut named = BTreeSet::new();
            for (i, _) in text.match_indices("crate::") {
                let rest = &text[i + "crate::".len()..];
                let heads: Vec<&str> = match rest.strip_prefix('{') {
                    Some(group) => top_level(group),
                    None => vec![rest],
                };
                for head in heads {
                    let first: String = head
                        .trim()
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if names.contains(&first) && first != *module {
                        named.insert(first);
                    }
                }
            }
            (module.clone(), named)
        })
        .collect()
}

/// The top-level items of a `{...}` group (`group` starts after its `{`).
fn top_level(group: &str) -> Vec<&str> {
    let (mut depth, mut start, mut parts) = (0, 0, Vec::new());
    for (i, c) in group.char_indices() {
        match c {
            '{' => depth += 1,
            '}' if depth == 0 => {
                parts.push(&group[start..i]);
                return parts;
            }
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(&group[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    parts
}

#[test]
fn stages_name_only_earlier_homes() {
    let g = graph();
    println!("{g:?}");
    for (module, forbidden) in [
        ("extract", &["prepare", "node"][..]),
        ("prepare", &["extract", "node"]),
        ("node", &["extract", "prepare"]),
        (
            "view",
            &["extract", "prepare", "node", "uniforms", "pipelines"],
        ),
        (
            "uniforms",
            &["extract", "prepare", "node", "view", "pipelines"],
        ),
    ] {
        let named = g
            .get(module)
            .unwrap_or_else(|| panic!("no src/{module}.rs"));
        for f in forbidden {
            assert!(!named.contains(*f), "{module} names {f}: {named:?}");
        }
    }
}

#[test]
fn no_module_cycle() {
    let g = graph();
    // Depth-first search for a back edge.
    fn visit<'a>(
        g: &'a BTreeMap<String, BTreeSet<String>>,
        m: &'a str,
        path: &mut Vec<&'a str>,
        done: &mut BTreeSet<&'a str>,
    ) {
        if let Some(i) = path.iter().position(|p| *p == m) {
            panic!("module cycle: {:?} -> {m}", &path[i..]);
        }
        if !done.insert(m) {
            return;
        }
        path.push(m);
        for n in g.get(m).into_iter().flatten() {
            visit(g, n, path, done);
        }
        path.pop();
    }
    let mut done = BTreeSet::new();
    for m in g.keys() {
        visit(&g, m, &mut Vec::new(), &mut done);
    }
}

#[test]
fn the_uniform_block_is_packed_in_one_place() {
    // One call of `uniforms::pack` (in extraction); preparation uploads it.
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut calls = Vec::new();
    for entry in std::fs::read_dir(&src).expect("src/") {
        let path = entry.expect("entry").path();
        let text = std::fs::read_to_string(&path).expect("read");
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        for needle in ["pack(", "derive(&", "uniforms::derive"] {
            let n = text.matches(needle).count();
            if n > 0 && stem != "uniforms" {
                calls.push((stem.clone(), needle, n));
            }
        }
    }
    assert_eq!(
        calls,
        vec![("extract".to_string(), "pack(", 1)],
        "{calls:?}"
    );
}
