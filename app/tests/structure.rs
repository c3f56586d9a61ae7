//! The structure the docs promise: no import circles, in the backend or the application, and no source
//! file over 500 lines. A module's imports are read from its source (`crate::a::...`, `crate::{a, b}`,
//! `super::sibling`): top-level modules must form no circle, nor must the files of one folder among
//! themselves (a folder's `mod.rs` declares and re-exports its files, so its edges down into them are
//! not counted).
mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

type Graph = BTreeMap<String, BTreeSet<String>>;

/// Every `.rs` file under `src` (except the binaries), as its path parts without the extension.
fn modules(src: &Path) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let rel = p.strip_prefix(src).unwrap().with_extension("");
                let parts: Vec<String> = rel
                    .iter()
                    .map(|c| c.to_string_lossy().into_owned())
                    .collect();
                if parts[0] != "bin" && parts[0] != "lib" {
                    out.push(parts);
                }
            }
        }
    }
    out.sort();
    out
}

/// Source without line comments (doc links name modules without importing them).
fn code(path: &Path) -> String {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Identifiers that follow `prefix` in `text` (`crate::` gives `a` for `crate::a::b`, and `a`, `b` for
/// `crate::{a::x, b}`).
fn after(text: &str, prefix: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (i, _) in text.match_indices(prefix) {
        let rest = &text[i + prefix.len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let inner = &group[..group.find('}').unwrap_or(group.len())];
            for item in inner.split(',') {
                let name: String = item
                    .trim()
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                out.push(name);
            }
        } else {
            out.push(
                rest.chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect(),
            );
        }
    }
    out
}

/// Tarjan's walk: visit order and low link per module, the stack and what is on it.
#[derive(Default)]
struct Tarjan {
    next: usize,
    index: BTreeMap<String, (usize, usize)>,
    stack: Vec<String>,
    on_stack: BTreeSet<String>,
    circles: Vec<Vec<String>>,
}

impl Tarjan {
    fn visit(&mut self, v: &str, g: &Graph) {
        let i = self.next;
        self.next += 1;
        self.index.insert(v.into(), (i, i));
        self.stack.push(v.into());
        self.on_stack.insert(v.into());
        for w in g.get(v).into_iter().flatten() {
            let low = if !self.index.contains_key(w) {
                self.visit(w, g);
                self.index[w].1
            } else if self.on_stack.contains(w) {
                self.index[w].0
            } else {
                continue;
            };
            let e = self.index.get_mut(v).unwrap();
            e.1 = e.1.min(low);
        }
        if self.index[v].0 == self.index[v].1 {
            let mut comp = Vec::new();
            while let Some(w) = self.stack.pop() {
                self.on_stack.remove(&w);
                let done = w == v;
                comp.push(w);
                if done {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                self.circles.push(comp);
            }
        }
    }
}

/// The circles of `g`, each as its modules (strongly connected components of two or more).
fn circles(g: &Graph) -> Vec<Vec<String>> {
    let mut t = Tarjan::default();
    for v in g.keys() {
        if !t.index.contains_key(v) {
            t.visit(v, g);
        }
    }
    t.circles
}

/// The circles among `src`'s top-level modules and among the files of each folder.
fn import_circles(src: &Path) -> Vec<String> {
    let mods = modules(src);
    let tops: BTreeSet<String> = mods.iter().map(|m| m[0].clone()).collect();
    let mut top = Graph::new();
    let mut inner: BTreeMap<String, Graph> = BTreeMap::new();
    for m in &mods {
        let mut path = src.to_path_buf();
        m.iter().for_each(|p| path.push(p));
        let text = code(&path.with_extension("rs"));
        let me = &m[0];
        top.entry(me.clone()).or_default();
        for t in after(&text, "crate::") {
            if tops.contains(&t) && &t != me {
                top.entry(me.clone()).or_default().insert(t);
            }
        }
        if m.len() == 2 && m[1] != "mod" {
            let folder = src.join(me);
            let sibling = |name: &str| {
                folder.join(format!("{name}.rs")).is_file() || folder.join(name).is_dir()
            };
            let g = inner.entry(me.clone()).or_default();
            g.entry(m[1].clone()).or_default();
            let own = format!("crate::{me}::");
            for name in after(&text, "super::")
                .into_iter()
                .chain(after(&text, &own))
            {
                if name != m[1] && sibling(&name) {
                    g.entry(m[1].clone()).or_default().insert(name);
                }
            }
        }
    }
    let mut out: Vec<String> = circles(&top).into_iter().map(|c| c.join(" <-> ")).collect();
    for (folder, g) in &inner {
        out.extend(
            circles(g)
                .into_iter()
                .map(|c| format!("{folder}/: {}", c.join(" <-> "))),
        );
    }
    out
}

#[test]
fn the_backend_has_no_import_circles() {
    let circles = import_circles(&common::root().join("src"));
    assert!(
        circles.is_empty(),
        "import circles in the backend: {circles:?}"
    );
}

#[test]
fn the_checker_finds_a_circle() {
    let g: Graph = [("a", "b"), ("b", "c"), ("c", "a"), ("c", "d")]
        .into_iter()
        .fold(Graph::new(), |mut g, (x, y)| {
            g.entry(x.into()).or_default().insert(y.into());
            g
        });
    assert_eq!(
        circles(&g),
        vec![vec!["a".to_string(), "b".into(), "c".into()]]
    );
}

#[test]
fn the_application_has_no_import_circles() {
    let circles = import_circles(&common::root().join("app/src"));
    assert!(
        circles.is_empty(),
        "import circles in the application: {circles:?}"
    );
}

/// The `.rs` files under `dir`, recursively.
fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn no_source_file_is_over_500_lines() {
    let root = common::root();
    let mut files = Vec::new();
    for dir in [
        "src",
        "tests",
        "benches",
        "examples",
        "app/src",
        "app/tests",
        "app/benches",
    ] {
        rust_files(&root.join(dir), &mut files);
    }
    assert!(files.len() > 100, "{} files", files.len());
    let mut long: Vec<String> = files
        .iter()
        .filter_map(|p| {
            let lines = std::fs::read_to_string(p).unwrap().lines().count();
            let name = p.strip_prefix(&root).unwrap().display().to_string();
            (lines > 500).then(|| format!("{name}: {lines}"))
        })
        .collect();
    long.sort();
    assert!(long.is_empty(), "files over 500 lines: {long:?}");
}
