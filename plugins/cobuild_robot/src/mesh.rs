//! Triangle meshes for URDF `<mesh>` geometry: STL (binary and ASCII) and
//! Wavefront OBJ, and how their file names are resolved.
//!
//! Only what a robot description needs: positions and triangles (polygons are
//! fanned). Normals, texture coordinates and materials in the files are not
//! read; the scene computes flat normals.

use std::path::{Path, PathBuf};

/// Positions and triangles, in the mesh file's own units (scale applied by the
/// caller, as the URDF's `scale` says).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    pub positions: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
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
    #[error("{path}: mesh format {ext:?} is not supported (STL and OBJ are)")]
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
}

impl MeshResolver {
    /// The file a URDF mesh name refers to, and every place it was looked for
    /// when it is not found.
    pub fn resolve(&self, filename: &str) -> Result<PathBuf, Vec<PathBuf>> {
        let mut tried = Vec::new();
        if let Some(rest) = filename.strip_prefix("package://") {
            let (package, inner) = rest.split_once('/').unwrap_or((rest, ""));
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

/// Reads an STL or OBJ file (by extension).
pub fn load(path: &Path) -> Result<TriMesh, MeshError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let bytes = std::fs::read(path).map_err(|source| MeshError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let parsed = match ext.as_str() {
        "stl" => parse_stl(&bytes),
        "obj" => parse_obj(&String::from_utf8_lossy(&bytes)),
        _ => {
            return Err(MeshError::Unsupported {
                path: path.to_path_buf(),
                ext,
            });
        }
    };
    let mesh = parsed.map_err(|message| MeshError::Format {
        path: path.to_path_buf(),
        message,
    })?;
    if mesh.triangles.is_empty() {
        return Err(MeshError::Format {
            path: path.to_path_buf(),
            message: "the mesh has no triangles".into(),
        });
    }
    Ok(mesh)
}

/// Binary STL (80-byte header, count, 50-byte records) or ASCII (`solid …`).
pub fn parse_stl(bytes: &[u8]) -> Result<TriMesh, String> {
    // An ASCII file starts with "solid"; some binary files do too, so trust the
    // binary layout when the size matches it exactly.
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if n.checked_mul(50).and_then(|b| b.checked_add(84)) == Some(bytes.len()) {
            let mut mesh = TriMesh::default();
            for rec in bytes[84..].chunks_exact(50) {
                let f = |o: usize| f32::from_le_bytes([rec[o], rec[o + 1], rec[o + 2], rec[o + 3]]);
                let base = mesh.positions.len() as u32;
                for v in 0..3 {
                    let o = 12 + v * 12;
                    let p = [f(o), f(o + 4), f(o + 8)];
                    if p.iter().any(|c| !c.is_finite()) {
                        return Err(format!("triangle {} has a non-finite vertex", base / 3));
                    }
                    mesh.positions.push(p);
                }
                mesh.triangles.push([base, base + 1, base + 2]);
            }
            return Ok(mesh);
        }
    }
    let text = std::str::from_utf8(bytes).map_err(|_| {
        "neither a binary STL (its size does not match its triangle count) nor ASCII STL"
            .to_string()
    })?;
    if !text.trim_start().starts_with("solid") {
        return Err("not an STL file (no binary layout, no \"solid\" header)".into());
    }
    let mut mesh = TriMesh::default();
    let mut facet = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("vertex") => facet.push(vertex(&mut words, n)?),
            Some("endfacet") => {
                if facet.len() < 3 {
                    return Err(format!("line {}: a facet with {} vertices", n + 1, facet.len()));
                }
                let base = mesh.positions.len() as u32;
                mesh.positions.extend(facet.drain(..));
                let count = mesh.positions.len() as u32 - base;
                for i in 1..count - 1 {
                    mesh.triangles.push([base, base + i, base + i + 1]);
                }
            }
            _ => {}
        }
    }
    Ok(mesh)
}

/// Wavefront OBJ: `v x y z` and `f a b c …` (with `a/t/n` forms and negative
/// indices); polygons are fanned into triangles.
pub fn parse_obj(text: &str) -> Result<TriMesh, String> {
    let mut mesh = TriMesh::default();
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => mesh.positions.push(vertex(&mut words, n)?),
            Some("f") => {
                let count = mesh.positions.len() as i64;
                let mut face = Vec::with_capacity(4);
                for w in words {
                    let i: i64 = w
                        .split('/')
                        .next()
                        .and_then(|s| s.parse().ok())
                        .ok_or_else(|| format!("line {}: bad face index {w:?}", n + 1))?;
                    let i = if i < 0 { count + i } else { i - 1 };
                    if i < 0 || i >= count {
                        return Err(format!(
                            "line {}: face index {w} is outside the {count} vertices so far",
                            n + 1
                        ));
                    }
                    face.push(i as u32);
                }
                if face.len() < 3 {
                    return Err(format!("line {}: a face needs three vertices", n + 1));
                }
                for i in 1..face.len() - 1 {
                    mesh.triangles.push([face[0], face[i], face[i + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok(mesh)
}

/// Three finite coordinates from a line's next words (line `n`, 0-based).
fn vertex<'a>(words: &mut impl Iterator<Item = &'a str>, n: usize) -> Result<[f32; 3], String> {
    let mut p = [0f32; 3];
    for c in &mut p {
        *c = words
            .next()
            .and_then(|w| w.parse().ok())
            .filter(|v: &f32| v.is_finite())
            .ok_or_else(|| format!("line {}: bad vertex", n + 1))?;
    }
    Ok(p)
}
