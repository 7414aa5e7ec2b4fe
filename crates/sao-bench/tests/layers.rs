//! The harness's modules depend on each other in one direction: every
//! `crate::<module>` path in a module's code (comments aside, strings such
//! as serde's `serialize_with` included) is an edge, and the graph has no
//! circle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The modules `src/lib.rs` declares.
fn modules(lib: &str) -> Vec<String> {
    lib.lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod "))
        .map(|m| m.trim_end_matches(';').to_string())
        .collect()
}

/// The crate-level modules `source` names through `crate::` paths, grouped
/// imports (`use crate::{a::X, b::{Y, Z}}`) included.
fn references(source: &str, modules: &[String]) -> BTreeSet<String> {
    let code: String = source
        .lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n");
    let mut found = BTreeSet::new();
    let mut rest = code.as_str();
    while let Some(i) = rest.find("crate::") {
        rest = &rest[i + "crate::".len()..];
        let names: Vec<String> = if let Some(group) = rest.strip_prefix('{') {
            // Top-level names of the group: the first identifier of each
            // comma-separated item at brace depth 0.
            let mut depth = 0;
            let mut items = vec![String::new()];
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => items.push(String::new()),
                    _ if depth == 0 => items.last_mut().unwrap().push(c),
                    _ => {}
                }
            }
            items
                .iter()
                .map(|i| {
                    i.trim()
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect()
                })
                .collect()
        } else {
            vec![
                rest.chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect(),
            ]
        };
        found.extend(names.into_iter().filter(|n| modules.contains(n)));
    }
    found
}

/// A circle in `graph` (module -> modules it names), as the path around it.
fn circle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        m: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|p| p == m) {
            let mut c = path[i..].to_vec();
            c.push(m.to_string());
            return Some(c);
        }
        if done.contains(m) {
            return None;
        }
        path.push(m.to_string());
        for next in graph.get(m).into_iter().flatten() {
            if let Some(c) = visit(next, graph, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(m.to_string());
        None
    }
    let mut done = BTreeSet::new();
    graph
        .keys()
        .find_map(|m| visit(m, graph, &mut Vec::new(), &mut done))
}

#[test]
fn the_harness_modules_have_no_import_circle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let lib = std::fs::read_to_string(src.join("lib.rs")).unwrap();
    let mods = modules(&lib);
    assert!(mods.len() >= 8, "lib.rs declares {mods:?}");
    let graph: BTreeMap<String, BTreeSet<String>> = mods
        .iter()
        .map(|m| {
            let path = src.join(format!("{m}.rs"));
            let source = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let mut refs = references(&source, &mods);
            refs.remove(m);
            (m.clone(), refs)
        })
        .collect();
    // The layering lib.rs documents: these read no other module.
    for leaf in ["config", "stats", "scenes", "timer", "images", "converged"] {
        assert_eq!(
            graph[leaf],
            BTreeSet::new(),
            "{leaf} names {:?}",
            graph[leaf]
        );
    }
    for (m, refs) in &graph {
        for r in refs {
            assert!(
                !["sweep", "vertex_ao", "calibrate", "plots", "report"].contains(&r.as_str())
                    || (m == "report" && r == "plots"),
                "{m} reaches up to {r}"
            );
        }
    }
    assert_eq!(circle(&graph), None, "graph: {graph:?}");
}

#[test]
fn the_circle_finder_finds_circles_and_grouped_imports() {
    let mods: Vec<String> = ["a", "b", "c"].map(String::from).to_vec();
    assert_eq!(
        references("use crate::{a::X, b::{Y, Z}};\n// crate::c\n", &mods),
        ["a", "b"].map(String::from).into()
    );
    assert_eq!(
        references("#[serde(with = \"crate::c::f\")]", &mods),
        ["c"].map(String::from).into()
    );
    let g = |edges: &[(&str, &str)]| {
        let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (a, b) in edges {
            g.entry(a.to_string()).or_default().insert(b.to_string());
            g.entry(b.to_string()).or_default();
        }
        g
    };
    assert_eq!(circle(&g(&[("a", "b"), ("b", "c")])), None);
    assert_eq!(
        circle(&g(&[("a", "b"), ("b", "c"), ("c", "a")])),
        Some(["a", "b", "c", "a"].map(String::from).to_vec())
    );
}
