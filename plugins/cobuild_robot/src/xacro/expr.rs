//! `${…}` expressions: the Python subset robot descriptions are written in.
//!
//! Numbers, strings, `True`/`False`/`None`, names, attribute access
//! (`math.pi`, `limits.lower` on YAML dicts), subscripts and slices, calls
//! with keyword arguments, lists, tuples and dicts, `+ - * / // % **`,
//! comparisons (chained), `in`/`not in`, `and`/`or`/`not`, and the
//! conditional `a if c else b`; the functions xacro exposes (`math.*`
//! directly too, `radians`, `len`, `min`, `float`, `str`, `dict`, …) and
//! the string and dict methods descriptions call (`split`, `get`, …).

use std::rc::Rc;

use super::value::{Value, dict_get, parse_float, parse_int};

/// What an expression needs from where it is evaluated.
pub trait Env {
    /// A property (or a block, or an include's namespace) by name.
    fn lookup(&self, name: &str) -> Result<Option<Value>, String>;
    /// A name inside an include's namespace.
    fn lookup_in(&self, scope: &Rc<super::expand::Table>, name: &str) -> Result<Option<Value>, String>;
    /// The `xacro.*` functions that need the expander: `load_yaml`,
    /// `abs_filename`, `arg`, the message functions and `fatal`.
    fn host(&self, func: &'static str, args: Vec<Value>) -> Result<Value, String>;
}

pub fn eval(src: &str, env: &dyn Env) -> Result<Value, String> {
    let tokens = lex(src)?;
    let mut p = Parser { t: tokens, i: 0 };
    let ast = p.test()?;
    if !matches!(p.peek(), Tok::End) {
        return Err(format!("invalid syntax near {}", p.peek().describe()));
    }
    Evaluator { env }.eval(&ast)
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Int(i64),
    Float(f64),
    Str(String),
    Name(String),
    Op(&'static str),
    End,
}

impl Tok {
    fn describe(&self) -> String {
        match self {
            Tok::Int(i) => i.to_string(),
            Tok::Float(f) => f.to_string(),
            Tok::Str(s) => format!("'{s}'"),
            Tok::Name(n) => format!("'{n}'"),
            Tok::Op(o) => format!("'{o}'"),
            Tok::End => "the end".into(),
        }
    }
}

const OPS: [&str; 29] = [
    "**", "//", "==", "!=", "<=", ">=", "(", ")", "[", "]", "{", "}", ",", ":", ".", "+", "-", "*", "/", "%", "<",
    ">", "=", "~", "&", "|", "^", ";", "@",
];

fn lex(src: &str) -> Result<Vec<Tok>, String> {
    let b = src.as_bytes();
    let mut i = 0;
    let mut out = Vec::new();
    while i < b.len() {
        let c = b[i];
        if c.is_ascii_whitespace() {
            i += 1;
        } else if c.is_ascii_digit() || (c == b'.' && b.get(i + 1).is_some_and(u8::is_ascii_digit)) {
            let start = i;
            let mut float = false;
            while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'_') {
                i += 1;
            }
            if i < b.len() && b[i] == b'.' {
                float = true;
                i += 1;
                while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'_') {
                    i += 1;
                }
            }
            if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
                let save = i;
                i += 1;
                if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
                    i += 1;
                }
                if i < b.len() && b[i].is_ascii_digit() {
                    float = true;
                    while i < b.len() && b[i].is_ascii_digit() {
                        i += 1;
                    }
                } else {
                    i = save;
                }
            }
            let text: String = src[start..i].chars().filter(|c| *c != '_').collect();
            if float {
                out.push(Tok::Float(text.parse().map_err(|_| format!("a bad number {text}"))?));
            } else {
                out.push(Tok::Int(text.parse().map_err(|_| format!("a bad number {text}"))?));
            }
        } else if c.is_ascii_alphabetic() || c == b'_' {
            let start = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                i += 1;
            }
            out.push(Tok::Name(src[start..i].to_owned()));
        } else if c == b'\'' || c == b'"' {
            let quote = c;
            i += 1;
            let mut s = String::new();
            loop {
                let Some(&ch) = b.get(i) else {
                    return Err("a string that is never closed".into());
                };
                if ch == quote {
                    i += 1;
                    break;
                }
                if ch == b'\\' {
                    let esc = b.get(i + 1).copied().ok_or("a string that is never closed")?;
                    s.push(match esc {
                        b'n' => '\n',
                        b't' => '\t',
                        b'r' => '\r',
                        b'0' => '\0',
                        other => other as char,
                    });
                    i += 2;
                    continue;
                }
                // Copy one UTF-8 character.
                let ch_len = src[i..].chars().next().map_or(1, char::len_utf8);
                s.push_str(&src[i..i + ch_len]);
                i += ch_len;
            }
            out.push(Tok::Str(s));
        } else if let Some(op) = OPS.iter().find(|op| src[i..].starts_with(**op)) {
            out.push(Tok::Op(op));
            i += op.len();
        } else {
            let ch = src[i..].chars().next().unwrap_or('?');
            return Err(format!("an unexpected character '{ch}'"));
        }
    }
    out.push(Tok::End);
    Ok(out)
}

#[derive(Debug, Clone)]
enum Ast {
    Lit(Value),
    Name(String),
    Attr(Box<Ast>, String),
    Index(Box<Ast>, Box<Ast>),
    Slice(Box<Ast>, Option<Box<Ast>>, Option<Box<Ast>>),
    Call(Box<Ast>, Vec<Ast>, Vec<(String, Ast)>),
    List(Vec<Ast>),
    Dict(Vec<(Ast, Ast)>),
    Unary(&'static str, Box<Ast>),
    Binary(&'static str, Box<Ast>, Box<Ast>),
    /// `a < b <= c`: operands and operators.
    Compare(Vec<Ast>, Vec<&'static str>),
    And(Box<Ast>, Box<Ast>),
    Or(Box<Ast>, Box<Ast>),
    Not(Box<Ast>),
    IfElse(Box<Ast>, Box<Ast>, Box<Ast>),
}

struct Parser {
    t: Vec<Tok>,
    i: usize,
}

impl Parser {
    fn peek(&self) -> &Tok {
        &self.t[self.i]
    }
    fn next(&mut self) -> Tok {
        let t = self.t[self.i].clone();
        if self.i + 1 < self.t.len() {
            self.i += 1;
        }
        t
    }
    fn is_op(&self, op: &str) -> bool {
        matches!(self.peek(), Tok::Op(o) if *o == op)
    }
    fn is_kw(&self, kw: &str) -> bool {
        matches!(self.peek(), Tok::Name(n) if n == kw)
    }
    fn expect(&mut self, op: &str) -> Result<(), String> {
        if self.is_op(op) {
            self.next();
            Ok(())
        } else {
            Err(format!("invalid syntax: expected '{op}', found {}", self.peek().describe()))
        }
    }

    fn test(&mut self) -> Result<Ast, String> {
        if self.is_kw("lambda") {
            return Err("lambda is not supported".into());
        }
        let body = self.or_test()?;
        if self.is_kw("if") {
            self.next();
            let cond = self.or_test()?;
            if !self.is_kw("else") {
                return Err("invalid syntax: 'if' without 'else'".into());
            }
            self.next();
            let other = self.test()?;
            return Ok(Ast::IfElse(Box::new(cond), Box::new(body), Box::new(other)));
        }
        Ok(body)
    }
    fn or_test(&mut self) -> Result<Ast, String> {
        let mut a = self.and_test()?;
        while self.is_kw("or") {
            self.next();
            a = Ast::Or(Box::new(a), Box::new(self.and_test()?));
        }
        Ok(a)
    }
    fn and_test(&mut self) -> Result<Ast, String> {
        let mut a = self.not_test()?;
        while self.is_kw("and") {
            self.next();
            a = Ast::And(Box::new(a), Box::new(self.not_test()?));
        }
        Ok(a)
    }
    fn not_test(&mut self) -> Result<Ast, String> {
        if self.is_kw("not") {
            self.next();
            return Ok(Ast::Not(Box::new(self.not_test()?)));
        }
        self.comparison()
    }
    fn comparison(&mut self) -> Result<Ast, String> {
        let first = self.arith()?;
        let mut operands = vec![first];
        let mut ops = Vec::new();
        loop {
            let op: &'static str = match self.peek() {
                Tok::Op(o) if matches!(*o, "<" | ">" | "==" | "!=" | "<=" | ">=") => o,
                Tok::Name(n) if n == "in" => "in",
                Tok::Name(n) if n == "is" => {
                    self.next();
                    if self.is_kw("not") {
                        self.next();
                        ops.push("is not");
                    } else {
                        ops.push("is");
                    }
                    operands.push(self.arith()?);
                    continue;
                }
                Tok::Name(n) if n == "not" && matches!(&self.t[self.i + 1], Tok::Name(m) if m == "in") => {
                    self.next();
                    "not in"
                }
                _ => break,
            };
            self.next();
            ops.push(op);
            operands.push(self.arith()?);
        }
        Ok(if ops.is_empty() { operands.pop().expect("one operand") } else { Ast::Compare(operands, ops) })
    }
    fn arith(&mut self) -> Result<Ast, String> {
        let mut a = self.term()?;
        while let Tok::Op(o @ ("+" | "-")) = self.peek() {
            let o = *o;
            self.next();
            a = Ast::Binary(o, Box::new(a), Box::new(self.term()?));
        }
        Ok(a)
    }
    fn term(&mut self) -> Result<Ast, String> {
        let mut a = self.factor()?;
        while let Tok::Op(o @ ("*" | "/" | "//" | "%")) = self.peek() {
            let o = *o;
            self.next();
            a = Ast::Binary(o, Box::new(a), Box::new(self.factor()?));
        }
        Ok(a)
    }
    fn factor(&mut self) -> Result<Ast, String> {
        if let Tok::Op(o @ ("-" | "+")) = self.peek() {
            let o = *o;
            self.next();
            return Ok(Ast::Unary(o, Box::new(self.factor()?)));
        }
        self.power()
    }
    fn power(&mut self) -> Result<Ast, String> {
        let base = self.primary()?;
        if self.is_op("**") {
            self.next();
            let exp = self.factor()?;
            return Ok(Ast::Binary("**", Box::new(base), Box::new(exp)));
        }
        Ok(base)
    }
    fn primary(&mut self) -> Result<Ast, String> {
        let mut a = self.atom()?;
        loop {
            if self.is_op(".") {
                self.next();
                match self.next() {
                    Tok::Name(n) => a = Ast::Attr(Box::new(a), n),
                    other => return Err(format!("invalid syntax: a name after '.', found {}", other.describe())),
                }
            } else if self.is_op("[") {
                self.next();
                let start = if self.is_op(":") { None } else { Some(Box::new(self.test()?)) };
                if self.is_op(":") {
                    self.next();
                    let end = if self.is_op("]") { None } else { Some(Box::new(self.test()?)) };
                    self.expect("]")?;
                    a = Ast::Slice(Box::new(a), start, end);
                } else {
                    self.expect("]")?;
                    a = Ast::Index(Box::new(a), start.expect("an index"));
                }
            } else if self.is_op("(") {
                self.next();
                let mut args = Vec::new();
                let mut kwargs = Vec::new();
                while !self.is_op(")") {
                    if let (Tok::Name(n), Tok::Op("=")) = (self.peek().clone(), &self.t[self.i + 1]) {
                        self.next();
                        self.next();
                        kwargs.push((n, self.test()?));
                    } else {
                        args.push(self.test()?);
                    }
                    if !self.is_op(",") {
                        break;
                    }
                    self.next();
                }
                self.expect(")")?;
                a = Ast::Call(Box::new(a), args, kwargs);
            } else {
                return Ok(a);
            }
        }
    }
    fn atom(&mut self) -> Result<Ast, String> {
        match self.next() {
            Tok::Int(i) => Ok(Ast::Lit(Value::Int(i))),
            Tok::Float(f) => Ok(Ast::Lit(Value::Float(f))),
            Tok::Str(mut s) => {
                while let Tok::Str(more) = self.peek() {
                    s.push_str(more);
                    self.next();
                }
                Ok(Ast::Lit(Value::str(&s)))
            }
            Tok::Name(n) => Ok(match n.as_str() {
                "True" => Ast::Lit(Value::Bool(true)),
                "False" => Ast::Lit(Value::Bool(false)),
                "None" => Ast::Lit(Value::None),
                "for" | "if" | "else" | "in" | "and" | "or" | "not" | "is" | "lambda" => {
                    return Err(format!("invalid syntax near '{n}'"));
                }
                _ => Ast::Name(n),
            }),
            Tok::Op("(") => {
                if self.is_op(")") {
                    self.next();
                    return Ok(Ast::List(vec![]));
                }
                let first = self.test()?;
                if self.is_kw("for") {
                    return Err("comprehensions are not supported".into());
                }
                if self.is_op(")") {
                    self.next();
                    return Ok(first);
                }
                let mut items = vec![first];
                while self.is_op(",") {
                    self.next();
                    if self.is_op(")") {
                        break;
                    }
                    items.push(self.test()?);
                }
                self.expect(")")?;
                Ok(Ast::List(items))
            }
            Tok::Op("[") => {
                let mut items = Vec::new();
                while !self.is_op("]") {
                    items.push(self.test()?);
                    if self.is_kw("for") {
                        return Err("comprehensions are not supported".into());
                    }
                    if !self.is_op(",") {
                        break;
                    }
                    self.next();
                }
                self.expect("]")?;
                Ok(Ast::List(items))
            }
            Tok::Op("{") => {
                let mut items = Vec::new();
                while !self.is_op("}") {
                    let k = self.test()?;
                    self.expect(":")?;
                    items.push((k, self.test()?));
                    if !self.is_op(",") {
                        break;
                    }
                    self.next();
                }
                self.expect("}")?;
                Ok(Ast::Dict(items))
            }
            other => Err(format!("invalid syntax near {}", other.describe())),
        }
    }
}

struct Evaluator<'a> {
    env: &'a dyn Env,
}

/// The functions of Python's `math` module that xacro exposes.
const MATH: &[&str] = &[
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh", "sqrt",
    "exp", "log", "log10", "log2", "pow", "fabs", "floor", "ceil", "trunc", "radians", "degrees", "hypot", "fmod",
    "copysign", "isnan", "isinf", "isfinite", "isclose",
];
const MATH_CONSTANTS: &[(&str, f64)] = &[
    ("pi", std::f64::consts::PI),
    ("e", std::f64::consts::E),
    ("tau", std::f64::consts::TAU),
    ("inf", f64::INFINITY),
    ("nan", f64::NAN),
];
/// Python built-ins xacro exposes at the top level.
const BUILTINS: &[&str] = &["list", "dict", "map", "len", "str", "float", "int", "bool", "min", "max", "round"];
/// Python built-ins under `python.` (and a few more at the top, deprecated).
const PYTHON: &[&str] = &[
    "list", "dict", "map", "len", "str", "float", "int", "bool", "min", "max", "round", "abs", "all", "any", "sorted",
    "range", "sum", "tuple", "reversed", "zip", "enumerate", "repr", "ord", "set",
];
const XACRO: &[&str] = &[
    "load_yaml", "abs_filename", "dotify", "arg", "message", "warning", "error", "print_location", "fatal", "tokenize",
];

/// A global name: what Python xacro's global symbols hold.
fn global(name: &str) -> Option<Value> {
    if let Some((_, v)) = MATH_CONSTANTS.iter().find(|(n, _)| *n == name) {
        return Some(Value::Float(*v));
    }
    if let Some(f) = MATH.iter().find(|n| **n == name) {
        return Some(Value::Func(f));
    }
    if let Some(f) = BUILTINS.iter().find(|n| **n == name) {
        return Some(Value::Func(f));
    }
    match name {
        "math" => Some(Value::Namespace("math")),
        "python" => Some(Value::Namespace("python")),
        "xacro" => Some(Value::Namespace("xacro")),
        "sorted" | "range" => Some(Value::Func(if name == "sorted" { "sorted" } else { "range" })),
        "load_yaml" | "abs_filename" | "dotify" => XACRO.iter().find(|n| **n == name).map(|f| Value::Func(f)),
        _ => None,
    }
}

fn namespace_member(ns: &str, name: &str) -> Option<Value> {
    match ns {
        "math" => MATH_CONSTANTS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| Value::Float(*v))
            .or_else(|| MATH.iter().find(|n| **n == name).map(|f| Value::Func(f))),
        "python" => PYTHON.iter().find(|n| **n == name).map(|f| Value::Func(f)),
        "xacro" => XACRO.iter().find(|n| **n == name).map(|f| Value::Func(f)),
        _ => None,
    }
}

const STR_METHODS: &[&str] = &[
    "split", "strip", "lstrip", "rstrip", "lower", "upper", "replace", "startswith", "endswith", "join", "find",
    "count", "format",
];
const DICT_METHODS: &[&str] = &["get", "keys", "values", "items"];

impl Evaluator<'_> {
    fn eval(&self, ast: &Ast) -> Result<Value, String> {
        Ok(match ast {
            Ast::Lit(v) => v.clone(),
            Ast::Name(n) => match self.env.lookup(n)? {
                Some(v) => v,
                None => global(n).ok_or_else(|| format!("name '{n}' is not defined"))?,
            },
            Ast::Attr(obj, name) => {
                let obj = self.eval(obj)?;
                self.attr(obj, name)?
            }
            Ast::Index(obj, idx) => {
                let obj = self.eval(obj)?;
                let idx = self.eval(idx)?;
                index(&obj, &idx)?
            }
            Ast::Slice(obj, start, end) => {
                let obj = self.eval(obj)?;
                let start = start.as_ref().map(|a| self.eval(a)).transpose()?;
                let end = end.as_ref().map(|a| self.eval(a)).transpose()?;
                slice(&obj, start, end)?
            }
            Ast::Call(f, args, kwargs) => {
                let f = self.eval(f)?;
                let args = args.iter().map(|a| self.eval(a)).collect::<Result<Vec<_>, _>>()?;
                let kwargs =
                    kwargs.iter().map(|(k, a)| Ok((k.clone(), self.eval(a)?))).collect::<Result<Vec<_>, String>>()?;
                self.call(f, args, kwargs)?
            }
            Ast::List(items) => Value::List(Rc::new(items.iter().map(|a| self.eval(a)).collect::<Result<_, _>>()?)),
            Ast::Dict(items) => Value::Dict(Rc::new(
                items.iter().map(|(k, v)| Ok((self.eval(k)?, self.eval(v)?))).collect::<Result<_, String>>()?,
            )),
            Ast::Unary(op, a) => {
                let v = self.eval(a)?;
                match (*op, &v) {
                    ("-", Value::Int(i)) => Value::Int(-i),
                    ("-", Value::Bool(b)) => Value::Int(-i64::from(*b)),
                    ("-", Value::Float(f)) => Value::Float(-f),
                    ("+", Value::Int(_) | Value::Float(_)) => v,
                    ("+", Value::Bool(b)) => Value::Int(i64::from(*b)),
                    _ => return Err(format!("bad operand type for unary {op}: '{}'", v.type_name())),
                }
            }
            Ast::Binary(op, a, b) => {
                let a = self.eval(a)?;
                let b = self.eval(b)?;
                binary(op, &a, &b)?
            }
            Ast::Compare(operands, ops) => {
                let mut left = self.eval(&operands[0])?;
                for (op, right) in ops.iter().zip(&operands[1..]) {
                    let right = self.eval(right)?;
                    if !compare(op, &left, &right)? {
                        return Ok(Value::Bool(false));
                    }
                    left = right;
                }
                Value::Bool(true)
            }
            Ast::And(a, b) => {
                let a = self.eval(a)?;
                if a.truthy() { self.eval(b)? } else { a }
            }
            Ast::Or(a, b) => {
                let a = self.eval(a)?;
                if a.truthy() { a } else { self.eval(b)? }
            }
            Ast::Not(a) => Value::Bool(!self.eval(a)?.truthy()),
            Ast::IfElse(cond, yes, no) => {
                if self.eval(cond)?.truthy() {
                    self.eval(yes)?
                } else {
                    self.eval(no)?
                }
            }
        })
    }

    fn attr(&self, obj: Value, name: &str) -> Result<Value, String> {
        match &obj {
            Value::Namespace(ns) => {
                namespace_member(ns, name).ok_or_else(|| format!("module '{ns}' has no attribute '{name}'"))
            }
            Value::Scope(t) => {
                self.env.lookup_in(t, name)?.ok_or_else(|| format!("name '{name}' is not defined"))
            }
            Value::Dict(d) => {
                if let Some(v) = dict_get(d, &Value::str(name)) {
                    return Ok(v.clone());
                }
                if let Some(m) = DICT_METHODS.iter().find(|m| **m == name) {
                    return Ok(Value::Method(Rc::new(obj.clone()), m));
                }
                Err(format!("The yaml dictionary has no key '{name}'"))
            }
            Value::Str(_) => match STR_METHODS.iter().find(|m| **m == name) {
                Some(m) => Ok(Value::Method(Rc::new(obj.clone()), m)),
                None => Err(format!("'str' object has no attribute '{name}'")),
            },
            other => Err(format!("'{}' object has no attribute '{name}'", other.type_name())),
        }
    }

    fn call(&self, f: Value, args: Vec<Value>, kwargs: Vec<(String, Value)>) -> Result<Value, String> {
        match f {
            Value::Func(name) => {
                if XACRO.contains(&name) && !matches!(name, "dotify" | "tokenize") {
                    return self.env.host(name, args);
                }
                builtin(name, args, kwargs)
            }
            Value::Method(recv, name) => method(&recv, name, args),
            other => Err(format!("'{}' object is not callable", other.type_name())),
        }
    }
}

fn arg_count(name: &str, args: &[Value], n: std::ops::RangeInclusive<usize>) -> Result<(), String> {
    if n.contains(&args.len()) {
        Ok(())
    } else {
        Err(format!("{name}() takes {} arguments ({} given)", if n.start() == n.end() { n.start().to_string() } else { format!("{} to {}", n.start(), n.end()) }, args.len()))
    }
}

fn num(name: &str, v: &Value) -> Result<f64, String> {
    v.number().ok_or_else(|| format!("{name}(): must be a real number, not '{}'", v.type_name()))
}

fn builtin(name: &'static str, args: Vec<Value>, kwargs: Vec<(String, Value)>) -> Result<Value, String> {
    if MATH.contains(&name) {
        return math(name, &args);
    }
    match name {
        "len" => {
            arg_count(name, &args, 1..=1)?;
            let n = match &args[0] {
                Value::Str(s) => s.chars().count(),
                Value::List(l) => l.len(),
                Value::Dict(d) => d.len(),
                other => return Err(format!("object of type '{}' has no len()", other.type_name())),
            };
            Ok(Value::Int(n as i64))
        }
        "str" => Ok(Value::str(&args.first().map(Value::to_text).unwrap_or_default())),
        "repr" => {
            arg_count(name, &args, 1..=1)?;
            Ok(Value::str(&args[0].repr()))
        }
        "float" => match args.first() {
            None => Ok(Value::Float(0.0)),
            Some(Value::Str(s)) => {
                parse_float(s).map(Value::Float).ok_or_else(|| format!("could not convert string to float: '{s}'"))
            }
            Some(v) => Ok(Value::Float(num(name, v)?)),
        },
        "int" => match args.first() {
            None => Ok(Value::Int(0)),
            Some(Value::Str(s)) => {
                parse_int(s).map(Value::Int).ok_or_else(|| format!("invalid literal for int() with base 10: '{s}'"))
            }
            Some(Value::Float(f)) => Ok(Value::Int(f.trunc() as i64)),
            Some(v) => Ok(Value::Int(v.int().ok_or_else(|| format!("int() can't convert '{}'", v.type_name()))?)),
        },
        "bool" => Ok(Value::Bool(args.first().is_some_and(Value::truthy))),
        "abs" => {
            arg_count(name, &args, 1..=1)?;
            match &args[0] {
                Value::Int(i) => Ok(Value::Int(i.abs())),
                v => Ok(Value::Float(num(name, v)?.abs())),
            }
        }
        "min" | "max" => {
            let items: Vec<Value> = match args.as_slice() {
                [Value::List(l)] => l.to_vec(),
                _ => args,
            };
            let mut best: Option<Value> = None;
            for v in items {
                best = Some(match best {
                    None => v,
                    Some(b) => {
                        let better = if name == "min" { compare("<", &v, &b)? } else { compare(">", &v, &b)? };
                        if better { v } else { b }
                    }
                });
            }
            best.ok_or_else(|| format!("{name}() arg is an empty sequence"))
        }
        "round" => {
            arg_count(name, &args, 1..=2)?;
            let x = num(name, &args[0])?;
            match args.get(1) {
                None => Ok(Value::Int(round_half_even(x) as i64)),
                Some(d) => {
                    let d = d.int().ok_or("round(): ndigits must be an integer")?;
                    // Rounded on the float's exact decimal value, as Python
                    // does (round(2.675, 2) is 2.67).
                    let r = if d >= 0 {
                        format!("{x:.*}", d as usize).parse().unwrap_or(x)
                    } else {
                        let scale = 10f64.powi(-d as i32);
                        round_half_even(x / scale) * scale
                    };
                    Ok(if matches!(args[0], Value::Int(_)) { Value::Int(r as i64) } else { Value::Float(r) })
                }
            }
        }
        "list" | "tuple" => match args.first() {
            None => Ok(Value::List(Rc::new(vec![]))),
            Some(v) => Ok(Value::List(Rc::new(iterate(v)?))),
        },
        "sorted" => {
            arg_count(name, &args, 1..=1)?;
            let mut items = iterate(&args[0])?;
            let mut err = None;
            items.sort_by(|a, b| match (compare("<", a, b), compare("<", b, a)) {
                (Ok(true), _) => std::cmp::Ordering::Less,
                (_, Ok(true)) => std::cmp::Ordering::Greater,
                (Err(e), _) | (_, Err(e)) => {
                    err = Some(e);
                    std::cmp::Ordering::Equal
                }
                _ => std::cmp::Ordering::Equal,
            });
            match err {
                Some(e) => Err(e),
                None => Ok(Value::List(Rc::new(items))),
            }
        }
        "reversed" => {
            arg_count(name, &args, 1..=1)?;
            let mut items = iterate(&args[0])?;
            items.reverse();
            Ok(Value::List(Rc::new(items)))
        }
        "sum" => {
            let mut total = Value::Int(0);
            for v in iterate(args.first().ok_or("sum() takes an iterable")?)? {
                total = binary("+", &total, &v)?;
            }
            Ok(total)
        }
        "all" => Ok(Value::Bool(iterate(args.first().ok_or("all() takes an iterable")?)?.iter().all(Value::truthy))),
        "any" => Ok(Value::Bool(iterate(args.first().ok_or("any() takes an iterable")?)?.iter().any(Value::truthy))),
        "range" => {
            let ints: Vec<i64> = args
                .iter()
                .map(|a| a.int().ok_or_else(|| format!("range(): '{}' is not an integer", a.type_name())))
                .collect::<Result<_, _>>()?;
            let (start, stop, step) = match ints.as_slice() {
                [stop] => (0, *stop, 1),
                [start, stop] => (*start, *stop, 1),
                [start, stop, step] if *step != 0 => (*start, *stop, *step),
                _ => return Err("range() takes 1 to 3 integers, the step not 0".into()),
            };
            let mut out = Vec::new();
            let mut i = start;
            while (step > 0 && i < stop) || (step < 0 && i > stop) {
                out.push(Value::Int(i));
                i += step;
            }
            Ok(Value::List(Rc::new(out)))
        }
        "zip" => {
            let lists = args.iter().map(iterate).collect::<Result<Vec<_>, _>>()?;
            let n = lists.iter().map(Vec::len).min().unwrap_or(0);
            Ok(Value::List(Rc::new(
                (0..n).map(|i| Value::List(Rc::new(lists.iter().map(|l| l[i].clone()).collect()))).collect(),
            )))
        }
        "enumerate" => {
            let items = iterate(args.first().ok_or("enumerate() takes an iterable")?)?;
            Ok(Value::List(Rc::new(
                items
                    .into_iter()
                    .enumerate()
                    .map(|(i, v)| Value::List(Rc::new(vec![Value::Int(i as i64), v])))
                    .collect(),
            )))
        }
        "ord" => match args.as_slice() {
            [Value::Str(s)] if s.chars().count() == 1 => Ok(Value::Int(s.chars().next().map_or(0, |c| c as i64))),
            _ => Err("ord() expected a character".into()),
        },
        "dict" | "dotify" => {
            let mut out: Vec<(Value, Value)> = match args.first() {
                None => Vec::new(),
                Some(Value::Dict(d)) => d.to_vec(),
                Some(other) => iterate(other)?
                    .into_iter()
                    .map(|pair| match iterate(&pair)?.as_slice() {
                        [k, v] => Ok((k.clone(), v.clone())),
                        _ => Err("dict(): each item must be a pair".to_string()),
                    })
                    .collect::<Result<_, _>>()?,
            };
            for (k, v) in kwargs {
                let key = Value::str(&k);
                match out.iter_mut().find(|(kk, _)| kk.equals(&key)) {
                    Some(slot) => slot.1 = v,
                    None => out.push((key, v)),
                }
            }
            Ok(Value::Dict(Rc::new(out)))
        }
        "tokenize" => {
            let s = match args.first() {
                Some(Value::Str(s)) => s.clone(),
                _ => return Err("tokenize() takes a string".into()),
            };
            let sep = match args.get(1) {
                Some(Value::Str(sep)) => sep.to_string(),
                _ => ",; ".into(),
            };
            Ok(Value::List(Rc::new(
                s.split(|c| sep.contains(c)).filter(|t| !t.is_empty()).map(Value::str).collect(),
            )))
        }
        "map" | "set" => Err(format!("{name}() is not supported")),
        _ => Err(format!("{name}() is not supported")),
    }
}

fn round_half_even(x: f64) -> f64 {
    let r = x.round();
    if (x - x.trunc()).abs() == 0.5 { 2.0 * (x / 2.0).round() } else { r }
}

fn math(name: &str, args: &[Value]) -> Result<Value, String> {
    let two = matches!(name, "atan2" | "pow" | "hypot" | "fmod" | "copysign" | "isclose");
    let log_base = name == "log" && args.len() == 2;
    if !log_base {
        arg_count(name, args, if two { 2..=2 } else { 1..=1 })?;
    }
    let x = num(name, &args[0])?;
    let y = if two || log_base { num(name, &args[1])? } else { 0.0 };
    let domain = || format!("math domain error in {name}()");
    let f = match name {
        "sin" => x.sin(),
        "cos" => x.cos(),
        "tan" => x.tan(),
        "asin" if (-1.0..=1.0).contains(&x) => x.asin(),
        "acos" if (-1.0..=1.0).contains(&x) => x.acos(),
        "atan" => x.atan(),
        "atan2" => x.atan2(y),
        "sinh" => x.sinh(),
        "cosh" => x.cosh(),
        "tanh" => x.tanh(),
        "asinh" => x.asinh(),
        "acosh" if x >= 1.0 => x.acosh(),
        "atanh" if x > -1.0 && x < 1.0 => x.atanh(),
        "sqrt" if x >= 0.0 => x.sqrt(),
        "exp" => x.exp(),
        "log" if x > 0.0 => {
            if log_base {
                x.ln() / y.ln()
            } else {
                x.ln()
            }
        }
        "log10" if x > 0.0 => x.log10(),
        "log2" if x > 0.0 => x.log2(),
        "pow" => x.powf(y),
        "fabs" => x.abs(),
        "floor" => return Ok(Value::Int(x.floor() as i64)),
        "ceil" => return Ok(Value::Int(x.ceil() as i64)),
        "trunc" => return Ok(Value::Int(x.trunc() as i64)),
        "radians" => x.to_radians(),
        "degrees" => x.to_degrees(),
        "hypot" => x.hypot(y),
        "fmod" => x % y,
        "copysign" => x.copysign(y),
        "isnan" => return Ok(Value::Bool(x.is_nan())),
        "isinf" => return Ok(Value::Bool(x.is_infinite())),
        "isfinite" => return Ok(Value::Bool(x.is_finite())),
        "isclose" => return Ok(Value::Bool((x - y).abs() <= 1e-9 * x.abs().max(y.abs()))),
        _ => return Err(domain()),
    };
    Ok(Value::Float(f))
}

fn method(recv: &Value, name: &str, args: Vec<Value>) -> Result<Value, String> {
    let strarg = |i: usize| -> Result<Option<String>, String> {
        match args.get(i) {
            None | Some(Value::None) => Ok(None),
            Some(Value::Str(s)) => Ok(Some(s.to_string())),
            Some(v) => Err(format!("{name}() argument must be str, not '{}'", v.type_name())),
        }
    };
    match recv {
        Value::Str(s) => {
            let s: &str = s;
            Ok(match name {
                "split" => {
                    let parts: Vec<Value> = match strarg(0)? {
                        None => s.split_whitespace().map(Value::str).collect(),
                        Some(sep) if sep.is_empty() => return Err("empty separator".into()),
                        Some(sep) => s.split(sep.as_str()).map(Value::str).collect(),
                    };
                    Value::List(Rc::new(parts))
                }
                "strip" => Value::str(match strarg(0)? {
                    None => s.trim(),
                    Some(c) => s.trim_matches(|ch| c.contains(ch)),
                }),
                "lstrip" => Value::str(match strarg(0)? {
                    None => s.trim_start(),
                    Some(c) => s.trim_start_matches(|ch| c.contains(ch)),
                }),
                "rstrip" => Value::str(match strarg(0)? {
                    None => s.trim_end(),
                    Some(c) => s.trim_end_matches(|ch| c.contains(ch)),
                }),
                "lower" => Value::str(&s.to_lowercase()),
                "upper" => Value::str(&s.to_uppercase()),
                "replace" => {
                    let (Some(a), Some(b)) = (strarg(0)?, strarg(1)?) else {
                        return Err("replace() takes two strings".into());
                    };
                    Value::str(&s.replace(&a, &b))
                }
                "startswith" => Value::Bool(strarg(0)?.is_some_and(|p| s.starts_with(&p))),
                "endswith" => Value::Bool(strarg(0)?.is_some_and(|p| s.ends_with(&p))),
                "find" => Value::Int(
                    strarg(0)?.and_then(|p| s.find(&p)).map_or(-1, |i| s[..i].chars().count() as i64),
                ),
                "count" => Value::Int(strarg(0)?.map_or(0, |p| s.matches(&p).count() as i64)),
                "join" => {
                    let items = iterate(args.first().ok_or("join() takes an iterable")?)?;
                    let parts: Vec<String> = items
                        .iter()
                        .map(|v| match v {
                            Value::Str(t) => Ok(t.to_string()),
                            other => Err(format!("join(): expected str, found '{}'", other.type_name())),
                        })
                        .collect::<Result<_, _>>()?;
                    Value::str(&parts.join(s))
                }
                "format" => {
                    let mut out = String::new();
                    let mut next = 0;
                    let mut rest = s;
                    while let Some(i) = rest.find("{}") {
                        out.push_str(&rest[..i]);
                        out.push_str(&args.get(next).ok_or("format(): too few arguments")?.to_text());
                        next += 1;
                        rest = &rest[i + 2..];
                    }
                    out.push_str(rest);
                    Value::str(&out)
                }
                _ => return Err(format!("'str' object has no attribute '{name}'")),
            })
        }
        Value::Dict(d) => Ok(match name {
            "get" => {
                let key = args.first().ok_or("get() takes a key")?;
                dict_get(d, key).cloned().unwrap_or_else(|| args.get(1).cloned().unwrap_or(Value::None))
            }
            "keys" => Value::List(Rc::new(d.iter().map(|(k, _)| k.clone()).collect())),
            "values" => Value::List(Rc::new(d.iter().map(|(_, v)| v.clone()).collect())),
            "items" => Value::List(Rc::new(
                d.iter().map(|(k, v)| Value::List(Rc::new(vec![k.clone(), v.clone()]))).collect(),
            )),
            _ => return Err(format!("'dict' object has no attribute '{name}'")),
        }),
        other => Err(format!("'{}' object has no attribute '{name}'", other.type_name())),
    }
}

fn iterate(v: &Value) -> Result<Vec<Value>, String> {
    match v {
        Value::List(l) => Ok(l.to_vec()),
        Value::Dict(d) => Ok(d.iter().map(|(k, _)| k.clone()).collect()),
        Value::Str(s) => Ok(s.chars().map(|c| Value::str(&c.to_string())).collect()),
        other => Err(format!("'{}' object is not iterable", other.type_name())),
    }
}

fn index(obj: &Value, idx: &Value) -> Result<Value, String> {
    match obj {
        Value::Dict(d) => dict_get(d, idx).cloned().ok_or_else(|| format!("KeyError: {}", idx.repr())),
        Value::List(l) => {
            let i = idx.int().ok_or_else(|| format!("list indices must be integers, not '{}'", idx.type_name()))?;
            let n = l.len() as i64;
            let j = if i < 0 { i + n } else { i };
            l.get(usize::try_from(j).map_err(|_| "list index out of range".to_string())?)
                .cloned()
                .ok_or_else(|| "list index out of range".to_string())
        }
        Value::Str(s) => {
            let chars: Vec<char> = s.chars().collect();
            let i = idx.int().ok_or_else(|| format!("string indices must be integers, not '{}'", idx.type_name()))?;
            let n = chars.len() as i64;
            let j = if i < 0 { i + n } else { i };
            usize::try_from(j)
                .ok()
                .and_then(|j| chars.get(j))
                .map(|c| Value::str(&c.to_string()))
                .ok_or_else(|| "string index out of range".to_string())
        }
        other => Err(format!("'{}' object is not subscriptable", other.type_name())),
    }
}

fn slice(obj: &Value, start: Option<Value>, end: Option<Value>) -> Result<Value, String> {
    let bound = |v: Option<Value>, n: usize, default: usize| -> Result<usize, String> {
        match v {
            None | Some(Value::None) => Ok(default),
            Some(v) => {
                let i = v.int().ok_or("slice indices must be integers")?;
                let n = n as i64;
                Ok((if i < 0 { (i + n).max(0) } else { i.min(n) }) as usize)
            }
        }
    };
    match obj {
        Value::List(l) => {
            let (a, b) = (bound(start, l.len(), 0)?, bound(end, l.len(), l.len())?);
            Ok(Value::List(Rc::new(if a < b { l[a..b].to_vec() } else { vec![] })))
        }
        Value::Str(s) => {
            let chars: Vec<char> = s.chars().collect();
            let (a, b) = (bound(start, chars.len(), 0)?, bound(end, chars.len(), chars.len())?);
            Ok(Value::str(&if a < b { chars[a..b].iter().collect::<String>() } else { String::new() }))
        }
        other => Err(format!("'{}' object is not subscriptable", other.type_name())),
    }
}

fn binary(op: &str, a: &Value, b: &Value) -> Result<Value, String> {
    let unsupported =
        || format!("unsupported operand type(s) for {op}: '{}' and '{}'", a.type_name(), b.type_name());
    match (op, a, b) {
        ("+", Value::Str(x), Value::Str(y)) => return Ok(Value::str(&format!("{x}{y}"))),
        ("+", Value::List(x), Value::List(y)) => {
            return Ok(Value::List(Rc::new(x.iter().chain(y.iter()).cloned().collect())));
        }
        ("*", Value::Str(s), n) | ("*", n, Value::Str(s)) if n.int().is_some() => {
            return Ok(Value::str(&s.repeat(n.int().unwrap_or(0).max(0) as usize)));
        }
        ("%", Value::Str(_), _) => return Err("string formatting with % is not supported".into()),
        _ => {}
    }
    if let (Some(x), Some(y)) = (a.int(), b.int()) {
        return Ok(match op {
            "+" => Value::Int(x.checked_add(y).ok_or("integer overflow")?),
            "-" => Value::Int(x.checked_sub(y).ok_or("integer overflow")?),
            "*" => Value::Int(x.checked_mul(y).ok_or("integer overflow")?),
            "/" if y == 0 => return Err("division by zero".into()),
            "/" => Value::Float(x as f64 / y as f64),
            "//" if y == 0 => return Err("integer division or modulo by zero".into()),
            "//" => Value::Int(x.div_euclid(y) - if y < 0 && x.rem_euclid(y) != 0 { 1 } else { 0 }),
            "%" if y == 0 => return Err("integer division or modulo by zero".into()),
            "%" => Value::Int(((x % y) + y) % y),
            "**" if y >= 0 => Value::Int(x.checked_pow(y as u32).ok_or("integer overflow")?),
            "**" => Value::Float((x as f64).powf(y as f64)),
            _ => return Err(unsupported()),
        });
    }
    let (Some(x), Some(y)) = (a.number(), b.number()) else {
        return Err(unsupported());
    };
    Ok(Value::Float(match op {
        "+" => x + y,
        "-" => x - y,
        "*" => x * y,
        "/" if y == 0.0 => return Err("float division by zero".into()),
        "/" => x / y,
        "//" if y == 0.0 => return Err("float floor division by zero".into()),
        "//" => (x / y).floor(),
        "%" if y == 0.0 => return Err("float modulo".into()),
        "%" => x - y * (x / y).floor(),
        "**" => x.powf(y),
        _ => return Err(unsupported()),
    }))
}

fn compare(op: &str, a: &Value, b: &Value) -> Result<bool, String> {
    match op {
        "==" => Ok(a.equals(b)),
        "!=" => Ok(!a.equals(b)),
        "is" => Ok(matches!((a, b), (Value::None, Value::None)) || (a.type_name() == b.type_name() && a.equals(b))),
        "is not" => Ok(!compare("is", a, b)?),
        "in" | "not in" => {
            let found = match b {
                Value::Str(s) => match a {
                    Value::Str(sub) => s.contains(&**sub),
                    other => return Err(format!("'in <string>' requires string as left operand, not {}", other.type_name())),
                },
                Value::List(l) => l.iter().any(|v| v.equals(a)),
                Value::Dict(d) => dict_get(d, a).is_some(),
                other => return Err(format!("argument of type '{}' is not iterable", other.type_name())),
            };
            Ok(if op == "in" { found } else { !found })
        }
        _ => {
            let ord = match (a, b) {
                (Value::Str(x), Value::Str(y)) => x.cmp(y),
                _ => match (a.number(), b.number()) {
                    (Some(x), Some(y)) => match x.partial_cmp(&y) {
                        Some(o) => o,
                        None => return Ok(false),
                    },
                    _ => {
                        return Err(format!(
                            "'{op}' not supported between instances of '{}' and '{}'",
                            a.type_name(),
                            b.type_name()
                        ));
                    }
                },
            };
            Ok(match op {
                "<" => ord.is_lt(),
                ">" => ord.is_gt(),
                "<=" => ord.is_le(),
                ">=" => ord.is_ge(),
                _ => unreachable!("comparison operators are listed in the parser"),
            })
        }
    }
}
