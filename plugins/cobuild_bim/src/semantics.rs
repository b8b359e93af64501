//! The semantics an import keeps, read straight from the file with
//! ifc-lite-core's scanner and decoder: the products' and spatial elements'
//! identity, their property sets and quantities (own and from their type), their
//! materials, containment and aggregation. Only those records are decoded — not
//! every point and direction of the file, as a full data model would — so a 50 MB
//! model's semantics cost a fraction of its meshing.
//!
//! The result is ifc-lite-processing's `DataModel` shape (the fields the import
//! reads), so the rest of the import does not care where it came from.

use std::collections::{HashMap, HashSet};
use std::sync::Arc;

use ifc_lite_core::{AttributeValue, DecodedEntity, EntityDecoder, EntityIndex, EntityScanner, SchemaVersion};
use ifc_lite_processing::data_model::{
    DataModel, EntityMetadata, MaterialAssociation, Property, PropertySet, Quantity, QuantitySet,
    Relationship, SpatialHierarchyData, SpatialNode,
};
use rayon::prelude::*;

#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Product,
    Spatial,
    TypeObject,
    PropertySet,
    ElementQuantity,
    DefinesByProperties,
    DefinesByType,
    Aggregates,
    Contained,
    AssociatesMaterial,
    Other,
}

fn kind_of(schema: SchemaVersion, t: &str) -> Kind {
    let is = |p: &str| schema.is_subtype_of(t, p);
    match t.to_ascii_uppercase().as_str() {
        "IFCPROPERTYSET" => Kind::PropertySet,
        "IFCELEMENTQUANTITY" => Kind::ElementQuantity,
        "IFCRELDEFINESBYPROPERTIES" => Kind::DefinesByProperties,
        "IFCRELDEFINESBYTYPE" => Kind::DefinesByType,
        "IFCRELAGGREGATES" => Kind::Aggregates,
        "IFCRELCONTAINEDINSPATIALSTRUCTURE" => Kind::Contained,
        "IFCRELASSOCIATESMATERIAL" => Kind::AssociatesMaterial,
        "IFCPROJECT" => Kind::Spatial,
        _ if is("IfcSpatialElement") || is("IfcSpatialStructureElement") => Kind::Spatial,
        _ if is("IfcProduct") => Kind::Product,
        _ if is("IfcTypeObject") => Kind::TypeObject,
        _ => Kind::Other,
    }
}

/// Attribute positions by name, per entity type.
struct Slots {
    global_id: Option<usize>,
    name: Option<usize>,
    object_type: Option<usize>,
    tag: Option<usize>,
    predefined_type: Option<usize>,
    elevation: Option<usize>,
    has_property_sets: Option<usize>,
}

fn slots(schema: SchemaVersion, t: &str) -> Slots {
    let names = schema.attribute_names(t).unwrap_or(&[]);
    let at = |n: &str| names.iter().position(|x| x.eq_ignore_ascii_case(n));
    Slots {
        global_id: at("GlobalId"),
        name: at("Name"),
        object_type: at("ObjectType").or_else(|| at("ElementType")),
        tag: at("Tag"),
        predefined_type: at("PredefinedType"),
        elevation: at("Elevation"),
        has_property_sets: at("HasPropertySets"),
    }
}

/// A string attribute, decoded; an empty one is none.
pub(crate) fn text(e: &DecodedEntity, i: Option<usize>) -> Option<String> {
    let v = e.get(i?)?;
    v.as_string()
        .map(|s| ifc_lite_core::decode_ifc_string(s).into_owned())
        .filter(|s| !s.is_empty())
}

/// The entities an attribute references: a list's, or the one.
pub(crate) fn refs(e: &DecodedEntity, i: usize) -> Vec<u32> {
    match e.get(i) {
        Some(AttributeValue::List(items)) => items.iter().filter_map(|v| v.as_entity_ref()).collect(),
        Some(v) => v.as_entity_ref().into_iter().collect(),
        None => Vec::new(),
    }
}

/// A property's nominal value as (text, kind, IFC type), the way the import
/// types it: kinds "boolean", "logical", "integer", "real", "string", "null".
fn value_of(v: Option<&AttributeValue>) -> (String, String, Option<String>) {
    let Some(v) = v else {
        return (String::new(), "null".into(), None);
    };
    if let AttributeValue::Typed { name, value } = v {
        let ty = name.to_ascii_uppercase();
        if ty.contains("BOOLEAN") || ty.contains("LOGICAL") {
            let e = value.as_enum().unwrap_or("").trim_matches('.').to_ascii_uppercase();
            let s = match e.as_str() {
                "T" | "TRUE" => "true",
                "F" | "FALSE" => "false",
                _ => "",
            };
            return (s.into(), "boolean".into(), Some(ty));
        }
        if let Some(n) = value.as_float() {
            let kind = if ty == "IFCINTEGER" || ty == "IFCCOUNTMEASURE" {
                "integer"
            } else {
                "real"
            };
            let text = if kind == "integer" {
                format!("{}", n as i64)
            } else {
                format!("{n}")
            };
            return (text, kind.into(), Some(ty));
        }
        if let Some(s) = value.as_string() {
            return (ifc_lite_core::decode_ifc_string(s).into_owned(), "string".into(), Some(ty));
        }
        if let Some(e) = value.as_enum() {
            return (e.trim_matches('.').to_string(), "string".into(), Some(ty));
        }
        return (String::new(), "null".into(), Some(ty));
    }
    match v {
        AttributeValue::Integer(i) => (i.to_string(), "integer".into(), None),
        AttributeValue::Float(f) => (format!("{f}"), "real".into(), None),
        AttributeValue::String(s) => (ifc_lite_core::decode_ifc_string(s).into_owned(), "string".into(), None),
        AttributeValue::Enum(e) => match e.trim_matches('.') {
            "T" => ("true".into(), "boolean".into(), None),
            "F" => ("false".into(), "boolean".into(), None),
            other => (other.to_string(), "string".into(), None),
        },
        _ => (String::new(), "null".into(), None),
    }
}

fn property(d: &mut EntityDecoder, id: u32) -> Option<Property> {
    let p = d.decode_by_id(id).ok()?;
    let name = text(&p, Some(0))?;
    let t = p.ifc_type.name().to_ascii_uppercase();
    let (property_value, property_type, data_type) = match t.as_str() {
        "IFCPROPERTYSINGLEVALUE" => value_of(p.get(2)),
        "IFCPROPERTYENUMERATEDVALUE" => {
            let items: Vec<String> = p
                .get_list(2)
                .unwrap_or(&[])
                .iter()
                .map(|v| value_of(Some(v)).0)
                .collect();
            (items.join(", "), "string".into(), None)
        }
        _ => return None,
    };
    Some(Property {
        property_name: name,
        property_value,
        property_type,
        data_type,
        data_type_mixed: false,
        values: None,
    })
}

fn quantity(d: &mut EntityDecoder, id: u32) -> Option<Quantity> {
    let q = d.decode_by_id(id).ok()?;
    let t = q.ifc_type.name().to_ascii_uppercase();
    let kind = t.strip_prefix("IFCQUANTITY")?.to_ascii_lowercase();
    Some(Quantity {
        quantity_name: text(&q, Some(0))?,
        quantity_value: q.get(3)?.as_float()?,
        quantity_type: kind,
    })
}

/// The names of the materials a material definition stands for.
fn material_names(d: &mut EntityDecoder, id: u32, depth: u32, out: &mut Vec<String>) {
    if depth > 4 {
        return;
    }
    let Ok(m) = d.decode_by_id(id) else { return };
    let t = m.ifc_type.name().to_ascii_uppercase();
    // Where each kind of definition lists what it is made of.
    let list = match t.as_str() {
        "IFCMATERIAL" => {
            if let Some(n) = text(&m, Some(0)) {
                out.push(n);
            }
            return;
        }
        "IFCMATERIALLAYERSETUSAGE"
        | "IFCMATERIALPROFILESETUSAGE"
        | "IFCMATERIALLAYERSET"
        | "IFCMATERIALLIST"
        | "IFCMATERIALLAYER" => refs(&m, 0),
        "IFCMATERIALCONSTITUENTSET"
        | "IFCMATERIALPROFILESET"
        | "IFCMATERIALCONSTITUENT"
        | "IFCMATERIALPROFILE" => refs(&m, 2),
        _ => return,
    };
    for r in list {
        material_names(d, r, depth + 1, out);
    }
}

/// Decodes each set of `list` (property sets, element quantities) and the
/// members it lists, in parallel: each worker a chunk, with its own decoder.
fn each_set<T: Send>(
    bytes: &[u8],
    index: &Arc<EntityIndex>,
    list: &[(u32, &str, usize, usize)],
    make: impl Fn(&mut EntityDecoder, u32, &DecodedEntity) -> Option<T> + Sync,
) -> Vec<T> {
    list.par_chunks(128)
        .flat_map_iter(|chunk| {
            let mut d = EntityDecoder::with_arc_index(bytes, index.clone());
            chunk
                .iter()
                .filter_map(|&(id, _, s, e)| {
                    let set = d.decode_at(s, e).ok()?;
                    make(&mut d, id, &set)
                })
                .collect::<Vec<_>>()
        })
        .collect()
}

/// Reads the semantics the import keeps (see the module docs).
pub(crate) fn read(bytes: &[u8], index: Arc<EntityIndex>, schema: SchemaVersion) -> DataModel {
    // One pass over the records: what each is, where it is.
    let mut kinds: HashMap<&str, Kind> = HashMap::new();
    let mut jobs: HashMap<u8, Vec<(u32, &str, usize, usize)>> = HashMap::new();
    let mut scanner = EntityScanner::new(bytes);
    while let Some((id, t, start, end)) = scanner.next_entity() {
        let k = *kinds.entry(t).or_insert_with(|| kind_of(schema, t));
        if k != Kind::Other {
            jobs.entry(k as u8).or_default().push((id, t, start, end));
        }
    }
    let take = |k: Kind| jobs.get(&(k as u8)).cloned().unwrap_or_default();
    let mut slot_memo: HashMap<String, Slots> = HashMap::new();

    // Decodes a bucket in parallel, each worker with its own decoder.
    let decode = |list: &[(u32, &str, usize, usize)]| -> Vec<(u32, String, DecodedEntity)> {
        list.par_chunks(256)
            .flat_map_iter(|chunk| {
                let mut d = EntityDecoder::with_arc_index(bytes, index.clone());
                chunk
                    .iter()
                    .filter_map(|&(id, t, s, e)| d.decode_at(s, e).ok().map(|x| (id, t.to_string(), x)))
                    .collect::<Vec<_>>()
            })
            .collect()
    };

    // Identity of products and spatial elements.
    let mut entities = Vec::new();
    let mut spatial_rows = Vec::new();
    for (kind, list) in [(Kind::Product, take(Kind::Product)), (Kind::Spatial, take(Kind::Spatial))] {
        for (id, t, e) in decode(&list) {
            let s = slot_memo.entry(t.clone()).or_insert_with(|| slots(schema, &t));
            let meta = EntityMetadata {
                entity_id: id,
                type_name: t.clone(),
                global_id: text(&e, s.global_id),
                name: text(&e, s.name),
                description: None,
                object_type: text(&e, s.object_type),
                tag: text(&e, s.tag),
                predefined_type: s
                    .predefined_type
                    .and_then(|i| e.get(i))
                    .and_then(|v| v.as_enum())
                    .map(|v| v.trim_matches('.').to_string())
                    .filter(|v| !v.is_empty()),
                has_geometry: ifc_lite_core::has_geometry_by_name(&t),
            };
            if kind == Kind::Spatial {
                let elevation = s.elevation.and_then(|i| e.get(i)).and_then(|v| v.as_float());
                spatial_rows.push((id, t.clone(), meta.name.clone(), elevation));
            }
            entities.push(meta);
        }
    }

    // Relationships.
    let mut relationships = Vec::new();
    let mut parent_of: HashMap<u32, u32> = HashMap::new();
    let mut contained_in: HashMap<u32, u32> = HashMap::new();
    let mut material_rels = Vec::new();
    let rel = |rel_type: &str, rel_id, relating, related| Relationship {
        rel_type: rel_type.into(),
        rel_id,
        relating_id: relating,
        related_id: related,
    };
    for (kind, name, relating_at, related_at) in [
        (Kind::DefinesByProperties, "IFCRELDEFINESBYPROPERTIES", 5, 4),
        (Kind::DefinesByType, "IFCRELDEFINESBYTYPE", 5, 4),
        (Kind::Aggregates, "IFCRELAGGREGATES", 4, 5),
        (Kind::Contained, "IFCRELCONTAINEDINSPATIALSTRUCTURE", 5, 4),
        (Kind::AssociatesMaterial, "IFCRELASSOCIATESMATERIAL", 5, 4),
    ] {
        for (rid, _, e) in decode(&take(kind)) {
            let relating = refs(&e, relating_at);
            let Some(&relating) = relating.first() else { continue };
            for related in refs(&e, related_at) {
                match kind {
                    Kind::Aggregates => {
                        parent_of.insert(related, relating);
                    }
                    Kind::Contained => {
                        contained_in.insert(related, relating);
                    }
                    Kind::AssociatesMaterial => material_rels.push((related, rid, relating)),
                    _ => {}
                }
                relationships.push(rel(name, rid, relating, related));
            }
        }
    }
    // Property sets of types.
    for (tid, t, e) in decode(&take(Kind::TypeObject)) {
        let s = slot_memo.entry(t.clone()).or_insert_with(|| slots(schema, &t));
        if let Some(i) = s.has_property_sets {
            for set in refs(&e, i) {
                relationships.push(rel("TYPEHASPROPERTYSETS", 0, set, tid));
            }
        }
    }

    // Property sets and quantities, in parallel.
    let psets = each_set(bytes, &index, &take(Kind::PropertySet), |d, id, p| {
        Some(PropertySet {
            pset_id: id,
            pset_name: text(p, Some(2)).unwrap_or_default(),
            properties: refs(p, 4).into_iter().filter_map(|r| property(d, r)).collect(),
        })
    });
    let qsets = each_set(bytes, &index, &take(Kind::ElementQuantity), |d, id, q| {
        Some(QuantitySet {
            qset_id: id,
            qset_name: text(q, Some(2)).unwrap_or_default(),
            method_of_measurement: text(q, Some(4)),
            quantities: refs(q, 5).into_iter().filter_map(|r| quantity(d, r)).collect(),
        })
    });

    // Materials (a definition is usually shared by many elements: resolve once).
    let mut d = EntityDecoder::with_arc_index(bytes, index.clone());
    let mut names_of: HashMap<u32, Vec<String>> = HashMap::new();
    let mut materials = Vec::new();
    for (element, rid, def) in material_rels {
        let names = names_of.entry(def).or_insert_with(|| {
            let mut v = Vec::new();
            material_names(&mut d, def, 0, &mut v);
            v
        });
        for (i, n) in names.iter().enumerate() {
            materials.push(MaterialAssociation {
                element_id: element,
                association_id: rid,
                definition_id: def,
                member_count: names.len() as u32,
                kind: String::new(),
                set_name: None,
                layer_index: i as u32,
                material_name: n.clone(),
                material_name_present: true,
                material_id: None,
                member_name: None,
                material_category: None,
                fraction: None,
                thickness: None,
                is_ventilated: None,
                category: None,
            });
        }
    }

    // The spatial tree: nodes, their parents, what each contains, and for every
    // element its storey (through its container and aggregates).
    let spatial_ids: HashSet<u32> = spatial_rows.iter().map(|r| r.0).collect();
    let class_of: HashMap<u32, String> = spatial_rows.iter().map(|r| (r.0, r.1.clone())).collect();
    let mut elements_of: HashMap<u32, Vec<u32>> = HashMap::new();
    for (&element, &container) in &contained_in {
        elements_of.entry(container).or_default().push(element);
    }
    let project_id = spatial_rows
        .iter()
        .find(|r| r.1.eq_ignore_ascii_case("IFCPROJECT"))
        .map_or(0, |r| r.0);
    let nodes = spatial_rows
        .iter()
        .map(|(id, t, name, elevation)| SpatialNode {
            entity_id: *id,
            parent_id: parent_of
                .get(id)
                .or_else(|| contained_in.get(id))
                .copied()
                .filter(|p| spatial_ids.contains(p))
                .unwrap_or(0),
            level: 0,
            path: String::new(),
            type_name: t.clone(),
            name: name.clone(),
            elevation: *elevation,
            children_ids: Vec::new(),
            element_ids: elements_of.get(id).cloned().unwrap_or_default(),
        })
        .collect();
    let storey_of = |mut at: u32| -> Option<u32> {
        for _ in 0..32 {
            if class_of
                .get(&at)
                .is_some_and(|c| c.eq_ignore_ascii_case("IFCBUILDINGSTOREY"))
            {
                return Some(at);
            }
            at = *contained_in.get(&at).or_else(|| parent_of.get(&at))?;
        }
        None
    };
    let element_to_storey = entities
        .iter()
        .filter(|e| !spatial_ids.contains(&e.entity_id))
        .filter_map(|e| storey_of(e.entity_id).map(|s| (e.entity_id, s)))
        .collect();

    DataModel {
        entities,
        property_sets: psets,
        quantity_sets: qsets,
        relationships,
        classifications: Vec::new(),
        materials,
        documents: Vec::new(),
        spatial_hierarchy: SpatialHierarchyData {
            nodes,
            project_id,
            element_to_storey,
            element_to_building: Vec::new(),
            element_to_site: Vec::new(),
            element_to_space: Vec::new(),
        },
        refused: None,
    }
}
