//! # cobuild_bim — BIM models in the ECS, with their semantics
//!
//! Imports IFC (IFC2X3, IFC4; STEP) and glTF-with-metadata models into a Bevy
//! world. Every product becomes an entity with a [`BimElement`] (GlobalId, IFC
//! class, predefined type, Name, Tag, ObjectType, storey, layer, material, and its
//! property sets and quantities as typed values), arranged in the spatial tree
//! (project → site → building → storey → element) as parents and children, with
//! `Mesh3d` + material. [`BimIndex`] finds the entity for a GlobalId or a Tag (the
//! ID people say, "501") and back.
//!
//! - Loading: send [`LoadBim`] (or spawn [`BimLoading::start`]); the file is read,
//!   parsed and meshed on a worker thread, [`BimLoading`] carries its
//!   [`Progress`], the entities are spawned a chunk per frame, and [`BimLoaded`]
//!   or [`BimLoadFailed`] says how it ended. A 50 MB file does not stall frames.
//! - Without Bevy: [`import::import_ifc`] gives the plain [`BimModel`] (what
//!   `cobuild bim inspect` prints), [`site::site_from_elements`] the task model,
//!   [`generate`] writes drywall-lab sites as IFC4, and [`progress`] writes the
//!   work done back into a model as IFC4 tasks (and reads it again).
//! - glTF: [`gltf::GltfBimPlugin`] turns nodes of a glTF scene (their names and
//!   `GltfExtras`, as IfcConvert and Rhino exporters write them) into the same
//!   `BimElement`s.
//!
//! Frames: the model keeps IFC's Z-up site frame (metres) under its root entity,
//! which turns it into Bevy's Y-up (a rotation of −90° about X).

use std::collections::{BTreeMap, HashMap};

use bevy::prelude::*;

pub mod bcf;
pub mod ceiling;
pub mod generate;
pub mod gltf;
pub mod import;
pub mod infer;
pub mod progress;
pub mod site;
mod semantics;
pub mod step;
mod spawn;

pub use import::{BimModel, ImportError, Phase, Progress, Skipped};
pub use spawn::{BimLoadFailed, BimLoaded, BimLoading, BimModelInfo, BimPlacement, BimSpatial, LoadBim};

/// A property or quantity value, typed as in IFC.
#[derive(Clone, Debug, PartialEq, Reflect)]
pub enum PropertyValue {
    Text(String),
    Integer(i64),
    Real(f64),
    Bool(bool),
    /// A measure with its SI unit name, e.g. `(1.2192, "m")`.
    Measure(f64, String),
}

impl std::fmt::Display for PropertyValue {
    /// As a person reads it: "EI 30", "12.5 mm"… (a measure with its unit).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PropertyValue::Text(t) => f.write_str(t.trim()),
            PropertyValue::Integer(i) => write!(f, "{i}"),
            PropertyValue::Real(r) => write!(f, "{r}"),
            PropertyValue::Bool(b) => write!(f, "{b}"),
            PropertyValue::Measure(x, unit) => write!(f, "{x} {unit}"),
        }
    }
}

/// The identity and semantic data of one building element.
#[derive(Component, Clone, Debug, Default, PartialEq, Reflect)]
#[reflect(Component)]
pub struct BimElement {
    /// IFC GlobalId (22 characters, base64), or another exporter's stable ID.
    pub global_id: String,
    /// IFC class, e.g. `IfcMember`.
    pub class: String,
    pub predefined_type: Option<String>,
    pub name: Option<String>,
    /// The ID people use for it (IFC `Tag`), e.g. `"602"`.
    pub tag: Option<String>,
    pub object_type: Option<String>,
    pub storey: Option<String>,
    pub layer: Option<String>,
    pub material: Option<String>,
    /// `"Pset_Name.Property"` → value.
    pub properties: BTreeMap<String, PropertyValue>,
}

impl BimElement {
    /// The ID to show and to say: the tag where there is one, else the GlobalId.
    pub fn element_id(&self) -> &str {
        self.tag.as_deref().unwrap_or(&self.global_id)
    }

    pub fn property(&self, pset: &str, name: &str) -> Option<&PropertyValue> {
        self.properties.get(&format!("{pset}.{name}"))
    }
}

/// GlobalId / Tag → entity, and back.
#[derive(Resource, Default, Debug)]
pub struct BimIndex {
    by_global_id: HashMap<String, Entity>,
    by_tag: HashMap<String, Entity>,
    by_entity: HashMap<Entity, (String, Option<String>)>,
}

impl BimIndex {
    pub fn by_global_id(&self, id: &str) -> Option<Entity> {
        self.by_global_id.get(id).copied()
    }

    pub fn by_tag(&self, tag: &str) -> Option<Entity> {
        self.by_tag.get(tag).copied()
    }

    /// A GlobalId or a Tag.
    pub fn find(&self, id: &str) -> Option<Entity> {
        self.by_global_id(id).or_else(|| self.by_tag(id))
    }

    /// The GlobalId and Tag of an entity.
    pub fn ids_of(&self, entity: Entity) -> Option<(&str, Option<&str>)> {
        self.by_entity
            .get(&entity)
            .map(|(g, t)| (g.as_str(), t.as_deref()))
    }

    pub fn len(&self) -> usize {
        self.by_entity.len()
    }

    pub fn is_empty(&self) -> bool {
        self.by_entity.is_empty()
    }

    fn insert(&mut self, entity: Entity, e: &BimElement) {
        self.remove(entity);
        self.by_global_id.insert(e.global_id.clone(), entity);
        if let Some(t) = &e.tag {
            self.by_tag.insert(t.clone(), entity);
        }
        self.by_entity
            .insert(entity, (e.global_id.clone(), e.tag.clone()));
    }

    fn remove(&mut self, entity: Entity) {
        if let Some((g, t)) = self.by_entity.remove(&entity) {
            if self.by_global_id.get(&g) == Some(&entity) {
                self.by_global_id.remove(&g);
            }
            if let Some(t) = t
                && self.by_tag.get(&t) == Some(&entity)
            {
                self.by_tag.remove(&t);
            }
        }
    }
}

/// Settings of the BIM plugin. (Which elements are targets and destinations,
/// and so pointable, is the site mapping's business: [`site::SiteMapping`].)
#[derive(Clone, Debug, Resource)]
pub struct BimSettings {
    /// Elements spawned per frame when a model arrives (keeps frames short).
    pub spawn_per_frame: usize,
}

impl Default for BimSettings {
    fn default() -> Self {
        BimSettings {
            spawn_per_frame: 2_000,
        }
    }
}

/// Ordering points other plugins can use.
#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub enum BimSystems {
    /// Starts loads, polls the worker threads, spawns imported entities (Update).
    Load,
    /// Keeps [`BimIndex`] in step with the `BimElement`s in the world (PostUpdate).
    Index,
}

/// Adds the BIM component types, the index and its upkeep.
#[derive(Default)]
pub struct BimPlugin {
    pub settings: BimSettings,
}

impl Plugin for BimPlugin {
    fn build(&self, app: &mut App) {
        app.register_type::<BimElement>()
            .insert_resource(self.settings.clone())
            .init_resource::<BimIndex>()
            .add_systems(PostUpdate, update_index.in_set(BimSystems::Index));
        spawn::build(app);
    }
}

fn update_index(
    mut index: ResMut<BimIndex>,
    changed: Query<(Entity, &BimElement), Changed<BimElement>>,
    mut removed: RemovedComponents<BimElement>,
) {
    for entity in removed.read() {
        index.remove(entity);
    }
    for (entity, element) in &changed {
        index.insert(entity, element);
    }
}

pub mod prelude {
    pub use crate::gltf::GltfBimPlugin;
    pub use crate::site::{site_from_elements, SiteMapping};
    pub use crate::{
        BimElement, BimIndex, BimLoadFailed, BimLoaded, BimLoading, BimModel, BimModelInfo,
        BimPlacement, BimPlugin, BimSystems, BimSettings, BimSpatial, LoadBim, Progress,
        PropertyValue,
    };
}
