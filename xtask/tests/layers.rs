//! The workspace's crates have no import circles between their modules:
//! every module (one file) is a room, a `crate::…`, `super::…` or
//! `self::…` path in its code is a door to the module it names, and the
//! doors never lead round in a circle. Read from the source text (paths in
//! comments and strings are left out), so the check needs no compiler
//! plug-in; `cargo xtask test` runs it with the other tests.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// The module path of a source file under `src`: `a/b.rs` and `a/b/mod.rs`
/// are `a::b`, `lib.rs` and `main.rs` the crate root (empty).
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap();
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    let last = parts.pop().unwrap();
    let stem = last.trim_end_matches(".rs");
    if !(stem == "mod" || (parts.is_empty() && (stem == "lib" || stem == "main"))) {
        parts.push(stem.to_string());
    }
    parts
}

/// The code without comments and string literals (their text is not a door).
fn code_only(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
                    depth += 1;
                    i += 2;
                } else if b[i] == b'*' && b.get(i + 1) == Some(&b'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if b[i] == b'r' && (b.get(i + 1) == Some(&b'"') || b.get(i + 1) == Some(&b'#')) {
            // A raw string: r"…" or r#"…"#.
            let mut j = i + 1;
            let mut hashes = 0;
            while b.get(j) == Some(&b'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&b'"') {
                out.push(b[i] as char);
                i += 1;
                continue;
            }
            j += 1;
            let close: Vec<u8> = std::iter::once(b'"')
                .chain(std::iter::repeat_n(b'#', hashes))
                .collect();
            while j < b.len() && !b[j..].starts_with(&close) {
                j += 1;
            }
            i = j + close.len();
            out.push_str("\"\"");
        } else if b[i] == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                if b[i] == b'\\' {
                    i += 1;
                }
                i += 1;
            }
            i += 1;
            out.push_str("\"\"");
        } else if b[i] == b'\'' && b.get(i + 2) == Some(&b'\'') {
            // A char literal such as '"'.
            i += 3;
        } else if b[i] == b'\'' && b.get(i + 1) == Some(&b'\\') {
            i += 2;
            while i < b.len() && b[i] != b'\'' {
                i += 1;
            }
            i += 1;
        } else {
            let ch = text[i..].chars().next().unwrap();
            out.push(ch);
            i += ch.len_utf8();
        }
    }
    out
}

/// Every path in `code` that starts at `crate`, `super` or `self`, as the
/// segments after it (with the braces of a `use` group opened: `crate::{a,
/// b::c}` gives `a` and `b::c`).
fn paths(code: &str) -> Vec<(String, Vec<String>)> {
    let mut found = Vec::new();
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    for start in ["crate::", "super::", "self::"] {
        let mut from = 0;
        while let Some(k) = code[from..].find(start) {
            let at = from + k;
            from = at + start.len();
            if at > 0
                && (ident(code[..at].chars().next_back().unwrap()) || code[..at].ends_with("::"))
            {
                continue;
            }
            let head = start.trim_end_matches("::").to_string();
            let rest = &code[from..];
            if rest.starts_with('{') {
                let mut depth = 0;
                let mut end = 0;
                for (n, c) in rest.char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' => {
                            depth -= 1;
                            if depth == 0 {
                                end = n;
                                break;
                            }
                        }
                        _ => {}
                    }
                }
                // Only the first segment of each item in the group matters
                // for the first level; deeper groups are rare and resolved
                // to their first segment too.
                for item in rest[1..end].split(',') {
                    let segs = segments(item.trim());
                    if !segs.is_empty() {
                        found.push((head.clone(), segs));
                    }
                }
            } else {
                let segs = segments(rest);
                if !segs.is_empty() {
                    found.push((head, segs));
                }
            }
        }
    }
    found
}

/// The identifiers of a path, up to the first one not followed by `::`.
fn segments(s: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = s;
    loop {
        let n = rest
            .char_indices()
            .find(|(_, c)| !(c.is_alphanumeric() || *c == '_'))
            .map_or(rest.len(), |(n, _)| n);
        if n == 0 {
            break;
        }
        out.push(rest[..n].to_string());
        match rest[n..].strip_prefix("::") {
            Some(r) => rest = r,
            None => break,
        }
    }
    out
}

/// The import graph of one crate: module → modules its code names.
fn graph(src: &Path) -> Graph {
    let mut files = Vec::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                files.push(p);
            }
        }
    }
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(src, f)).collect();
    // The longest module that is a prefix of `path`.
    let resolve = |path: &[String]| -> Vec<String> {
        (0..=path.len())
            .rev()
            .map(|n| path[..n].to_vec())
            .find(|p| modules.contains(p))
            .unwrap_or_default()
    };
    let mut g = BTreeMap::new();
    for f in &files {
        let m = module_of(src, f);
        // A file that is a binary of its own (src/bin/…) has its own crate root.
        if f.strip_prefix(src).unwrap().starts_with("bin") {
            continue;
        }
        let code = code_only(&std::fs::read_to_string(f).unwrap());
        let mut to = BTreeSet::new();
        for (head, segs) in paths(&code) {
            let base: Vec<String> = match head.as_str() {
                "crate" => vec![],
                "self" => m.clone(),
                _ => m[..m.len().saturating_sub(1)].to_vec(),
            };
            let mut full = base;
            for s in segs {
                match s.as_str() {
                    "super" => {
                        full.pop();
                    }
                    "self" => {}
                    _ => full.push(s),
                }
            }
            let r = resolve(&full);
            // Naming a module's own items, or its ancestors' (the parent
            // that declared it), is not a door out of the room.
            if r != m && !m.starts_with(&r) {
                to.insert(r);
            }
        }
        g.insert(m, to);
    }
    g
}

type Graph = BTreeMap<Vec<String>, BTreeSet<Vec<String>>>;

fn reachable(g: &Graph, from: &Vec<String>) -> BTreeSet<Vec<String>> {
    let mut seen = BTreeSet::new();
    let mut stack: Vec<&Vec<String>> = g.get(from).into_iter().flatten().collect();
    while let Some(n) = stack.pop() {
        if seen.insert(n.clone()) {
            stack.extend(g.get(n).into_iter().flatten());
        }
    }
    seen
}

/// The graph's circles: each set of modules that all reach one another
/// (a strongly connected component of more than one module).
fn circles(g: &Graph) -> Vec<Vec<Vec<String>>> {
    let reach: BTreeMap<&Vec<String>, BTreeSet<Vec<String>>> =
        g.keys().map(|m| (m, reachable(g, m))).collect();
    let mut out: Vec<Vec<Vec<String>>> = Vec::new();
    for m in g.keys() {
        if out.iter().any(|c| c.contains(m)) || !reach[m].contains(m) {
            continue;
        }
        let c: Vec<Vec<String>> = g
            .keys()
            .filter(|n| reach[m].contains(*n) && reach[*n].contains(m))
            .cloned()
            .collect();
        out.push(c);
    }
    out
}

fn crates() -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(root()).unwrap() {
        let d = e.unwrap().path();
        if d.join("Cargo.toml").is_file() && d.join("src").is_dir() {
            out.push(d.join("src"));
        }
    }
    out.sort();
    out
}

fn shown(m: &[String]) -> String {
    if m.is_empty() {
        "crate".into()
    } else {
        m.join("::")
    }
}

#[test]
fn no_crate_has_an_import_circle_between_its_modules() {
    let mut found = Vec::new();
    for src in crates() {
        for c in circles(&graph(&src)) {
            found.push(format!(
                "{}: {}",
                src.parent().unwrap().file_name().unwrap().to_string_lossy(),
                c.iter().map(|m| shown(m)).collect::<Vec<_>>().join(" ↔ ")
            ));
        }
    }
    assert!(found.is_empty(), "import circles:\n{}", found.join("\n"));
}

/// The checker finds a circle where there is one, and follows `super`,
/// `self`, `use` groups and nested modules, but not comments or strings.
#[test]
fn the_circle_check_can_fail() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    std::fs::create_dir_all(src.join("fmu")).unwrap();
    std::fs::write(src.join("lib.rs"), "mod a; mod b; mod fmu;\n").unwrap();
    std::fs::write(
        src.join("a.rs"),
        "use crate::{b::X, fmu};\n// crate::c::Y\n",
    )
    .unwrap();
    std::fs::write(
        src.join("b.rs"),
        "pub struct X; const S: &str = \"crate::a\";\n",
    )
    .unwrap();
    std::fs::write(src.join("fmu/mod.rs"), "mod slave;\n").unwrap();
    std::fs::write(src.join("fmu/slave.rs"), "use super::super::b::X;\n").unwrap();
    let g = graph(src);
    assert!(circles(&g).is_empty(), "{g:?}");
    std::fs::write(
        src.join("b.rs"),
        "pub struct X; fn f() { crate::fmu::slave::g() }\n",
    )
    .unwrap();
    std::fs::write(
        src.join("fmu/slave.rs"),
        "pub fn g() { super::super::a::h() }\n",
    )
    .unwrap();
    let c = circles(&graph(src));
    let names: Vec<Vec<String>> = c
        .iter()
        .map(|c| c.iter().map(|m| shown(m)).collect())
        .collect();
    assert_eq!(names, [["a", "b", "fmu::slave"]], "a → b → fmu::slave → a");
}
