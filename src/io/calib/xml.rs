//! OpenCV FileStorage XML, parsed by hand: it is tiny. Elements, attributes (skipped), text
//! with the five predefined entities and numeric character references, comments, the `<?xml?>`
//! prolog and a DOCTYPE. An element with child elements is a mapping (a sequence when every
//! child is OpenCV's `_`); an element with only text is a scalar (its trimmed text).

use super::tree::{Node, Val, MAX_DEPTH};
use super::Ctx;
use crate::error::Result;

/// Parses an OpenCV XML file into its `<opencv_storage>` root's tree.
pub(crate) fn parse(text: &str, cx: &Ctx) -> Result<Node> {
    let mut p = XmlParser {
        s: text,
        pos: 0,
        cx,
        seen: std::cell::Cell::new((0, 1)),
    };
    p.misc()?;
    let (name, node) = p.element(0)?;
    if name != "opencv_storage" {
        return Err(p.fail(format!(
            "the XML root element is <{name}>, expected <opencv_storage>"
        )));
    }
    p.misc()?;
    if p.pos < p.s.len() {
        return Err(p.fail("text after </opencv_storage>"));
    }
    match node.val {
        Val::Scalar(ref t) if t.is_empty() => Ok(Node {
            line: node.line,
            val: Val::Map(Vec::new()),
        }),
        _ => Ok(node),
    }
}

struct XmlParser<'a> {
    s: &'a str,
    pos: usize,
    cx: &'a Ctx<'a>,
    /// A position whose line is known, and that line (lines are counted forward from it).
    seen: std::cell::Cell<(usize, usize)>,
}

impl<'a> XmlParser<'a> {
    fn line(&self) -> usize {
        let (at, line) = self.seen.get();
        let to = self.pos.min(self.s.len());
        let (from, base) = if to >= at { (at, line) } else { (0, 1) };
        let line = base
            + self.s.as_bytes()[from..to]
                .iter()
                .filter(|&&b| b == b'\n')
                .count();
        self.seen.set((to, line));
        line
    }

    fn fail(&self, msg: impl AsRef<str>) -> crate::error::Error {
        self.cx
            .err(Some(self.line()), format!("XML: {}", msg.as_ref()))
    }

    fn rest(&self) -> &'a str {
        &self.s[self.pos..]
    }

    fn skip_ws(&mut self) {
        let r = self.rest();
        self.pos += r.len() - r.trim_start().len();
    }

    /// Skips past `end`, or fails naming `what`.
    fn skip_past(&mut self, end: &str, what: &str) -> Result<()> {
        match self.rest().find(end) {
            Some(i) => {
                self.pos += i + end.len();
                Ok(())
            }
            None => Err(self.fail(format!("unterminated {what}"))),
        }
    }

    /// Blanks, comments, processing instructions and a DOCTYPE between elements.
    fn misc(&mut self) -> Result<()> {
        loop {
            self.skip_ws();
            let r = self.rest();
            if r.starts_with("<?") {
                self.skip_past("?>", "<? ... ?>")?;
            } else if r.starts_with("<!--") {
                self.skip_past("-->", "comment")?;
            } else if r.starts_with("<!") {
                self.skip_past(">", "<! ... >")?;
            } else {
                return Ok(());
            }
        }
    }

    fn name(&mut self) -> Result<&str> {
        let start = self.pos;
        let r = self.rest();
        let len = r
            .find(|c: char| c.is_whitespace() || matches!(c, '>' | '/' | '<' | '='))
            .unwrap_or(r.len());
        if len == 0 {
            return Err(self.fail("expected an element name"));
        }
        self.pos += len;
        Ok(&self.s[start..start + len])
    }

    /// An element at the cursor (`<`), with its name.
    fn element(&mut self, depth: usize) -> Result<(String, Node)> {
        if depth >= MAX_DEPTH {
            return Err(self.fail(format!("elements nested more than {MAX_DEPTH} deep")));
        }
        let line = self.line();
        if !self.rest().starts_with('<') {
            return Err(self.fail("expected an element"));
        }
        self.pos += 1;
        let name = self.name()?.to_string();
        // Attributes: name="value" or name='value', skipped.
        loop {
            self.skip_ws();
            let r = self.rest();
            if r.starts_with("/>") {
                self.pos += 2;
                return Ok((name, scalar(line, String::new())));
            }
            if r.starts_with('>') {
                self.pos += 1;
                break;
            }
            if r.is_empty() {
                return Err(self.fail(format!("unterminated <{name}>")));
            }
            self.name()?;
            self.skip_ws();
            if !self.rest().starts_with('=') {
                return Err(self.fail(format!("an attribute of <{name}> without a value")));
            }
            self.pos += 1;
            self.skip_ws();
            let q = match self.rest().chars().next() {
                Some(q @ ('"' | '\'')) => q,
                _ => return Err(self.fail(format!("an unquoted attribute value in <{name}>"))),
            };
            self.pos += 1;
            match self.rest().find(q) {
                Some(i) => self.pos += i + 1,
                None => return Err(self.fail("unterminated attribute value")),
            }
        }
        let mut text = String::new();
        let mut children: Vec<(String, Node)> = Vec::new();
        loop {
            let r = self.rest();
            let lt = r.find('<').unwrap_or(r.len());
            if lt > 0 {
                let piece = &r[..lt];
                self.pos += lt;
                decode(piece, &mut text).map_err(|e| self.fail(e))?;
            }
            let r = self.rest();
            if r.is_empty() {
                return Err(self.fail(format!("<{name}> is never closed")));
            }
            if r.starts_with("<!--") {
                self.skip_past("-->", "comment")?;
            } else if r.starts_with("<![CDATA[") {
                self.pos += 9;
                let end = self
                    .rest()
                    .find("]]>")
                    .ok_or_else(|| self.fail("unterminated CDATA"))?;
                text.push_str(&self.rest()[..end]);
                self.pos += end + 3;
            } else if r.starts_with("<?") {
                self.skip_past("?>", "<? ... ?>")?;
            } else if let Some(after) = r.strip_prefix("</") {
                let len = after
                    .find('>')
                    .ok_or_else(|| self.fail("unterminated end tag"))?;
                let end = after[..len].trim();
                if end != name {
                    return Err(self.fail(format!("</{end}> closes <{name}>")));
                }
                self.pos += 2 + len + 1;
                break;
            } else {
                children.push(self.element(depth + 1)?);
            }
        }
        if children.is_empty() {
            return Ok((name, scalar(line, text.trim().to_string())));
        }
        if !text.trim().is_empty() {
            return Err(self.fail(format!("<{name}> mixes text and elements")));
        }
        let val = if children.iter().all(|(k, _)| k == "_") {
            Val::Seq(children.into_iter().map(|(_, n)| n).collect())
        } else {
            if let Some(dup) = super::tree::duplicate(&children) {
                return Err(self.fail(format!("<{dup}> appears twice in <{name}>")));
            }
            Val::Map(children)
        };
        Ok((
            name,
            Node {
                line: Some(line),
                val,
            },
        ))
    }
}

fn scalar(line: usize, s: String) -> Node {
    Node {
        line: Some(line),
        val: Val::Scalar(s),
    }
}

/// Appends `piece` with its entities decoded.
fn decode(piece: &str, out: &mut String) -> std::result::Result<(), String> {
    let mut rest = piece;
    while let Some(amp) = rest.find('&') {
        out.push_str(&rest[..amp]);
        let after = &rest[amp + 1..];
        let semi = after
            .find(';')
            .filter(|&i| i <= 10)
            .ok_or_else(|| "an '&' that starts no entity".to_string())?;
        let ent = &after[..semi];
        let c = match ent {
            "lt" => Some('<'),
            "gt" => Some('>'),
            "amp" => Some('&'),
            "quot" => Some('"'),
            "apos" => Some('\''),
            _ => ent
                .strip_prefix("#x")
                .and_then(|h| u32::from_str_radix(h, 16).ok())
                .or_else(|| ent.strip_prefix('#').and_then(|d| d.parse().ok()))
                .and_then(char::from_u32),
        };
        out.push(c.ok_or_else(|| format!("unknown entity &{ent};"))?);
        rest = &after[semi + 1..];
    }
    out.push_str(rest);
    Ok(())
}
