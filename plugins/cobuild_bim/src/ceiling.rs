//! A generator for ceiling-grid sites as IFC4 (STEP) text: the second trade's
//! site (`prompts/ceiling.toml`), whose work is overhead, not on a wall.
//!
//! [`CeilingLayout::ceiling_lab`] is a suspended ceiling's row of grid cells
//! 8 ft above the floor: two main runners 2 ft apart along +x, cross tees
//! between them making four cells (Tag 701…704) that take a 2×4, 2×4, 2×2
//! and 2×4 ft acoustic tile, and four 5/8 in mineral-fibre tiles (Tag
//! 801…804) standing on edge on a staging rack, as drywall boards do. The
//! robot's track runs under the row; it reaches up and pushes each tile,
//! face down, into its cell from below.
//!
//! Classes: the tiles are `IfcCovering` `.CEILING.` with
//! `Cobuild_Target.Size` / `Width` / `Height` / `Thickness`; the grid is
//! `IfcMember` `.MEMBER.` (object type "Main runner" / "Cross tee", the
//! envelope of each T profile); a cell is an `IfcVirtualElement` — IFC's
//! element for a placeholder that is not built — with
//! `Cobuild_Destination.Accepts`, its placement the centre of the cell's
//! face (the plane of the grid's underside) and its body a thin sheet at
//! the top of the grid, which the worker points at through the open cell.
//! A tile's placement on the rack is the bottom centre of its back face.

use crate::generate::size_in_metres;
use crate::step::{StepWriter, real, text};

/// The grid's T profile, metres: face width and height (15/16 in × 1.5 in).
pub const MEMBER_WIDTH: f64 = 0.0238;
pub const MEMBER_HEIGHT: f64 = 0.0381;
/// A 5/8 in tile.
pub const TILE_THICKNESS: f64 = 0.0159;
/// What a tile lacks of its cell's opening on each side, metres.
pub const TILE_GAP: f64 = 0.004;
/// The cell's sheet, at the top of the grid.
const CELL_SHEET: f64 = 0.002;

/// What to generate.
#[derive(Clone, Debug, PartialEq)]
pub struct CeilingLayout {
    /// Site name, also the seed of the GlobalIds.
    pub name: String,
    /// The cells along +x, left to right, by the tile size each takes,
    /// "W×L" in feet: W across the row (the same for every cell), L along it.
    pub cell_sizes: Vec<String>,
    /// The tiles on the rack, in Tag order.
    pub tile_sizes: Vec<String>,
    /// The grid's underside above the floor, metres.
    pub height: f64,
    pub first_cell_tag: u32,
    pub first_tile_tag: u32,
}

impl CeilingLayout {
    /// The ceiling lab: one row of four cells, 8 ft up.
    pub fn ceiling_lab() -> Self {
        CeilingLayout {
            name: "ceiling-lab".into(),
            cell_sizes: ["2x4", "2x4", "2x2", "2x4"].map(String::from).to_vec(),
            tile_sizes: ["2x4", "2x4", "2x4", "2x2"].map(String::from).to_vec(),
            height: 2.4384,
            first_cell_tag: 701,
            first_tile_tag: 801,
        }
    }
}

/// A generated cell or tile.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedElement {
    pub tag: String,
    pub global_id: String,
    /// Site-frame position of its placement, metres.
    pub position: [f64; 3],
    /// A tile's size, or the size a cell takes.
    pub size: String,
    /// A tile's width, height and thickness, or a cell's opening (across,
    /// along, 0), metres.
    pub dimensions: [f64; 3],
}

/// The text of the file and what went into it.
#[derive(Clone, Debug)]
pub struct GeneratedCeiling {
    pub text: String,
    pub cells: Vec<PlannedElement>,
    pub tiles: Vec<PlannedElement>,
}

/// Why a ceiling layout can't be generated.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CeilingError {
    #[error("a ceiling needs at least one cell and one tile")]
    Empty,
    #[error("tile size {0:?} is not W×L in feet, e.g. \"2x4\"")]
    BadSize(String),
    #[error("the cells of one row must be equally wide across it: {0:?} is not as wide as {1:?}")]
    Ragged(String, String),
    #[error("the grid's underside must be between 2 and 6 m above the floor, got {0} m")]
    Height(f64),
}

/// Writes the layout as IFC4.
pub fn generate_ceiling(layout: &CeilingLayout) -> Result<GeneratedCeiling, CeilingError> {
    if layout.cell_sizes.is_empty() || layout.tile_sizes.is_empty() {
        return Err(CeilingError::Empty);
    }
    let mut cells_m = Vec::new();
    for s in &layout.cell_sizes {
        let m = size_in_metres(s).ok_or_else(|| CeilingError::BadSize(s.clone()))?;
        if (m.0 - size_in_metres(&layout.cell_sizes[0]).expect("checked").0).abs() > 1e-9 {
            return Err(CeilingError::Ragged(s.clone(), layout.cell_sizes[0].clone()));
        }
        cells_m.push(m);
    }
    for s in &layout.tile_sizes {
        size_in_metres(s).ok_or_else(|| CeilingError::BadSize(s.clone()))?;
    }
    if !(2.0..=6.0).contains(&layout.height) {
        return Err(CeilingError::Height(layout.height));
    }
    let depth = cells_m[0].0;
    let h = layout.height;
    let mut w = StepWriter::new(&layout.name);
    let shared = crate::generate::preamble(&mut w, &layout.name, "Ceiling lab");
    let body = shared.body;
    let storey_place = shared.storey_place;

    let steel = w.surface_style("Painted steel", [0.95, 0.95, 0.95]);
    let fibre = w.surface_style("Mineral fibre", [0.88, 0.87, 0.83]);
    let plenum = w.surface_style("Plenum", [0.32, 0.33, 0.36]);
    let rack_style = w.surface_style("Steel", [0.25, 0.32, 0.45]);
    let concrete = w.surface_style("Concrete", [0.55, 0.56, 0.58]);
    let mat_steel = w.add("IFCMATERIAL('Steel, painted',$,'Steel')".into());
    let mat_fibre = w.add("IFCMATERIAL('Mineral fibre tile 5/8 in',$,'Mineral fibre')".into());
    let mat_concrete = w.add("IFCMATERIAL('Concrete',$,'Concrete')".into());

    let mut contained = Vec::new();
    let mut members = Vec::new();
    let mut grid_reps = Vec::new();
    let mut tile_reps = Vec::new();
    let row_len: f64 = cells_m.iter().map(|c| c.1).sum();

    // Two main runners along the row, under the cells' edges.
    for (i, y) in [0.0, depth].into_iter().enumerate() {
        let solid = w.block([row_len / 2.0, 0.0], [row_len + MEMBER_WIDTH, MEMBER_WIDTH], 0.0, MEMBER_HEIGHT);
        let (shape, pds) = w.body(body, solid, steel);
        grid_reps.push(shape);
        let place = w.placement(Some(storey_place), [0.0, y, h], None);
        let id = w.add(format!(
            "IFCMEMBER('{}',$,{},$,'Main runner',#{place},#{pds},$,.MEMBER.)",
            w.guid(&format!("runner-{i}")),
            text(&format!("Main runner {}", i + 1))
        ));
        contained.push(id);
        members.push(id);
    }
    // Cross tees at every cell boundary, between the runners.
    let mut x = 0.0;
    let mut bounds = vec![0.0];
    for c in &cells_m {
        x += c.1;
        bounds.push(x);
    }
    for (i, bx) in bounds.iter().enumerate() {
        let solid = w.block([0.0, depth / 2.0], [MEMBER_WIDTH, depth - MEMBER_WIDTH], 0.0, MEMBER_HEIGHT);
        let (shape, pds) = w.body(body, solid, steel);
        grid_reps.push(shape);
        let place = w.placement(Some(storey_place), [*bx, 0.0, h], None);
        let id = w.add(format!(
            "IFCMEMBER('{}',$,{},$,'Cross tee',#{place},#{pds},$,.MEMBER.)",
            w.guid(&format!("tee-{i}")),
            text(&format!("Cross tee {}", i + 1))
        ));
        contained.push(id);
        members.push(id);
    }

    // The cells.
    let mut cells = Vec::new();
    let mut cell_psets = Vec::new();
    for (i, (size, (across, along))) in layout.cell_sizes.iter().zip(&cells_m).enumerate() {
        let tag = layout.first_cell_tag + i as u32;
        let pos = [bounds[i] + along / 2.0, depth / 2.0, h];
        let opening = [across - MEMBER_WIDTH, along - MEMBER_WIDTH];
        let solid = w.block([0.0, 0.0], [opening[1], opening[0]], MEMBER_HEIGHT - CELL_SHEET, CELL_SHEET);
        let (_, pds) = w.body(body, solid, plenum);
        let place = w.placement(Some(storey_place), pos, None);
        let guid = w.guid(&format!("cell-{tag}"));
        let id = w.add(format!(
            "IFCVIRTUALELEMENT('{guid}',$,'Grid cell {tag}',$,{},#{place},#{pds},'{tag}')",
            text(&format!("Ceiling grid cell {size}"))
        ));
        contained.push(id);
        cell_psets.push((id, size.clone()));
        cells.push(PlannedElement {
            tag: tag.to_string(),
            global_id: guid,
            position: pos,
            size: size.clone(),
            dimensions: [opening[0], opening[1], 0.0],
        });
    }

    // The tiles on the rack, on edge, front faces towards the row, on a
    // table high enough that the gripper takes a 2×2 one clear of the floor.
    let rack_y = depth / 2.0 - 1.85;
    let rack_z = 0.45;
    let mut tiles = Vec::new();
    let mut tile_ids = Vec::new();
    let mut rack_x = (f64::MAX, f64::MIN);
    for (i, size) in layout.tile_sizes.iter().enumerate() {
        let (across, along) = size_in_metres(size).expect("checked above");
        let (tw, th) = (across - MEMBER_WIDTH - 2.0 * TILE_GAP, along - MEMBER_WIDTH - 2.0 * TILE_GAP);
        let tag = layout.first_tile_tag + i as u32;
        let pos = [0.5 + 0.9 * i as f64, rack_y - TILE_THICKNESS, rack_z];
        rack_x = (rack_x.0.min(pos[0] - tw / 2.0), rack_x.1.max(pos[0] + tw / 2.0));
        let solid = w.block([0.0, -TILE_THICKNESS / 2.0], [tw, TILE_THICKNESS], 0.0, th);
        let (shape, pds) = w.body(body, solid, fibre);
        tile_reps.push(shape);
        let place = w.placement(Some(storey_place), pos, Some([-1.0, 0.0, 0.0]));
        let guid = w.guid(&format!("tile-{tag}"));
        let id = w.add(format!(
            "IFCCOVERING('{guid}',$,'Ceiling tile {tag}',$,{},#{place},#{pds},'{tag}',.CEILING.)",
            text(&format!("Acoustic tile {size}"))
        ));
        contained.push(id);
        tile_ids.push((id, size.clone(), tw, th));
        tiles.push(PlannedElement {
            tag: tag.to_string(),
            global_id: guid,
            position: pos,
            size: size.clone(),
            dimensions: [tw, th, TILE_THICKNESS],
        });
    }

    // The rack, and the floor slab under everything.
    let len = rack_x.1 - rack_x.0 + 0.1;
    let solid = w.block([len / 2.0, -0.15], [len, 0.3], 0.0, rack_z);
    let (_, pds) = w.body(body, solid, rack_style);
    let place = w.placement(Some(storey_place), [rack_x.0 - 0.05, rack_y, 0.0], None);
    let rack = w.add(format!(
        "IFCBUILDINGELEMENTPROXY('{}',$,'Staging rack',$,'Staging rack',#{place},#{pds},$,.ELEMENT.)",
        w.guid("rack")
    ));
    contained.push(rack);
    let (sx0, sx1) = ((-2.0f64).min(rack_x.0 - 2.0), (row_len + 2.0).max(rack_x.1 + 2.0));
    let (sy0, sy1) = (rack_y - 2.0, depth + 2.0);
    let solid = w.block([(sx1 - sx0) / 2.0, (sy1 - sy0) / 2.0], [sx1 - sx0, sy1 - sy0], -0.2, 0.2);
    let (_, pds) = w.body(body, solid, concrete);
    let place = w.placement(Some(storey_place), [sx0, sy0, 0.0], None);
    let slab = w.add(format!(
        "IFCSLAB('{}',$,'Floor slab',$,$,#{place},#{pds},$,.FLOOR.)",
        w.guid("slab")
    ));
    contained.push(slab);

    let list = |ids: &[u32]| ids.iter().map(|i| format!("#{i}")).collect::<Vec<_>>().join(",");
    w.add(format!(
        "IFCRELCONTAINEDINSPATIALSTRUCTURE('{}',$,'Lab contents',$,({}),#{})",
        w.guid("contained"),
        list(&contained),
        shared.storey
    ));
    w.add(format!("IFCPRESENTATIONLAYERASSIGNMENT('A-CLNG-GRID',$,({}),$)", list(&grid_reps)));
    w.add(format!("IFCPRESENTATIONLAYERASSIGNMENT('A-CLNG-TILE',$,({}),$)", list(&tile_reps)));
    w.associate_material("steel", &members, mat_steel);
    let tile_list: Vec<u32> = tile_ids.iter().map(|t| t.0).collect();
    w.associate_material("fibre", &tile_list, mat_fibre);
    w.associate_material("concrete", &[slab], mat_concrete);

    for (id, size) in &cell_psets {
        let pset = w.pset("Cobuild_Destination", &[("Accepts", format!("IFCLABEL({})", text(size)))]);
        w.define(&format!("destination-{id}"), &[*id], pset);
    }
    for (id, size, tw, th) in &tile_ids {
        let pset = w.pset(
            "Cobuild_Target",
            &[
                ("Size", format!("IFCLABEL({})", text(size))),
                ("Width", format!("IFCPOSITIVELENGTHMEASURE({})", real(*tw))),
                ("Height", format!("IFCPOSITIVELENGTHMEASURE({})", real(*th))),
                ("Thickness", format!("IFCPOSITIVELENGTHMEASURE({})", real(TILE_THICKNESS))),
            ],
        );
        w.define(&format!("target-{id}"), &[*id], pset);
        let common = w.pset("Pset_CoveringCommon", &[("IsExternal", "IFCBOOLEAN(.F.)".into())]);
        w.define(&format!("covering-common-{id}"), &[*id], common);
        let qto = w.quantities("Qto_CoveringBaseQuantities", &[("Width", TILE_THICKNESS), ("GrossArea", tw * th)]);
        w.define(&format!("covering-qto-{id}"), &[*id], qto);
    }
    Ok(GeneratedCeiling { text: w.finish(), cells, tiles })
}
