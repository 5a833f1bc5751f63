//! The library's module graph has no cycle: each top-level module (`engine`, `gpu`, `native`,
//! `reference`, `rig`, `view`, ...) only uses modules below it.
//!
//! How: every `.rs` file under src/ is read as text; each `crate::a::...` path (in `use` lines,
//! grouped `use crate::{a::x, b}` imports and inline paths) and each `super::` path is an edge
//! from the file's top-level module to `a`; names the crate root re-exports (`crate::Error`)
//! count as edges to the module they come from. Comments and `#[cfg(test)]` blocks are left
//! out (a module's unit tests may use the f64 reference). Then Tarjan's algorithm finds the
//! strongly connected components; any with more than one module is a cycle, printed with the
//! file and line of every edge inside it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn rs_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .expect("read src/")
        .map(|e| e.expect("dir entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rs_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a file below src/: src/gpu/mod.rs -> ["gpu"], src/gpu/lut.rs ->
/// ["gpu", "lut"], src/lib.rs -> [].
fn module_path(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).expect("below src/");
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

/// The code of a file without comments and without `#[cfg(test)]` items (from the attribute
/// to the end of the file: unit tests sit at the bottom here).
fn code_lines(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        if t.starts_with("#[cfg(test)]") {
            break;
        }
        if t.starts_with("//") {
            continue;
        }
        let code = match line.find("//") {
            Some(k) if !line[..k].contains('"') => &line[..k],
            _ => line,
        };
        out.push((i + 1, code.to_string()));
    }
    out
}

fn ident_at(s: &str) -> String {
    s.chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect()
}

/// The first path segment of every `crate::` path in `code`, grouped imports expanded.
fn crate_targets(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(k) = rest.find("crate::") {
        let before = rest[..k].chars().last();
        let after = &rest[k + "crate::".len()..];
        rest = after;
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == '$') {
            continue; // `$crate::` or an identifier ending in "crate"
        }
        if let Some(group) = after.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for item in group[..end].split(',') {
                let name = ident_at(item.trim());
                if !name.is_empty() {
                    out.push(name);
                }
            }
        } else {
            let name = ident_at(after);
            if !name.is_empty() {
                out.push(name);
            }
        }
    }
    out
}

/// For `super::x` in a file of module path `here`, the top-level module `x` resolves to.
fn super_targets(code: &str, here: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(k) = rest.find("super::") {
        let mut after = &rest[k + "super::".len()..];
        let mut depth = 1;
        while let Some(a) = after.strip_prefix("super::") {
            depth += 1;
            after = a;
        }
        rest = after;
        // A mod.rs file's path is its directory's module, so `super` is one level up either way.
        let mut base: Vec<String> = here.to_vec();
        for _ in 0..depth {
            base.pop();
        }
        let top = match base.first() {
            Some(t) => t.clone(),
            None => ident_at(after),
        };
        if !top.is_empty() {
            out.push(top);
        }
    }
    out
}

#[test]
fn no_cycle_between_the_library_modules() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let src = root.join("src");
    let mut files = Vec::new();
    rs_files(&src, &mut files);
    let modules: BTreeSet<String> = files
        .iter()
        .filter_map(|f| module_path(&src, f).first().cloned())
        .collect();

    // Names re-exported at the crate root: `pub use engine::{Engine, EngineChoice};`.
    let lib = std::fs::read_to_string(src.join("lib.rs")).expect("lib.rs");
    let mut reexport: BTreeMap<String, String> = BTreeMap::new();
    for (_, line) in code_lines(&lib) {
        let Some(rest) = line.trim().strip_prefix("pub use ") else {
            continue;
        };
        let module = ident_at(rest);
        let names = match rest.find('{') {
            Some(a) => rest[a + 1..rest.find('}').unwrap_or(rest.len())].to_string(),
            None => rest.rsplit("::").next().unwrap_or("").to_string(),
        };
        for n in names.split(',') {
            let n = ident_at(n.trim());
            if !n.is_empty() {
                reexport.insert(n, module.clone());
            }
        }
    }

    // Edges between top-level modules, with where each is written.
    let mut edges: BTreeMap<(String, String), Vec<String>> = BTreeMap::new();
    for f in &files {
        let path = module_path(&src, f);
        let Some(from) = path.first().cloned() else {
            continue; // lib.rs: declarations and re-exports only
        };
        let text = std::fs::read_to_string(f).expect("source file");
        for (line_no, code) in code_lines(&text) {
            let mut targets = crate_targets(&code);
            targets.extend(super_targets(&code, &path));
            for t in targets {
                let to = if modules.contains(&t) {
                    t
                } else if let Some(m) = reexport.get(&t) {
                    m.clone()
                } else {
                    continue;
                };
                if to != from {
                    let at = format!("{}:{line_no}", f.strip_prefix(root).unwrap_or(f).display());
                    edges.entry((from.clone(), to)).or_default().push(at);
                }
            }
        }
    }

    // Tarjan's strongly connected components.
    let names: Vec<String> = modules.iter().cloned().collect();
    let index_of = |n: &str| names.iter().position(|m| m == n).expect("module");
    let mut adj = vec![Vec::new(); names.len()];
    for (a, b) in edges.keys() {
        adj[index_of(a)].push(index_of(b));
    }
    struct Tarjan<'a> {
        adj: &'a [Vec<usize>],
        index: Vec<Option<usize>>,
        low: Vec<usize>,
        on_stack: Vec<bool>,
        stack: Vec<usize>,
        next: usize,
        sccs: Vec<Vec<usize>>,
    }
    impl Tarjan<'_> {
        fn visit(&mut self, v: usize) {
            self.index[v] = Some(self.next);
            self.low[v] = self.next;
            self.next += 1;
            self.stack.push(v);
            self.on_stack[v] = true;
            for &w in &self.adj[v].clone() {
                match self.index[w] {
                    None => {
                        self.visit(w);
                        self.low[v] = self.low[v].min(self.low[w]);
                    }
                    Some(iw) if self.on_stack[w] => self.low[v] = self.low[v].min(iw),
                    Some(_) => {}
                }
            }
            if Some(self.low[v]) == self.index[v] {
                let mut scc = Vec::new();
                while let Some(w) = self.stack.pop() {
                    self.on_stack[w] = false;
                    scc.push(w);
                    if w == v {
                        break;
                    }
                }
                self.sccs.push(scc);
            }
        }
    }
    let n = names.len();
    let mut t = Tarjan {
        adj: &adj,
        index: vec![None; n],
        low: vec![0; n],
        on_stack: vec![false; n],
        stack: Vec::new(),
        next: 0,
        sccs: Vec::new(),
    };
    for v in 0..n {
        if t.index[v].is_none() {
            t.visit(v);
        }
    }
    let mut report = String::new();
    for scc in t.sccs.iter().filter(|s| s.len() > 1) {
        let members: BTreeSet<&str> = scc.iter().map(|&i| names[i].as_str()).collect();
        report.push_str(&format!("cycle among {members:?}:\n"));
        for ((a, b), at) in &edges {
            if members.contains(a.as_str()) && members.contains(b.as_str()) {
                report.push_str(&format!("  {a} -> {b}: {}\n", at.join(", ")));
            }
        }
    }
    assert!(report.is_empty(), "import cycles in src/:\n{report}");
    // The check sees the graph: the engine uses the GPU, native and reference modules.
    for m in ["gpu", "native"] {
        assert!(
            edges.contains_key(&("engine".to_string(), m.to_string())),
            "no edge engine -> {m}: the scan is broken; edges: {:?}",
            edges.keys().collect::<Vec<_>>()
        );
    }
}
