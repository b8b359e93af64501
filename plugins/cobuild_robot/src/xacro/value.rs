//! The values xacro expressions compute with, and how Python would print them.
//!
//! xacro evaluates `${…}` as Python; what lands in the XML is Python's
//! `str()` of the result. The values here are the part of Python that robot
//! descriptions use: numbers, strings, booleans, `None`, lists, dicts (from
//! `xacro.load_yaml` or `dict(…)`), the functions and namespaces xacro
//! exposes, and the XML blocks a macro receives.

use std::fmt::Write as _;
use std::rc::Rc;

use super::dom::Element;

#[derive(Clone, Debug)]
pub enum Value {
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(Rc<str>),
    List(Rc<Vec<Value>>),
    /// Insertion-ordered, as Python's dict.
    Dict(Rc<Vec<(Value, Value)>>),
    /// A built-in function (`radians`, `xacro.load_yaml`, `len`, …).
    Func(&'static str),
    /// A method bound to its receiver (`"a b".split`).
    Method(Rc<Value>, &'static str),
    /// `math`, `python` or `xacro`.
    Namespace(&'static str),
    /// A namespace of an include with `ns=` (its properties).
    Scope(Rc<super::expand::Table>),
    /// A macro's block parameter (`*origin`): the element itself.
    Block(Rc<Element>),
}

impl Value {
    pub fn str(s: &str) -> Value {
        Value::Str(Rc::from(s))
    }

    /// Python's truth value.
    pub fn truthy(&self) -> bool {
        match self {
            Value::None => false,
            Value::Bool(b) => *b,
            Value::Int(i) => *i != 0,
            Value::Float(f) => *f != 0.0,
            Value::Str(s) => !s.is_empty(),
            Value::List(l) => !l.is_empty(),
            Value::Dict(d) => !d.is_empty(),
            _ => true,
        }
    }

    pub fn type_name(&self) -> &'static str {
        match self {
            Value::None => "NoneType",
            Value::Bool(_) => "bool",
            Value::Int(_) => "int",
            Value::Float(_) => "float",
            Value::Str(_) => "str",
            Value::List(_) => "list",
            Value::Dict(_) => "dict",
            Value::Func(_) | Value::Method(..) => "function",
            Value::Namespace(_) | Value::Scope(_) => "namespace",
            Value::Block(_) => "block",
        }
    }

    /// The number, for arithmetic (bool counts as int, as in Python).
    pub fn number(&self) -> Option<f64> {
        match self {
            Value::Bool(b) => Some(f64::from(u8::from(*b))),
            Value::Int(i) => Some(*i as f64),
            Value::Float(f) => Some(*f),
            _ => None,
        }
    }

    pub fn int(&self) -> Option<i64> {
        match self {
            Value::Bool(b) => Some(i64::from(*b)),
            Value::Int(i) => Some(*i),
            _ => None,
        }
    }

    /// Python's `str(value)`.
    pub fn to_text(&self) -> String {
        match self {
            Value::Str(s) => s.to_string(),
            other => other.repr(),
        }
    }

    /// Python's `repr(value)`.
    pub fn repr(&self) -> String {
        match self {
            Value::None => "None".into(),
            Value::Bool(true) => "True".into(),
            Value::Bool(false) => "False".into(),
            Value::Int(i) => i.to_string(),
            Value::Float(f) => float_repr(*f),
            Value::Str(s) => str_repr(s),
            Value::List(l) => {
                let items: Vec<String> = l.iter().map(Value::repr).collect();
                format!("[{}]", items.join(", "))
            }
            Value::Dict(d) => {
                let items: Vec<String> = d.iter().map(|(k, v)| format!("{}: {}", k.repr(), v.repr())).collect();
                format!("{{{}}}", items.join(", "))
            }
            Value::Func(name) => format!("<built-in function {name}>"),
            Value::Method(_, name) => format!("<built-in method {name}>"),
            Value::Namespace(name) => format!("<namespace {name}>"),
            Value::Scope(_) => "<namespace>".into(),
            Value::Block(e) => format!("<{}>", e.name),
        }
    }

    /// Python's `==`.
    pub fn equals(&self, other: &Value) -> bool {
        match (self, other) {
            (Value::None, Value::None) => true,
            (Value::Str(a), Value::Str(b)) => a == b,
            (Value::List(a), Value::List(b)) => a.len() == b.len() && a.iter().zip(b.iter()).all(|(x, y)| x.equals(y)),
            (Value::Dict(a), Value::Dict(b)) => {
                a.len() == b.len() && a.iter().all(|(k, v)| dict_get(b, k).is_some_and(|w| w.equals(v)))
            }
            (a, b) => match (a.number(), b.number()) {
                (Some(x), Some(y)) => x == y,
                _ => false,
            },
        }
    }
}

impl Value {
    /// A dict's value by string key.
    pub fn get(&self, key: &str) -> Option<&Value> {
        match self {
            Value::Dict(d) => dict_get(d, &Value::str(key)),
            _ => None,
        }
    }

    /// A dict's entries, keys as text.
    pub fn entries(&self) -> Option<Vec<(String, Value)>> {
        match self {
            Value::Dict(d) => Some(d.iter().map(|(k, v)| (k.to_text(), v.clone())).collect()),
            _ => None,
        }
    }
}

pub fn dict_get<'a>(d: &'a [(Value, Value)], key: &Value) -> Option<&'a Value> {
    d.iter().find(|(k, _)| k.equals(key)).map(|(_, v)| v)
}

/// Python's `repr` of a float: the shortest digits that read back the same,
/// in positional notation for exponents -4 … 15, else scientific
/// (`1e-05`, `1.5e+16`), and always with a point or an exponent.
pub fn float_repr(f: f64) -> String {
    if f.is_nan() {
        return "nan".into();
    }
    if f.is_infinite() {
        return if f > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if f == 0.0 {
        return if f.is_sign_negative() { "-0.0".into() } else { "0.0".into() };
    }
    // Rust's `{:e}` gives the shortest round-trip digits: "1.2345e-5".
    let sci = format!("{:e}", f.abs());
    let (mantissa, exp) = sci.split_once('e').expect("{:e} has an exponent");
    let exp: i32 = exp.parse().expect("{:e} exponent is a number");
    let digits: String = mantissa.chars().filter(|c| *c != '.').collect();
    let sign = if f < 0.0 { "-" } else { "" };
    let mut out = String::from(sign);
    if (-4..16).contains(&exp) {
        let n = digits.len() as i32;
        if exp < 0 {
            out.push_str("0.");
            out.push_str(&"0".repeat((-exp - 1) as usize));
            out.push_str(&digits);
        } else if exp + 1 >= n {
            out.push_str(&digits);
            out.push_str(&"0".repeat((exp + 1 - n) as usize));
            out.push_str(".0");
        } else {
            let (int, frac) = digits.split_at((exp + 1) as usize);
            let _ = write!(out, "{int}.{frac}");
        }
    } else {
        let (first, rest) = digits.split_at(1);
        out.push_str(first);
        if !rest.is_empty() {
            out.push('.');
            out.push_str(rest);
        }
        let _ = write!(out, "e{}{:02}", if exp < 0 { '-' } else { '+' }, exp.abs());
    }
    out
}

fn str_repr(s: &str) -> String {
    let quote = if s.contains('\'') && !s.contains('"') { '"' } else { '\'' };
    let mut out = String::new();
    out.push(quote);
    for c in s.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            c if c == quote => {
                out.push('\\');
                out.push(c);
            }
            c => out.push(c),
        }
    }
    out.push(quote);
    out
}

/// Python's `int(s)` for a string: optional sign, digits, surrounding
/// white space; no underscores (xacro keeps those strings).
pub fn parse_int(s: &str) -> Option<i64> {
    let t = s.trim();
    let digits = t.strip_prefix(['+', '-']).unwrap_or(t);
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    t.parse().ok()
}

/// Python's `float(s)` for a string.
pub fn parse_float(s: &str) -> Option<f64> {
    let t = s.trim();
    let body = t.strip_prefix(['+', '-']).unwrap_or(t).to_ascii_lowercase();
    if matches!(body.as_str(), "inf" | "infinity" | "nan") {
        return t.to_ascii_lowercase().replace("infinity", "inf").parse().ok();
    }
    // Rust accepts what Python does for digits, points and exponents, but
    // also "inf"/"nan" spelled otherwise (handled above) — nothing else.
    if body.is_empty() || !body.bytes().all(|b| b.is_ascii_digit() || matches!(b, b'.' | b'e' | b'+' | b'-')) {
        return None;
    }
    t.parse().ok()
}

/// xacro's `_eval_literal`: a property's or a macro argument's text read as
/// what it looks like — a quoted string, an int, a float, a boolean — else
/// kept as text.
pub fn literal(text: &str) -> Value {
    if text.len() >= 2 && text.starts_with('\'') && text.ends_with('\'') {
        return Value::str(&text[1..text.len() - 1]);
    }
    if text.contains('_') {
        return Value::str(text);
    }
    if let Some(i) = parse_int(text) {
        return Value::Int(i);
    }
    if let Some(f) = parse_float(text) {
        return Value::Float(f);
    }
    match text {
        "true" | "True" => Value::Bool(true),
        "false" | "False" => Value::Bool(false),
        _ => Value::str(text),
    }
}

/// xacro's `get_boolean_value`: the condition of an `if`/`unless`.
pub fn boolean(value: &Value) -> Option<bool> {
    match value {
        Value::Str(s) => match &**s {
            "true" | "True" => Some(true),
            "false" | "False" => Some(false),
            other => parse_int(other).map(|i| i != 0),
        },
        other => Some(other.truthy()),
    }
}
