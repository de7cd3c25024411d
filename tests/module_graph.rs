//! The crate's modules form layers: no import cycle among the top-level modules, nor
//! among the IK's files. Edges are read from the code outside test modules: a
//! `crate::NAME` path names a top-level module, and inside `src/ik/` a `super::name`
//! path, or a `super::Item` re-exported by `ik/mod.rs`, names a sibling file.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The code of a file without its test module and its comments.
fn code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let text = &text[..text.find("#[cfg(test)]").unwrap_or(text.len())];
    text.lines()
        .map(|l| l.split("//").next().unwrap())
        .collect::<Vec<_>>()
        .join("\n")
}

/// Every `prefix` followed by an identifier in `text`: the identifiers.
fn after<'a>(text: &'a str, prefix: &str) -> Vec<&'a str> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find(prefix) {
        let before_ok = i == 0
            || !rest[..i]
                .chars()
                .next_back()
                .is_some_and(|c| c.is_alphanumeric() || c == '_');
        rest = &rest[i + prefix.len()..];
        let end = rest
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        if before_ok && end > 0 {
            out.push(&rest[..end]);
        }
    }
    out
}

type Graph = BTreeMap<String, BTreeSet<String>>;

/// The modules on some cycle of `g` (Tarjan's strongly connected components of more
/// than one module), each component sorted.
fn cycles(g: &Graph) -> Vec<Vec<String>> {
    struct T<'a> {
        g: &'a Graph,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a str) {
        let i = t.index.len();
        t.index.insert(v, i);
        t.low.insert(v, i);
        t.stack.push(v);
        t.on.insert(v);
        for w in t.g.get(v).into_iter().flatten() {
            let w = w.as_str();
            if !t.index.contains_key(w) {
                visit(t, w);
                let lw = t.low[w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if t.on.contains(w) {
                let iw = t.index[w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = t.stack.pop() {
                t.on.remove(w);
                comp.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                t.out.push(comp);
            }
        }
    }
    let mut t = T {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in g.keys() {
        if !t.index.contains_key(v.as_str()) {
            visit(&mut t, v);
        }
    }
    t.out
}

fn top_level_graph() -> Graph {
    let src = common::root().join("src");
    let mut files = Vec::new();
    common::files_under(&src, "rs", &mut files);
    let mut g = Graph::new();
    for f in files {
        let rel = f.strip_prefix(&src).unwrap();
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let module = first.trim_end_matches(".rs").to_string();
        if module == "main" || module == "lib" || module == "cli" {
            continue;
        }
        for dep in after(&code(&f), "crate::") {
            if dep != module {
                g.entry(module.clone()).or_default().insert(dep.to_string());
            }
        }
    }
    g
}

fn ik_graph() -> Graph {
    let dir = common::root().join("src/ik");
    let mod_rs = code(&dir.join("mod.rs"));
    let files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| {
            let n = e.ok()?.file_name().into_string().ok()?;
            (n.ends_with(".rs") && n != "mod.rs").then(|| n.trim_end_matches(".rs").to_string())
        })
        .collect();
    // `pub use file::{Item, ...}` in mod.rs: which file each re-exported item is from
    let mut home: BTreeMap<String, String> = BTreeMap::new();
    for stmt in mod_rs.split("pub use ").skip(1) {
        let stmt = &stmt[..stmt.find(';').unwrap_or(stmt.len())];
        if let Some((file, items)) = stmt.split_once("::") {
            for item in items.split(|c: char| !(c.is_alphanumeric() || c == '_')) {
                if !item.is_empty() {
                    home.insert(item.to_string(), file.trim().to_string());
                }
            }
        }
    }
    let mut g = Graph::new();
    for f in &files {
        let text = code(&dir.join(format!("{f}.rs")));
        let mut deps: Vec<&str> = after(&text, "super::");
        deps.extend(after(&text, "crate::ik::"));
        // `use super::{A, b::C}` lists
        for list in text.split("use super::{").skip(1) {
            deps.extend(
                list[..list.find('}').unwrap_or(0)]
                    .split(|c: char| !(c.is_alphanumeric() || c == '_'))
                    .filter(|w| !w.is_empty()),
            );
        }
        for d in deps {
            let target = if files.iter().any(|x| x == d) {
                Some(d.to_string())
            } else {
                home.get(d).cloned()
            };
            if let Some(t) = target.filter(|t| t != f) {
                g.entry(f.clone()).or_default().insert(t);
            }
        }
    }
    g
}

#[test]
fn the_top_level_modules_have_no_import_cycle() {
    let g = top_level_graph();
    assert!(g.len() >= 12, "{g:?}");
    assert!(g["sweep"].contains("verdict") && g["robot"].contains("math"));
    let c = cycles(&g);
    assert!(c.is_empty(), "import cycles: {c:?}");
}

#[test]
fn the_ik_files_have_no_import_cycle() {
    let g = ik_graph();
    assert!(
        g["trajectory"].contains("follow") && g["solve"].contains("data"),
        "{g:?}"
    );
    let c = cycles(&g);
    assert!(c.is_empty(), "import cycles in ik/: {c:?}");
}

#[test]
fn a_cycle_is_found() {
    let mut g = top_level_graph();
    g.entry("math".into()).or_default().insert("sweep".into());
    let c = cycles(&g);
    assert!(
        c.iter()
            .any(|comp| comp.contains(&"math".to_string()) && comp.contains(&"sweep".to_string())),
        "{c:?}"
    );
}
