//! Triangle meshes for URDF `<mesh>` geometry — STL (binary and ASCII),
//! COLLADA (`.dae`) and Wavefront OBJ, read with `mesh-loader` — and how
//! their file names are resolved.
//!
//! What a robot description needs: positions and triangles in the link's
//! frame (COLLADA's unit and node transforms applied; its `up_axis` ignored,
//! as ROS's viewers do), and each vertex's colour from its material where the
//! file has materials (the makers' DAE visuals do). The scene computes flat
//! normals.

use std::path::{Path, PathBuf};

/// Positions and triangles, in metres for COLLADA (its `<unit>`), in the
/// file's own units otherwise (scale applied by the caller, as the URDF's
/// `scale` says).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    pub positions: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
    /// Linear RGBA per vertex, from the file's materials; empty when it has
    /// none.
    pub colors: Vec<[f32; 4]>,
}

impl TriMesh {
    /// Axis-aligned bounds, `None` when empty.
    pub fn bounds(&self) -> Option<([f32; 3], [f32; 3])> {
        let mut it = self.positions.iter();
        let first = *it.next()?;
        Some(it.fold((first, first), |(mut lo, mut hi), p| {
            for i in 0..3 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
            (lo, hi)
        }))
    }
}

/// Why a mesh could not be used.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Format { path: PathBuf, message: String },
    #[error("{path}: mesh format {ext:?} is not supported (STL, COLLADA .dae and OBJ are)")]
    Unsupported { path: PathBuf, ext: String },
}

/// Where `package://` URIs are looked for, and what relative paths are relative to.
#[derive(Clone, Debug, Default)]
pub struct MeshResolver {
    /// The URDF file's folder: relative mesh paths start here.
    pub base_dir: Option<PathBuf>,
    /// Folders that hold packages: `package://pkg/x.stl` is `DIR/pkg/x.stl` for
    /// the first such DIR where it exists (also tried: the folder itself when
    /// its name is `pkg`, as a package's own root).
    pub package_paths: Vec<PathBuf>,
    /// Packages found by name (a xacro expansion's `$(find)` rules):
    /// `package://pkg/x` is `DIR/x` for the `(pkg, DIR)` here, tried first.
    pub packages: Vec<(String, PathBuf)>,
}

impl MeshResolver {
    /// The file a URDF mesh name refers to, and every place it was looked for
    /// when it is not found.
    pub fn resolve(&self, filename: &str) -> Result<PathBuf, Vec<PathBuf>> {
        let mut tried = Vec::new();
        if let Some(rest) = filename.strip_prefix("package://") {
            let (package, inner) = rest.split_once('/').unwrap_or((rest, ""));
            for (name, dir) in &self.packages {
                if name == package {
                    let p = dir.join(inner);
                    if p.is_file() {
                        return Ok(p);
                    }
                    tried.push(p);
                }
            }
            for dir in &self.package_paths {
                let in_dir = dir.join(package).join(inner);
                if in_dir.is_file() {
                    return Ok(in_dir);
                }
                tried.push(in_dir);
                if dir.file_name().is_some_and(|n| n == package) {
                    let own = dir.join(inner);
                    if own.is_file() {
                        return Ok(own);
                    }
                    tried.push(own);
                }
            }
            // A package beside the URDF's own folder (robot_description/urdf/x.urdf
            // next to robot_description/meshes/...).
            if let Some(base) = &self.base_dir {
                for up in base.ancestors().take(3) {
                    if up.file_name().is_some_and(|n| n == package) {
                        let p = up.join(inner);
                        if p.is_file() {
                            return Ok(p);
                        }
                        tried.push(p);
                    }
                }
            }
            return Err(tried);
        }
        let path = filename.strip_prefix("file://").unwrap_or(filename);
        let p = Path::new(path);
        let candidate = match (&self.base_dir, p.is_absolute()) {
            (Some(base), false) => base.join(p),
            _ => p.to_path_buf(),
        };
        if candidate.is_file() {
            Ok(candidate)
        } else {
            tried.push(candidate);
            Err(tried)
        }
    }
}

/// Reads an STL, COLLADA or OBJ file (by extension).
pub fn load(path: &Path) -> Result<TriMesh, MeshError> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if !matches!(ext.as_str(), "stl" | "dae" | "obj") {
        return Err(MeshError::Unsupported { path: path.to_path_buf(), ext });
    }
    let bytes = std::fs::read(path).map_err(|source| MeshError::Io { path: path.to_path_buf(), source })?;
    let format = |message: String| MeshError::Format { path: path.to_path_buf(), message };
    let scene = mesh_loader::Loader::default()
        .load_from_slice(&bytes, path)
        .map_err(|e| format(e.to_string()))?;
    // COLLADA's <up_axis> is not applied, as ROS's viewers (RViz sets
    // assimp's IGNORE_UP_DIRECTION) and the makers' packages have it: the
    // ABB IRB 4600's visuals say Y_UP but are z-up like their collision STLs
    // (the robot test compares the two for every link).
    let mut mesh = TriMesh::default();
    let has_colors = scene.materials.iter().any(|m| m.color.diffuse.is_some());
    for (i, m) in scene.meshes.iter().enumerate() {
        let base = u32::try_from(mesh.positions.len()).map_err(|_| format("too many vertices".into()))?;
        let n = m.vertices.len() as u32;
        for f in &m.faces {
            if f.iter().any(|&v| v >= n) {
                return Err(format(format!("a face refers to vertex {} of {n}", f.iter().max().unwrap_or(&0))));
            }
            mesh.triangles.push([f[0] + base, f[1] + base, f[2] + base]);
        }
        for v in &m.vertices {
            if v.iter().any(|c| !c.is_finite()) {
                return Err(format(format!("a vertex is not finite: {v:?}")));
            }
            mesh.positions.push(*v);
        }
        if has_colors {
            let color = scene.materials.get(i).and_then(|mat| mat.color.diffuse).unwrap_or([0.6, 0.6, 0.62, 1.0]);
            mesh.colors.extend(std::iter::repeat_n(srgb_to_linear(color), m.vertices.len()));
        }
    }
    if mesh.triangles.is_empty() {
        return Err(format("the mesh has no triangles".into()));
    }
    Ok(mesh)
}

/// COLLADA's colours are sRGB, Bevy's vertex colours linear.
fn srgb_to_linear(c: [f32; 4]) -> [f32; 4] {
    let f = |v: f32| if v <= 0.04045 { v / 12.92 } else { ((v + 0.055) / 1.055).powf(2.4) };
    [f(c[0]), f(c[1]), f(c[2]), c[3]]
}
