//! Where things are in a RON text: a small syntax tree with byte spans, so that an error found
//! after parsing (a negative spacing, a block outside the container) can name its line and
//! column, so that a parse error's position can name its field, and so that `--set PATH=VALUE`
//! can replace or insert one value in the text (the overridden file is then parsed and checked
//! exactly like the original, with the same errors).
//!
//! Paths are written `fluids[0].blocks[1].min`: field names joined by dots, list indices in
//! brackets. An enum variant with fields (`Cuboid(half_extents: ..)`) and `Some(..)` are
//! looked through, so `bodies[0].shape.half_extents` names the half extents.

/// One step of a path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Segment {
    /// A struct field.
    Field(String),
    /// A list element.
    Index(usize),
}

/// Parses `a.b[2].c` into segments; `None` if it is not a path.
pub fn parse_path(path: &str) -> Option<Vec<Segment>> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(k) => (&part[..k], &part[k..]),
            None => (part, ""),
        };
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return None;
        }
        out.push(Segment::Field(name.to_string()));
        while !rest.is_empty() {
            let close = rest.find(']')?;
            out.push(Segment::Index(rest[1..close].trim().parse().ok()?));
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return None;
            }
        }
    }
    Some(out)
}

/// Writes segments back as a path.
pub fn format_path(path: &[Segment]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Segment::Field(f) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(f);
            }
            Segment::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// A value in the text.
#[derive(Clone, Debug)]
pub struct Node {
    /// Byte range of the value.
    pub start: usize,
    /// End of the value (exclusive).
    pub end: usize,
    /// What the value is.
    pub kind: NodeKind,
}

/// The shape of a value.
#[derive(Clone, Debug)]
pub enum NodeKind {
    /// `Name(field: value, ...)` or `(field: value, ...)`. `close` is the byte offset of `)`;
    /// `trailing_comma` whether the last field is followed by a comma.
    Struct {
        /// Fields in order, with the offset of each field name.
        fields: Vec<(String, usize, Node)>,
        /// Offset of the closing parenthesis.
        close: usize,
        /// Whether a comma follows the last field.
        trailing_comma: bool,
    },
    /// `[a, b]`.
    Seq(Vec<Node>),
    /// `(a, b)`, `Name(a, b)` or `Some(a)`.
    Tuple(Vec<Node>),
    /// Anything else (number, string, identifier, map).
    Atom,
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
}

impl Parser<'_> {
    fn skip_ws(&mut self) {
        loop {
            while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
                self.i += 1;
            }
            if self.s[self.i..].starts_with(b"//") {
                while self.i < self.s.len() && self.s[self.i] != b'\n' {
                    self.i += 1;
                }
            } else if self.s[self.i..].starts_with(b"/*") {
                // RON block comments nest.
                let mut depth = 0;
                while self.i < self.s.len() {
                    if self.s[self.i..].starts_with(b"/*") {
                        depth += 1;
                        self.i += 2;
                    } else if self.s[self.i..].starts_with(b"*/") {
                        depth -= 1;
                        self.i += 2;
                        if depth == 0 {
                            break;
                        }
                    } else {
                        self.i += 1;
                    }
                }
            } else if self.s[self.i..].starts_with(b"#![") {
                // An attribute such as #![enable(implicit_some)].
                while self.i < self.s.len() && self.s[self.i] != b']' {
                    self.i += 1;
                }
                self.i += 1;
            } else {
                return;
            }
        }
    }

    fn peek(&self) -> Option<u8> {
        self.s.get(self.i).copied()
    }

    fn ident(&mut self) -> Option<(usize, usize)> {
        let start = self.i;
        if self.s[self.i..].starts_with(b"r#") {
            self.i += 2;
        }
        while self
            .peek()
            .is_some_and(|c| c.is_ascii_alphanumeric() || c == b'_')
        {
            self.i += 1;
        }
        (self.i > start).then_some((start, self.i))
    }

    fn value(&mut self) -> Option<Node> {
        self.skip_ws();
        let start = self.i;
        match self.peek()? {
            b'(' => self.parens(start),
            b'[' => {
                self.i += 1;
                let items = self.items(b']')?;
                Some(Node {
                    start,
                    end: self.i,
                    kind: NodeKind::Seq(items),
                })
            }
            b'{' => {
                self.skip_balanced(b'{', b'}')?;
                Some(self.atom(start))
            }
            b'"' => {
                self.i += 1;
                while let Some(c) = self.peek() {
                    self.i += 1;
                    match c {
                        b'\\' => self.i += 1,
                        b'"' => break,
                        _ => {}
                    }
                }
                Some(self.atom(start))
            }
            b'\'' => {
                self.i += 1;
                while let Some(c) = self.peek() {
                    self.i += 1;
                    match c {
                        b'\\' => self.i += 1,
                        b'\'' => break,
                        _ => {}
                    }
                }
                Some(self.atom(start))
            }
            c if c.is_ascii_alphabetic() || c == b'_' => {
                self.ident()?;
                let after = self.i;
                self.skip_ws();
                if self.peek() == Some(b'(') {
                    let mut n = self.parens(start)?;
                    n.start = start;
                    Some(n)
                } else {
                    self.i = after;
                    Some(self.atom(start))
                }
            }
            _ => {
                // A number (or something the real parser has already refused).
                while self.peek().is_some_and(|c| {
                    c.is_ascii_alphanumeric() || matches!(c, b'.' | b'+' | b'-' | b'_')
                }) {
                    self.i += 1;
                }
                (self.i > start).then(|| self.atom(start))
            }
        }
    }

    fn atom(&self, start: usize) -> Node {
        Node {
            start,
            end: self.i,
            kind: NodeKind::Atom,
        }
    }

    fn skip_balanced(&mut self, open: u8, close: u8) -> Option<()> {
        let mut depth = 0;
        while let Some(c) = self.peek() {
            self.i += 1;
            if c == open {
                depth += 1;
            } else if c == close {
                depth -= 1;
                if depth == 0 {
                    return Some(());
                }
            } else if c == b'"' {
                while let Some(c) = self.peek() {
                    self.i += 1;
                    match c {
                        b'\\' => self.i += 1,
                        b'"' => break,
                        _ => {}
                    }
                }
            }
        }
        None
    }

    /// `(` ... `)`: a struct if it starts with `ident :`, else a tuple.
    fn parens(&mut self, start: usize) -> Option<Node> {
        self.i += 1;
        self.skip_ws();
        let save = self.i;
        let is_struct = self.ident().is_some() && {
            self.skip_ws();
            self.peek() == Some(b':')
        };
        self.i = save;
        if !is_struct {
            let items = self.items(b')')?;
            return Some(Node {
                start,
                end: self.i,
                kind: NodeKind::Tuple(items),
            });
        }
        let mut fields = Vec::new();
        let mut trailing_comma = false;
        loop {
            self.skip_ws();
            if self.peek()? == b')' {
                let close = self.i;
                self.i += 1;
                return Some(Node {
                    start,
                    end: self.i,
                    kind: NodeKind::Struct {
                        fields,
                        close,
                        trailing_comma,
                    },
                });
            }
            let (a, b) = self.ident()?;
            let name = String::from_utf8_lossy(&self.s[a..b])
                .trim_start_matches("r#")
                .to_string();
            self.skip_ws();
            if self.peek()? != b':' {
                return None;
            }
            self.i += 1;
            let v = self.value()?;
            fields.push((name, a, v));
            self.skip_ws();
            trailing_comma = self.peek() == Some(b',');
            if trailing_comma {
                self.i += 1;
            }
        }
    }

    fn items(&mut self, close: u8) -> Option<Vec<Node>> {
        let mut items = Vec::new();
        loop {
            self.skip_ws();
            if self.peek()? == close {
                self.i += 1;
                return Some(items);
            }
            items.push(self.value()?);
            self.skip_ws();
            if self.peek() == Some(b',') {
                self.i += 1;
            }
        }
    }
}

/// The syntax tree of a RON document, or `None` if it is not one this reader understands
/// (the real parser reports why).
pub fn parse(text: &str) -> Option<Node> {
    let mut p = Parser {
        s: text.as_bytes(),
        i: 0,
    };
    let v = p.value()?;
    Some(v)
}

/// Looks through `Some(x)` and one-element tuples.
fn unwrap_single(node: &Node) -> &Node {
    match &node.kind {
        NodeKind::Tuple(items) if items.len() == 1 => unwrap_single(&items[0]),
        _ => node,
    }
}

/// Where a path leads: the nodes found along it (the last is the deepest that exists) and how
/// many segments they cover.
pub fn walk<'a>(root: &'a Node, path: &[Segment]) -> (Vec<&'a Node>, usize) {
    let mut found = vec![root];
    let mut node = root;
    for (k, seg) in path.iter().enumerate() {
        let here = match seg {
            Segment::Field(_) => unwrap_single(node),
            Segment::Index(_) => node,
        };
        let next = match (seg, &here.kind) {
            (Segment::Field(f), NodeKind::Struct { fields, .. }) => {
                fields.iter().find(|(n, _, _)| n == f).map(|(_, _, v)| v)
            }
            (Segment::Index(i), NodeKind::Seq(items) | NodeKind::Tuple(items)) => items.get(*i),
            _ => None,
        };
        match next {
            Some(n) => {
                found.push(n);
                node = n;
            }
            None => return (found, k),
        }
    }
    (found, path.len())
}

/// Line and column (1-based, columns in characters) of a byte offset.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..text.floor_char_boundary(offset)];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Byte offset of a (1-based) line and column.
pub fn offset_of(text: &str, line: usize, col: usize) -> usize {
    let mut off = 0;
    for (k, l) in text.split_inclusive('\n').enumerate() {
        if k + 1 == line {
            return off
                + l.char_indices()
                    .nth(col.saturating_sub(1))
                    .map_or(l.len(), |(b, _)| b);
        }
        off += l.len();
    }
    text.len()
}

/// The path of the deepest value whose span holds `offset` (the field a parse error is in).
pub fn path_at(root: &Node, offset: usize) -> Vec<Segment> {
    let mut path = Vec::new();
    let mut node = root;
    'down: loop {
        let here = unwrap_single(node);
        match &here.kind {
            NodeKind::Struct { fields, .. } => {
                for (name, name_at, v) in fields {
                    if (*name_at..v.end.max(*name_at + name.len())).contains(&offset) {
                        path.push(Segment::Field(name.clone()));
                        node = v;
                        continue 'down;
                    }
                }
                return path;
            }
            NodeKind::Seq(items) | NodeKind::Tuple(items) => {
                for (i, v) in items.iter().enumerate() {
                    if (v.start..v.end).contains(&offset) {
                        path.push(Segment::Index(i));
                        node = v;
                        continue 'down;
                    }
                }
                return path;
            }
            NodeKind::Atom => return path,
        }
    }
}

/// Why an override could not be applied to the text.
#[derive(Clone, Debug, PartialEq)]
pub struct OverrideError(pub String);

/// Replaces the value at `path` in `text` by `value` (RON text), or inserts the missing fields
/// along it. Returns the new text and the byte range the value occupies in it.
pub fn apply_override(
    text: &str,
    path: &[Segment],
    value: &str,
) -> Result<(String, std::ops::Range<usize>), OverrideError> {
    let root = parse(text).ok_or_else(|| OverrideError("the file does not parse".into()))?;
    let (found, covered) = walk(&root, path);
    if covered == path.len() {
        let node = found[found.len() - 1];
        let mut out = String::with_capacity(text.len() + value.len());
        out.push_str(&text[..node.start]);
        out.push_str(value);
        out.push_str(&text[node.end..]);
        return Ok((out, node.start..node.start + value.len()));
    }
    // Insert the rest as nested structs into the deepest struct found.
    let parent = unwrap_single(found[found.len() - 1]);
    let rest = &path[covered..];
    let prefix = format_path(&path[..covered]);
    let (close, trailing_comma, has_fields) = match &parent.kind {
        NodeKind::Struct {
            close,
            trailing_comma,
            fields,
        } => (*close, *trailing_comma, !fields.is_empty()),
        NodeKind::Seq(items) | NodeKind::Tuple(items) => {
            let what = if prefix.is_empty() {
                "the scene"
            } else {
                &prefix
            };
            return Err(OverrideError(match rest.first() {
                Some(Segment::Index(i)) => format!(
                    "{what} has {} entries, so index {i} does not exist",
                    items.len()
                ),
                _ => format!("{what} is a list or tuple: index it as {what}[N]"),
            }));
        }
        NodeKind::Atom if parent.start + 1 == parent.end || rest.is_empty() => {
            return Err(OverrideError(format!("cannot set inside {prefix}")));
        }
        NodeKind::Atom => {
            let what = if prefix.is_empty() {
                "the scene"
            } else {
                &prefix
            };
            return Err(OverrideError(format!(
                "{what} has no fields to set (it is written as a single value)"
            )));
        }
    };
    let mut inner = value.to_string();
    let mut names = Vec::new();
    for (k, seg) in rest.iter().enumerate().rev() {
        match seg {
            Segment::Field(f) => names.push(f.clone()),
            Segment::Index(i) => {
                let what = format_path(&path[..covered + k]);
                return Err(OverrideError(format!(
                    "{what} is not in the file, so {what}[{i}] does not exist"
                )));
            }
        }
    }
    names.reverse();
    for name in names.iter().skip(1).rev() {
        inner = format!("({name}: {inner})");
    }
    let insertion_head = format!(
        "{}{}: ",
        if has_fields && !trailing_comma {
            ", "
        } else {
            " "
        },
        names[0]
    );
    let mut out = String::with_capacity(text.len() + inner.len() + 16);
    out.push_str(&text[..close]);
    out.push_str(&insertion_head);
    let at = out.len();
    out.push_str(&inner);
    out.push(' ');
    out.push_str(&text[close..]);
    Ok((out, at..at + inner.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "Scene( // a comment\n  name: \"x\",\n  fluids: [\n    (blocks: [(min: (0, 0, 0), max: (1, 1, 1))], spacing: 0.02),\n  ],\n  bodies: [(shape: Cuboid(half_extents: (1, 2, 3)))]\n)\n";

    #[test]
    fn paths_round_trip() {
        let p = parse_path("fluids[0].blocks[12].min").unwrap();
        assert_eq!(format_path(&p), "fluids[0].blocks[12].min");
        assert!(parse_path("fluids[x]").is_none());
        assert!(parse_path("a..b").is_none());
    }

    #[test]
    fn finds_values_and_their_lines() {
        let root = parse(TEXT).unwrap();
        let path = parse_path("fluids[0].spacing").unwrap();
        let (found, covered) = walk(&root, &path);
        assert_eq!(covered, 3);
        let n = found.last().unwrap();
        assert_eq!(&TEXT[n.start..n.end], "0.02");
        assert_eq!(line_col(TEXT, n.start), (4, 59));
        let path = parse_path("bodies[0].shape.half_extents").unwrap();
        let (found, covered) = walk(&root, &path);
        assert_eq!(covered, 4);
        assert_eq!(
            &TEXT[found[4].start..found[4].end],
            "(1, 2, 3)",
            "variant fields are looked through"
        );
        assert_eq!(
            format_path(&path_at(&root, TEXT.find("0.02").unwrap())),
            "fluids[0].spacing"
        );
        let (l, c) = line_col(TEXT, 40);
        assert_eq!(offset_of(TEXT, l, c), 40);
    }

    #[test]
    fn overrides_replace_or_insert() {
        let (t, r) =
            apply_override(TEXT, &parse_path("fluids[0].spacing").unwrap(), "0.01").unwrap();
        assert!(t.contains("spacing: 0.01)"), "{t}");
        assert_eq!(&t[r], "0.01");
        let (t, _) = apply_override(TEXT, &parse_path("solver.dt").unwrap(), "0.002").unwrap();
        assert!(t.contains(", solver: (dt: 0.002) )"), "{t}");
        let e = apply_override(TEXT, &parse_path("fluids[3].spacing").unwrap(), "1").unwrap_err();
        assert!(e.0.contains("fluids has 1 entries"), "{}", e.0);
        let e = apply_override(TEXT, &parse_path("emitters[0].rate").unwrap(), "1").unwrap_err();
        assert!(e.0.contains("emitters is not in the file"), "{}", e.0);
    }
}
