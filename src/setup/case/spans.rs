//! The error spans: from a byte offset of the case's text to its line and the dotted key
//! there (for the deserialiser's errors), and from a dotted key back to its span (for the
//! validation's).

use std::ops::Range;

use toml_edit::{Item, TableLike, Value};

/// 1-based line of byte offset `pos` in `text`.
pub(super) fn line_of(text: &str, pos: usize) -> usize {
    let end = pos.min(text.len());
    1 + text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

pub(super) fn one_line(message: &str) -> String {
    message
        .trim()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

/// The text between `prefix` and the next backquote, if `message` starts with `prefix`.
pub(super) fn backquoted_after<'a>(message: &'a str, prefix: &str) -> Option<&'a str> {
    let rest = message.strip_prefix(prefix)?;
    rest.find('`').map(|end| &rest[..end])
}

#[derive(Debug, Clone, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

fn dotted(path: &[Seg]) -> String {
    let mut out = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(k);
            }
            Seg::Index(i) => out.push_str(&format!("[{i}]")),
        }
    }
    out
}

/// Parse `a.b[1].c` into segments (case keys contain no dots or brackets).
fn parse_dotted(key: &str) -> Vec<Seg> {
    let mut segs = Vec::new();
    for part in key.split('.') {
        let mut pieces = part.split('[');
        if let Some(name) = pieces.next() {
            if !name.is_empty() {
                segs.push(Seg::Key(name.to_string()));
            }
        }
        for piece in pieces {
            if let Ok(i) = piece.trim_end_matches(']').parse() {
                segs.push(Seg::Index(i));
            }
        }
    }
    segs
}

fn contains(span: Option<Range<usize>>, pos: usize) -> bool {
    span.is_some_and(|r| r.start <= pos && pos < r.end.max(r.start + 1))
}

/// Dotted path of the deepest key, value or table (only tables if `tables_only`) whose
/// span contains byte `pos` (empty at the top level).
pub(super) fn path_at(root: &toml_edit::Table, pos: usize, tables_only: bool) -> String {
    let mut search = Search {
        pos,
        tables_only,
        path: Vec::new(),
        best: None,
    };
    search.table(root);
    search.best.map(|p| dotted(&p)).unwrap_or_default()
}

/// A walk over the document looking for the deepest node at byte `pos`.
struct Search {
    pos: usize,
    tables_only: bool,
    path: Vec<Seg>,
    best: Option<Vec<Seg>>,
}

impl Search {
    fn record(&mut self, span: Option<Range<usize>>, is_table: bool) {
        if (is_table || !self.tables_only)
            && contains(span, self.pos)
            && self.best.as_ref().is_none_or(|b| self.path.len() > b.len())
        {
            self.best = Some(self.path.clone());
        }
    }

    fn table(&mut self, t: &dyn TableLike) {
        for (name, _) in t.iter() {
            if let Some((key, item)) = t.get_key_value(name) {
                self.path.push(Seg::Key(name.to_string()));
                self.record(key.span(), false);
                self.item(item);
                self.path.pop();
            }
        }
    }

    fn item(&mut self, item: &Item) {
        match item {
            Item::None => {}
            Item::Table(t) => {
                self.record(t.span(), true);
                self.table(t);
            }
            Item::ArrayOfTables(a) => {
                for (i, t) in a.iter().enumerate() {
                    self.path.push(Seg::Index(i));
                    self.record(t.span(), true);
                    self.table(t);
                    self.path.pop();
                }
            }
            Item::Value(v) => self.value(v),
        }
    }

    fn value(&mut self, v: &Value) {
        self.record(v.span(), matches!(v, Value::InlineTable(_)));
        match v {
            Value::Array(a) => {
                for (i, el) in a.iter().enumerate() {
                    self.path.push(Seg::Index(i));
                    self.value(el);
                    self.path.pop();
                }
            }
            Value::InlineTable(t) => self.table(t),
            _ => {}
        }
    }
}

enum Node<'a> {
    Table(&'a dyn TableLike),
    Array(&'a toml_edit::Array),
    Tables(&'a toml_edit::ArrayOfTables),
    Leaf,
}

fn node_of_item(item: &Item) -> Node<'_> {
    match item {
        Item::Table(t) => Node::Table(t),
        Item::ArrayOfTables(a) => Node::Tables(a),
        Item::Value(v) => node_of_value(v),
        Item::None => Node::Leaf,
    }
}

fn node_of_value(v: &Value) -> Node<'_> {
    match v {
        Value::Array(a) => Node::Array(a),
        Value::InlineTable(t) => Node::Table(t),
        _ => Node::Leaf,
    }
}

/// Span of the dotted `key` in the document, or of its nearest ancestor that is written
/// there (a missing key: its table's header). `None` when not even the first part is.
pub(super) fn span_of_key(root: &toml_edit::Table, key: &str) -> Option<Range<usize>> {
    let mut node = Node::Table(root);
    let mut span = None;
    for seg in parse_dotted(key) {
        node = match (&seg, node) {
            (Seg::Key(k), Node::Table(t)) => match t.get_key_value(k) {
                Some((key, item)) => {
                    span = key.span().or_else(|| item.span()).or(span);
                    node_of_item(item)
                }
                None => break,
            },
            (Seg::Index(i), Node::Tables(a)) => match a.get(*i) {
                Some(t) => {
                    span = t.span().or(span);
                    Node::Table(t)
                }
                None => break,
            },
            (Seg::Index(i), Node::Array(a)) => match a.get(*i) {
                Some(v) => {
                    span = v.span().or(span);
                    node_of_value(v)
                }
                None => break,
            },
            _ => break,
        };
    }
    span
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dotted_keys_parse_and_print_back() {
        for key in [
            "mesh",
            "material.density",
            "loading.schedule[0]",
            "geometry.flaws[1].length",
        ] {
            assert_eq!(dotted(&parse_dotted(key)), key);
        }
        assert_eq!(one_line(" a\n  b\n\n c "), "a; b; c");
        assert_eq!(
            backquoted_after("missing field `density`", "missing field `"),
            Some("density")
        );
        assert_eq!(
            backquoted_after("unknown field `x`", "missing field `"),
            None
        );
    }

    #[test]
    fn a_key_is_found_at_its_line_and_back() {
        let text = "title = \"t\"\n\n[material]\ndensity = 1.0\n\n[[geometry.flaws]]\n\
                    length = 1\n\n[[geometry.flaws]]\nlength = 2\n";
        let doc = toml_edit::ImDocument::parse(text).expect("parses");
        let root = doc.as_table();
        let line = |key| span_of_key(root, key).map(|r| line_of(text, r.start));
        assert_eq!(line("material.density"), Some(4));
        // a missing key: its table's header
        assert_eq!(line("material.cohesion"), Some(3));
        assert_eq!(line("geometry.flaws[1].length"), Some(10));
        assert_eq!(line("solver.dt_safety"), None);
        let at = |s: &str| text.find(s).expect("in the text");
        assert_eq!(
            path_at(root, at("length = 2"), false),
            "geometry.flaws[1].length"
        );
        assert_eq!(path_at(root, at("density"), false), "material.density");
        assert_eq!(line_of(text, text.len() + 5), 11);
    }
}
