//! IFC (STEP) import into a plain model, no ECS: [`import_ifc`] and [`BimModel`].
//!
//! Parsing and meshing are ifc-lite's (`ifc-lite-core`, `ifc-lite-geometry`, and
//! the `ifc-lite-processing` pipeline that drives them the same way their server
//! does): the STEP text is scanned and decoded, the element semantics (GlobalId,
//! class, predefined type, Name, Tag, ObjectType, property sets, quantities,
//! materials, spatial structure) are read from the data model, and each product's
//! representation is meshed with its `IfcLocalPlacement` chain resolved, openings
//! cut, mapped items kept as shared templates and colours taken from styled items.
//!
//! Coordinates: the model is in the site frame (metres, Z up). Lengths are
//! converted from the file's unit. Large world coordinates (kilometres of site
//! offset are common) are taken off in `f64` before anything becomes `f32`; the
//! offset is kept in [`BimModel::to_source`] so poses map back to the file's own
//! coordinates exactly.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::Path;
use std::time::{Duration, Instant};

use bevy::math::{DMat4, DVec3};
use ifc_lite_core::SchemaVersion;
use ifc_lite_processing::data_model::DataModel;
use ifc_lite_processing::{MeshData, ProcessingRequest, ProcessingSink};

use crate::{BimElement, PropertyValue};

/// The phases of an import, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Phase {
    Reading,
    Parsing,
    Geometry,
    Spawning,
}

impl Phase {
    pub fn label(self) -> &'static str {
        match self {
            Phase::Reading => "reading",
            Phase::Parsing => "parsing",
            Phase::Geometry => "meshing",
            Phase::Spawning => "spawning",
        }
    }
}

/// How far an import is: `done` of `total` in `phase`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    pub phase: Phase,
    pub done: usize,
    pub total: usize,
}

impl Progress {
    /// 0..1 over the whole import (phases weighted by their usual share of time).
    pub fn overall(&self) -> f32 {
        let (start, span) = match self.phase {
            Phase::Reading => (0.0, 0.05),
            Phase::Parsing => (0.05, 0.25),
            Phase::Geometry => (0.30, 0.60),
            Phase::Spawning => (0.90, 0.10),
        };
        let f = if self.total == 0 {
            0.0
        } else {
            (self.done as f32 / self.total as f32).clamp(0.0, 1.0)
        };
        start + span * f
    }
}

/// Why a file could not be imported at all. (Elements that can't be imported
/// are [`Skipped`], and the rest goes on.)
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error("{path}: cannot read: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: not an IFC file: {reason}")]
    NotIfc { path: String, reason: String },
    #[error("{path}: the IFC importer failed: {message}")]
    Crashed { path: String, message: String },
}

/// An element that was left out, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Skipped {
    pub global_id: Option<String>,
    pub class: String,
    pub express_id: u32,
    pub reason: String,
}

/// A triangle mesh in the site frame (Z up), relative to where its parts place it.
#[derive(Clone, Debug, PartialEq)]
pub struct Geometry {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub indices: Vec<u32>,
}

impl Geometry {
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Local bounds (min, max).
    pub fn bounds(&self) -> Option<([f32; 3], [f32; 3])> {
        let mut it = self.positions.iter();
        let first = *it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
                [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
            )
        }))
    }
}

/// One drawn piece of an element: shared geometry placed in the site frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    /// Index into [`BimModel::geometries`]; parts of instanced elements share one.
    pub geometry: usize,
    /// Geometry → site frame (metres, Z up, re-centred).
    pub transform: DMat4,
    /// RGBA (sRGB, 0..1) from the styled item (or the class default).
    pub colour: [f32; 4],
    pub style: Option<String>,
}

impl Part {
    /// Its vertices in the site frame (for collision hulls and measurements).
    pub fn world_points(&self, geometries: &[Geometry]) -> Vec<[f64; 3]> {
        geometries[self.geometry]
            .positions
            .iter()
            .map(|p| {
                let w = self
                    .transform
                    .transform_point3(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64));
                [w.x, w.y, w.z]
            })
            .collect()
    }
}

/// A node of the spatial structure (project, site, building, storey, space…).
#[derive(Clone, Debug, PartialEq)]
pub struct SpatialNode {
    pub express_id: u32,
    pub class: String,
    pub name: Option<String>,
    pub global_id: Option<String>,
    /// The node it belongs to; `None` for the project.
    pub parent: Option<u32>,
    pub elevation: Option<f64>,
    /// Its own geometry, where it has some (a site's terrain, a space's volume).
    pub parts: Vec<Part>,
}

/// One imported product.
#[derive(Clone, Debug, PartialEq)]
pub struct Element {
    pub express_id: u32,
    pub bim: BimElement,
    /// The spatial node that contains it (a storey, usually).
    pub container: Option<u32>,
    pub parts: Vec<Part>,
    /// Its `ObjectPlacement` resolved to the site frame, where known.
    pub placement: Option<DMat4>,
}

impl Element {
    /// World bounds of all its parts in the site frame.
    pub fn bounds(&self, geometries: &[Geometry]) -> Option<(DVec3, DVec3)> {
        let mut out: Option<(DVec3, DVec3)> = None;
        for part in &self.parts {
            let Some((lo, hi)) = geometries[part.geometry].bounds() else {
                continue;
            };
            for i in 0..8 {
                let c = DVec3::new(
                    if i & 1 == 0 { lo[0] } else { hi[0] } as f64,
                    if i & 2 == 0 { lo[1] } else { hi[1] } as f64,
                    if i & 4 == 0 { lo[2] } else { hi[2] } as f64,
                );
                let w = part.transform.transform_point3(c);
                out = Some(match out {
                    None => (w, w),
                    Some((a, b)) => (a.min(w), b.max(w)),
                });
            }
        }
        out
    }
}

/// Time spent per phase. Parsing the semantics and meshing run side by side,
/// so `wall` (the whole import, without reading the file) is less than the sum.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timings {
    pub read: Duration,
    /// Semantics: entities, property sets, quantities, materials, spatial tree.
    pub parse: Duration,
    /// Meshing, placements, styles.
    pub geometry: Duration,
    /// Joining the two, f64 placements, re-centring.
    pub assemble: Duration,
    pub wall: Duration,
}

/// Everything imported from one IFC file.
#[derive(Clone, Debug)]
pub struct BimModel {
    pub source: String,
    /// `FILE_SCHEMA` as written, e.g. `IFC2X3`, `IFC4`.
    pub schema: String,
    /// Metres per file length unit (0.0254 for inches).
    pub length_unit: f64,
    pub entity_count: usize,
    pub spatial: Vec<SpatialNode>,
    pub elements: Vec<Element>,
    pub geometries: Vec<Geometry>,
    /// Site frame → the file's own world coordinates (metres): the offset and
    /// site rotation taken off before going to `f32`.
    pub to_source: DMat4,
    pub skipped: Vec<Skipped>,
    pub warnings: Vec<String>,
    pub timings: Timings,
}

impl BimModel {
    /// Products per IFC class.
    pub fn counts(&self) -> BTreeMap<&str, usize> {
        let mut m = BTreeMap::new();
        for e in &self.elements {
            *m.entry(e.bim.class.as_str()).or_default() += 1;
        }
        m
    }

    /// Drawn parts (one per mesh the renderer gets).
    pub fn mesh_count(&self) -> usize {
        self.elements.iter().map(|e| e.parts.len()).sum::<usize>()
            + self.spatial.iter().map(|n| n.parts.len()).sum::<usize>()
    }

    /// Products (elements and spatial nodes) with at least one mesh.
    pub fn meshed_elements(&self) -> usize {
        self.elements.iter().filter(|e| !e.parts.is_empty()).count()
            + self.spatial.iter().filter(|n| !n.parts.is_empty()).count()
    }

    pub fn triangle_count(&self) -> usize {
        self.elements
            .iter()
            .flat_map(|e| &e.parts)
            .chain(self.spatial.iter().flat_map(|n| &n.parts))
            .map(|p| self.geometries[p.geometry].triangle_count())
            .sum()
    }

    pub fn storeys(&self) -> impl Iterator<Item = &SpatialNode> {
        self.spatial
            .iter()
            .filter(|n| n.class.eq_ignore_ascii_case("IfcBuildingStorey"))
    }

    pub fn element_by_tag(&self, tag: &str) -> Option<&Element> {
        self.elements
            .iter()
            .find(|e| e.bim.tag.as_deref() == Some(tag))
    }

    pub fn element_by_global_id(&self, id: &str) -> Option<&Element> {
        self.elements.iter().find(|e| e.bim.global_id == id)
    }
}

/// Reads and imports an IFC file, reporting progress.
pub fn import_ifc_file(
    path: &Path,
    progress: &mut dyn FnMut(Progress),
) -> Result<BimModel, ImportError> {
    let name = path.display().to_string();
    let start = Instant::now();
    progress(Progress {
        phase: Phase::Reading,
        done: 0,
        total: 1,
    });
    let bytes = std::fs::read(path).map_err(|source| ImportError::Read {
        path: name.clone(),
        source,
    })?;
    let read = start.elapsed();
    let mut model = import_ifc(&bytes, &name, progress)?;
    model.timings.read = read;
    Ok(model)
}

/// Imports IFC (STEP) text. `source` names it in messages. Never panics: an
/// internal failure of the parser or mesher comes back as [`ImportError::Crashed`].
pub fn import_ifc(
    bytes: &[u8],
    source: &str,
    progress: &mut dyn FnMut(Progress),
) -> Result<BimModel, ImportError> {
    let header = check_header(bytes).map_err(|reason| ImportError::NotIfc {
        path: source.to_string(),
        reason,
    })?;
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        import_checked(bytes, source, header, progress)
    }));
    match result {
        Ok(r) => r,
        Err(panic) => {
            let message = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(ImportError::Crashed {
                path: source.to_string(),
                message,
            })
        }
    }
}

struct Header {
    schema: String,
    complete: bool,
}

/// A STEP file starts with `ISO-10303-21;` and names its schema in the header.
fn check_header(bytes: &[u8]) -> Result<Header, String> {
    let head = &bytes[..bytes.len().min(64 * 1024)];
    let text = String::from_utf8_lossy(head);
    let trimmed = text.trim_start_matches('\u{feff}').trim_start();
    if trimmed.is_empty() {
        return Err("the file is empty".into());
    }
    if !trimmed.starts_with("ISO-10303-21") {
        let what = if trimmed.starts_with("glTF") || bytes.starts_with(b"glTF") {
            "it is a binary glTF (load it as glTF)".to_string()
        } else if trimmed.starts_with('{') {
            "it looks like JSON (IFC5/IFCX and glTF JSON are not read here)".to_string()
        } else if trimmed.starts_with("PK") {
            "it is a ZIP archive (unpack .ifczip first)".to_string()
        } else {
            "it does not start with ISO-10303-21 (STEP)".to_string()
        };
        return Err(what);
    }
    let upper = text.to_ascii_uppercase();
    let schema = upper
        .find("FILE_SCHEMA")
        .and_then(|i| {
            let rest = &text[i..];
            let a = rest.find('\'')?;
            let b = rest[a + 1..].find('\'')?;
            Some(rest[a + 1..a + 1 + b].trim().to_string())
        })
        .ok_or_else(|| "the STEP header has no FILE_SCHEMA".to_string())?;
    // The DATA section usually starts within the header's 64 KB; look further
    // only when it does not (bytes, no copy of the file).
    if !upper.contains("DATA;") && !bytes.windows(5).any(|w| w == b"DATA;") {
        return Err("the STEP file has no DATA section".into());
    }
    let tail = &bytes[bytes.len().saturating_sub(256)..];
    let complete = String::from_utf8_lossy(tail).contains("END-ISO-10303-21");
    Ok(Header { schema, complete })
}

/// Collects what the geometry pass sends.
struct Sink<'a> {
    progress: &'a mut dyn FnMut(Progress),
    colours: Vec<(u32, [f32; 4])>,
    basis: Option<[f64; 16]>,
}

impl ProcessingSink for Sink<'_> {
    fn on_frame(&mut self, frame: &ifc_lite_processing::FrameEvent) {
        self.basis = Some(frame.baked_basis);
    }
    fn on_batch(&mut self, _meshes: &[MeshData], processed: usize, total: usize) {
        (self.progress)(Progress {
            phase: Phase::Geometry,
            done: processed,
            total,
        });
    }
    fn on_color_update(&mut self, updates: &[(u32, [f32; 4])]) {
        self.colours.extend_from_slice(updates);
    }
}

fn import_checked(
    bytes: &[u8],
    source: &str,
    header: Header,
    progress: &mut dyn FnMut(Progress),
) -> Result<BimModel, ImportError> {
    let t_start = Instant::now();
    let mut warnings = Vec::new();
    if !header.complete {
        warnings.push(
            "the file ends before END-ISO-10303-21 (truncated?): importing what is there".into(),
        );
    }
    let schema_version = SchemaVersion::from_file_schema(&header.schema);
    if schema_version.is_none() {
        warnings.push(format!(
            "unknown schema {:?}: read as IFC4, results may be incomplete",
            header.schema
        ));
    }
    let schema = schema_version.unwrap_or(SchemaVersion::Ifc4);

    // Semantics (on a second thread) and geometry (on this one, with progress)
    // side by side: each is parallel inside, but both have serial stretches.
    progress(Progress {
        phase: Phase::Parsing,
        done: 0,
        total: 1,
    });
    let mut sink = Sink {
        progress,
        colours: Vec::new(),
        basis: None,
    };
    // One entity index for the geometry pass and the f64 placements.
    let index = std::sync::Arc::new(ifc_lite_core::build_entity_index(bytes));
    let ((data, parse), result, geometry) = std::thread::scope(|scope| {
        let semantics = std::thread::Builder::new()
            .name("cobuild-bim-semantics".into())
            .spawn_scoped(scope, || {
                let t = Instant::now();
                let d = crate::semantics::read(bytes, index.clone(), schema);
                (d, t.elapsed())
            });
        let t = Instant::now();
        let request = ProcessingRequest::default()
            .retain_meshes(true)
            .instancing(true)
            // Property sets come from the data model; the geometry pass only
            // needs presentation layers.
            .features(ifc_lite_processing::Features::default().properties(false))
            .index(index.clone());
        let result = ifc_lite_processing::process(bytes, &request, &mut sink);
        let geometry = t.elapsed();
        let data = match semantics {
            Ok(handle) => handle.join().unwrap_or_else(|p| std::panic::resume_unwind(p)),
            // No second thread to be had: do it here.
            Err(_) => {
                let t = Instant::now();
                let d = crate::semantics::read(bytes, index.clone(), schema);
                (d, t.elapsed())
            }
        };
        (data, result, geometry)
    });
    let t_assemble = Instant::now();
    if data.entities.is_empty() {
        return Err(ImportError::NotIfc {
            path: source.to_string(),
            reason: "the DATA section holds no IFC entities".into(),
        });
    }
    if let Some(refused) = &data.refused {
        warnings.push(format!("part of the data model was refused: {refused}"));
    }
    let colour_updates: HashMap<u32, [f32; 4]> = sink.colours.into_iter().collect();
    let basis = sink.basis.unwrap_or_else(|| {
        ifc_lite_processing::native_to_baked(
            result.mesh_coordinate_space,
            result.site_transform.as_deref(),
            result.metadata.coordinate_info.origin_shift,
        )
    });
    // Row-major → glam (column-major).
    let native_to_baked = DMat4::from_cols_array(&basis).transpose();
    if let Some(unit) = result.metadata.length_unit_refused {
        warnings.push(format!(
            "the length unit (#{unit}) is unusable (zero, negative or not finite): no geometry"
        ));
    }
    let length_unit = result
        .metadata
        .length_unit_scale
        .filter(|s| s.is_finite() && *s > 0.0)
        .unwrap_or(1.0);

    let mut model = assemble(
        &data,
        schema,
        length_unit,
        result.meshes,
        result.instances,
        &colour_updates,
    );
    // Placements in f64, straight from the file (the meshes' own are f32):
    // file world → the baked frame the meshes are in.
    {
        let mut decoder = ifc_lite_core::EntityDecoder::with_arc_index(bytes, index.clone());
        let router = ifc_lite_geometry::GeometryRouter::with_units(bytes, &mut decoder);
        for e in &mut model.elements {
            let Ok(entity) = decoder.decode_by_id(e.express_id) else {
                continue;
            };
            if let Ok(m) = router.resolve_scaled_placement(&entity, &mut decoder) {
                let m = DMat4::from_cols_array(&m);
                if m.is_finite() {
                    e.placement = Some(native_to_baked * m);
                }
            }
        }
    }
    // Re-centre what is still far away (a model-level RTC the pipeline did not
    // take off): keep f32 precision near the elements.
    let recentre = recentre_offset(&model);
    if recentre != DVec3::ZERO {
        let shift = DMat4::from_translation(-recentre);
        for e in &mut model.elements {
            for p in &mut e.parts {
                p.transform = shift * p.transform;
            }
            if let Some(pl) = &mut e.placement {
                *pl = shift * *pl;
            }
        }
    }
    model.to_source = native_to_baked.inverse() * DMat4::from_translation(recentre);
    model.source = source.to_string();
    model.schema = header.schema;
    model.warnings.splice(0..0, warnings);
    model.entity_count = result.metadata.entity_count.max(data.entities.len());
    model.timings = Timings {
        read: Duration::ZERO,
        parse,
        geometry,
        assemble: t_assemble.elapsed(),
        wall: t_start.elapsed(),
    };
    Ok(model)
}

/// Far-away models are moved near the origin (in f64), to the nearest 100 m.
fn recentre_offset(model: &BimModel) -> DVec3 {
    let mut sum = DVec3::ZERO;
    let mut n = 0.0;
    for e in &model.elements {
        for p in &e.parts {
            sum += p.transform.w_axis.truncate();
            n += 1.0;
        }
    }
    if n == 0.0 {
        return DVec3::ZERO;
    }
    let centre = sum / n;
    if centre.length() < 1_000.0 {
        DVec3::ZERO
    } else {
        (centre / 100.0).round() * 100.0
    }
}

/// `IFCWALL` → `IfcWall` (the schema's spelling; unknown names as written).
fn pretty_class(name: &str) -> String {
    match ifc_lite_core::IfcType::from_str(name) {
        ifc_lite_core::IfcType::Unknown(_) => name.to_string(),
        t => t.name().to_string(),
    }
}

fn typed_value(
    value: &str,
    kind: &str,
    data_type: Option<&str>,
    length_unit: f64,
) -> PropertyValue {
    let dt = data_type.unwrap_or("").to_ascii_uppercase();
    match kind {
        "boolean" | "logical" if value == "true" || value == "false" => {
            PropertyValue::Bool(value == "true")
        }
        "integer" => value
            .parse::<i64>()
            .map(PropertyValue::Integer)
            .unwrap_or_else(|_| PropertyValue::Text(value.to_string())),
        "real" => match value.parse::<f64>() {
            Ok(v) => measure(v, &dt, length_unit),
            Err(_) => PropertyValue::Text(value.to_string()),
        },
        _ => PropertyValue::Text(value.to_string()),
    }
}

/// A number with its unit in SI, where the IFC type says what it measures.
fn measure(v: f64, data_type: &str, length_unit: f64) -> PropertyValue {
    if data_type.contains("LENGTHMEASURE") {
        PropertyValue::Measure(v * length_unit, "m".into())
    } else if data_type.contains("AREAMEASURE") {
        PropertyValue::Measure(v * length_unit * length_unit, "m2".into())
    } else if data_type.contains("VOLUMEMEASURE") {
        PropertyValue::Measure(v * length_unit.powi(3), "m3".into())
    } else if data_type.contains("PLANEANGLEMEASURE") {
        PropertyValue::Measure(v, "rad".into())
    } else if data_type.contains("MASSMEASURE") {
        PropertyValue::Measure(v, "kg".into())
    } else {
        PropertyValue::Real(v)
    }
}

fn quantity_value(v: f64, kind: &str, length_unit: f64) -> PropertyValue {
    match kind {
        "length" => PropertyValue::Measure(v * length_unit, "m".into()),
        "area" => PropertyValue::Measure(v * length_unit * length_unit, "m2".into()),
        "volume" => PropertyValue::Measure(v * length_unit.powi(3), "m3".into()),
        "weight" => PropertyValue::Measure(v, "kg".into()),
        "time" => PropertyValue::Measure(v, "s".into()),
        "count" if v.fract() == 0.0 => PropertyValue::Integer(v as i64),
        _ => PropertyValue::Real(v),
    }
}

fn row_major(m: &[f64; 16]) -> DMat4 {
    DMat4::from_cols_array(m).transpose()
}

fn to_geometry(mesh: &MeshData) -> Geometry {
    let positions: Vec<[f32; 3]> = mesh
        .positions
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    let mut normals: Vec<[f32; 3]> = mesh
        .normals
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    if normals.len() != positions.len() {
        normals = vec![[0.0, 0.0, 1.0]; positions.len()];
    }
    let n = positions.len() as u32;
    let indices = if mesh.indices.iter().all(|&i| i < n) {
        let mut idx = mesh.indices.clone();
        idx.truncate(idx.len() / 3 * 3);
        idx
    } else {
        Vec::new()
    };
    Geometry {
        positions,
        normals,
        indices,
    }
}

fn assemble(
    data: &DataModel,
    schema: SchemaVersion,
    length_unit: f64,
    meshes: Vec<MeshData>,
    instances: Vec<ifc_lite_processing::InstanceRecord>,
    colour_updates: &HashMap<u32, [f32; 4]>,
) -> BimModel {
    let entities: HashMap<u32, &ifc_lite_processing::data_model::EntityMetadata> =
        data.entities.iter().map(|e| (e.entity_id, e)).collect();

    // Spatial structure.
    let mut spatial = Vec::new();
    let mut spatial_ids = HashSet::new();
    for node in &data.spatial_hierarchy.nodes {
        let meta = entities.get(&node.entity_id);
        spatial_ids.insert(node.entity_id);
        spatial.push(SpatialNode {
            express_id: node.entity_id,
            class: pretty_class(&node.type_name),
            name: node.name.clone(),
            global_id: meta.and_then(|m| m.global_id.clone()),
            parent: (node.parent_id != 0 && node.parent_id != node.entity_id)
                .then_some(node.parent_id),
            elevation: node.elevation,
            parts: Vec::new(),
        });
    }
    let storey_of: HashMap<u32, u32> = data
        .spatial_hierarchy
        .element_to_storey
        .iter()
        .copied()
        .collect();
    let mut container_of: HashMap<u32, u32> = HashMap::new();
    for node in &data.spatial_hierarchy.nodes {
        for &e in &node.element_ids {
            container_of.entry(e).or_insert(node.entity_id);
        }
    }
    let storey_name = |id: u32| -> Option<String> {
        let storey = storey_of.get(&id)?;
        data.spatial_hierarchy
            .nodes
            .iter()
            .find(|n| n.entity_id == *storey)
            .and_then(|n| n.name.clone())
    };

    // Property and quantity sets, by the elements (and types) they define.
    let psets: HashMap<u32, &ifc_lite_processing::data_model::PropertySet> =
        data.property_sets.iter().map(|p| (p.pset_id, p)).collect();
    let qsets: HashMap<u32, &ifc_lite_processing::data_model::QuantitySet> =
        data.quantity_sets.iter().map(|q| (q.qset_id, q)).collect();
    let mut defined_by: HashMap<u32, Vec<u32>> = HashMap::new();
    let mut type_sets: HashMap<u32, Vec<u32>> = HashMap::new();
    let mut type_of: HashMap<u32, u32> = HashMap::new();
    for r in &data.relationships {
        match r.rel_type.to_ascii_uppercase().as_str() {
            "IFCRELDEFINESBYPROPERTIES" => defined_by
                .entry(r.related_id)
                .or_default()
                .push(r.relating_id),
            "TYPEHASPROPERTYSETS" => type_sets.entry(r.related_id).or_default().push(r.relating_id),
            "IFCRELDEFINESBYTYPE" => {
                type_of.insert(r.related_id, r.relating_id);
            }
            _ => {}
        }
    }
    let mut material_of: HashMap<u32, String> = HashMap::new();
    for m in &data.materials {
        if m.material_name_present && !m.material_name.is_empty() {
            material_of
                .entry(m.element_id)
                .and_modify(|s| {
                    if !s.split(" / ").any(|x| x == m.material_name) {
                        s.push_str(" / ");
                        s.push_str(&m.material_name);
                    }
                })
                .or_insert_with(|| m.material_name.clone());
        }
    }
    let properties_of = |id: u32| -> BTreeMap<String, PropertyValue> {
        let mut out = BTreeMap::new();
        // Type sets first, so the occurrence's own values win.
        let mut sets: Vec<u32> = type_of
            .get(&id)
            .and_then(|t| type_sets.get(t))
            .cloned()
            .unwrap_or_default();
        sets.extend(defined_by.get(&id).into_iter().flatten().copied());
        for set in sets {
            if let Some(p) = psets.get(&set) {
                for prop in &p.properties {
                    out.insert(
                        format!("{}.{}", p.pset_name, prop.property_name),
                        typed_value(
                            &prop.property_value,
                            &prop.property_type,
                            prop.data_type.as_deref(),
                            length_unit,
                        ),
                    );
                }
            }
            if let Some(q) = qsets.get(&set) {
                for quantity in &q.quantities {
                    out.insert(
                        format!("{}.{}", q.qset_name, quantity.quantity_name),
                        quantity_value(quantity.quantity_value, &quantity.quantity_type, length_unit),
                    );
                }
            }
        }
        out
    };

    // Geometry: one shared geometry per mesh; instances reuse their template's.
    let mut geometries = Vec::new();
    let mut parts_of: HashMap<u32, Vec<Part>> = HashMap::new();
    let mut placement_of: HashMap<u32, DMat4> = HashMap::new();
    let mut layer_of: HashMap<u32, String> = HashMap::new();
    let mut template_parts: HashMap<u32, Vec<(usize, DMat4)>> = HashMap::new();
    // Converting the vertex data is the bulk of the work: in parallel.
    let converted: Vec<Option<Geometry>> = {
        use rayon::prelude::*;
        meshes
            .par_iter()
            .map(|m| (m.geometry_class == 0).then(|| to_geometry(m)))
            .collect()
    };
    for (mesh, geometry) in meshes.iter().zip(converted) {
        // Type-library shapes that no occurrence places are not products.
        let Some(geometry) = geometry.filter(|g| !g.indices.is_empty()) else {
            continue;
        };
        let index = geometries.len();
        geometries.push(geometry);
        let origin = DVec3::from_array(mesh.origin);
        let transform = DMat4::from_translation(origin);
        let colour = colour_updates
            .get(&mesh.express_id)
            .copied()
            .unwrap_or(mesh.color);
        parts_of.entry(mesh.express_id).or_default().push(Part {
            geometry: index,
            transform,
            colour,
            style: mesh.material_name.clone(),
        });
        template_parts
            .entry(mesh.express_id)
            .or_default()
            .push((index, transform));
        if let Some(l2w) = &mesh.local_to_world {
            placement_of.entry(mesh.express_id).or_insert_with(|| row_major(l2w));
        }
        if let Some(layer) = &mesh.presentation_layer {
            layer_of.entry(mesh.express_id).or_insert_with(|| layer.clone());
        }
    }
    for inst in &instances {
        let rel = DMat4::from_cols_array(&inst.transform.map(|v| v as f64)).transpose();
        let Some(template) = template_parts.get(&inst.template_express_id) else {
            continue;
        };
        let parts: Vec<Part> = template
            .iter()
            .map(|(geometry, t)| Part {
                geometry: *geometry,
                transform: rel * *t,
                colour: inst.color,
                style: None,
            })
            .collect();
        if let Some(tp) = placement_of.get(&inst.template_express_id).copied() {
            placement_of.entry(inst.express_id).or_insert(rel * tp);
        }
        if let Some(layer) = &inst.presentation_layer {
            layer_of.entry(inst.express_id).or_insert_with(|| layer.clone());
        }
        parts_of.entry(inst.express_id).or_default().extend(parts);
    }

    for node in &mut spatial {
        node.parts = parts_of.remove(&node.express_id).unwrap_or_default();
    }
    // Aggregates (a roof of slabs, a stair of flights) are drawn by their parts.
    let aggregates: HashSet<u32> = data
        .relationships
        .iter()
        .filter(|r| r.rel_type.eq_ignore_ascii_case("IFCRELAGGREGATES"))
        .map(|r| r.relating_id)
        .collect();

    // Products: every element entity that is an IfcProduct and not spatial.
    let mut elements = Vec::new();
    let mut skipped = Vec::new();
    for e in &data.entities {
        let class = pretty_class(&e.type_name);
        let is_product = schema.is_subtype_of(&e.type_name, "IfcProduct");
        if !is_product || spatial_ids.contains(&e.entity_id) {
            continue;
        }
        if schema.is_subtype_of(&e.type_name, "IfcOpeningElement")
            || schema.is_subtype_of(&e.type_name, "IfcAnnotation")
            || schema.is_subtype_of(&e.type_name, "IfcGrid")
            || schema.is_subtype_of(&e.type_name, "IfcPort")
        {
            continue;
        }
        let parts = parts_of.remove(&e.entity_id).unwrap_or_default();
        let Some(global_id) = e.global_id.clone().filter(|g| !g.is_empty()) else {
            skipped.push(Skipped {
                global_id: None,
                class,
                express_id: e.entity_id,
                reason: "it has no GlobalId".into(),
            });
            continue;
        };
        let virtual_element = schema.is_subtype_of(&e.type_name, "IfcVirtualElement");
        if e.has_geometry && parts.is_empty() && !aggregates.contains(&e.entity_id) && !virtual_element {
            skipped.push(Skipped {
                global_id: Some(global_id.clone()),
                class: class.clone(),
                express_id: e.entity_id,
                reason: "its representation could not be meshed (broken or unsupported geometry)"
                    .into(),
            });
        }
        let bim = BimElement {
            global_id,
            class,
            predefined_type: e.predefined_type.clone().filter(|p| !p.is_empty()),
            name: e.name.clone().filter(|s| !s.is_empty()),
            tag: e.tag.clone().filter(|s| !s.is_empty()),
            object_type: e.object_type.clone().filter(|s| !s.is_empty()),
            storey: storey_name(e.entity_id),
            layer: layer_of.get(&e.entity_id).cloned(),
            material: material_of.get(&e.entity_id).cloned(),
            properties: properties_of(e.entity_id),
        };
        elements.push(Element {
            express_id: e.entity_id,
            bim,
            container: container_of.get(&e.entity_id).copied(),
            parts,
            placement: placement_of.get(&e.entity_id).copied(),
        });
    }
    BimModel {
        source: String::new(),
        schema: String::new(),
        length_unit,
        entity_count: data.entities.len(),
        spatial,
        elements,
        geometries,
        to_source: DMat4::IDENTITY,
        skipped,
        warnings: Vec::new(),
        timings: Timings::default(),
    }
}
