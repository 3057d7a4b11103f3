//! The folder tree is the data flow: a stage of `crates/xrudder/src` may use the stages before
//! it, never one after it, and no two modules import each other (directly or round a cycle).
//!
//! Every `.rs` file under `src/` is parsed with `syn`; every `crate::…` and `super::…` path
//! (in `use` items, expressions, types and patterns; doc comments are not paths) is resolved to
//! the module it names. A stage is a top-level module; the common modules (`error`, `input`,
//! `output`, `random`, `timing`) may be used by every stage and use no stage themselves.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use syn::visit::Visit;

/// The stages in data-flow order. Index = rank; a module may use ranks ≤ its own.
const STAGES: &[&str] = &[
    "linalg",
    "vehicle",
    "design",
    "environment",
    "navigation",
    "sim",
    "evaluate",
    "report",
];

/// Modules every stage may use; they use nothing but each other (and `error` the stages' own
/// error types, which it wraps).
const COMMON: &[&str] = &["error", "input", "output", "random", "timing"];

/// Items re-exported at the crate root and the module they come from.
const ROOT_ITEMS: &[(&str, &str)] = &[
    ("Error", "error"),
    ("InputError", "error"),
    ("Result", "error"),
];

/// Module path (from the crate root) of a source file: `src/vehicle/file.rs` → `[vehicle, file]`.
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).expect("file under src");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    let last = parts.pop().expect("a file name");
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" {
        parts.push(stem.to_string());
    }
    parts
}

/// Collects the module paths named by `crate::` and `super::` paths in one file.
struct Collector {
    /// Module path of the current (possibly inline) module.
    here: Vec<String>,
    /// (module path of the user, resolved path it names)
    found: Vec<(Vec<String>, Vec<String>)>,
}

impl Collector {
    fn record(&mut self, segments: &[String]) {
        let Some(first) = segments.first() else {
            return;
        };
        let resolved: Vec<String> = match first.as_str() {
            "crate" => segments[1..].to_vec(),
            "super" => {
                let mut base = self.here.clone();
                let mut rest = segments;
                while rest.first().map(String::as_str) == Some("super") {
                    base.pop();
                    rest = &rest[1..];
                }
                base.extend(rest.iter().cloned());
                base
            }
            _ => return,
        };
        self.found.push((self.here.clone(), resolved));
    }

    fn use_tree(&mut self, prefix: &mut Vec<String>, tree: &syn::UseTree) {
        match tree {
            syn::UseTree::Path(p) => {
                prefix.push(p.ident.to_string());
                self.use_tree(prefix, &p.tree);
                prefix.pop();
            }
            syn::UseTree::Name(n) => {
                prefix.push(n.ident.to_string());
                let s = prefix.clone();
                self.record(&s);
                prefix.pop();
            }
            syn::UseTree::Rename(r) => {
                prefix.push(r.ident.to_string());
                let s = prefix.clone();
                self.record(&s);
                prefix.pop();
            }
            syn::UseTree::Glob(_) => {
                let s = prefix.clone();
                self.record(&s);
            }
            syn::UseTree::Group(g) => {
                for t in &g.items {
                    self.use_tree(prefix, t);
                }
            }
        }
    }
}

impl<'ast> Visit<'ast> for Collector {
    fn visit_item_use(&mut self, u: &'ast syn::ItemUse) {
        let mut prefix = Vec::new();
        self.use_tree(&mut prefix, &u.tree);
    }

    fn visit_path(&mut self, p: &'ast syn::Path) {
        let segments: Vec<String> = p.segments.iter().map(|s| s.ident.to_string()).collect();
        self.record(&segments);
        syn::visit::visit_path(self, p);
    }

    fn visit_item_mod(&mut self, m: &'ast syn::ItemMod) {
        self.here.push(m.ident.to_string());
        syn::visit::visit_item_mod(self, m);
        self.here.pop();
    }
}

/// Every (user module, used module) pair in the source tree `src`, modules cut to `depth`
/// segments.
fn edges_of(files: &[(Vec<String>, String)]) -> Vec<(Vec<String>, Vec<String>, String)> {
    let mut out = Vec::new();
    for (module, text) in files {
        let ast = syn::parse_file(text).unwrap_or_else(|e| panic!("{module:?}: {e}"));
        let mut c = Collector {
            here: module.clone(),
            found: Vec::new(),
        };
        c.visit_file(&ast);
        for (user, used) in c.found {
            out.push((user, used, module.join("::")));
        }
    }
    out
}

/// The stage (top-level module) a resolved path belongs to, with root re-exports mapped.
fn stage_of(path: &[String]) -> Option<String> {
    let first = path.first()?;
    if let Some((_, m)) = ROOT_ITEMS.iter().find(|(item, _)| item == first) {
        return Some(m.to_string());
    }
    Some(first.clone())
}

/// Layering violations: a use of a later stage, or a common module using a stage.
fn violations(files: &[(Vec<String>, String)]) -> Vec<String> {
    let rank = |s: &str| STAGES.iter().position(|x| *x == s);
    let mut bad = Vec::new();
    for (user, used, file) in edges_of(files) {
        let (Some(from), Some(to)) = (user.first(), stage_of(&used)) else {
            continue;
        };
        if COMMON.contains(&from.as_str()) {
            // The crate's error enum wraps each stage's own error type, and nothing else.
            let wraps_error = used.last().is_some_and(|s| s.ends_with("Error"));
            if !COMMON.contains(&to.as_str()) && !wraps_error {
                bad.push(format!(
                    "{file}: common module `{from}` uses stage `{to}` ({})",
                    used.join("::")
                ));
            }
            continue;
        }
        if COMMON.contains(&to.as_str()) {
            continue;
        }
        match (rank(from), rank(&to)) {
            (Some(a), Some(b)) if b > a => bad.push(format!(
                "{file}: stage `{from}` reaches the later stage `{to}` ({})",
                used.join("::")
            )),
            (None, _) => bad.push(format!("{file}: `{from}` is neither a stage nor common")),
            (_, None) => bad.push(format!(
                "{file}: uses `{}`, which is neither a stage nor common",
                used.join("::")
            )),
            _ => {}
        }
    }
    bad
}

/// Import cycles between second-level modules (`vehicle::file`, `sim::runner`, …): each cycle
/// as the list of modules round it.
fn cycles(files: &[(Vec<String>, String)]) -> Vec<Vec<String>> {
    let known: BTreeSet<Vec<String>> = files
        .iter()
        .map(|(m, _)| m.iter().take(2).cloned().collect())
        .collect();
    let mut graph: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for (user, used, _) in edges_of(files) {
        let from: Vec<String> = user.iter().take(2).cloned().collect();
        // The longest known module prefix of the used path (items are not modules).
        let to = (1..=used.len().min(2))
            .rev()
            .map(|n| used[..n].to_vec())
            .find(|p| known.contains(p));
        if let Some(to) = to {
            if to != from && !from.starts_with(&to) && !to.starts_with(&from) {
                graph.entry(from).or_default().insert(to);
            }
        }
    }
    // Depth-first search for back edges.
    let mut found = Vec::new();
    let mut state: BTreeMap<Vec<String>, u8> = BTreeMap::new();
    fn dfs(
        n: &Vec<String>,
        graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        state: &mut BTreeMap<Vec<String>, u8>,
        stack: &mut Vec<Vec<String>>,
        found: &mut Vec<Vec<String>>,
    ) {
        state.insert(n.clone(), 1);
        stack.push(n.clone());
        for m in graph.get(n).into_iter().flatten() {
            match state.get(m).copied().unwrap_or(0) {
                0 => dfs(m, graph, state, stack, found),
                1 => {
                    let i = stack.iter().position(|x| x == m).unwrap_or(0);
                    found.push(stack[i..].iter().map(|p| p.join("::")).collect());
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n.clone(), 2);
    }
    let nodes: Vec<Vec<String>> = graph.keys().cloned().collect();
    for n in &nodes {
        if state.get(n).copied().unwrap_or(0) == 0 {
            dfs(n, &graph, &mut state, &mut Vec::new(), &mut found);
        }
    }
    found
}

fn rs_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("readable src dir") {
        let p = e.expect("dir entry").path();
        if p.is_dir() {
            rs_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

fn crate_sources() -> Vec<(Vec<String>, String)> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rs_files(&src, &mut files);
    files.sort();
    files
        .iter()
        .map(|f| {
            (
                module_of(&src, f),
                std::fs::read_to_string(f).expect("readable source"),
            )
        })
        .collect()
}

#[test]
fn no_stage_reaches_a_later_stage() {
    let files = crate_sources();
    assert!(files.len() > 30, "found only {} source files", files.len());
    let bad = violations(&files);
    assert!(bad.is_empty(), "layering violations:\n{}", bad.join("\n"));
}

#[test]
fn every_top_level_module_is_a_stage_or_common() {
    for (m, _) in crate_sources() {
        if let Some(top) = m.first() {
            assert!(
                STAGES.contains(&top.as_str()) || COMMON.contains(&top.as_str()),
                "src/{} is in no stage: add it to STAGES or COMMON in tests/layering.rs",
                m.join("/")
            );
        }
    }
}

#[test]
fn no_import_cycle_between_modules() {
    let c = cycles(&crate_sources());
    assert!(c.is_empty(), "import cycles: {c:?}");
}

/// The checker itself must be able to fail: a synthetic tree with a design module that reaches
/// the simulator (and is used by it: a cycle too), a common module that uses a stage, and a
/// two-module cycle inside a stage.
#[test]
fn the_checker_finds_planted_violations() {
    let m = |p: &str| p.split("::").map(str::to_string).collect::<Vec<_>>();
    let files = vec![
        (m("design::lqr"), "use crate::sim::runner::run;".to_string()),
        (
            m("error"),
            "fn f() { let _ = crate::vehicle::params::N_FINS; }".to_string(),
        ),
        (
            m("vehicle::params"),
            "use super::model::State; mod tests { use super::super::trim; }".to_string(),
        ),
        (
            m("vehicle::model"),
            "use crate::vehicle::params::N_FINS;".to_string(),
        ),
        (m("vehicle::trim"), "".to_string()),
        (m("sim::runner"), "use crate::design::lqr::x;".to_string()),
    ];
    let bad = violations(&files);
    assert_eq!(bad.len(), 2, "{bad:?}");
    assert!(bad[0].contains("stage `design` reaches the later stage `sim`"));
    assert!(bad[1].contains("common module `error` uses stage `vehicle`"));
    let c = cycles(&files);
    let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    assert_eq!(
        c,
        vec![
            names(&["design::lqr", "sim::runner"]),
            names(&["vehicle::params", "vehicle::model"]),
        ]
    );
}
