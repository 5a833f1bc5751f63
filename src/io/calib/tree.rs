//! One small document tree for the YAML, JSON and XML calibration files: scalars kept as their
//! text (numbers are parsed by the readers, correctly rounded), sequences, mappings in file
//! order, and the line each node starts on where the format gives it.

use yaml_rust2::parser::{Event, Parser};
use yaml_rust2::scanner::TScalarStyle;

use super::Ctx;
use crate::error::Result;

/// The deepest nesting a calibration file may have (real ones nest 3 deep).
pub(crate) const MAX_DEPTH: usize = 32;

/// The most nodes a document may expand to (aliases included).
const MAX_NODES: usize = 1 << 20;

/// A node of a calibration document.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Node {
    /// The 1-based line it starts on, when known.
    pub(crate) line: Option<usize>,
    /// The value.
    pub(crate) val: Val,
}

/// A node's value.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Val {
    /// A scalar's text (a YAML null is empty text).
    Scalar(String),
    /// A sequence.
    Seq(Vec<Node>),
    /// A mapping, keys in file order.
    Map(Vec<(String, Node)>),
}

impl Node {
    /// The scalar's text.
    pub(crate) fn scalar(&self) -> Option<&str> {
        match &self.val {
            Val::Scalar(s) => Some(s),
            _ => None,
        }
    }

    /// The sequence's items.
    pub(crate) fn seq(&self) -> Option<&[Node]> {
        match &self.val {
            Val::Seq(v) => Some(v),
            _ => None,
        }
    }

    /// The mapping's entries.
    pub(crate) fn map(&self) -> Option<&[(String, Node)]> {
        match &self.val {
            Val::Map(v) => Some(v),
            _ => None,
        }
    }

    /// The value of `key` (exact spelling) in a mapping.
    pub(crate) fn get(&self, key: &str) -> Option<&Node> {
        self.map()?.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }

    /// The keys of a mapping matching `key` case-insensitively, with their values.
    pub(crate) fn get_ci<'a>(&'a self, key: &str) -> Vec<(&'a str, &'a Node)> {
        self.map()
            .unwrap_or_default()
            .iter()
            .filter(|(k, _)| k.eq_ignore_ascii_case(key))
            .map(|(k, v)| (k.as_str(), v))
            .collect()
    }

    /// What the node is, for an error ("a list of 3", "a mapping", "\"abc\"").
    pub(crate) fn describe(&self) -> String {
        match &self.val {
            Val::Scalar(s) => super::show(s),
            Val::Seq(v) => format!("a list of {}", v.len()),
            Val::Map(_) => "a mapping".into(),
        }
    }
}

/// A parsed YAML document.
#[derive(Debug)]
pub(crate) struct YamlDoc {
    /// The first document's root.
    pub(crate) root: Node,
    /// Whether any node had OpenCV's `!!opencv-matrix` tag.
    pub(crate) opencv_tags: bool,
}

/// An open collection while building.
enum Open {
    Seq(Vec<Node>, usize, usize),
    /// Entries, the key waiting for its value, the line, the anchor.
    Map(Vec<(String, Node)>, Option<String>, usize, usize),
}

/// Parses the first YAML document of `text` (OpenCV's `%YAML:1.0` first line is blanked
/// first: it is not a YAML directive). Keys must be scalars and unique.
pub(crate) fn from_yaml(text: &str, cx: &Ctx) -> Result<YamlDoc> {
    let cleaned;
    let mut text = text;
    let lead = text.len() - text.trim_start().len();
    if text[lead..].starts_with("%YAML:") {
        let end = text[lead..].find('\n').map_or(text.len(), |i| lead + i);
        cleaned = format!("{}{}", &text[..lead], &text[end..]);
        text = &cleaned;
    }
    let mut parser = Parser::new_from_str(text);
    let mut stack: Vec<Open> = Vec::new();
    let mut anchors: Vec<(usize, Node)> = Vec::new();
    let mut nodes = 0usize;
    let mut opencv_tags = false;
    loop {
        let (event, mark) = parser.next_token().map_err(|e| {
            cx.err(
                Some(e.marker().line()),
                format!("not valid YAML: {}", e.info()),
            )
        })?;
        let line = mark.line();
        let done: Option<(Node, usize)> = match event {
            Event::StreamEnd => return Err(cx.err(None, "the YAML file holds no document")),
            Event::StreamStart | Event::DocumentStart | Event::Nothing => None,
            Event::DocumentEnd => return Err(cx.err(None, "the YAML document is empty")),
            Event::Alias(id) => {
                let node = anchors
                    .iter()
                    .rev()
                    .find(|(a, _)| *a == id)
                    .map(|(_, n)| n.clone())
                    .ok_or_else(|| cx.err(Some(line), "an alias to an unknown anchor"))?;
                nodes = nodes.saturating_add(count(&node));
                Some((node, 0))
            }
            Event::Scalar(s, style, anchor, tag) => {
                let null = style == TScalarStyle::Plain && matches!(s.as_str(), "~" | "null");
                if tag.as_ref().is_some_and(|t| t.suffix == "opencv-matrix") {
                    opencv_tags = true;
                }
                let s = if null { String::new() } else { s };
                Some((
                    Node {
                        line: Some(line),
                        val: Val::Scalar(s),
                    },
                    anchor,
                ))
            }
            Event::SequenceStart(anchor, _) => {
                open(&mut stack, Open::Seq(Vec::new(), line, anchor), cx, line)?;
                None
            }
            Event::MappingStart(anchor, tag) => {
                if tag.as_ref().is_some_and(|t| t.suffix == "opencv-matrix") {
                    opencv_tags = true;
                }
                open(
                    &mut stack,
                    Open::Map(Vec::new(), None, line, anchor),
                    cx,
                    line,
                )?;
                None
            }
            Event::SequenceEnd => match stack.pop() {
                Some(Open::Seq(items, l, anchor)) => Some((
                    Node {
                        line: Some(l),
                        val: Val::Seq(items),
                    },
                    anchor,
                )),
                _ => return Err(cx.err(Some(line), "unbalanced YAML sequence")),
            },
            Event::MappingEnd => match stack.pop() {
                Some(Open::Map(entries, None, l, anchor)) => {
                    if let Some(k) = duplicate(&entries) {
                        return Err(cx.err(
                            Some(l),
                            format!("the key {} appears twice in one mapping", super::show(&k)),
                        ));
                    }
                    Some((
                        Node {
                            line: Some(l),
                            val: Val::Map(entries),
                        },
                        anchor,
                    ))
                }
                _ => return Err(cx.err(Some(line), "unbalanced YAML mapping")),
            },
        };
        let Some((node, anchor)) = done else {
            continue;
        };
        nodes += 1;
        if nodes > MAX_NODES {
            return Err(cx.err(Some(line), format!("more than {MAX_NODES} YAML nodes")));
        }
        if anchor != 0 {
            anchors.push((anchor, node.clone()));
        }
        match stack.last_mut() {
            None => {
                return Ok(YamlDoc {
                    root: node,
                    opencv_tags,
                })
            }
            Some(Open::Seq(items, ..)) => items.push(node),
            Some(Open::Map(entries, key, ..)) => match key.take() {
                None => match node.val {
                    Val::Scalar(k) => *key = Some(k),
                    _ => {
                        return Err(cx.err(
                            Some(line),
                            "a YAML mapping key that is a list or a mapping (expected a name)",
                        ))
                    }
                },
                Some(k) => entries.push((k, node)),
            },
        }
    }
}

/// Pushes a collection, within [`MAX_DEPTH`].
fn open(stack: &mut Vec<Open>, o: Open, cx: &Ctx, line: usize) -> Result<()> {
    if stack.len() >= MAX_DEPTH {
        return Err(cx.err(
            Some(line),
            format!("nested more than {MAX_DEPTH} deep (a calibration nests 3 deep)"),
        ));
    }
    stack.push(o);
    Ok(())
}

/// A key that appears twice among `entries` (sorted, so O(n log n)).
pub(crate) fn duplicate(entries: &[(String, Node)]) -> Option<String> {
    let mut keys: Vec<&str> = entries.iter().map(|(k, _)| k.as_str()).collect();
    keys.sort_unstable();
    keys.windows(2)
        .find(|w| w[0] == w[1])
        .map(|w| w[0].to_string())
}

/// The nodes of a tree.
fn count(n: &Node) -> usize {
    match &n.val {
        Val::Scalar(_) => 1,
        Val::Seq(v) => 1 + v.iter().map(count).sum::<usize>(),
        Val::Map(v) => 1 + v.iter().map(|(_, n)| count(n)).sum::<usize>(),
    }
}

/// Parses JSON (serde_json, its nesting limit of 128; floats correctly rounded through the
/// `float_roundtrip` feature) into a tree; numbers keep a text that parses back to the same
/// value (shortest round-trip form).
pub(crate) fn from_json(text: &str, cx: &Ctx) -> Result<Node> {
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| {
        cx.err(
            Some(e.line()).filter(|l| *l > 0),
            format!("not valid JSON: {e}"),
        )
    })?;
    let mut depth_ok = true;
    let node = convert(&v, 0, &mut depth_ok);
    if !depth_ok {
        return Err(cx.err(
            None,
            format!("nested more than {MAX_DEPTH} deep (a calibration nests 4 deep)"),
        ));
    }
    Ok(node)
}

fn convert(v: &serde_json::Value, depth: usize, ok: &mut bool) -> Node {
    use serde_json::Value as J;
    let val = if depth > MAX_DEPTH {
        *ok = false;
        Val::Scalar(String::new())
    } else {
        match v {
            J::Null => Val::Scalar(String::new()),
            J::Bool(b) => Val::Scalar(b.to_string()),
            J::Number(n) => Val::Scalar(n.to_string()),
            J::String(s) => Val::Scalar(s.clone()),
            J::Array(a) => Val::Seq(a.iter().map(|x| convert(x, depth + 1, ok)).collect()),
            J::Object(o) => Val::Map(
                o.iter()
                    .map(|(k, x)| (k.clone(), convert(x, depth + 1, ok)))
                    .collect(),
            ),
        }
    };
    Node { line: None, val }
}
