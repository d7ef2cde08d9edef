//! XML files of AT tools (MicMac, Metashape) through roxmltree, with errors at the line of
//! the element they are about.
//!
//! roxmltree's tokenizer recurses once per open element, so a crafted file nested tens of
//! thousands deep would overflow the stack. Before parsing, a lexical pass (comments, CDATA,
//! processing instructions, the DTD and quoted attribute values skipped) measures the nesting
//! and refuses a file deeper than [`MAX_XML_DEPTH`] elements at the line where it gets so;
//! the formats read here nest fewer than ten.

use crate::error::{Error, Location, Result};
use roxmltree::{Document, Node};
use std::path::Path;

/// A parsed XML file and its path, for errors.
pub struct Xml<'a> {
    pub path: &'a Path,
    pub doc: Document<'a>,
}

impl<'a> Xml<'a> {
    /// Parses `text` (the contents of `path`).
    pub fn parse(path: &'a Path, text: &'a str) -> Result<Xml<'a>> {
        if let Some(at) = too_deep_at(text) {
            let line = 1 + text.as_bytes()[..at]
                .iter()
                .filter(|&&b| b == b'\n')
                .count();
            return Err(Error::input_at(
                Location::line(path, line),
                format!(
                    "XML nested more than {MAX_XML_DEPTH} elements deep (a limit of this reader)"
                ),
            ));
        }
        let opts = roxmltree::ParsingOptions {
            allow_dtd: true,
            ..Default::default()
        };
        let doc = Document::parse_with_options(text, opts).map_err(|e| {
            Error::input_at(
                Location::line(path, e.pos().row as usize),
                format!("not well-formed XML: {e}"),
            )
        })?;
        Ok(Xml { path, doc })
    }

    pub fn root(&self) -> Node<'_, 'a> {
        self.doc.root_element()
    }

    /// The location of a node (its line).
    pub fn at(&self, n: Node) -> Location {
        Location::line(
            self.path,
            self.doc.text_pos_at(n.range().start).row as usize,
        )
    }

    /// An error about node `n`'s field.
    pub fn bad(&self, n: Node, field: &str, message: impl Into<String>) -> Error {
        Error::input(self.at(n), field, message)
    }

    /// The required child element `name` of `n`.
    pub fn req<'d>(&self, n: Node<'d, 'a>, name: &str) -> Result<Node<'d, 'a>> {
        child(n, name).ok_or_else(|| {
            self.bad(
                n,
                name,
                format!("<{}> has no <{name}>", n.tag_name().name()),
            )
        })
    }

    /// The numbers of element `n`'s text (space-separated), exactly `N` of them.
    pub fn nums<const N: usize>(&self, n: Node) -> Result<[f64; N]> {
        let t = n.text().unwrap_or("").trim();
        let v: Vec<f64> = t
            .split_whitespace()
            .map(str::parse)
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| {
                self.bad(
                    n,
                    n.tag_name().name(),
                    format!("'{t}' is not a number list"),
                )
            })?;
        let v: [f64; N] = v.try_into().map_err(|v: Vec<f64>| {
            self.bad(
                n,
                n.tag_name().name(),
                format!("{} numbers where {N} are expected", v.len()),
            )
        })?;
        if v.iter().any(|x| !x.is_finite()) {
            return Err(self.bad(n, n.tag_name().name(), "not finite"));
        }
        Ok(v)
    }

    /// The numbers of the required child `name`.
    pub fn child_nums<const N: usize>(&self, n: Node<'_, 'a>, name: &str) -> Result<[f64; N]> {
        self.nums(self.req(n, name)?)
    }

    /// A numeric attribute of `n`.
    pub fn attr_num(&self, n: Node, name: &str) -> Result<f64> {
        let t = n
            .attribute(name)
            .ok_or_else(|| self.bad(n, name, "attribute missing"))?;
        t.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| self.bad(n, name, format!("'{t}' is not a number")))
    }
}

/// The deepest element nesting [`Xml::parse`] accepts.
pub const MAX_XML_DEPTH: usize = 256;

/// The byte offset of the first start tag that opens element number [`MAX_XML_DEPTH`] + 1
/// of a nesting, if any. Malformed markup is left for the parser to name.
fn too_deep_at(text: &str) -> Option<usize> {
    let b = text.as_bytes();
    let find = |from: usize, pat: &[u8]| {
        b.get(from..)
            .and_then(|r| r.windows(pat.len()).position(|w| w == pat))
            .map(|k| from + k + pat.len())
    };
    // The end of a tag or declaration at `from`: past its `>`, quoted values and (for the
    // DTD) a bracketed internal subset skipped.
    let tag_end = |from: usize| {
        let (mut i, mut quote, mut brackets) = (from, 0u8, 0usize);
        while i < b.len() {
            match (quote, b[i]) {
                (0, q @ (b'"' | b'\'')) => quote = q,
                (0, b'[') => brackets += 1,
                (0, b']') => brackets = brackets.saturating_sub(1),
                (0, b'>') if brackets == 0 => return i + 1,
                (q, c) if q == c => quote = 0,
                _ => {}
            }
            i += 1;
        }
        b.len()
    };
    let (mut i, mut depth) = (0, 0usize);
    while let Some(k) = b.get(i..).and_then(|r| r.iter().position(|&c| c == b'<')) {
        let at = i + k;
        let rest = &b[at..];
        i = if rest.starts_with(b"<!--") {
            find(at + 4, b"-->").unwrap_or(b.len())
        } else if rest.starts_with(b"<![CDATA[") {
            find(at + 9, b"]]>").unwrap_or(b.len())
        } else if rest.starts_with(b"<?") {
            find(at + 2, b"?>").unwrap_or(b.len())
        } else if rest.starts_with(b"<!") {
            tag_end(at + 2)
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            tag_end(at + 2)
        } else {
            let end = tag_end(at + 1);
            if end < 2 || b[end - 2] != b'/' {
                depth += 1;
                if depth > MAX_XML_DEPTH {
                    return Some(at);
                }
            }
            end
        };
    }
    None
}

/// The first child element named `name`.
pub fn child<'a, 'i>(n: Node<'a, 'i>, name: &str) -> Option<Node<'a, 'i>> {
    n.children()
        .find(|c| c.is_element() && c.tag_name().name() == name)
}

/// Every child element named `name`.
pub fn children<'a, 'i>(n: Node<'a, 'i>, name: &'a str) -> impl Iterator<Item = Node<'a, 'i>> {
    n.children()
        .filter(move |c| c.is_element() && c.tag_name().name() == name)
}

/// The trimmed text of the child `name`, if any.
pub fn child_text<'a>(n: Node<'a, '_>, name: &str) -> Option<&'a str> {
    child(n, name).and_then(|c| c.text()).map(str::trim)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nested(n: usize) -> String {
        format!(
            "<?xml version=\"1.0\"?>\n<r>\n{}{}\n</r>\n",
            "<a>".repeat(n),
            "</a>".repeat(n)
        )
    }

    #[test]
    fn nesting_is_measured_past_comments_cdata_dtd_quotes_and_empty_elements() {
        assert_eq!(too_deep_at(&nested(MAX_XML_DEPTH - 1)), None);
        let deep = nested(MAX_XML_DEPTH);
        let at = too_deep_at(&deep).unwrap();
        assert_eq!(&deep[at..at + 3], "<a>");
        assert_eq!(at, deep.find("<a>").unwrap() + 3 * (MAX_XML_DEPTH - 1));
        // None of these opens an element.
        let noise =
            "<!-- <a><a> --><![CDATA[<a><a>]]><?pi <a> ?><!DOCTYPE r [<!ENTITY e \"<a>\">]>\
                     <e x=\"a>b\" y='/>'/>";
        let flat = format!(
            "{}{}",
            noise.repeat(3 * MAX_XML_DEPTH),
            nested(MAX_XML_DEPTH - 1)
        );
        assert_eq!(too_deep_at(&flat), None);
    }

    #[test]
    fn a_file_nested_twenty_thousand_deep_is_refused_at_its_line() {
        let text = nested(20_000);
        let e = Xml::parse(Path::new("deep.xml"), &text)
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("deep.xml") && e.contains("line 3") && e.contains("256"),
            "{e}"
        );
        assert!(Xml::parse(Path::new("ok.xml"), &nested(200)).is_ok());
    }
}
