//! The crate's layers (ARCHITECTURE.md): every module imports only from its own layer or the layers below it, and
//! the modules of the library form no import cycle. Read from the source, so a new upward `use` fails here.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Top-level modules by layer, lowest first. `lib.rs` (the facade) may name any of them.
const LAYERS: &[&[&str]] = &[
    &["parallel"],
    &["geometry"],
    &["linalg"],
    &["field"],
    &["parameterization"],
    &["hexdom"],
    &["io"],
    &["tetrahedralize", "generate"],
    &["viewer"],
    &["web", "render"],
];

fn layer_of(top: &str) -> Option<usize> {
    LAYERS.iter().position(|layer| layer.contains(&top))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("src is readable") {
        let path = entry.expect("directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The module path of a source file under `src/`: `field/optimize/mod.rs` → `["field", "optimize"]`.
fn module_of(relative: &Path) -> Vec<String> {
    let mut parts: Vec<String> = relative.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    let file = parts.pop().unwrap_or_default();
    let stem = file.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" {
        parts.push(stem.to_string());
    }
    parts
}

/// The code of a file without comments (doc links name modules without importing them) and string literals.
fn code_lines(text: &str) -> impl Iterator<Item = (usize, String)> + '_ {
    text.lines().enumerate().filter_map(|(i, line)| {
        let code = match line.find("//") {
            Some(k) => &line[..k],
            None => line,
        };
        let mut kept = String::new();
        let mut in_string = false;
        let mut previous = ' ';
        for c in code.chars() {
            if c == '"' && previous != '\\' {
                in_string = !in_string;
            } else if !in_string {
                kept.push(c);
            }
            previous = c;
        }
        (!kept.trim().is_empty()).then_some((i + 1, kept))
    })
}

/// The first two segments of every `crate::a::b` path in `line` (`b` empty when the path stops at `a`).
fn crate_paths(line: &str) -> Vec<(String, String)> {
    let mut found = Vec::new();
    let mut rest = line;
    while let Some(k) = rest.find("crate::") {
        let before = rest[..k].chars().last();
        rest = &rest[k + "crate::".len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue; // `crossframe::` or another identifier ending in "crate"
        }
        let segment = |s: &str| s.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect::<String>();
        let first = segment(rest);
        let after = &rest[first.len()..];
        let second = after.strip_prefix("::").map(segment).unwrap_or_default();
        found.push((first, second));
    }
    found
}

struct Source {
    module: Vec<String>,
    path: PathBuf,
    text: String,
}

fn library_sources() -> Vec<Source> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    files
        .into_iter()
        .filter_map(|path| {
            let relative = path.strip_prefix(&src).expect("under src").to_path_buf();
            // The CLI is a separate crate on top of the library.
            if relative.starts_with("bin") {
                return None;
            }
            let text = std::fs::read_to_string(&path).expect("source is UTF-8");
            Some(Source { module: module_of(&relative), path: relative, text })
        })
        .collect()
}

#[test]
fn every_module_imports_only_from_its_layer_or_below() {
    let sources = library_sources();
    assert!(sources.len() > 20, "found only {} source files", sources.len());
    let mut violations = Vec::new();
    for source in &sources {
        let Some(top) = source.module.first() else { continue }; // lib.rs: the facade
        let own = layer_of(top).unwrap_or_else(|| panic!("{}: module `{top}` is in no layer", source.path.display()));
        for (line, code) in code_lines(&source.text) {
            for (first, _) in crate_paths(&code) {
                let Some(target) = layer_of(&first) else {
                    violations.push(format!("{}:{line}: `crate::{first}` is in no layer", source.path.display()));
                    continue;
                };
                if target > own {
                    violations.push(format!(
                        "{}:{line}: `{top}` (layer {own}) imports `crate::{first}` (layer {target})",
                        source.path.display()
                    ));
                }
            }
        }
    }
    assert!(violations.is_empty(), "upward imports:\n{}", violations.join("\n"));
}

#[test]
fn the_modules_form_no_import_cycle() {
    let sources = library_sources();
    // Units: the top-level modules' direct children (`field::energy`), or the top-level module itself.
    let known: BTreeSet<Vec<String>> = sources.iter().map(|s| s.module.iter().take(2).cloned().collect()).collect();
    let unit = |first: &str, second: &str| -> Vec<String> {
        let child = vec![first.to_string(), second.to_string()];
        if known.contains(&child) {
            child
        } else {
            vec![first.to_string()]
        }
    };
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for source in &sources {
        if source.module.is_empty() {
            continue;
        }
        let from: Vec<String> = source.module.iter().take(2).cloned().collect();
        for (_, code) in code_lines(&source.text) {
            let mut targets: Vec<Vec<String>> = crate_paths(&code).iter().map(|(a, b)| unit(a, b)).collect();
            // `super::x` from a top-level module's child names a sibling.
            if source.module.len() == 2 {
                let mut rest = code.as_str();
                while let Some(k) = rest.find("super::") {
                    rest = &rest[k + "super::".len()..];
                    let name: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
                    targets.push(unit(&source.module[0], &name));
                }
            }
            for to in targets {
                // A module's own `mod.rs` declares its children: that is containment, not an import.
                if to != from && !(to.len() == 1 && from.starts_with(&to)) {
                    edges.entry(from.clone()).or_default().insert(to);
                }
            }
        }
    }
    // Depth-first search for a back edge.
    fn visit(
        node: &Vec<String>,
        edges: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        state: &mut BTreeMap<Vec<String>, u8>,
        stack: &mut Vec<Vec<String>>,
    ) -> Option<Vec<Vec<String>>> {
        state.insert(node.clone(), 1);
        stack.push(node.clone());
        for next in edges.get(node).into_iter().flatten() {
            match state.get(next) {
                Some(1) => {
                    let start = stack.iter().position(|n| n == next).unwrap_or(0);
                    let mut cycle = stack[start..].to_vec();
                    cycle.push(next.clone());
                    return Some(cycle);
                }
                Some(_) => {}
                None => {
                    if let Some(cycle) = visit(next, edges, state, stack) {
                        return Some(cycle);
                    }
                }
            }
        }
        stack.pop();
        state.insert(node.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for node in edges.keys() {
        if !state.contains_key(node) {
            if let Some(cycle) = visit(node, &edges, &mut state, &mut Vec::new()) {
                let names: Vec<String> = cycle.iter().map(|m| m.join("::")).collect();
                panic!("import cycle: {}", names.join(" → "));
            }
        }
    }
}

#[test]
fn the_scanner_finds_paths_and_ignores_comments() {
    assert_eq!(crate_paths("use crate::field::sh::Sh9;"), vec![("field".to_string(), "sh".to_string())]);
    assert_eq!(crate_paths("x(crate::io::RawTetMesh)"), vec![("io".to_string(), "RawTetMesh".to_string())]);
    assert!(crate_paths("use crossframe::field::sh;").is_empty());
    let lines: Vec<_> = code_lines("// crate::web\nlet s = \"crate::web\";\ncrate::io::x(); // crate::web").collect();
    assert_eq!(lines.len(), 2);
    assert!(lines.iter().all(|(_, l)| !l.contains("web")));
}
