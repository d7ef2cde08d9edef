//! House rules a reviewer would otherwise check by hand: no function in `src/` longer than
//! 150 lines, and no reference to files outside the repository (`../shared`).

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
