//! A small XML tree for xacro to rewrite: elements keep the file and line
//! they came from (for errors), text and comments are kept as they are.

use std::path::Path;
use std::rc::Rc;

use quick_xml::events::Event;

#[derive(Clone, Debug)]
pub enum Node {
    Element(Element),
    Text(String),
    Comment(String),
}

#[derive(Clone, Debug)]
pub struct Element {
    pub name: String,
    pub attrs: Vec<(String, String)>,
    pub children: Vec<Node>,
    pub file: Rc<Path>,
    pub line: usize,
}

impl Element {
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }

    pub fn remove_attr(&mut self, name: &str) {
        self.attrs.retain(|(k, _)| k != name);
    }
}

/// Why a file is not XML, with the line.
#[derive(Debug)]
pub struct ParseError {
    pub line: usize,
    pub message: String,
}

/// The document element of `text` (read from `file`).
pub fn parse(text: &str, file: &Path) -> Result<Element, ParseError> {
    let file: Rc<Path> = Rc::from(file.to_path_buf().into_boxed_path());
    let mut reader = quick_xml::Reader::from_str(text);
    reader.config_mut().trim_text(false);
    let line_at = |pos: u64| text.as_bytes()[..(pos as usize).min(text.len())].iter().filter(|b| **b == b'\n').count() + 1;
    let mut stack: Vec<Element> = Vec::new();
    let mut root: Option<Element> = None;
    let mut text_buf = String::new();
    loop {
        let at = reader.buffer_position();
        let event = reader.read_event().map_err(|e| ParseError {
            line: line_at(reader.error_position()),
            message: e.to_string(),
        })?;
        let err = |message: String| ParseError { line: line_at(at), message };
        // Text comes in pieces (entity references apart); join them.
        match &event {
            Event::Text(_) | Event::GeneralRef(_) | Event::CData(_) => {}
            _ => {
                if !text_buf.is_empty() {
                    if let Some(top) = stack.last_mut() {
                        top.children.push(Node::Text(std::mem::take(&mut text_buf)));
                    } else {
                        text_buf.clear();
                    }
                }
            }
        }
        match event {
            Event::Start(ref s) | Event::Empty(ref s) => {
                let empty = matches!(event, Event::Empty(_));
                let name = String::from_utf8_lossy(s.name().as_ref()).into_owned();
                let mut attrs = Vec::new();
                for a in s.attributes() {
                    let a = a.map_err(|e| err(format!("a bad attribute in <{name}>: {e}")))?;
                    let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
                    let value = a
                        .unescape_value()
                        .map_err(|e| err(format!("a bad attribute value in <{name}>: {e}")))?
                        .into_owned();
                    attrs.push((key, value));
                }
                let el = Element { name, attrs, children: Vec::new(), file: file.clone(), line: line_at(at) };
                if empty {
                    close(&mut stack, &mut root, el);
                } else {
                    stack.push(el);
                }
            }
            Event::End(_) => {
                let el = stack.pop().ok_or_else(|| err("a closing tag with no opening one".into()))?;
                close(&mut stack, &mut root, el);
            }
            Event::Text(t) => {
                let s = t.xml_content().map_err(|e| err(e.to_string()))?;
                text_buf.push_str(&s);
            }
            Event::CData(t) => {
                let s = t.xml_content().map_err(|e| err(e.to_string()))?;
                text_buf.push_str(&s);
            }
            Event::GeneralRef(r) => {
                if let Some(c) = r.resolve_char_ref().map_err(|e| err(e.to_string()))? {
                    text_buf.push(c);
                } else {
                    let name = r.xml_content().map_err(|e| err(e.to_string()))?;
                    let s = quick_xml::escape::resolve_predefined_entity(&name)
                        .ok_or_else(|| err(format!("an unknown entity &{name};")))?;
                    text_buf.push_str(s);
                }
            }
            Event::Comment(c) => {
                if let Some(top) = stack.last_mut() {
                    let s = c.xml_content().map_err(|e| err(e.to_string()))?;
                    top.children.push(Node::Comment(s.into_owned()));
                }
            }
            Event::Decl(_) | Event::PI(_) | Event::DocType(_) => {}
            Event::Eof => break,
        }
    }
    if let Some(open) = stack.last() {
        return Err(ParseError { line: open.line, message: format!("<{}> is never closed", open.name) });
    }
    root.ok_or(ParseError { line: 1, message: "no document element".into() })
}

fn close(stack: &mut [Element], root: &mut Option<Element>, el: Element) {
    match stack.last_mut() {
        Some(parent) => parent.children.push(Node::Element(el)),
        None => *root = Some(el),
    }
}

/// The tree as indented XML, with an XML declaration.
pub fn write(root: &Element) -> String {
    let mut out = String::from("<?xml version=\"1.0\" ?>\n");
    write_element(root, 0, &mut out);
    out
}

fn write_element(e: &Element, depth: usize, out: &mut String) {
    let pad = "  ".repeat(depth);
    out.push_str(&pad);
    out.push('<');
    out.push_str(&e.name);
    for (k, v) in &e.attrs {
        out.push(' ');
        out.push_str(k);
        out.push_str("=\"");
        out.push_str(&escape_attr(v));
        out.push('"');
    }
    // Whitespace between elements is layout; other text is content.
    let content: Vec<&Node> = e
        .children
        .iter()
        .filter(|n| !matches!(n, Node::Text(t) if t.trim().is_empty()))
        .collect();
    if content.is_empty() {
        out.push_str("/>\n");
        return;
    }
    if let [Node::Text(t)] = content.as_slice() {
        out.push('>');
        out.push_str(&escape_text(t));
        out.push_str("</");
        out.push_str(&e.name);
        out.push_str(">\n");
        return;
    }
    out.push_str(">\n");
    for n in content {
        match n {
            Node::Element(c) => write_element(c, depth + 1, out),
            Node::Text(t) => {
                out.push_str(&"  ".repeat(depth + 1));
                out.push_str(&escape_text(t.trim()));
                out.push('\n');
            }
            Node::Comment(c) => {
                out.push_str(&"  ".repeat(depth + 1));
                out.push_str("<!--");
                out.push_str(c);
                out.push_str("-->\n");
            }
        }
    }
    out.push_str(&pad);
    out.push_str("</");
    out.push_str(&e.name);
    out.push_str(">\n");
}

fn escape_text(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn escape_attr(s: &str) -> String {
    escape_text(s).replace('"', "&quot;").replace('\n', "&#10;")
}

/// For error messages: `file:line`.
pub fn location(file: &Path, line: usize) -> String {
    format!("{}:{line}", file.display())
}
