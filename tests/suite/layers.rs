//! The module graph of `src/` and of `fmu/src` is a stack: no module uses one that uses
//! it back (directly or around a circle), and in `src/` no layer uses a layer above it
//! (`kernels` < `setup` < `solver` < `run`, the crate root on top).
//!
//! The graph is read from the source with `syn`: every `mod` (files and inline modules,
//! `#[cfg(test)]` modules left out, as a build leaves them out), and every path that names
//! a module of the crate (`use` trees, `crate::`, `super::`, `self::` and child-module
//! paths in types and expressions), each reduced to the deepest module it names. So a use
//! of `crate::solver::records::BreakEvent` is an arrow to `solver::records`, and a use of
//! `crate::solver::Solver` an arrow to `solver`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use syn::visit::Visit;

/// A module: its path from the crate root (empty for the root) and the paths it uses.
#[derive(Default)]
struct Graph {
    /// module path -> (the module paths it uses -> one source path that ties them)
    uses: BTreeMap<Vec<String>, BTreeMap<Vec<String>, String>>,
}

fn is_cfg_test(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| {
        a.path().is_ident("cfg")
            && a.parse_args::<syn::Meta>()
                .is_ok_and(|m| m.path().is_ident("test"))
    })
}

/// The file of `mod name;` declared in `file` (Rust 2018 rules: `name.rs` or
/// `name/mod.rs` beside a `mod.rs` / `lib.rs`, under `stem/` beside any other file).
fn child_file(file: &Path, name: &str) -> PathBuf {
    let dir = file.parent().expect("a file has a folder");
    let stem = file.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    let base = if stem == "mod" || stem == "lib" {
        dir.to_path_buf()
    } else {
        dir.join(stem)
    };
    let flat = base.join(format!("{name}.rs"));
    if flat.exists() {
        flat
    } else {
        base.join(name).join("mod.rs")
    }
}

/// Read the module at `path` (its items) and its children into `modules`.
fn read_module(
    file: &Path,
    path: Vec<String>,
    items: &[syn::Item],
    modules: &mut BTreeMap<Vec<String>, Vec<syn::Item>>,
) {
    modules.insert(path.clone(), items.to_vec());
    for item in items {
        let syn::Item::Mod(m) = item else { continue };
        if is_cfg_test(&m.attrs) {
            continue;
        }
        let mut child = path.clone();
        child.push(m.ident.to_string());
        match &m.content {
            Some((_, inner)) => read_module(file, child, inner, modules),
            None => {
                let f = child_file(file, &m.ident.to_string());
                let text =
                    std::fs::read_to_string(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
                let parsed =
                    syn::parse_file(&text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
                read_module(&f, child, &parsed.items, modules);
            }
        }
    }
}

/// Every path a module's items name (use trees flattened), as segment lists.
#[derive(Default)]
struct Paths(Vec<Vec<String>>);

impl<'a> Visit<'a> for Paths {
    fn visit_item_mod(&mut self, _: &'a syn::ItemMod) {
        // a child module's paths are its own
    }
    fn visit_item_use(&mut self, u: &'a syn::ItemUse) {
        fn flatten(t: &syn::UseTree, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
            match t {
                syn::UseTree::Path(p) => {
                    prefix.push(p.ident.to_string());
                    flatten(&p.tree, prefix, out);
                    prefix.pop();
                }
                syn::UseTree::Name(n) => {
                    let mut v = prefix.clone();
                    if n.ident != "self" {
                        v.push(n.ident.to_string());
                    }
                    out.push(v);
                }
                syn::UseTree::Rename(r) => {
                    let mut v = prefix.clone();
                    v.push(r.ident.to_string());
                    out.push(v);
                }
                syn::UseTree::Glob(_) => out.push(prefix.clone()),
                syn::UseTree::Group(g) => {
                    for t in &g.items {
                        flatten(t, prefix, out);
                    }
                }
            }
        }
        flatten(&u.tree, &mut Vec::new(), &mut self.0);
    }
    fn visit_visibility(&mut self, _: &'a syn::Visibility) {
        // `pub(crate)`, `pub(super)`: a visibility, not a use
    }
    fn visit_path(&mut self, p: &'a syn::Path) {
        self.0
            .push(p.segments.iter().map(|s| s.ident.to_string()).collect());
        syn::visit::visit_path(self, p);
    }
    fn visit_item_fn(&mut self, f: &'a syn::ItemFn) {
        if !is_cfg_test(&f.attrs) {
            syn::visit::visit_item_fn(self, f);
        }
    }
    fn visit_item_impl(&mut self, i: &'a syn::ItemImpl) {
        if !is_cfg_test(&i.attrs) {
            syn::visit::visit_item_impl(self, i);
        }
    }
}

/// The deepest module of `modules` that `path`, written in module `at`, names.
fn resolve(
    at: &[String],
    path: &[String],
    modules: &BTreeMap<Vec<String>, Vec<syn::Item>>,
) -> Option<Vec<String>> {
    let (mut base, rest): (Vec<String>, &[String]) = match path.first().map(String::as_str) {
        Some("crate") => (Vec::new(), &path[1..]),
        Some("self") => (at.to_vec(), &path[1..]),
        Some("super") => {
            let mut b = at.to_vec();
            let mut i = 0;
            while path.get(i).map(String::as_str) == Some("super") {
                b.pop();
                i += 1;
            }
            (b, &path[i..])
        }
        Some(first) => {
            // a child module of `at` by its bare name
            let mut child = at.to_vec();
            child.push(first.to_string());
            if !modules.contains_key(&child) {
                return None;
            }
            (at.to_vec(), path)
        }
        None => return None,
    };
    for seg in rest {
        let mut next = base.clone();
        next.push(seg.clone());
        if modules.contains_key(&next) {
            base = next;
        } else {
            break;
        }
    }
    Some(base)
}

fn graph_of(lib: &Path) -> Graph {
    let text = std::fs::read_to_string(lib).expect("the crate root");
    let root = syn::parse_file(&text).expect("the crate root parses");
    let mut modules = BTreeMap::new();
    read_module(lib, Vec::new(), &root.items, &mut modules);
    let mut g = Graph::default();
    for (at, items) in &modules {
        let mut paths = Paths::default();
        for item in items {
            paths.visit_item(item);
        }
        let entry = g.uses.entry(at.clone()).or_default();
        for p in &paths.0 {
            if let Some(to) = resolve(at, p, &modules) {
                // a module using itself or one of its own children is not an arrow back
                if to != *at && !to.starts_with(at) {
                    entry.entry(to).or_insert_with(|| p.join("::"));
                }
            }
        }
    }
    g
}

fn name(m: &[String]) -> String {
    if m.is_empty() {
        "crate".into()
    } else {
        m.join("::")
    }
}

/// The circles of the graph (strongly connected components of more than one module),
/// each with the arrows that make it.
fn circles(g: &Graph) -> Vec<String> {
    // Tarjan's algorithm, iterative over a small graph: plain recursion is fine here
    struct T<'g> {
        g: &'g Graph,
        index: BTreeMap<&'g Vec<String>, usize>,
        low: BTreeMap<&'g Vec<String>, usize>,
        stack: Vec<&'g Vec<String>>,
        on: BTreeSet<&'g Vec<String>>,
        out: Vec<Vec<&'g Vec<String>>>,
    }
    fn visit<'g>(t: &mut T<'g>, v: &'g Vec<String>) {
        let i = t.index.len();
        t.index.insert(v, i);
        t.low.insert(v, i);
        t.stack.push(v);
        t.on.insert(v);
        if let Some(edges) = t.g.uses.get(v) {
            for w in edges.keys() {
                let Some((w, _)) = t.g.uses.get_key_value(w) else {
                    continue;
                };
                if !t.index.contains_key(w) {
                    visit(t, w);
                    let lw = t.low[w];
                    let lv = t.low[v];
                    t.low.insert(v, lv.min(lw));
                } else if t.on.contains(w) {
                    let iw = t.index[w];
                    let lv = t.low[v];
                    t.low.insert(v, lv.min(iw));
                }
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = t.stack.pop() {
                t.on.remove(w);
                comp.push(w);
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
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
    for v in g.uses.keys() {
        if !t.index.contains_key(v) {
            visit(&mut t, v);
        }
    }
    t.out
        .iter()
        .map(|comp| {
            let set: BTreeSet<&Vec<String>> = comp.iter().copied().collect();
            let mut lines = vec![format!(
                "circle of {}:",
                comp.iter().map(|m| name(m)).collect::<Vec<_>>().join(", ")
            )];
            for m in &set {
                for (to, via) in &g.uses[*m] {
                    if set.contains(to) {
                        lines.push(format!("  {} -> {} ({via})", name(m), name(to)));
                    }
                }
            }
            lines.join("\n")
        })
        .collect()
}

fn manifest_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn no_module_circle_in_the_solver_crate() {
    let g = graph_of(&manifest_dir().join("src/lib.rs"));
    // the graph was read: the layers and their arrows are there
    assert!(g.uses.len() >= 18, "{} modules", g.uses.len());
    assert!(g.uses[&vec!["setup".to_string(), "model".to_string()]]
        .contains_key(&vec!["kernels".to_string(), "joint".to_string()]));
    let c = circles(&g);
    assert!(c.is_empty(), "module circles in src/:\n{}", c.join("\n"));
}

#[test]
fn no_layer_of_the_solver_crate_uses_one_above_it() {
    const LAYERS: [&str; 4] = ["kernels", "setup", "solver", "run"];
    let rank = |m: &[String]| -> usize {
        m.first()
            .and_then(|top| LAYERS.iter().position(|l| l == top))
            // the crate root re-exports, on top of every layer
            .unwrap_or(LAYERS.len())
    };
    let g = graph_of(&manifest_dir().join("src/lib.rs"));
    let mut up = Vec::new();
    for (from, tos) in &g.uses {
        for (to, via) in tos {
            if rank(to) > rank(from) {
                up.push(format!("{} -> {} ({via})", name(from), name(to)));
            }
        }
    }
    assert!(
        up.is_empty(),
        "arrows running up the layers {LAYERS:?}:\n{}",
        up.join("\n")
    );
    // every top-level module is one of the layers
    for m in g.uses.keys().filter(|m| m.len() == 1) {
        assert!(LAYERS.contains(&m[0].as_str()), "{} is not a layer", m[0]);
    }
}

#[test]
fn no_module_circle_in_the_fmu_crate() {
    let g = graph_of(&manifest_dir().join("fmu/src/lib.rs"));
    assert!(g.uses.len() >= 8, "{} modules", g.uses.len());
    let c = circles(&g);
    assert!(c.is_empty(), "module circles in fmu/src:\n{}", c.join("\n"));
}

/// The checker finds a circle where there is one: two modules of a made-up crate.
#[test]
fn the_checker_finds_a_planted_circle() {
    let dir = tempfile::tempdir().expect("temp dir");
    let w = |f: &str, t: &str| {
        let p = dir.path().join(f);
        std::fs::create_dir_all(p.parent().expect("folder")).expect("folder");
        std::fs::write(p, t).expect("write");
    };
    w("lib.rs", "pub mod low;\npub mod high;\n");
    w(
        "low/mod.rs",
        "pub mod inner;\npub fn f() -> crate::high::T { crate::high::T }\n",
    );
    w("low/inner.rs", "pub struct U;\n");
    w(
        "high.rs",
        "use crate::low::inner::U;\npub struct T;\npub fn g(_: U) {}\n",
    );
    let g = graph_of(&dir.path().join("lib.rs"));
    let c = circles(&g);
    // low -> high (a path in a return type), high -> low::inner (a use): no circle yet
    assert!(c.is_empty(), "{c:?}");
    w(
        "low/inner.rs",
        "pub struct U;\npub fn h() { super::super::high::g(U) }\n",
    );
    let g = graph_of(&dir.path().join("lib.rs"));
    let c = circles(&g);
    assert_eq!(c.len(), 1, "{c:?}");
    assert!(
        c[0].contains("high -> low::inner") && c[0].contains("low::inner -> high"),
        "{}",
        c[0]
    );
}
