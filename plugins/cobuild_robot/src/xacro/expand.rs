//! The expansion itself, as the reference `xacro` (ROS 2, 2.x) does it, in
//! document order: `xacro:arg`, `property` (lazy by default, `scope`,
//! `default`, `remove`, block properties), `macro` (parameters with
//! defaults, `^` to take the caller's value, `*block` and `**content`
//! parameters), macro calls (dynamic scope, as xacro has it), `include`
//! (relative to the including file, `ns=`, `optional`), `if`/`unless`,
//! `insert_block`, `element`, `attribute`, `call`, and `${…}` / `$(…)` in
//! attributes and text.

use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use super::dom::{self, Element, Node};
use super::expr::{self, Env};
use super::packages::{Origin, Packages};
use super::value::{Value, boolean, literal};
use super::{XacroError, yaml};

/// One scope of properties: the document's, a macro call's, or an
/// include's namespace. Lookups go to the parent when a name is not here.
#[derive(Debug)]
pub struct Table {
    vars: RefCell<HashMap<String, Slot>>,
    parent: Option<Rc<Table>>,
    /// An include's namespace (`ns=`): `scope="parent"` skips it.
    namespace: bool,
    resolving: RefCell<Vec<String>>,
}

#[derive(Clone, Debug)]
enum Slot {
    Ready(Value),
    /// Lazy: the text, evaluated in this table at first use.
    Lazy(String),
}

impl Table {
    fn new(parent: Option<Rc<Table>>, namespace: bool) -> Rc<Table> {
        Rc::new(Table { vars: RefCell::default(), parent, namespace, resolving: RefCell::default() })
    }

    fn contains(&self, name: &str) -> bool {
        self.vars.borrow().contains_key(name) || self.parent.as_ref().is_some_and(|p| p.contains(name))
    }

    /// xacro's `_setitem`: a text is read as a literal; one that is no
    /// literal stays lazy when asked.
    fn set(&self, name: &str, value: Value, lazy: bool) {
        let value = match value {
            Value::Str(s) => literal(&s),
            other => other,
        };
        let slot = match value {
            Value::Str(s) if lazy => Slot::Lazy(s.to_string()),
            other => Slot::Ready(other),
        };
        self.vars.borrow_mut().insert(name.to_owned(), slot);
    }

    fn remove(&self, name: &str) {
        self.vars.borrow_mut().remove(name);
        if let Some(p) = &self.parent {
            p.remove(name);
        }
    }

    /// The outermost table (the document's).
    fn top(self: &Rc<Self>) -> Rc<Table> {
        let mut t = self.clone();
        while let Some(p) = t.parent.clone() {
            t = p;
        }
        t
    }
}

#[derive(Debug)]
struct Macro {
    name: String,
    params: Vec<String>,
    /// Per parameter: the name to forward from the caller (`^`), the default.
    defaults: HashMap<String, (Option<String>, Option<String>)>,
    body: Rc<Element>,
}

#[derive(Debug, Default)]
struct Macros {
    map: RefCell<HashMap<String, MacroEntry>>,
    parent: Option<Rc<Macros>>,
}

#[derive(Debug, Clone)]
enum MacroEntry {
    Macro(Rc<Macro>),
    Namespace(Rc<Macros>, Rc<Table>),
}

impl Macros {
    fn get(&self, name: &str) -> Option<MacroEntry> {
        self.map.borrow().get(name).cloned().or_else(|| self.parent.as_ref().and_then(|p| p.get(name)))
    }
}

/// A file being expanded, and where the expansion is.
pub struct Expander {
    pub args: RefCell<HashMap<String, String>>,
    pub packages: Packages,
    files: RefCell<Vec<Rc<Path>>>,
    macro_stack: RefCell<Vec<String>>,
    /// Where the element being expanded came from.
    here: RefCell<(Rc<Path>, usize)>,
    /// Every file read: the includes and the YAML files.
    pub read: RefCell<Vec<PathBuf>>,
    /// The packages `$(find)` resolved, once each, and where.
    pub found: RefCell<Vec<(String, PathBuf, Origin)>>,
    pub warnings: RefCell<Vec<String>>,
    depth: RefCell<usize>,
    /// An error met while evaluating a property inside an expression, kept
    /// whole (the expression evaluator carries text only).
    nested: RefCell<Option<XacroError>>,
}

const MAX_DEPTH: usize = 200;

impl Expander {
    pub fn new(args: HashMap<String, String>, packages: Packages) -> Expander {
        let nowhere: Rc<Path> = Rc::from(PathBuf::new().into_boxed_path());
        Expander {
            args: RefCell::new(args),
            packages,
            files: RefCell::default(),
            macro_stack: RefCell::default(),
            here: RefCell::new((nowhere, 0)),
            read: RefCell::default(),
            found: RefCell::default(),
            warnings: RefCell::default(),
            depth: RefCell::new(0),
            nested: RefCell::new(None),
        }
    }

    pub fn error(&self, message: impl Into<String>) -> XacroError {
        let (file, line) = self.here.borrow().clone();
        XacroError::Expand {
            file: file.to_path_buf(),
            line,
            message: message.into(),
            macros: self.macro_stack.borrow().iter().rev().cloned().collect(),
        }
    }

    fn at(&self, e: &Element) {
        *self.here.borrow_mut() = (e.file.clone(), e.line);
    }

    /// Expands the file: the document element, expanded.
    pub fn run(&self, path: &Path) -> Result<Element, XacroError> {
        let mut root = self.parse_file(path)?;
        let file: Rc<Path> = root.file.clone();
        self.files.borrow_mut().push(file);
        let macros = Rc::new(Macros::default());
        let symbols = Table::new(None, false);
        // The document element's attributes come first, as in the reference
        // tool; one naming an argument whose `xacro:arg` default comes later
        // in the file (`<robot name="$(arg name)">`, as ur_description has it)
        // is tried again once the file is read, instead of failing there.
        let raw = root.attrs.clone();
        let early = self.eval_attrs(&mut root, &symbols);
        if early.is_err() {
            root.attrs = raw;
        }
        self.eval_kids(&mut root, &macros, &symbols)?;
        if early.is_err() {
            self.eval_attrs(&mut root, &symbols)?;
        }
        root.remove_attr("xmlns:xacro");
        Ok(root)
    }

    fn parse_file(&self, path: &Path) -> Result<Element, XacroError> {
        let text = std::fs::read_to_string(path).map_err(|e| XacroError::Read { file: path.to_path_buf(), error: e })?;
        dom::parse(&text, path).map_err(|e| XacroError::Xml { file: path.to_path_buf(), line: e.line, message: e.message })
    }

    fn current_file(&self) -> Rc<Path> {
        self.files.borrow().last().cloned().unwrap_or_else(|| self.here.borrow().0.clone())
    }

    /// xacro's `abs_filename_spec`: relative to the file being processed.
    fn abs_filename(&self, name: &str) -> PathBuf {
        let p = Path::new(name);
        if p.is_absolute() {
            return p.to_path_buf();
        }
        self.current_file().parent().map_or_else(|| p.to_path_buf(), |d| d.join(p))
    }

    // ---- text ----------------------------------------------------------

    /// xacro's `eval_text`: `${…}` evaluated, `$(…)` substituted, `$$`
    /// escaped. One piece alone keeps its type; several are joined as text.
    pub fn eval_text(&self, text: &str, symbols: &Rc<Table>) -> Result<Value, XacroError> {
        let mut results: Vec<Value> = Vec::new();
        let mut rest = text;
        while !rest.is_empty() {
            let b = rest.as_bytes();
            if b[0] == b'$' && b.len() > 1 && b[1] == b'$' {
                // $$+ followed by { or ( : one $ less.
                let n = b.iter().take_while(|c| **c == b'$').count();
                if matches!(b.get(n), Some(b'{' | b'(')) {
                    results.push(Value::str(&rest[1..=n]));
                    rest = &rest[n + 1..];
                    continue;
                }
            }
            if rest.starts_with("${") {
                let Some(end) = rest.find('}') else {
                    return Err(self.error(format!("invalid expression: {rest}")));
                };
                let inner = &rest[2..end];
                results.push(self.eval_expr(inner, symbols)?);
                rest = &rest[end + 1..];
                continue;
            }
            if rest.starts_with("$(") {
                let Some(end) = rest.find(')') else {
                    return Err(self.error(format!("invalid expression: {rest}")));
                };
                let inner = self.eval_text(&rest[2..end], symbols)?.to_text();
                results.push(Value::str(&self.substitute(&inner)?));
                rest = &rest[end + 1..];
                continue;
            }
            // Text up to the next $ that starts something (a lone $ is text).
            let mut end = 0;
            loop {
                match rest[end..].find('$') {
                    None => {
                        end = rest.len();
                        break;
                    }
                    Some(i) => {
                        let at = end + i;
                        let next = rest.as_bytes().get(at + 1);
                        if matches!(next, Some(b'{' | b'(' | b'$')) {
                            end = at;
                            break;
                        }
                        end = at + 1;
                    }
                }
            }
            if end == 0 {
                return Err(self.error(format!("invalid expression: {rest}")));
            }
            results.push(Value::str(&rest[..end]));
            rest = &rest[end..];
        }
        Ok(match results.len() {
            0 => Value::str(""),
            1 => results.pop().expect("one result"),
            _ => Value::str(&results.iter().map(Value::to_text).collect::<String>()),
        })
    }

    fn eval_expr(&self, inner: &str, symbols: &Rc<Table>) -> Result<Value, XacroError> {
        let src = self.eval_text(inner, symbols)?.to_text();
        let env = Scope { x: self, symbols };
        expr::eval(&src, &env).map_err(|e| match self.nested.borrow_mut().take() {
            // An error from a property evaluated on the way is the one to tell.
            Some(nested) if e == NESTED => nested,
            _ => self.error(format!("{e}, when evaluating the expression '{inner}'")),
        })
    }

    /// `$(…)`: `arg`, `find`, `env`, `optenv`, `dirname`, `cwd`, `eval`.
    fn substitute(&self, inner: &str) -> Result<String, XacroError> {
        let inner = inner.trim();
        if let Some(e) = inner.strip_prefix("eval ") {
            let env = ArgEnv { x: self };
            return expr::eval(e, &env)
                .map(|v| v.to_text())
                .map_err(|err| self.error(format!("$(eval {e}): {err}")));
        }
        let mut words = inner.split_whitespace();
        let cmd = words.next().unwrap_or("");
        let rest: Vec<&str> = words.collect();
        match cmd {
            "arg" => {
                let [name] = rest.as_slice() else {
                    return Err(self.error(format!("$({inner}): $(arg) takes one name")));
                };
                self.args
                    .borrow()
                    .get(*name)
                    .cloned()
                    .ok_or_else(|| self.error(format!("undefined substitution argument '{name}' (give it as {name}:=…)")))
            }
            "find" => {
                let [name] = rest.as_slice() else {
                    return Err(self.error(format!("$({inner}): $(find) takes one package")));
                };
                let (dir, origin) = self.packages.locate(name).ok_or_else(|| {
                    self.error(format!("$(find {name}): no package '{name}' found; looked in {}", self.packages.describe()))
                })?;
                let mut found = self.found.borrow_mut();
                if !found.iter().any(|(n, ..)| n == name) {
                    found.push((name.to_string(), dir.clone(), origin));
                }
                Ok(dir.display().to_string())
            }
            "env" => {
                let [name] = rest.as_slice() else {
                    return Err(self.error(format!("$({inner}): $(env) takes one variable")));
                };
                std::env::var(name).map_err(|_| self.error(format!("$(env {name}): the variable is not set")))
            }
            "optenv" => {
                let Some((name, default)) = rest.split_first() else {
                    return Err(self.error(format!("$({inner}): $(optenv) takes a variable")));
                };
                Ok(std::env::var(name).unwrap_or_else(|_| default.join(" ")))
            }
            "dirname" => {
                let file = self.current_file();
                let abs = std::fs::canonicalize(&*file).unwrap_or_else(|_| file.to_path_buf());
                Ok(abs.parent().map(|p| p.display().to_string()).unwrap_or_default())
            }
            "cwd" => Ok(std::env::current_dir().map(|p| p.display().to_string()).unwrap_or_default()),
            other => Err(self.error(format!(
                "unknown substitution $({other} …); the known ones are arg, find, env, optenv, dirname, cwd, eval"
            ))),
        }
    }

    // ---- elements ------------------------------------------------------

    /// Evaluates `e`'s attributes, then its children in place.
    fn eval_element(&self, e: &mut Element, macros: &Rc<Macros>, symbols: &Rc<Table>) -> Result<(), XacroError> {
        self.eval_attrs(e, symbols)?;
        self.eval_kids(e, macros, symbols)
    }

    fn eval_attrs(&self, e: &mut Element, symbols: &Rc<Table>) -> Result<(), XacroError> {
        self.at(e);
        let mut attrs = Vec::with_capacity(e.attrs.len());
        for (k, v) in &e.attrs {
            if k.starts_with("xacro:") || k == "xmlns:xacro" {
                continue;
            }
            let v = self.eval_text(v, symbols)?.to_text();
            attrs.push((k.clone(), v));
        }
        e.attrs = attrs;
        Ok(())
    }

    fn eval_kids(&self, e: &mut Element, macros: &Rc<Macros>, symbols: &Rc<Table>) -> Result<(), XacroError> {
        let children = std::mem::take(&mut e.children);
        let mut own_lifted = Vec::new();
        e.children = self.eval_children(children, macros, symbols, &mut e.attrs, &mut own_lifted)?;
        for (k, v) in own_lifted {
            if e.attr(&k).is_none() {
                e.attrs.push((k, v));
            }
        }
        Ok(())
    }

    /// The children of an element, expanded: directives done, macros
    /// called, text evaluated. `parent_attrs` are the element's own (for
    /// `xacro:attribute`); `lifted` gathers namespace declarations of
    /// included files and macro bodies for the element.
    fn eval_children(
        &self,
        children: Vec<Node>,
        macros: &Rc<Macros>,
        symbols: &Rc<Table>,
        parent_attrs: &mut Vec<(String, String)>,
        lifted: &mut Vec<(String, String)>,
    ) -> Result<Vec<Node>, XacroError> {
        let mut out: Vec<Node> = Vec::with_capacity(children.len());
        let mut eval_comments = false;
        let mut queue: std::collections::VecDeque<Node> = children.into();
        while let Some(node) = queue.pop_front() {
            match node {
                Node::Text(t) => {
                    let t = if t.contains('$') { self.eval_text(&t, symbols)?.to_text() } else { t };
                    if !t.trim().is_empty() {
                        eval_comments = false;
                    }
                    out.push(Node::Text(t));
                }
                Node::Comment(c) => {
                    if c.contains("xacro:eval-comments") {
                        eval_comments = !c.contains("xacro:eval-comments:off");
                    } else if eval_comments {
                        out.push(Node::Comment(self.eval_text(&c, symbols)?.to_text()));
                    } else {
                        out.push(Node::Comment(c));
                    }
                }
                Node::Element(mut el) => {
                    eval_comments = false;
                    self.at(&el);
                    if !el.name.starts_with("xacro:") {
                        self.eval_element(&mut el, macros, symbols)?;
                        out.push(Node::Element(el));
                        continue;
                    }
                    drop_comments_before(&mut out);
                    match el.name.as_str() {
                        "xacro:insert_block" => {
                            let name = self.required(&el, "name")?;
                            let (block, content_only) = match (
                                lookup_raw(symbols, &format!("**{name}")),
                                lookup_raw(symbols, &format!("*{name}")),
                            ) {
                                (Some(Value::Block(b)), _) => (b, true),
                                (_, Some(Value::Block(b))) => (b, false),
                                _ => return Err(self.error(format!("undefined block \"{name}\""))),
                            };
                            let mut block = (*block).clone();
                            self.eval_element(&mut block, macros, symbols)?;
                            if content_only {
                                out.extend(block.children);
                            } else {
                                out.push(Node::Element(block));
                            }
                        }
                        "xacro:include" => {
                            let nodes = self.include(&el, macros, symbols, lifted)?;
                            out.extend(nodes);
                        }
                        "xacro:property" => self.property(el, symbols)?,
                        "xacro:macro" => self.define_macro(el, macros)?,
                        "xacro:arg" => {
                            let name = self.required(&el, "name")?;
                            let default = self.required(&el, "default")?;
                            if !self.args.borrow().contains_key(&name) {
                                let v = self.eval_text(&default, symbols)?.to_text();
                                self.args.borrow_mut().insert(name, v);
                            }
                        }
                        "xacro:element" => {
                            let raw = el
                                .attr("xacro:name")
                                .ok_or_else(|| self.error("xacro:element needs a xacro:name"))?
                                .to_owned();
                            let name = self.eval_text(&raw, symbols)?.to_text();
                            if name.is_empty() {
                                return Err(self.error("xacro:element: empty name"));
                            }
                            el.remove_attr("xacro:name");
                            el.name = name;
                            queue.push_front(Node::Element(el));
                        }
                        "xacro:attribute" => {
                            let name = self.eval_text(&self.required(&el, "name")?, symbols)?.to_text();
                            let value = self.eval_text(&self.required(&el, "value")?, symbols)?.to_text();
                            if name.is_empty() {
                                return Err(self.error("xacro:attribute: empty name"));
                            }
                            match parent_attrs.iter_mut().find(|(k, _)| *k == name) {
                                Some(slot) => slot.1 = value,
                                None => parent_attrs.push((name, value)),
                            }
                        }
                        "xacro:if" | "xacro:unless" => {
                            let cond = self.required(&el, "value")?;
                            let v = self.eval_text(&cond, symbols)?;
                            let keep = boolean(&v).ok_or_else(|| {
                                self.error(format!(
                                    "the condition \"{cond}\" evaluated to \"{}\", which is not a boolean",
                                    v.to_text()
                                ))
                            })?;
                            let keep = if el.name == "xacro:unless" { !keep } else { keep };
                            if keep {
                                let kids = std::mem::take(&mut el.children);
                                let kids = self.eval_children(kids, macros, symbols, parent_attrs, lifted)?;
                                out.extend(kids);
                            }
                        }
                        _ => {
                            let nodes = self.call_macro(el, macros, symbols, lifted)?;
                            out.extend(nodes);
                        }
                    }
                }
            }
        }
        Ok(out)
    }

    fn required(&self, el: &Element, name: &str) -> Result<String, XacroError> {
        el.attr(name).map(str::to_owned).ok_or_else(|| self.error(format!("<{}> needs the attribute {name}", el.name)))
    }

    fn include(
        &self,
        el: &Element,
        macros: &Rc<Macros>,
        symbols: &Rc<Table>,
        lifted: &mut Vec<(String, String)>,
    ) -> Result<Vec<Node>, XacroError> {
        let spec = self.required(el, "filename")?;
        let name = self.eval_text(&spec, symbols)?.to_text();
        let optional = match el.attr("optional") {
            Some(o) => boolean(&literal(o)).unwrap_or(false),
            None => false,
        };
        let (ns_macros, ns_symbols) = match el.attr("ns") {
            Some(ns) => {
                let ns = self.eval_text(ns, symbols)?.to_text();
                let m = Rc::new(Macros::default());
                let t = Table::new(Some(symbols.clone()), true);
                macros.map.borrow_mut().insert(ns.clone(), MacroEntry::Namespace(m.clone(), t.clone()));
                symbols.vars.borrow_mut().insert(ns, Slot::Ready(Value::Scope(t.clone())));
                (m, t)
            }
            None => (macros.clone(), symbols.clone()),
        };
        let path = self.abs_filename(&name);
        if name.contains(['*', '?', '[']) {
            return Err(self.error(format!("include {name}: wildcard includes are not supported")));
        }
        if !path.is_file() {
            if optional {
                return Ok(Vec::new());
            }
            return Err(self.error(format!("the included file {} does not exist", path.display())));
        }
        self.read.borrow_mut().push(path.clone());
        let mut root = self.parse_file(&path)?;
        self.files.borrow_mut().push(root.file.clone());
        let here = self.here.borrow().clone();
        let result = self.eval_element(&mut root, &ns_macros, &ns_symbols);
        self.files.borrow_mut().pop();
        result?;
        *self.here.borrow_mut() = here;
        for (k, v) in root.attrs.iter().filter(|(k, _)| k.starts_with("xmlns:")) {
            lifted.push((k.clone(), v.clone()));
        }
        Ok(root.children)
    }

    fn property(&self, el: Element, symbols: &Rc<Table>) -> Result<(), XacroError> {
        let raw_name = self.required(&el, "name")?;
        let name = self.eval_text(&raw_name, symbols)?.to_text();
        if !is_identifier(&name) {
            return Err(self.error(format!("property names must be valid Python identifiers: {name}")));
        }
        if name.starts_with("__") {
            return Err(self.error(format!("property names must not start with two underscores: {name}")));
        }
        let remove = match el.attr("remove") {
            Some(r) => boolean(&self.eval_text(r, symbols)?).unwrap_or(false),
            None => false,
        };
        let value = el.attr("value").map(str::to_owned);
        let default = el.attr("default").map(str::to_owned);
        if [value.is_some(), default.is_some(), remove].iter().filter(|b| **b).count() > 1 {
            return Err(self.error(format!("the property {name}: default, value and remove exclude each other")));
        }
        if remove {
            symbols.remove(&name);
            return Ok(());
        }
        let scope = el.attr("scope").map(str::to_owned);
        let (key, value) = match (value, default) {
            (Some(v), _) => (name.clone(), Value::str(&v)),
            (None, Some(d)) => {
                if symbols.contains(&name) {
                    return Ok(());
                }
                (name.clone(), Value::str(&d))
            }
            (None, None) => (format!("**{name}"), Value::Block(Rc::new(el.clone()))),
        };
        let mut lazy = match el.attr("lazy_eval") {
            Some(l) => boolean(&self.eval_text(l, symbols)?).unwrap_or(true),
            None => true,
        };
        let target = match scope.as_deref() {
            Some("global") => {
                lazy = false;
                symbols.top()
            }
            Some("parent") => match &symbols.parent {
                Some(p) => {
                    lazy = false;
                    let mut t = p.clone();
                    if !symbols.namespace {
                        while t.namespace {
                            match t.parent.clone() {
                                Some(up) => t = up,
                                None => break,
                            }
                        }
                    }
                    t
                }
                None => {
                    self.warn(format!("{name}: no parent scope at the document's scope"));
                    return Ok(());
                }
            },
            _ => symbols.clone(),
        };
        let value = match value {
            Value::Str(s) if !lazy => self.eval_text(&s, symbols)?,
            other => other,
        };
        target.set(&key, value, lazy);
        Ok(())
    }

    fn define_macro(&self, el: Element, macros: &Rc<Macros>) -> Result<(), XacroError> {
        let mut name = self.required(&el, "name")?;
        if name == "call" {
            return Err(self.error("a macro cannot be named 'call'"));
        }
        if name.contains('.') {
            return Err(self.error(format!("macro names must not contain '.': {name}")));
        }
        if let Some(n) = name.strip_prefix("xacro:") {
            name = n.to_owned();
        }
        let mut params = Vec::new();
        let mut defaults = HashMap::new();
        let mut rest = el.attr("params").unwrap_or("").to_owned();
        while !rest.trim().is_empty() {
            let (param, default, tail) = parse_macro_arg(&rest);
            if let Some(d) = default {
                defaults.insert(param.clone(), d);
            }
            params.push(param);
            rest = tail;
        }
        let m = Macro { name: name.clone(), params, defaults, body: Rc::new(el) };
        macros.map.borrow_mut().insert(name, MacroEntry::Macro(Rc::new(m)));
        Ok(())
    }

    fn resolve_macro(&self, full: &str, macros: &Rc<Macros>, symbols: &Rc<Table>) -> Option<(Rc<Macro>, Rc<Table>)> {
        if let Some(MacroEntry::Macro(m)) = macros.get(full) {
            return Some((m, symbols.clone()));
        }
        let mut parts: Vec<&str> = full.split('.').collect();
        let name = parts.pop()?;
        let mut m = macros.clone();
        let mut s = symbols.clone();
        for ns in parts {
            match m.get(ns)? {
                MacroEntry::Namespace(mm, ss) => {
                    m = mm;
                    s = ss;
                }
                MacroEntry::Macro(_) => return None,
            }
        }
        match m.get(name)? {
            MacroEntry::Macro(mac) => Some((mac, s)),
            MacroEntry::Namespace(..) => None,
        }
    }

    fn call_macro(
        &self,
        mut node: Element,
        macros: &Rc<Macros>,
        symbols: &Rc<Table>,
        lifted: &mut Vec<(String, String)>,
    ) -> Result<Vec<Node>, XacroError> {
        if node.name == "xacro:call" {
            let name = self.required(&node, "macro")?;
            let name = self.eval_text(&name, symbols)?.to_text();
            node.remove_attr("macro");
            node.name = format!("xacro:{name}");
        }
        let full = node.name["xacro:".len()..].to_owned();
        let Some((m, scope_parent)) = self.resolve_macro(&full, macros, symbols) else {
            return Err(self.error(format!("unknown macro name: {}", node.name)));
        };
        {
            let mut depth = self.depth.borrow_mut();
            *depth += 1;
            if *depth > MAX_DEPTH {
                return Err(self.error(format!("macro {full} calls itself more than {MAX_DEPTH} deep")));
            }
        }
        self.macro_stack.borrow_mut().push(full.clone());
        let result = self.expand_call(node, &m, macros, symbols, &scope_parent, lifted);
        self.macro_stack.borrow_mut().pop();
        *self.depth.borrow_mut() -= 1;
        result
    }

    fn expand_call(
        &self,
        mut node: Element,
        m: &Macro,
        macros: &Rc<Macros>,
        symbols: &Rc<Table>,
        scope_parent: &Rc<Table>,
        lifted: &mut Vec<(String, String)>,
    ) -> Result<Vec<Node>, XacroError> {
        let scoped = Table::new(Some(scope_parent.clone()), false);
        let scoped_macros = Rc::new(Macros { map: RefCell::default(), parent: Some(macros.clone()) });
        let mut params = m.params.clone();
        for (name, value) in std::mem::take(&mut node.attrs) {
            if name.starts_with("xmlns") {
                continue;
            }
            let Some(i) = params.iter().position(|p| *p == name) else {
                return Err(self.error(format!("invalid parameter \"{name}\" of the macro {}", m.name)));
            };
            params.remove(i);
            let v = self.eval_text(&value, symbols)?;
            scoped.set(&name, v, false);
        }
        // The blocks, evaluated where the call is.
        let mut attrs_unused = Vec::new();
        let kids = std::mem::take(&mut node.children);
        let kids = self.eval_children(kids, macros, symbols, &mut attrs_unused, lifted)?;
        let mut blocks = kids.into_iter().filter_map(|n| match n {
            Node::Element(e) => Some(e),
            _ => None,
        });
        for param in params.clone() {
            if param.starts_with('*') {
                let block = blocks.next().ok_or_else(|| self.error(format!("not enough blocks for the macro {}", m.name)))?;
                params.retain(|p| *p != param);
                scoped.vars.borrow_mut().insert(param.clone(), Slot::Ready(Value::Block(Rc::new(block))));
            }
        }
        if let Some(extra) = blocks.next() {
            return Err(self.error(format!("unused block \"{}\" in the call of the macro {}", extra.name, m.name)));
        }
        for param in params.clone() {
            let Some((forward, default)) = m.defaults.get(&param) else { continue };
            let v = match forward {
                None => self.eval_text(default.as_deref().unwrap_or(""), symbols)?,
                Some(fwd) => match lookup(self, symbols, fwd)? {
                    Some(v) => v,
                    None => match default {
                        Some(d) => self.eval_text(d, symbols)?,
                        None => return Err(self.error(format!("undefined property to forward: {fwd}"))),
                    },
                },
            };
            scoped.set(&param, v, false);
            params.retain(|p| *p != param);
        }
        if !params.is_empty() {
            return Err(self.error(format!("the macro {} misses the parameters {}", m.name, params.join(", "))));
        }
        let mut body = (*m.body).clone();
        let kids = std::mem::take(&mut body.children);
        let mut body_attrs = Vec::new();
        let kids = self.eval_children(kids, &scoped_macros, &scoped, &mut body_attrs, lifted)?;
        for (k, v) in body.attrs.iter().filter(|(k, _)| k.starts_with("xmlns:") && k != "xmlns:xacro") {
            lifted.push((k.clone(), v.clone()));
        }
        Ok(kids)
    }

    /// Keeps `e` for [`Self::eval_expr`] to return as it is.
    fn keep(&self, e: XacroError) -> String {
        *self.nested.borrow_mut() = Some(e);
        NESTED.to_owned()
    }

    fn warn(&self, message: String) {
        let (file, line) = self.here.borrow().clone();
        let text = format!("{}: {message}", dom::location(&file, line));
        tracing::warn!("xacro: {text}");
        self.warnings.borrow_mut().push(text);
    }

    /// YAML text, its unit tags' expressions evaluated with no properties.
    pub fn yaml_text(&self, text: &str) -> Result<Value, String> {
        let env = Scope { x: self, symbols: &Table::new(None, false) };
        yaml::load(text, &|src| expr::eval(src, &env))
    }

    fn load_yaml(&self, name: &str) -> Result<Value, String> {
        let path = self.abs_filename(name);
        let text = std::fs::read_to_string(&path).map_err(|e| format!("xacro.load_yaml: {}: {e}", path.display()))?;
        self.read.borrow_mut().push(path.clone());
        let env = Scope { x: self, symbols: &Table::new(None, false) };
        yaml::load(&text, &|src| expr::eval(src, &env)).map_err(|e| format!("xacro.load_yaml: {}: {e}", path.display()))
    }
}

/// The expression error that stands for [`Expander::nested`].
const NESTED: &str = "\u{1}an error evaluating a property";

/// The names an expression sees: the properties, from this scope outwards.
struct Scope<'a> {
    x: &'a Expander,
    symbols: &'a Rc<Table>,
}

impl Env for Scope<'_> {
    fn lookup(&self, name: &str) -> Result<Option<Value>, String> {
        lookup(self.x, self.symbols, name).map_err(|e| self.x.keep(e))
    }

    fn lookup_in(&self, scope: &Rc<Table>, name: &str) -> Result<Option<Value>, String> {
        lookup(self.x, scope, name).map_err(|e| self.x.keep(e))
    }

    fn host(&self, func: &'static str, args: Vec<Value>) -> Result<Value, String> {
        let first = || args.first().map(Value::to_text).unwrap_or_default();
        match func {
            "load_yaml" => self.x.load_yaml(&first()),
            "abs_filename" => Ok(Value::str(&self.x.abs_filename(&first()).display().to_string())),
            "arg" => {
                let name = first();
                self.x.args.borrow().get(&name).map(|v| Value::str(v)).ok_or_else(|| format!("undefined argument '{name}'"))
            }
            "message" | "warning" | "error" | "print_location" => {
                let text = args.iter().map(Value::to_text).collect::<Vec<_>>().join(" ");
                if func != "message" && func != "print_location" {
                    self.x.warn(text);
                } else if func == "message" {
                    tracing::info!("xacro: {text}");
                }
                Ok(Value::str(""))
            }
            "fatal" => Err(args.iter().map(Value::to_text).collect::<Vec<_>>().join(" ")),
            other => Err(format!("xacro.{other}() is not supported")),
        }
    }
}

/// `$(eval …)`: the arguments as names, read as numbers or booleans.
struct ArgEnv<'a> {
    x: &'a Expander,
}

impl Env for ArgEnv<'_> {
    fn lookup(&self, name: &str) -> Result<Option<Value>, String> {
        if matches!(name, "true" | "false") {
            return Ok(Some(Value::Bool(name == "true")));
        }
        Ok(self.x.args.borrow().get(name).map(|v| {
            if v.contains('.') {
                v.parse().map(Value::Float).unwrap_or_else(|_| auto(v))
            } else {
                v.parse().map(Value::Int).unwrap_or_else(|_| auto(v))
            }
        }))
    }
    fn lookup_in(&self, _: &Rc<Table>, _: &str) -> Result<Option<Value>, String> {
        Ok(None)
    }
    fn host(&self, func: &'static str, _: Vec<Value>) -> Result<Value, String> {
        Err(format!("{func}() is not available in $(eval)"))
    }
}

fn auto(v: &str) -> Value {
    match v.to_lowercase().as_str() {
        "true" => Value::Bool(true),
        "false" => Value::Bool(false),
        _ => Value::str(v),
    }
}

/// A name's value from `symbols` outwards, lazy ones evaluated (once).
fn lookup(x: &Expander, symbols: &Rc<Table>, name: &str) -> Result<Option<Value>, XacroError> {
    let mut t = symbols.clone();
    loop {
        let slot = t.vars.borrow().get(name).cloned();
        match slot {
            Some(Slot::Ready(v)) => return Ok(Some(v)),
            Some(Slot::Lazy(text)) => {
                if t.resolving.borrow().iter().any(|n| n == name) {
                    let chain = t.resolving.borrow().join(" -> ");
                    return Err(x.error(format!("circular property definition: {chain} -> {name}")));
                }
                t.resolving.borrow_mut().push(name.to_owned());
                let v = x.eval_text(&text, &t);
                t.resolving.borrow_mut().retain(|n| n != name);
                let v = match v? {
                    Value::Str(s) => literal(&s),
                    other => other,
                };
                t.vars.borrow_mut().insert(name.to_owned(), Slot::Ready(v.clone()));
                return Ok(Some(v));
            }
            None => match t.parent.clone() {
                Some(p) => t = p,
                None => return Ok(None),
            },
        }
    }
}

/// A value already evaluated (blocks), without evaluating lazy ones.
fn lookup_raw(symbols: &Rc<Table>, name: &str) -> Option<Value> {
    let mut t = symbols.clone();
    loop {
        if let Some(Slot::Ready(v)) = t.vars.borrow().get(name) {
            return Some(v.clone());
        }
        t = t.parent.clone()?;
    }
}

/// Drops the comments just before a directive (xacro's
/// `remove_previous_comments`): they document the directive.
fn drop_comments_before(out: &mut Vec<Node>) {
    let mut i = out.len();
    loop {
        // One blank text of at most one line break may stand between.
        let mut j = i;
        if j > 0 && matches!(&out[j - 1], Node::Text(t) if t.trim().is_empty() && t.matches('\n').count() <= 1) {
            j -= 1;
        }
        if j > 0 && matches!(out[j - 1], Node::Comment(_)) {
            out.remove(j - 1);
            i = j - 1;
        } else {
            return;
        }
    }
}

fn is_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    chars.next().is_some_and(|c| c.is_alphabetic() || c == '_')
        && chars.all(|c| c.is_alphanumeric() || c == '_')
        && !matches!(
            name,
            "and" | "or" | "not" | "in" | "is" | "if" | "else" | "for" | "lambda" | "None" | "True" | "False"
                | "def" | "class" | "return" | "import" | "from" | "while" | "with" | "as" | "pass" | "del"
        )
}

/// One parameter of a macro's `params`: its name, its default
/// (`(forward, default)`: `name:=^|x`, `name:=x`, `name:=^`), the rest.
fn parse_macro_arg(s: &str) -> (String, Option<(Option<String>, Option<String>)>, String) {
    let s = s.trim_start();
    let name_end = s.find(|c: char| c.is_whitespace() || c == ':' || c == '=').unwrap_or(s.len());
    let name = &s[..name_end];
    let after = s[name_end..].trim_start();
    let spec = after.strip_prefix(":=").or_else(|| after.strip_prefix('='));
    let Some(spec) = spec else {
        return (name.to_owned(), None, s[name_end..].to_owned());
    };
    let spec = spec.trim_start();
    let (forward, spec) = if let Some(r) = spec.strip_prefix("^|") {
        (true, r)
    } else if let Some(r) = spec.strip_prefix('^') {
        (true, r)
    } else {
        (false, spec)
    };
    let len = default_len(spec);
    let default = &spec[..len];
    let rest = spec[len..].to_owned();
    let default = (!default.is_empty()).then(|| default.to_owned());
    (name.to_owned(), Some((forward.then(|| name.to_owned()), default)), rest)
}

/// The length of a default value: `${…}`, `$(…)`, or quoted and bare
/// pieces up to white space.
fn default_len(s: &str) -> usize {
    if s.starts_with("${") {
        return s.find('}').map_or(s.len(), |i| i + 1);
    }
    if s.starts_with("$(") {
        return s.find(')').map_or(s.len(), |i| i + 1);
    }
    let b = s.as_bytes();
    let mut i = 0;
    while i < b.len() && !b[i].is_ascii_whitespace() {
        if b[i] == b'\'' || b[i] == b'"' {
            match s[i + 1..].find(b[i] as char) {
                Some(j) => i += j + 2,
                None => return i,
            }
        } else {
            i += 1;
        }
    }
    i
}
