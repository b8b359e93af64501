//! glTF with metadata: nodes of a glTF scene loaded through `bevy_gltf` become
//! [`BimElement`]s, from their names and `extras`.
//!
//! Exporters differ in what they write, so [`element_from_node`] accepts the
//! common spellings: IfcConvert names each node with the element's GlobalId
//! (`use-element-guids`) and writes no extras; Rhino and other exporters put the
//! data in `extras` as JSON — `GlobalId` / `globalId` / `guid` / `ifc_guid`,
//! `IfcClass` / `class` / `type` / `ifcType`, `Tag` / `tag`, `Name`,
//! `PredefinedType`, `ObjectType`, and property sets either nested
//! (`{"Pset_WallCommon": {"IsExternal": true}}` under `properties` / `psets`) or
//! flat (`"Pset_WallCommon.IsExternal": true`). Where the same model was also
//! imported from IFC, [`BimSemantics`] fills in what the glTF lacks by GlobalId.

use std::collections::{BTreeMap, HashMap};

use bevy::gltf::GltfExtras;
use bevy::prelude::*;
use serde_json::Value;

use crate::{BimElement, PropertyValue};

/// GlobalId → what the IFC model says about it, for glTF nodes without extras.
#[derive(Resource, Default, Debug, Clone)]
pub struct BimSemantics(pub HashMap<String, BimElement>);

impl BimSemantics {
    pub fn from_model(model: &crate::BimModel) -> Self {
        BimSemantics(
            model
                .elements
                .iter()
                .map(|e| (e.bim.global_id.clone(), e.bim.clone()))
                .collect(),
        )
    }
}

/// Adds `BimElement`s to glTF scene nodes as they spawn.
#[derive(Default)]
pub struct GltfBimPlugin;

impl Plugin for GltfBimPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<BimSemantics>().add_systems(
            PostUpdate,
            tag_gltf_nodes.before(crate::BimSystems::Index),
        );
    }
}

/// True for a 22-character IFC GlobalId (its base-64 alphabet, first digit 0–3).
pub fn is_global_id(s: &str) -> bool {
    s.len() == 22
        && s.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'$')
        && matches!(s.as_bytes()[0], b'0'..=b'3')
}

fn json_value(v: &Value) -> Option<PropertyValue> {
    Some(match v {
        Value::Bool(b) => PropertyValue::Bool(*b),
        Value::Number(n) => match n.as_i64() {
            Some(i) => PropertyValue::Integer(i),
            None => PropertyValue::Real(n.as_f64()?),
        },
        Value::String(s) => PropertyValue::Text(s.clone()),
        Value::Null => return None,
        other => PropertyValue::Text(other.to_string()),
    })
}

fn first_str(obj: &serde_json::Map<String, Value>, keys: &[&str]) -> Option<String> {
    keys.iter()
        .find_map(|k| obj.get(*k))
        .and_then(|v| match v {
            Value::String(s) => Some(s.trim().to_string()),
            Value::Number(n) => Some(n.to_string()),
            _ => None,
        })
        .filter(|s| !s.is_empty())
}

const ID_KEYS: [&str; 6] = ["GlobalId", "globalId", "global_id", "guid", "GUID", "ifc_guid"];
const CLASS_KEYS: [&str; 6] = ["IfcClass", "ifcClass", "class", "ifcType", "IfcType", "type"];
const TAG_KEYS: [&str; 2] = ["Tag", "tag"];
const NAME_KEYS: [&str; 2] = ["Name", "name"];
const KNOWN: [&str; 22] = [
    "GlobalId", "globalId", "global_id", "guid", "GUID", "ifc_guid", "IfcClass", "ifcClass",
    "class", "ifcType", "IfcType", "type", "Tag", "tag", "Name", "name", "PredefinedType",
    "predefinedType", "ObjectType", "objectType", "properties", "psets",
];

/// The element a glTF node stands for, if any: from its extras (JSON), else from
/// a name that is a GlobalId, completed from `semantics`.
pub fn element_from_node(
    name: &str,
    extras: Option<&str>,
    semantics: &BimSemantics,
) -> Option<BimElement> {
    let obj = extras
        .and_then(|e| serde_json::from_str::<Value>(e).ok())
        .and_then(|v| match v {
            Value::Object(o) => Some(o),
            _ => None,
        })
        .unwrap_or_default();
    let global_id = first_str(&obj, &ID_KEYS)
        .or_else(|| is_global_id(name.trim()).then(|| name.trim().to_string()))?;
    let mut e = semantics
        .0
        .get(&global_id)
        .cloned()
        .unwrap_or_else(|| BimElement {
            global_id: global_id.clone(),
            class: "IfcProduct".into(),
            ..default()
        });
    if let Some(c) = first_str(&obj, &CLASS_KEYS) {
        e.class = c;
    }
    if let Some(t) = first_str(&obj, &TAG_KEYS) {
        e.tag = Some(t);
    }
    if let Some(n) = first_str(&obj, &NAME_KEYS) {
        e.name = Some(n);
    } else if e.name.is_none() && name.trim() != global_id {
        e.name = Some(name.trim().to_string());
    }
    if let Some(p) = first_str(&obj, &["PredefinedType", "predefinedType"]) {
        e.predefined_type = Some(p);
    }
    if let Some(o) = first_str(&obj, &["ObjectType", "objectType"]) {
        e.object_type = Some(o);
    }
    let mut props = BTreeMap::new();
    for key in ["properties", "psets"] {
        if let Some(Value::Object(sets)) = obj.get(key) {
            for (set, v) in sets {
                match v {
                    Value::Object(values) => {
                        for (k, v) in values {
                            if let Some(v) = json_value(v) {
                                props.insert(format!("{set}.{k}"), v);
                            }
                        }
                    }
                    other => {
                        if let Some(v) = json_value(other) {
                            props.insert(set.clone(), v);
                        }
                    }
                }
            }
        }
    }
    for (k, v) in &obj {
        if k.contains('.')
            && !KNOWN.contains(&k.as_str())
            && let Some(v) = json_value(v)
        {
            props.insert(k.clone(), v);
        }
    }
    e.properties.extend(props);
    Some(e)
}

fn tag_gltf_nodes(
    mut commands: Commands,
    nodes: Query<
        (Entity, &Name, Option<&GltfExtras>),
        (Without<BimElement>, Or<(Added<Name>, Added<GltfExtras>)>),
    >,
    semantics: Res<BimSemantics>,
) {
    for (entity, name, extras) in &nodes {
        if let Some(e) = element_from_node(name.as_str(), extras.map(|x| x.value.as_str()), &semantics)
        {
            commands.entity(entity).insert(e);
        }
    }
}
