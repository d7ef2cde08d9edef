//! House rules a reviewer would otherwise check by hand: no function in `src/` longer than
//! 150 lines, and no reference to files outside the repository (`../shared`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_FUNCTION_LINES: usize = 150;

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The source with comments, strings and character literals blanked (newlines kept), so
/// that braces and keywords can be counted.
fn code_only(src: &str) -> Vec<char> {
    let c: Vec<char> = src.chars().collect();
    let mut out = Vec::with_capacity(c.len());
    let mut i = 0;
    let blank = |ch: char| if ch == '\n' { '\n' } else { ' ' };
    while i < c.len() {
        let at = |k: usize| c.get(i + k).copied().unwrap_or('\0');
        let (a0, a1, a2) = (at(0), at(1), at(2));
        if a0 == '/' && a1 == '/' {
            while i < c.len() && c[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if a0 == '/' && a1 == '*' {
            let mut depth = 0;
            loop {
                let a = c.get(i).copied().unwrap_or('\0');
                let b = c.get(i + 1).copied().unwrap_or('\0');
                if a == '\0' {
                    break;
                }
                if a == '/' && b == '*' {
                    depth += 1;
                    out.extend([' ', ' ']);
                    i += 2;
                } else if a == '*' && b == '/' {
                    depth -= 1;
                    out.extend([' ', ' ']);
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(blank(a));
                    i += 1;
                }
            }
        } else if a0 == 'r'
            && (a1 == '"' || (a1 == '#' && (a2 == '"' || a2 == '#')))
            && !(i > 0 && (c[i - 1].is_alphanumeric() || c[i - 1] == '_'))
        {
            // Raw string r#*"…"#*.
            let mut hashes = 0;
            i += 1;
            out.push(' ');
            while c.get(i) == Some(&'#') {
                hashes += 1;
                i += 1;
                out.push(' ');
            }
            i += 1;
            out.push(' ');
            loop {
                if i >= c.len() {
                    break;
                }
                if c[i] == '"' && (0..hashes).all(|k| c.get(i + 1 + k) == Some(&'#')) {
                    out.extend(std::iter::repeat_n(' ', hashes + 1));
                    i += 1 + hashes;
                    break;
                }
                out.push(blank(c[i]));
                i += 1;
            }
        } else if a0 == '"' {
            out.push(' ');
            i += 1;
            while i < c.len() && c[i] != '"' {
                if c[i] == '\\' {
                    out.push(' ');
                    i += 1;
                }
                if i < c.len() {
                    out.push(blank(c[i]));
                    i += 1;
                }
            }
            out.push(' ');
            i += 1;
        } else if a0 == '\'' && (a1 == '\\' || a2 == '\'') {
            // A character literal (a lifetime has no closing quote two places on).
            out.push(' ');
            i += 1;
            while i < c.len() && c[i] != '\'' {
                if c[i] == '\\' {
                    out.push(' ');
                    i += 1;
                }
                out.push(' ');
                i += 1;
            }
            out.push(' ');
            i += 1;
        } else {
            out.push(a0);
            i += 1;
        }
    }
    out
}

/// (name, first line, number of lines) of every function with a body.
fn functions(src: &str) -> Vec<(String, usize, usize)> {
    let c = code_only(src);
    let mut line_of = Vec::with_capacity(c.len());
    let mut line = 1;
    for ch in &c {
        line_of.push(line);
        if *ch == '\n' {
            line += 1;
        }
    }
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    let mut out = Vec::new();
    let mut i = 0;
    while i + 2 < c.len() {
        let is_fn = c[i] == 'f'
            && c[i + 1] == 'n'
            && c[i + 2].is_whitespace()
            && (i == 0 || !ident(c[i - 1]));
        if !is_fn {
            i += 1;
            continue;
        }
        let start = i;
        let mut j = i + 2;
        while j < c.len() && c[j].is_whitespace() {
            j += 1;
        }
        let name: String = c[j..].iter().take_while(|ch| ident(**ch)).collect();
        // The body's opening brace comes before any `;` (a declaration has none).
        let mut k = j;
        while k < c.len() && c[k] != '{' && c[k] != ';' {
            k += 1;
        }
        if k >= c.len() || c[k] == ';' {
            i = k;
            continue;
        }
        let mut depth = 0;
        let mut end = k;
        while end < c.len() {
            match c[end] {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        break;
                    }
                }
                _ => {}
            }
            end += 1;
        }
        let (l0, l1) = (line_of[start], line_of[end.min(c.len() - 1)]);
        out.push((name, l0, l1 - l0 + 1));
        i = k + 1;
    }
    out
}

#[test]
fn the_scanner_measures_functions_and_ignores_braces_in_strings_and_comments() {
    let src = "fn a() {\n    let s = \"}}}\"; // }\n    let r = r#\"{\"#;\n    let c = '{';\n}\n/* fn b() { */\nfn c<'x>(v: &'x str) -> &'x str {\n    v\n}\ntrait T { fn d(&self); }\n";
    let f = functions(src);
    assert_eq!(
        f,
        vec![("a".to_string(), 1, 5), ("c".to_string(), 7, 3)],
        "{f:?}"
    );
}

#[test]
fn no_function_in_src_is_longer_than_150_lines() {
    let mut files = Vec::new();
    rust_files(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("src").as_path(),
        &mut files,
    );
    assert!(files.len() > 50, "{} files", files.len());
    let mut long = Vec::new();
    for p in &files {
        let src = std::fs::read_to_string(p).unwrap();
        for (name, line, n) in functions(&src) {
            if n > MAX_FUNCTION_LINES {
                long.push(format!("{}:{line} {name} ({n} lines)", p.display()));
            }
        }
    }
    assert!(
        long.is_empty(),
        "functions over {MAX_FUNCTION_LINES} lines:\n{}",
        long.join("\n")
    );
}

#[test]
fn the_repository_refers_to_its_own_docs_not_to_files_outside_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for d in ["src", "tests", "tools"] {
        rust_files(&root.join(d), &mut files);
    }
    files.push(root.join("README.md"));
    let outside: Vec<String> = files
        .iter()
        .filter(|p| p.file_name().is_none_or(|n| n != "house_rules.rs"))
        .filter(|p| {
            std::fs::read_to_string(p)
                .unwrap()
                .contains(concat!("../", "shared"))
        })
        .map(|p| p.display().to_string())
        .collect();
    assert!(outside.is_empty(), "{outside:?}");
    for doc in [
        "docs/CONVENTIONS.md",
        "docs/FORMATS.md",
        "docs/REPORT_SCHEMA.md",
    ] {
        assert!(root.join(doc).is_file(), "{doc} is missing");
    }
}

/// Module path of a source file (`src/io/nav/mod.rs` → `io::nav`; `lib.rs`/`main.rs` → root).
fn module_of(src_dir: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src_dir).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    if parts == ["lib"] || parts == ["main"] {
        parts.clear();
    }
    parts
}

/// The module graph of `src/` at file level: an edge from each file to every other file whose
/// items it names through `crate::…`, `super::…`, `self::…` or a child module's name (test
/// modules left out). Paths inside `{…}` use groups are resolved item by item.
fn module_graph(src_dir: &Path) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let mut files = Vec::new();
    rust_files(src_dir, &mut files);
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(src_dir, f)).collect();
    let resolve = |path: &[String]| -> Option<Vec<String>> {
        (1..=path.len())
            .rev()
            .map(|k| path[..k].to_vec())
            .find(|p| modules.contains(p))
    };
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    let mut graph = BTreeMap::new();
    for f in &files {
        let m = module_of(src_dir, f);
        let text = std::fs::read_to_string(f).unwrap();
        let code: String = code_only(&text).into_iter().collect();
        let code = match code.find("#[cfg(test)]") {
            Some(i) => &code[..i],
            None => &code[..],
        };
        let children: BTreeSet<String> = modules
            .iter()
            .filter(|k| k.len() == m.len() + 1 && k[..m.len()] == m[..])
            .map(|k| k[m.len()].clone())
            .collect();
        let base_of = |segs: &[&str]| -> Option<Vec<String>> {
            let mut path: Vec<String>;
            let mut rest = segs;
            match segs.first().copied() {
                Some("crate") => {
                    path = Vec::new();
                    rest = &segs[1..];
                }
                Some("super") => {
                    path = m.clone();
                    while rest.first() == Some(&"super") {
                        path.pop();
                        rest = &rest[1..];
                    }
                }
                Some("self") => {
                    path = m.clone();
                    rest = &segs[1..];
                }
                Some(s) if children.contains(s) => path = m.clone(),
                _ => return None,
            }
            path.extend(rest.iter().map(|s| s.to_string()));
            Some(path)
        };
        let mut edges = BTreeSet::new();
        let c: Vec<char> = code.chars().collect();
        let mut i = 0;
        while i < c.len() {
            if !(ident(c[i]) && (i == 0 || !(ident(c[i - 1]) || c[i - 1] == ':'))) {
                i += 1;
                continue;
            }
            // Read `a::b::c` and, if it ends in `::{`, the items of the group.
            let mut segs: Vec<String> = Vec::new();
            let mut j = i;
            loop {
                let s: String = c[j..].iter().take_while(|ch| ident(**ch)).collect();
                j += s.chars().count();
                segs.push(s);
                if c.get(j) == Some(&':') && c.get(j + 1) == Some(&':') {
                    j += 2;
                    if c.get(j).is_some_and(|ch| ident(*ch)) {
                        continue;
                    }
                }
                break;
            }
            let refs: Vec<&str> = segs.iter().map(|s| s.as_str()).collect();
            let mut targets = Vec::new();
            if c.get(j) == Some(&'{') && !refs.is_empty() {
                let close = (j..c.len()).find(|&k| c[k] == '}').unwrap_or(c.len());
                let group: String = c[j + 1..close].iter().collect();
                for item in group.split(',') {
                    let mut full = refs.clone();
                    full.extend(item.split("::").map(str::trim).filter(|s| !s.is_empty()));
                    targets.push(full.iter().map(|s| s.to_string()).collect::<Vec<_>>());
                }
            } else if refs.len() >= 2 {
                targets.push(segs.clone());
            }
            for t in targets {
                let t: Vec<&str> = t.iter().map(|s| s.as_str()).collect();
                if let Some(path) = base_of(&t) {
                    if let Some(target) = resolve(&path) {
                        if target != m {
                            edges.insert(target);
                        }
                    }
                }
            }
            i = j.max(i + 1);
        }
        graph.insert(m, edges);
    }
    graph
}

/// The strongly connected components with more than one node (Tarjan, iterative).
fn cycles(graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>) -> Vec<Vec<Vec<String>>> {
    let nodes: Vec<&Vec<String>> = graph
        .keys()
        .chain(graph.values().flatten())
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    let id: BTreeMap<&Vec<String>, usize> =
        nodes.iter().enumerate().map(|(k, n)| (*n, k)).collect();
    let adj: Vec<Vec<usize>> = nodes
        .iter()
        .map(|n| graph.get(*n).into_iter().flatten().map(|t| id[t]).collect())
        .collect();
    let n = nodes.len();
    let (mut index, mut low, mut on) = (vec![usize::MAX; n], vec![0; n], vec![false; n]);
    let (mut stack, mut out, mut next) = (Vec::new(), Vec::new(), 0);
    for root in 0..n {
        if index[root] != usize::MAX {
            continue;
        }
        let mut work = vec![(root, 0usize)];
        index[root] = next;
        low[root] = next;
        next += 1;
        stack.push(root);
        on[root] = true;
        while let Some(&mut (v, ref mut k)) = work.last_mut() {
            if *k < adj[v].len() {
                let w = adj[v][*k];
                *k += 1;
                if index[w] == usize::MAX {
                    index[w] = next;
                    low[w] = next;
                    next += 1;
                    stack.push(w);
                    on[w] = true;
                    work.push((w, 0));
                } else if on[w] {
                    low[v] = low[v].min(index[w]);
                }
            } else {
                work.pop();
                if let Some(&(u, _)) = work.last() {
                    low[u] = low[u].min(low[v]);
                }
                if low[v] == index[v] {
                    let mut comp = Vec::new();
                    while let Some(w) = stack.pop() {
                        on[w] = false;
                        comp.push(nodes[w].clone());
                        if w == v {
                            break;
                        }
                    }
                    if comp.len() > 1 {
                        out.push(comp);
                    }
                }
            }
        }
    }
    out
}

/// The graph with every module cut to its first `depth` path segments.
fn coarsened(
    graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
    depth: usize,
) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let mut out: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for (a, bs) in graph {
        for b in bs {
            let (ta, tb) = (
                a[..a.len().min(depth)].to_vec(),
                b[..b.len().min(depth)].to_vec(),
            );
            if ta != tb && !ta.is_empty() && !tb.is_empty() {
                out.entry(ta).or_default().insert(tb);
            }
        }
    }
    out
}

#[test]
fn the_module_scanner_sees_a_planted_cycle() {
    let dir = std::env::temp_dir().join(format!("syncal-house-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("a")).unwrap();
    std::fs::write(dir.join("lib.rs"), "pub mod a;\npub mod b;\n").unwrap();
    std::fs::write(dir.join("a/mod.rs"), "pub mod x;\npub mod y;\n").unwrap();
    std::fs::write(dir.join("a/x.rs"), "use super::y::Y; // crate::b::B\n").unwrap();
    std::fs::write(
        dir.join("a/y.rs"),
        "use crate::{b::{B, C}};\npub struct Y;\n#[cfg(test)]\nmod t { use crate::a::x; }\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("b.rs"),
        "pub fn f() -> crate::a::x::X { todo!() }\n",
    )
    .unwrap();
    let g = module_graph(&dir);
    let m = |s: &str| s.split("::").map(String::from).collect::<Vec<_>>();
    assert_eq!(g[&m("a::x")], BTreeSet::from([m("a::y")]));
    assert_eq!(g[&m("a::y")], BTreeSet::from([m("b")]));
    assert_eq!(g[&m("b")], BTreeSet::from([m("a::x")]));
    let c = cycles(&g);
    assert_eq!(c.len(), 1, "{c:?}");
    assert_eq!(c[0].len(), 3, "{c:?}");
    assert_eq!(cycles(&coarsened(&g, 1)).len(), 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn no_module_imports_another_that_imports_it_back() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let g = module_graph(&src);
    assert!(
        g.values().map(|e| e.len()).sum::<usize>() > 200,
        "scanner found too few imports"
    );
    for (level, depth) in [
        ("file", usize::MAX),
        ("top-level module", 1),
        ("sub-module", 2),
    ] {
        let graph = coarsened(&g, depth);
        let c = cycles(&graph);
        for comp in &c {
            for a in comp {
                for b in &graph[a] {
                    if comp.contains(b) {
                        eprintln!("  {} -> {}", a.join("::"), b.join("::"));
                    }
                }
            }
        }
        assert!(
            c.is_empty(),
            "import cycles at {level} level: {:?}",
            c.iter()
                .map(|comp| comp.iter().map(|m| m.join("::")).collect::<Vec<_>>())
                .collect::<Vec<_>>()
        );
    }
}

#[test]
fn io_has_rooms_and_no_reader_builds_a_trajectory_by_hand() {
    let io = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/io");
    let entries: Vec<PathBuf> = std::fs::read_dir(&io)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    let files = entries.iter().filter(|p| p.is_file()).count();
    let rooms = entries.iter().filter(|p| p.is_dir()).count();
    assert!(files <= 12, "{files} files at the top of src/io");
    assert!(rooms >= 3, "{rooms} sub-folders in src/io");
    let mut all = Vec::new();
    rust_files(&io, &mut all);
    let literal: Vec<String> = all
        .iter()
        .filter(|p| {
            let code: String = code_only(&std::fs::read_to_string(p).unwrap())
                .into_iter()
                .collect();
            has_struct_literal(&code, "Trajectory")
        })
        .map(|p| p.display().to_string())
        .collect();
    assert!(
        literal.is_empty(),
        "Trajectory {{ … }} built by hand in {literal:?}"
    );
}

/// Whether `code` builds `name { … }` as a struct literal (the name as a whole word followed
/// by `{`, not in a `struct`/`impl`/`enum` header).
fn has_struct_literal(code: &str, name: &str) -> bool {
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    code.match_indices(name).any(|(i, _)| {
        let before = code[..i].chars().next_back();
        let after = code[i + name.len()..].trim_start();
        let word_start = before.is_none_or(|c| !ident(c));
        let header = code[..i]
            .trim_end()
            .rsplit(|c: char| !ident(c))
            .next()
            .is_some_and(|w| matches!(w, "struct" | "impl" | "enum" | "for" | "trait"));
        word_start
            && after.starts_with('{')
            && !header
            && code[i + name.len()..].starts_with(|c: char| !ident(c))
    })
}

#[test]
fn the_literal_scanner_tells_a_literal_from_a_header() {
    assert!(has_struct_literal(
        "let t = Trajectory { a: 1 };",
        "Trajectory"
    ));
    assert!(has_struct_literal(
        "Ok(crate::trajectory::Trajectory {x})",
        "Trajectory"
    ));
    assert!(!has_struct_literal(
        "pub struct Trajectory { a: f64 }",
        "Trajectory"
    ));
    assert!(!has_struct_literal("impl Trajectory {", "Trajectory"));
    assert!(!has_struct_literal("FullTrajectory { a }", "Trajectory"));
    assert!(!has_struct_literal("Trajectory::new(c)", "Trajectory"));
}
