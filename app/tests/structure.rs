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

/// The module paths `text` (the file at module path `me`) imports: `crate::a::b` as `[a, b]`, and
/// `super::x` resolved against `me`'s parent. Only the leading identifiers count.
fn imports(text: &str, me: &[String]) -> Vec<Vec<String>> {
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    let path_at = |rest: &str| -> Vec<String> {
        rest.split("::")
            .map(|p| p.chars().take_while(|&c| ident(c)).collect::<String>())
            .take_while(|p| !p.is_empty())
            .collect()
    };
    let mut out = Vec::new();
    for (prefix, base) in [
        ("crate::", Vec::new()),
        // A file's `super` is its folder's parent module; a folder's mod.rs's is the one above.
        ("super::", {
            let mut b = me.to_vec();
            b.pop();
            if me.last().is_some_and(|l| l == "mod") {
                b.pop();
            }
            b
        }),
    ] {
        for (i, _) in text.match_indices(prefix) {
            if i > 0 && text[..i].ends_with(|c: char| ident(c) || c == ':') {
                continue;
            }
            let rest = &text[i + prefix.len()..];
            let heads: Vec<Vec<String>> = if let Some(group) = rest.strip_prefix('{') {
                let inner = &group[..group.find('}').unwrap_or(group.len())];
                inner.split(',').map(|item| path_at(item.trim())).collect()
            } else {
                vec![path_at(rest)]
            };
            for h in heads.into_iter().filter(|h| !h.is_empty()) {
                let mut p = base.clone();
                p.extend(h);
                out.push(p);
            }
        }
    }
    out
}

/// The import graph among the children of every folder (the crate root is the folder `""`): a file
/// under `a/x` importing `a/y/...` is an edge `x -> y` in folder `a`. A folder's `mod.rs` declares and
/// re-exports its files, so its edges down into them are not counted.
fn folder_graphs(src: &Path) -> BTreeMap<String, Graph> {
    let mods = modules(src);
    let exists = |path: &[String]| {
        let mut p = src.to_path_buf();
        path.iter().for_each(|x| p.push(x));
        p.with_extension("rs").is_file() || p.is_dir()
    };
    let mut graphs: BTreeMap<String, Graph> = BTreeMap::new();
    for m in &mods {
        let mut path = src.to_path_buf();
        m.iter().for_each(|p| path.push(p));
        let text = code(&path.with_extension("rs"));
        let own = if m.last().is_some_and(|l| l == "mod") {
            &m[..m.len() - 1]
        } else {
            &m[..]
        };
        for depth in 0..own.len() {
            let folder = own[..depth].join("/");
            graphs
                .entry(folder)
                .or_default()
                .entry(own[depth].clone())
                .or_default();
        }
        for imp in imports(&text, m) {
            let common = own.iter().zip(&imp).take_while(|(a, b)| a == b).count();
            if common >= own.len() || common >= imp.len() || !exists(&imp[..=common]) {
                continue;
            }
            let folder = own[..common].join("/");
            graphs
                .entry(folder)
                .or_default()
                .entry(own[common].clone())
                .or_default()
                .insert(imp[common].clone());
        }
    }
    graphs
}

/// The circles among the children of every folder of `src`.
fn import_circles(src: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for (folder, g) in folder_graphs(src) {
        out.extend(
            circles(&g)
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

/// The application's top-level modules, from the bottom layer up: each may import only those before it.
const LAYERS: &[&[&str]] = &[
    &["error"],
    &["io"],
    &["dataset", "plot"],
    &["config"],
    &["stages", "simulate"],
    &["pipeline"],
    &["run_folder"],
    &["commands"],
];

#[test]
fn the_application_layers_import_only_downwards() {
    let src = common::root().join("app/src");
    let graphs = folder_graphs(&src);
    let top = &graphs[""];
    let layer = |m: &str| LAYERS.iter().position(|l| l.contains(&m));
    let mut up = Vec::new();
    for (from, tos) in top {
        let lf = layer(from).unwrap_or_else(|| panic!("{from} is in no layer"));
        for to in tos {
            let lt = layer(to).unwrap_or_else(|| panic!("{to} is in no layer"));
            if lt > lf {
                up.push(format!("{from} -> {to}"));
            }
        }
    }
    assert!(up.is_empty(), "imports that run up a layer: {up:?}");
    assert!(
        top.len() <= 10,
        "lib.rs lists {} top-level modules: {:?}",
        top.len(),
        top.keys()
    );
    // The layer order says it: the stages know nothing of the pipeline that runs them, and each
    // has a module of its own.
    assert!(
        graphs["stages"].len() >= 10,
        "{:?}",
        graphs["stages"].keys()
    );
}

#[test]
fn the_checker_reads_nested_and_grouped_imports() {
    let me: Vec<String> = ["stages", "loops", "index"].map(String::from).to_vec();
    let got = imports(
        "use crate::config::{Config, X};\nuse super::offsets::densest_ball;\nuse crate::{io::output, dataset};\nuse rfslam_graph::crate::no;",
        &me,
    );
    // A group counts as its module: only the first identifiers before `{` matter for the edges.
    let want: Vec<Vec<String>> = [
        vec!["config"],
        vec!["io", "output"],
        vec!["dataset"],
        vec!["stages", "loops", "offsets", "densest_ball"],
    ]
    .iter()
    .map(|v| v.iter().map(|s| s.to_string()).collect())
    .collect();
    let mut got = got;
    got.sort();
    let mut want = want;
    want.sort();
    assert_eq!(got, want);
}
