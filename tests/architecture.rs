//! The shape of the source tree: no import cycle between files of `src/`, no file over 1200
//! lines, and every file opening with a doc comment that says what the file may import.
//!
//! An import is a `crate::`, `super::` or `self::` path (in a `use` or inline), or a `use` of a
//! child module; test modules (`#[cfg(test)]` to the end of the file) and comments are not read.
//! A `pub use` re-export is part of a module's face, not an import: a path through it is followed
//! to the file that defines the item, so a parent that re-exports its children makes no cycle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_LINES: usize = 1200;

/// Every `.rs` file under `dir`, sorted.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .expect("read src/")
        .map(|e| e.expect("dir entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a file: `src/a/mod.rs` and `src/a.rs` are `["a"]`, `src/lib.rs` is `[]`.
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).expect("under src");
    let mut segs: Vec<String> = rel
        .iter()
        .map(|s| s.to_string_lossy().into_owned())
        .collect();
    let last = segs.pop().expect("file name");
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" {
        segs.push(stem.to_string());
    }
    segs
}

/// The code of a file without comments, string and char literals, and without its test module.
fn code_of(text: &str) -> String {
    let text = match text.find("#[cfg(test)]\nmod ") {
        Some(i) => &text[..i],
        None => text,
    };
    let b = text.as_bytes();
    let mut out = String::with_capacity(b.len());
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
        } else if b[i] == b'r'
            && (b.get(i + 1) == Some(&b'#') || b.get(i + 1) == Some(&b'"'))
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'))
        {
            // Raw string r#"..."#.
            let mut j = i + 1;
            let mut hashes = 0;
            while b.get(j) == Some(&b'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&b'"') {
                out.push('r');
                i += 1;
                continue;
            }
            j += 1;
            loop {
                if j >= b.len() {
                    break;
                }
                if b[j] == b'"'
                    && b[j + 1..]
                        .iter()
                        .take(hashes)
                        .filter(|&&c| c == b'#')
                        .count()
                        == hashes
                {
                    j += 1 + hashes;
                    break;
                }
                j += 1;
            }
            out.push_str("\"\"");
            i = j;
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
        } else if b[i] == b'\'' {
            // A char literal ('x', '\n', '\u{..}') or a lifetime ('a).
            let close = if b.get(i + 1) == Some(&b'\\') {
                b[i + 2..]
                    .iter()
                    .position(|&c| c == b'\'')
                    .map(|p| i + 2 + p)
            } else if b.get(i + 2) == Some(&b'\'') {
                Some(i + 2)
            } else {
                None
            };
            match close {
                Some(c) => {
                    out.push_str("' '");
                    i = c + 1;
                }
                None => {
                    out.push('\'');
                    i += 1;
                }
            }
        } else {
            // Keep UTF-8 intact: copy the whole char.
            let ch = text[i..].chars().next().expect("char");
            out.push(ch);
            i += ch.len_utf8();
        }
    }
    out
}

/// Expands a use tree (`a::{b, c::{d, e as f}, self}`) into its paths.
fn expand_use(tree: &str, prefix: &[String], out: &mut Vec<Vec<String>>) {
    let tree = tree.trim();
    if tree.is_empty() {
        return;
    }
    // Split at the first top-level `{`.
    if let Some(open) = tree.find('{') {
        let head: Vec<String> = tree[..open]
            .split("::")
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(String::from)
            .collect();
        let close = tree.rfind('}').unwrap_or(tree.len());
        let inner = &tree[open + 1..close];
        let mut p = prefix.to_vec();
        p.extend(head);
        let mut depth = 0;
        let mut start = 0;
        for (k, c) in inner.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    expand_use(&inner[start..k], &p, out);
                    start = k + 1;
                }
                _ => {}
            }
        }
        expand_use(&inner[start..], &p, out);
    } else {
        let path = tree.split(" as ").next().unwrap_or(tree);
        let mut p = prefix.to_vec();
        for s in path.split("::").map(str::trim).filter(|s| !s.is_empty()) {
            if s == "self" {
                continue;
            }
            p.push(s.to_string());
        }
        if p.last().is_some_and(|s| s == "*") {
            p.pop();
        }
        out.push(p);
    }
}

struct Module {
    file: PathBuf,
    path: Vec<String>,
    code: String,
    /// Child modules declared here (`mod x;`).
    children: BTreeSet<String>,
    /// Items defined here (fn, struct, enum, trait, type, const, static, macro names).
    items: BTreeSet<String>,
    /// `pub use` re-exports: exported name → absolute path of its target.
    reexports: BTreeMap<String, Vec<String>>,
    /// Every path this file uses, absolute from the crate root.
    uses: Vec<Vec<String>>,
}

fn ident_after(code: &str, kw: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find(kw) {
        let before_ok = i == 0 || {
            let c = rest.as_bytes()[i - 1];
            !(c.is_ascii_alphanumeric() || c == b'_')
        };
        let tail = &rest[i + kw.len()..];
        if before_ok {
            let name: String = tail
                .trim_start()
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                out.push(name);
            }
        }
        rest = tail;
    }
    out
}

/// Resolves a relative path (`crate::`, `super::`, `self::`, or a child module) to absolute.
fn absolute(
    m: &[String],
    is_parent_file: bool,
    rel: &[String],
    children: &BTreeSet<String>,
) -> Option<Vec<String>> {
    let first = rel.first()?;
    // The module whose children `self::` names: a file's own module.
    let _ = is_parent_file;
    match first.as_str() {
        "crate" => Some(rel[1..].to_vec()),
        "self" => {
            let mut p = m.to_vec();
            p.extend_from_slice(&rel[1..]);
            Some(p)
        }
        "super" => {
            let mut p = m.to_vec();
            let mut k = 0;
            while rel.get(k).is_some_and(|s| s == "super") {
                p.pop()?;
                k += 1;
            }
            p.extend_from_slice(&rel[k..]);
            Some(p)
        }
        s if children.contains(s) => {
            let mut p = m.to_vec();
            p.extend_from_slice(rel);
            Some(p)
        }
        _ => None,
    }
}

fn parse(src: &Path, file: &Path) -> Module {
    let text = std::fs::read_to_string(file).expect("read source");
    let code = code_of(&text);
    let path = module_of(src, file);
    let children: BTreeSet<String> = ident_after(&code, "mod ").into_iter().collect();
    let mut items = BTreeSet::new();
    for kw in [
        "fn ", "struct ", "enum ", "trait ", "type ", "const ", "static ", "union ",
    ] {
        items.extend(ident_after(&code, kw));
    }
    let mut reexports = BTreeMap::new();
    let mut uses = Vec::new();
    // `use` statements, to their `;`.
    let mut rest = code.as_str();
    while let Some(i) = rest.find("use ") {
        let ok = i == 0 || {
            let c = rest.as_bytes()[i - 1];
            !(c.is_ascii_alphanumeric() || c == b'_')
        };
        let tail = &rest[i + 4..];
        let Some(end) = tail.find(';') else { break };
        if ok {
            let stmt = &tail[..end];
            let is_pub =
                rest[..i].trim_end().ends_with("pub") || rest[..i].trim_end().ends_with(')');
            let mut paths = Vec::new();
            expand_use(stmt, &[], &mut paths);
            for rel in paths {
                if let Some(abs) = absolute(&path, false, &rel, &children) {
                    // A re-export declares the module's face; it is followed, not counted.
                    if is_pub {
                        if let Some(last) = abs.last() {
                            reexports.insert(last.clone(), abs.clone());
                        }
                    } else {
                        uses.push(abs);
                    }
                }
            }
        }
        rest = &tail[end..];
    }
    // Inline paths: crate::a::b, super::a.
    for kw in ["crate::", "super::"] {
        let mut rest = code.as_str();
        while let Some(i) = rest.find(kw) {
            let ok = i == 0 || {
                let c = rest.as_bytes()[i - 1];
                !(c.is_ascii_alphanumeric() || c == b'_' || c == b':')
            };
            let tail = &rest[i..];
            let seg: String = tail
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                .collect();
            if ok {
                let rel: Vec<String> = seg
                    .split("::")
                    .filter(|s| !s.is_empty())
                    .map(String::from)
                    .collect();
                if let Some(abs) = absolute(&path, false, &rel, &children) {
                    uses.push(abs);
                }
            }
            rest = &tail[kw.len()..];
        }
    }
    Module {
        file: file.to_path_buf(),
        path,
        code,
        children,
        items,
        reexports,
        uses,
    }
}

/// The file a path lands in: the deepest module on it, then through re-exports to the file that
/// defines the item.
fn resolve(mods: &BTreeMap<Vec<String>, Module>, path: &[String], depth: usize) -> Option<PathBuf> {
    let mut k = path.len();
    while k > 0 && !mods.contains_key(&path[..k]) {
        k -= 1;
    }
    let m = mods.get(&path[..k])?;
    if depth < 8
        && let Some(name) = path.get(k)
        && !m.items.contains(name)
        && let Some(target) = m.reexports.get(name)
        && target.as_slice() != path
    {
        let mut t = target.clone();
        t.extend_from_slice(&path[k + 1..]);
        if let Some(f) = resolve(mods, &t, depth + 1) {
            return Some(f);
        }
    }
    Some(m.file.clone())
}

fn src_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn modules(src: &Path) -> BTreeMap<Vec<String>, Module> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    files
        .iter()
        .filter(|f| f.file_name().is_some_and(|n| n != "main.rs"))
        .map(|f| {
            let m = parse(src, f);
            (m.path.clone(), m)
        })
        .collect()
}

/// The import graph: file → files it imports.
fn graph(src: &Path) -> BTreeMap<PathBuf, BTreeSet<PathBuf>> {
    let mods = modules(src);
    let mut g: BTreeMap<PathBuf, BTreeSet<PathBuf>> = BTreeMap::new();
    for m in mods.values() {
        let e = g.entry(m.file.clone()).or_default();
        for u in &m.uses {
            if let Some(f) = resolve(&mods, u, 0)
                && f != m.file
            {
                e.insert(f);
            }
        }
        // A use of a child module (`pub use x::Item`) already resolved above; `mod x;` alone
        // declares and does not import.
        let _ = (&m.children, &m.code);
    }
    g
}

/// Strongly connected components of more than one file (Tarjan).
fn cycles(g: &BTreeMap<PathBuf, BTreeSet<PathBuf>>) -> Vec<Vec<PathBuf>> {
    struct T<'a> {
        g: &'a BTreeMap<PathBuf, BTreeSet<PathBuf>>,
        index: BTreeMap<&'a PathBuf, usize>,
        low: BTreeMap<&'a PathBuf, usize>,
        on: BTreeSet<&'a PathBuf>,
        stack: Vec<&'a PathBuf>,
        next: usize,
        out: Vec<Vec<PathBuf>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a PathBuf) {
        t.index.insert(v, t.next);
        t.low.insert(v, t.next);
        t.next += 1;
        t.stack.push(v);
        t.on.insert(v);
        if let Some(ws) = t.g.get(v) {
            for w in ws {
                let Some((w, _)) = t.g.get_key_value(w) else {
                    continue;
                };
                if !t.index.contains_key(w) {
                    visit(t, w);
                    let lw = t.low[w];
                    let lv = t.low.get_mut(v).expect("low");
                    *lv = (*lv).min(lw);
                } else if t.on.contains(w) {
                    let iw = t.index[w];
                    let lv = t.low.get_mut(v).expect("low");
                    *lv = (*lv).min(iw);
                }
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = t.stack.pop() {
                t.on.remove(w);
                comp.push(w.clone());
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
        on: BTreeSet::new(),
        stack: Vec::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in g.keys() {
        if !t.index.contains_key(v) {
            visit(&mut t, v);
        }
    }
    t.out
}

#[test]
fn no_import_cycle_between_files() {
    let src = src_dir();
    let g = graph(&src);
    let found = cycles(&g);
    let names: Vec<Vec<String>> = found
        .iter()
        .map(|c| {
            c.iter()
                .map(|f| f.strip_prefix(&src).unwrap_or(f).display().to_string())
                .collect()
        })
        .collect();
    assert!(names.is_empty(), "import cycles between files: {names:?}");
}

#[test]
fn the_checker_finds_a_planted_cycle() {
    let src = &std::env::temp_dir().join(format!("unfold-arch-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(src);
    std::fs::create_dir_all(src.join("m")).expect("mkdir");
    std::fs::write(src.join("lib.rs"), "//! x\npub mod m;\npub mod z;\n").expect("write");
    // m/mod.rs only re-exports: no cycle through it.
    std::fs::write(
        src.join("m/mod.rs"),
        "//! x\npub mod a;\npub mod b;\npub use a::A;\n",
    )
    .expect("write");
    std::fs::write(
        src.join("m/a.rs"),
        "//! x\nuse crate::m::b::B;\npub struct A;\n",
    )
    .expect("write");
    std::fs::write(src.join("m/b.rs"), "//! x\n// use crate::m::a; (a comment)\npub struct B;\nfn f() { let _ = \"crate::m::a\"; }\n").expect("write");
    std::fs::write(src.join("z.rs"), "//! x\nuse crate::m::A;\n").expect("write");
    assert!(cycles(&graph(src)).is_empty());
    // b reaching back to a through the re-export makes a cycle a <-> b.
    std::fs::write(
        src.join("m/b.rs"),
        "//! x\npub struct B;\nfn f() { let _ = crate::m::A; }\n",
    )
    .expect("write");
    let c = cycles(&graph(src));
    assert_eq!(c.len(), 1, "{c:?}");
    assert_eq!(c[0], vec![src.join("m/a.rs"), src.join("m/b.rs")]);
    // A test module may import anything.
    std::fs::write(
        src.join("m/b.rs"),
        "//! x\npub struct B;\n#[cfg(test)]\nmod tests {\n    use super::super::a::A;\n}\n",
    )
    .expect("write");
    assert!(cycles(&graph(src)).is_empty());
    let _ = std::fs::remove_dir_all(src);
}

#[test]
fn no_source_file_over_1200_lines() {
    let src = src_dir();
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let long: Vec<String> = files
        .iter()
        .filter_map(|f| {
            let n = std::fs::read_to_string(f).expect("read").lines().count();
            (n > MAX_LINES).then(|| {
                format!(
                    "{} ({n} lines)",
                    f.strip_prefix(&src).unwrap_or(f).display()
                )
            })
        })
        .collect();
    assert!(long.is_empty(), "files over {MAX_LINES} lines: {long:?}");
}

/// The leading `//!` block of a file.
fn leading_doc(text: &str) -> String {
    text.lines()
        .take_while(|l| l.starts_with("//!"))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn every_source_file_says_what_it_may_import() {
    let src = src_dir();
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let silent: Vec<String> = files
        .iter()
        .filter(|f| !leading_doc(&std::fs::read_to_string(f).expect("read")).contains("Imports"))
        .map(|f| f.strip_prefix(&src).unwrap_or(f).display().to_string())
        .collect();
    assert!(
        silent.is_empty(),
        "files whose leading doc has no 'Imports' line: {silent:?}"
    );
}

#[test]
fn every_source_file_opens_with_a_doc_comment() {
    let src = src_dir();
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let bare: Vec<String> = files
        .iter()
        .filter(|f| {
            let t = std::fs::read_to_string(f).expect("read");
            !t.trim_start().starts_with("//!")
        })
        .map(|f| f.strip_prefix(&src).unwrap_or(f).display().to_string())
        .collect();
    assert!(
        bare.is_empty(),
        "files without a leading //! doc comment: {bare:?}"
    );
}
