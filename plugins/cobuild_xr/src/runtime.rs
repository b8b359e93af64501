//! Whether VR can start, and what to do when it can't: the OpenXR loader's own
//! rules for finding the active runtime (`XR_RUNTIME_JSON`, else
//! `active_runtime.json` under `$XDG_CONFIG_HOME/openxr/1`, each of
//! `$XDG_CONFIG_DIRS` (default `/etc/xdg`) and `/etc`), checked before anything
//! is loaded, so a machine without VR gets one clear line and the desktop.

use std::path::{Path, PathBuf};

use crate::XrRequest;

/// Why VR can't start, in words for one log line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Unavailable {
    /// This build has no OpenXR session (built without the `openxr`
    /// feature); the runtime it would use, if found.
    NotBuilt { runtime: Option<PathBuf> },
    /// The OpenXR loader library (`libopenxr_loader.so`) could not be opened.
    NoLoader(String),
    /// No runtime manifest where the loader looks.
    NoRuntime { looked_in: Vec<PathBuf> },
    /// `XR_RUNTIME_JSON` or the manifest names a file that isn't there.
    BrokenManifest { path: PathBuf, why: String },
    /// The runtime is there but the session did not start (no headset, …).
    SessionFailed(String),
}

impl std::fmt::Display for Unavailable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Unavailable::NotBuilt { runtime: None } => {
                write!(f, "this build has no OpenXR session (built without the `openxr` feature)")
            }
            Unavailable::NotBuilt { runtime: Some(m) } => write!(
                f,
                "this build has no OpenXR session (built without the `openxr` feature; the runtime found is {})",
                m.display()
            ),
            Unavailable::NoLoader(why) => write!(
                f,
                "the OpenXR loader (libopenxr_loader.so) could not be opened ({why}); on Debian or Ubuntu: apt install libopenxr-loader1 libopenxr-dev"
            ),
            Unavailable::NoRuntime { looked_in } => {
                let dirs: Vec<String> = looked_in.iter().map(|p| p.display().to_string()).collect();
                write!(
                    f,
                    "no OpenXR runtime is installed (no active_runtime.json in {}, and XR_RUNTIME_JSON is not set)",
                    dirs.join(", ")
                )
            }
            Unavailable::BrokenManifest { path, why } => {
                write!(
                    f,
                    "the OpenXR runtime manifest {} is unusable: {why}",
                    path.display()
                )
            }
            Unavailable::SessionFailed(why) => write!(f, "the OpenXR session did not start: {why}"),
        }
    }
}

/// The active runtime's manifest, found as the OpenXR loader finds it;
/// `env` looks up environment variables.
pub fn find_runtime(env: impl Fn(&str) -> Option<String>) -> Result<PathBuf, Unavailable> {
    if let Some(p) = env("XR_RUNTIME_JSON").filter(|p| !p.is_empty()) {
        return check_manifest(Path::new(&p));
    }
    let mut dirs = Vec::new();
    match env("XDG_CONFIG_HOME").filter(|p| !p.is_empty()) {
        Some(h) => dirs.push(PathBuf::from(h)),
        None => {
            if let Some(home) = env("HOME") {
                dirs.push(Path::new(&home).join(".config"));
            }
        }
    }
    let config_dirs = env("XDG_CONFIG_DIRS")
        .filter(|p| !p.is_empty())
        .unwrap_or_else(|| "/etc/xdg".into());
    dirs.extend(
        config_dirs
            .split(':')
            .filter(|d| !d.is_empty())
            .map(PathBuf::from),
    );
    dirs.push(PathBuf::from("/etc"));
    let looked_in: Vec<PathBuf> = dirs.iter().map(|d| d.join("openxr/1")).collect();
    for d in &looked_in {
        let m = d.join("active_runtime.json");
        if m.exists() {
            return check_manifest(&m);
        }
    }
    Err(Unavailable::NoRuntime { looked_in })
}

/// A manifest that exists, parses, and names a library path.
fn check_manifest(path: &Path) -> Result<PathBuf, Unavailable> {
    let broken = |why: String| Unavailable::BrokenManifest {
        path: path.to_owned(),
        why,
    };
    let text = std::fs::read_to_string(path).map_err(|e| broken(e.to_string()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| broken(format!("not JSON: {e}")))?;
    let lib = v
        .pointer("/runtime/library_path")
        .and_then(|l| l.as_str())
        .ok_or_else(|| broken("no runtime.library_path".into()))?;
    let lib_path = Path::new(lib);
    // A bare name is found on the library path by the loader; a path must exist.
    if lib.contains('/') {
        let full = if lib_path.is_absolute() {
            lib_path.to_owned()
        } else {
            path.parent().unwrap_or(Path::new(".")).join(lib_path)
        };
        if !full.exists() {
            return Err(broken(format!(
                "its library {} is not there",
                full.display()
            )));
        }
    }
    Ok(path.to_owned())
}

/// What the app does.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Decision {
    Desktop,
    /// Try VR with this runtime manifest.
    Xr {
        manifest: PathBuf,
    },
    /// Desktop, and this one line says why.
    FallBack(String),
}

impl std::error::Error for Unavailable {}

/// `--xr=require`, and VR is not there: why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Required(pub Unavailable);

impl std::fmt::Display for Required {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "--xr=require: VR play mode unavailable: {}", self.0)
    }
}

impl std::error::Error for Required {}

/// Decides the mode for a request, given what [`find_runtime`] found (or that
/// OpenXR isn't built in). `Require` turns a fall-back into an error.
pub fn decide(request: XrRequest, found: Result<PathBuf, Unavailable>) -> Result<Decision, Required> {
    match (request, found) {
        (XrRequest::Off, _) => Ok(Decision::Desktop),
        (_, Ok(manifest)) => Ok(Decision::Xr { manifest }),
        (XrRequest::Auto, Err(why)) => Ok(Decision::FallBack(format!(
            "VR play mode unavailable: {why}; continuing in desktop mode"
        ))),
        (XrRequest::Require, Err(why)) => Err(Required(why)),
    }
}
