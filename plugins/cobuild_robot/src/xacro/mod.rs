//! xacro in Rust: the ROS description packages robot makers publish, read
//! with no ROS installed.
//!
//! ```no_run
//! use cobuild_robot::xacro::Xacro;
//! let urdf = Xacro::new()
//!     .arg("ur_type", "ur10e")
//!     .expand("ur_description/urdf/ur.urdf.xacro")?;
//! println!("{}", urdf.xml);
//! # Ok::<(), cobuild_robot::xacro::XacroError>(())
//! ```
//!
//! It follows the reference tool (ROS 2's `xacro` 2.x): properties,
//! macros with defaults, forwarded (`^`) and block parameters, includes,
//! `if`/`unless`, `$(arg)`, `$(find pkg)` (see [`Packages`]), `$(env)`,
//! `$(optenv)`, `$(dirname)`, `$(eval)`, `${…}` expressions in the Python
//! that descriptions use, and
//! `xacro.load_yaml` with dictionary access and xacro's unit tags. The
//! robot test compares its output with the reference tool's, element for
//! element, for each robot package in `tests/fixtures/robots`.
//!
//! Errors name the file and the line, what was undefined or wrong, and the
//! macros the expansion was in.

mod dom;
mod expand;
mod expr;
mod packages;
pub(crate) mod value;
mod yaml;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

pub use packages::{Origin, Packages, package_dir_of, package_name};

/// A xacro expansion to run: its arguments and where packages are.
#[derive(Clone, Debug, Default)]
pub struct Xacro {
    args: Vec<(String, String)>,
    packages: Option<Packages>,
}

/// What an expansion gave.
#[derive(Clone, Debug)]
pub struct Expansion {
    /// The URDF (or SRDF): the document, expanded.
    pub xml: String,
    /// The files read besides the first: includes and YAML files.
    pub read: Vec<PathBuf>,
    /// What `xacro.warning` and the expander warned about, with places.
    pub warnings: Vec<String>,
    /// The packages `$(find)` resolved, where.
    pub packages: Vec<(String, PathBuf, Origin)>,
}

#[derive(Debug, thiserror::Error)]
pub enum XacroError {
    #[error("{}: cannot read it: {error}", file.display())]
    Read { file: PathBuf, error: std::io::Error },
    #[error("{}:{line}: not well-formed XML: {message}", file.display())]
    Xml { file: PathBuf, line: usize, message: String },
    #[error("{}:{line}: {message}{}", file.display(), in_macros(macros))]
    Expand { file: PathBuf, line: usize, message: String, macros: Vec<String> },
}

fn in_macros(macros: &[String]) -> String {
    match macros.split_first() {
        None => String::new(),
        Some((first, callers)) => {
            let mut s = format!(" (in the macro {first}");
            for c in callers {
                s.push_str(&format!(", called from {c}"));
            }
            s.push(')');
            s
        }
    }
}

impl XacroError {
    /// The file the error is in.
    pub fn file(&self) -> &Path {
        match self {
            XacroError::Read { file, .. } | XacroError::Xml { file, .. } | XacroError::Expand { file, .. } => file,
        }
    }
}

impl Xacro {
    pub fn new() -> Xacro {
        Xacro::default()
    }

    /// An argument (`name:=value` on xacro's command line).
    pub fn arg(mut self, name: impl Into<String>, value: impl Into<String>) -> Xacro {
        self.args.push((name.into(), value.into()));
        self
    }

    /// Arguments as `name:=value`.
    pub fn args<'a>(mut self, args: impl IntoIterator<Item = &'a str>) -> Result<Xacro, String> {
        for a in args {
            let (k, v) = a.split_once(":=").ok_or_else(|| format!("the xacro argument '{a}' is not name:=value"))?;
            self.args.push((k.trim().to_owned(), v.to_owned()));
        }
        Ok(self)
    }

    /// Where packages are; by default [`Packages::from_env`] and the folder
    /// holding the file's own package.
    pub fn packages(mut self, packages: Packages) -> Xacro {
        self.packages = Some(packages);
        self
    }

    pub fn expand(&self, file: impl AsRef<Path>) -> Result<Expansion, XacroError> {
        let file = file.as_ref();
        let packages = self.packages.clone().unwrap_or_else(Packages::from_env).with_home_of(file);
        let args: HashMap<String, String> = self.args.iter().cloned().collect();
        let x = expand::Expander::new(args, packages);
        let root = x.run(file)?;
        Ok(Expansion {
            xml: dom::write(&root),
            read: x.read.take(),
            warnings: x.warnings.take(),
            packages: x.found.take(),
        })
    }
}

/// A YAML file read as `xacro.load_yaml` reads it (unit tags applied).
pub(crate) fn read_yaml(path: &Path) -> Result<value::Value, String> {
    let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
    let x = expand::Expander::new(HashMap::new(), Packages::default());
    x.yaml_text(&text)
}

/// Whether `file` is xacro rather than plain URDF: by its name, or by the
/// xacro namespace in it.
pub fn is_xacro(file: &Path, text: &str) -> bool {
    file.extension().is_some_and(|e| e == "xacro") || text.contains("xmlns:xacro")
}
