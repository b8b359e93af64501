//! `xacro.load_yaml`: a YAML file as xacro's Python reads it (PyYAML's safe
//! loader, YAML 1.1 scalars), with xacro's unit tags (`!degrees 90`,
//! `!millimeters 12`, …) turned into radians and metres.

use std::collections::HashMap;
use std::rc::Rc;

use saphyr_parser::{Event, Parser, ScalarStyle, StrInput, Tag};

use super::value::Value;

/// The document of `text`; `eval` evaluates a unit tag's expression.
pub fn load(text: &str, eval: &dyn Fn(&str) -> Result<Value, String>) -> Result<Value, String> {
    let mut parser = Parser::new_from_str(text);
    let mut builder = Builder { anchors: HashMap::new(), eval };
    let mut root = None;
    loop {
        let Some(ev) = parser.next_event() else { break };
        let (ev, span) = ev.map_err(|e| e.to_string())?;
        match ev {
            Event::StreamStart | Event::DocumentStart(_) | Event::Nothing => {}
            Event::StreamEnd | Event::DocumentEnd => {
                if root.is_some() {
                    break;
                }
            }
            other => {
                root = Some(builder.node(other, &mut parser).map_err(|e| format!("line {}: {e}", span.start.line()))?);
            }
        }
    }
    Ok(root.unwrap_or(Value::None))
}

struct Builder<'a> {
    anchors: HashMap<usize, Value>,
    eval: &'a dyn Fn(&str) -> Result<Value, String>,
}

impl Builder<'_> {
    fn next<'i>(&mut self, parser: &mut Parser<'i, StrInput<'i>>) -> Result<Event<'i>, String> {
        match parser.next_event() {
            Some(Ok((ev, _))) => Ok(ev),
            Some(Err(e)) => Err(e.to_string()),
            None => Err("the file ends inside a value".into()),
        }
    }

    fn node<'i>(&mut self, ev: Event<'i>, parser: &mut Parser<'i, StrInput<'i>>) -> Result<Value, String> {
        let (value, anchor) = match ev {
            Event::Alias(id) => {
                return self.anchors.get(&id).cloned().ok_or_else(|| "an alias to an unknown anchor".to_string());
            }
            Event::Scalar(text, style, anchor, tag) => (self.scalar(&text, style, tag.as_deref())?, anchor),
            Event::SequenceStart(anchor, _) => {
                let mut items = Vec::new();
                loop {
                    match self.next(parser)? {
                        Event::SequenceEnd => break,
                        ev => items.push(self.node(ev, parser)?),
                    }
                }
                (Value::List(Rc::new(items)), anchor)
            }
            Event::MappingStart(anchor, _) => {
                let mut items: Vec<(Value, Value)> = Vec::new();
                loop {
                    let key = match self.next(parser)? {
                        Event::MappingEnd => break,
                        ev => self.node(ev, parser)?,
                    };
                    let ev = self.next(parser)?;
                    let value = self.node(ev, parser)?;
                    // A repeated key keeps the last value, as PyYAML does.
                    match items.iter_mut().find(|(k, _)| k.equals(&key)) {
                        Some(slot) => slot.1 = value,
                        None => items.push((key, value)),
                    }
                }
                (Value::Dict(Rc::new(items)), anchor)
            }
            other => return Err(format!("unexpected {other:?}")),
        };
        if anchor > 0 {
            self.anchors.insert(anchor, value.clone());
        }
        Ok(value)
    }

    fn scalar(&self, text: &str, style: ScalarStyle, tag: Option<&Tag>) -> Result<Value, String> {
        if let Some(tag) = tag {
            let name = format!("{}{}", tag.handle, tag.suffix);
            if let Some(factor) = unit(&name) {
                let v = (self.eval)(text)?;
                let x = v.number().ok_or_else(|| format!("{name} {text}: not a number"))?;
                return Ok(Value::Float(x * factor));
            }
            return Ok(match name.as_str() {
                "!!str" | "tag:yaml.org,2002:str" => Value::str(text),
                "!!float" | "tag:yaml.org,2002:float" => {
                    Value::Float(text.parse().map_err(|_| format!("!!float {text}: not a number"))?)
                }
                "!!int" | "tag:yaml.org,2002:int" => {
                    Value::Int(text.parse().map_err(|_| format!("!!int {text}: not an integer"))?)
                }
                _ => return Err(format!("an unknown tag {name}")),
            });
        }
        if style != ScalarStyle::Plain {
            return Ok(Value::str(text));
        }
        Ok(resolve_plain(text))
    }
}

/// xacro's unit tags and their factors to radians or metres.
fn unit(tag: &str) -> Option<f64> {
    Some(match tag {
        "!radians" | "!meters" => 1.0,
        "!degrees" => std::f64::consts::PI / 180.0,
        "!millimeters" => 0.001,
        "!foot" => 0.3048,
        "!inches" => 0.0254,
        _ => return None,
    })
}

/// PyYAML's implicit resolvers (YAML 1.1) for a plain scalar.
fn resolve_plain(t: &str) -> Value {
    match t {
        "" | "~" | "null" | "Null" | "NULL" => return Value::None,
        "yes" | "Yes" | "YES" | "true" | "True" | "TRUE" | "on" | "On" | "ON" => return Value::Bool(true),
        "no" | "No" | "NO" | "false" | "False" | "FALSE" | "off" | "Off" | "OFF" => return Value::Bool(false),
        _ => {}
    }
    let body = t.strip_prefix(['+', '-']).unwrap_or(t);
    let negative = t.starts_with('-');
    let clean: String = body.chars().filter(|c| *c != '_').collect();
    // int: decimal, 0x…, 0o… / 0…, 0b…
    if !clean.is_empty() && clean.bytes().all(|b| b.is_ascii_digit()) && body.starts_with(|c: char| c.is_ascii_digit()) {
        let parsed = if clean.len() > 1 && clean.starts_with('0') {
            i64::from_str_radix(&clean[1..], 8).ok()
        } else {
            clean.parse::<i64>().ok()
        };
        if let Some(i) = parsed {
            return Value::Int(if negative { -i } else { i });
        }
    }
    for (prefix, radix) in [("0x", 16), ("0o", 8), ("0b", 2)] {
        if let Some(digits) = clean.strip_prefix(prefix) {
            if let Ok(i) = i64::from_str_radix(digits, radix) {
                return Value::Int(if negative { -i } else { i });
            }
        }
    }
    // float: needs a point (PyYAML's 1.1 rule: "1e3" stays a string).
    match body {
        ".inf" | ".Inf" | ".INF" => return Value::Float(if negative { f64::NEG_INFINITY } else { f64::INFINITY }),
        ".nan" | ".NaN" | ".NAN" if body == t => return Value::Float(f64::NAN),
        _ => {}
    }
    if clean.contains('.') && clean.bytes().all(|b| b.is_ascii_digit() || matches!(b, b'.' | b'e' | b'E' | b'+' | b'-')) {
        let mantissa_ok = clean.split(['e', 'E']).next().is_some_and(|m| m.bytes().any(|b| b.is_ascii_digit()));
        if mantissa_ok {
            if let Ok(f) = clean.parse::<f64>() {
                return Value::Float(if negative { -f } else { f });
            }
        }
    }
    Value::str(t)
}
