//! The workspace's crates have no import circles between their modules:
//! every module (one file) is a room, a `crate::…`, `super::…` or
//! `self::…` path in its code is a door to the module it names, and the
//! doors never lead round in a circle (a re-exported name is a door to the
//! module that defines it), and inside a crate no code names the root's
//! re-exports. Read from the source text (paths in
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
    let files = rust_files(src);
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(src, f)).collect();
    let reexports: BTreeMap<Vec<String>, BTreeMap<String, Vec<String>>> = files
        .iter()
        .map(|f| {
            let m = module_of(src, f);
            let code = code_only(&std::fs::read_to_string(f).unwrap());
            let r = reexports_of(&code, &m, &modules);
            (m, r)
        })
        .collect();
    // The longest module that is a prefix of `path`.
    let longest = |path: &[String]| -> Vec<String> {
        (0..=path.len())
            .rev()
            .map(|n| path[..n].to_vec())
            .find(|p| modules.contains(p))
            .unwrap_or_default()
    };
    // The module that defines what `path` names: a name a module
    // re-exports (`pub use`) leads on to the module it comes from, so that
    // `crate::Name` of a root re-export is a door to the defining module,
    // not to the root every module may name.
    let resolve = |path: &[String]| -> Vec<String> {
        let mut path = path.to_vec();
        for _ in 0..8 {
            let r = longest(&path);
            let next = path
                .get(r.len())
                .and_then(|name| reexports.get(&r).and_then(|m| m.get(name)));
            match next {
                Some(target) => {
                    let mut p = target.clone();
                    p.extend_from_slice(&path[r.len() + 1..]);
                    path = p;
                }
                None => return r,
            }
        }
        longest(&path)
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

/// The names module `m` re-exports (`pub use` / `pub(crate) use`) that
/// come from a module of this crate: name → the full path it stands for.
fn reexports_of(
    code: &str,
    m: &[String],
    modules: &BTreeSet<Vec<String>>,
) -> BTreeMap<String, Vec<String>> {
    let mut out = BTreeMap::new();
    for start in ["pub use ", "pub(crate) use ", "pub(super) use "] {
        let mut from = 0;
        while let Some(k) = code[from..].find(start) {
            let at = from + k + start.len();
            let end = at + code[at..].find(';').unwrap_or(code.len() - at);
            from = end;
            let stmt: String = code[at..end]
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" ");
            let (prefix, items) = match stmt.find("::{") {
                Some(b) => (
                    stmt[..b].to_string(),
                    stmt[b + 3..stmt.len().saturating_sub(1)]
                        .split(',')
                        .map(|s| s.trim().to_string())
                        .filter(|s| !s.is_empty())
                        .collect::<Vec<_>>(),
                ),
                None => (String::new(), vec![stmt.clone()]),
            };
            for item in items {
                let (path, alias) = match item.split_once(" as ") {
                    Some((p, a)) => (p.trim().to_string(), Some(a.trim().to_string())),
                    None => (item.clone(), None),
                };
                let full_text = if prefix.is_empty() {
                    path
                } else {
                    format!("{prefix}::{path}")
                };
                let segs: Vec<String> = full_text
                    .split("::")
                    .map(|s| s.trim().to_string())
                    .collect();
                let mut full: Vec<String> = match segs[0].as_str() {
                    "crate" => vec![],
                    "self" => m.to_vec(),
                    "super" => m[..m.len().saturating_sub(1)].to_vec(),
                    // A child module of `m` (2018 paths), else another crate.
                    first => {
                        let mut child = m.to_vec();
                        child.push(first.to_string());
                        if !modules.contains(&child) {
                            continue;
                        }
                        m.to_vec()
                    }
                };
                let skip = usize::from(matches!(segs[0].as_str(), "crate" | "self" | "super"));
                for s in &segs[skip..] {
                    match s.as_str() {
                        "super" => {
                            full.pop();
                        }
                        "self" | "*" => {}
                        _ => full.push(s.clone()),
                    }
                }
                let name = alias.unwrap_or_else(|| full.last().cloned().unwrap_or_default());
                if !name.is_empty() && name != "*" && name != "self" {
                    out.insert(name, full);
                }
            }
        }
    }
    out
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

/// The `.rs` files under `src`.
fn rust_files(src: &Path) -> Vec<PathBuf> {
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
    files.sort();
    files
}

/// Every `crate::Name` in the crate at `src` (outside `lib.rs`) where Name
/// is one of the root's re-exports of its own modules. Macros' `$crate::…`
/// paths are the users' paths (their code is expanded in other crates) and
/// are left out.
fn root_names_used_inside(src: &Path) -> Vec<String> {
    let lib = src.join("lib.rs");
    let Ok(lib_code) = std::fs::read_to_string(&lib) else {
        return vec![];
    };
    let files = rust_files(src);
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(src, f)).collect();
    let root = reexports_of(&code_only(&lib_code), &[], &modules);
    let mut found = Vec::new();
    for f in files {
        if f == lib || f.strip_prefix(src).unwrap().starts_with("bin") {
            continue;
        }
        let code = code_only(&std::fs::read_to_string(&f).unwrap()).replace("$crate", "$krate");
        for (head, segs) in paths(&code) {
            if head == "crate" && root.contains_key(&segs[0]) {
                let rel = f.strip_prefix(src).unwrap().display();
                found.push(format!("{rel}: crate::{}", segs.join("::")));
            }
        }
    }
    found
}

/// Code inside a crate names the module that defines a name, never the
/// crate root's re-export of it: the root is the crate's face to its users.
#[test]
fn inside_a_crate_names_come_from_their_modules_not_the_root() {
    let mut found = Vec::new();
    for src in crates() {
        let name = src
            .parent()
            .unwrap()
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        found.extend(
            root_names_used_inside(&src)
                .into_iter()
                .map(|h| format!("{name}/src/{h}")),
        );
    }
    assert!(
        found.is_empty(),
        "root re-exports named inside their crate:\n{}",
        found.join("\n")
    );
    // The check can fail.
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    std::fs::write(src.join("lib.rs"), "mod a; mod b;\npub use b::X;\n").unwrap();
    std::fs::write(
        src.join("a.rs"),
        "use crate::X;\nmacro_rules! m { () => { $crate::X } }\n",
    )
    .unwrap();
    std::fs::write(src.join("b.rs"), "pub struct X;\n").unwrap();
    assert_eq!(root_names_used_inside(src), ["a.rs: crate::X"]);
}

/// A name a module re-exports is a door to the module that defines it: a
/// circle through the crate root's `pub use` (or a `mod.rs`'s) is found.
#[test]
fn a_circle_through_a_re_export_is_found() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    std::fs::create_dir_all(src.join("sys")).unwrap();
    std::fs::write(
        src.join("lib.rs"),
        "mod a; mod b; mod sys;\npub use b::X;\npub use crate::sys::{run::Run as Go, Y};\n",
    )
    .unwrap();
    std::fs::write(src.join("a.rs"), "use crate::X;\npub fn f() {}\n").unwrap();
    std::fs::write(src.join("b.rs"), "pub struct X;\n").unwrap();
    std::fs::write(src.join("sys/mod.rs"), "mod run;\npub struct Y;\n").unwrap();
    std::fs::write(src.join("sys/run.rs"), "pub struct Run;\n").unwrap();
    assert!(circles(&graph(src)).is_empty());
    // b → a, and a → b only through the root's re-export of X.
    std::fs::write(
        src.join("b.rs"),
        "pub struct X;\nfn g() { crate::a::f() }\n",
    )
    .unwrap();
    let names: Vec<Vec<String>> = circles(&graph(src))
        .iter()
        .map(|c| c.iter().map(|m| shown(m)).collect())
        .collect();
    assert_eq!(names, [["a", "b"]]);
    // An aliased item of a group: crate::Go is sys::run's Run.
    std::fs::write(src.join("b.rs"), "pub struct X;\n").unwrap();
    std::fs::write(src.join("a.rs"), "use crate::Go;\npub fn f() {}\n").unwrap();
    std::fs::write(
        src.join("sys/run.rs"),
        "pub struct Run;\nfn h() { crate::a::f() }\n",
    )
    .unwrap();
    let names: Vec<Vec<String>> = circles(&graph(src))
        .iter()
        .map(|c| c.iter().map(|m| shown(m)).collect())
        .collect();
    assert_eq!(names, [["a", "sys::run"]]);
}
