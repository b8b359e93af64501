//! `cobuild bim …`: inspect an IFC file (also the import's performance probe),
//! and generate drywall-lab sites as IFC4.

use std::io::Write as _;
use std::path::Path;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use bevy::prelude::*;
use cobuild_bim::generate::{self, LabLayout};
use cobuild_bim::import::{self, BimModel, Phase, Progress};
use cobuild_bim::{BimLoaded, BimLoading, BimPlugin, BimSettings};
use serde::Serialize;

use crate::StartError;

/// A progress line on stderr, rewritten in place when stderr is a terminal.
pub fn progress_line(label: &str) -> impl FnMut(Progress) + '_ {
    use std::io::IsTerminal;
    let tty = std::io::stderr().is_terminal();
    let mut last: Option<(Phase, u32)> = None;
    move |p: Progress| {
        let pct = (p.overall() * 100.0) as u32;
        // Print on a phase change, and on a terminal every few per cent.
        let step = if tty { 2 } else { 101 };
        let show = match last {
            None => true,
            Some((ph, q)) => ph != p.phase || pct >= q + step,
        };
        if show {
            last = Some((p.phase, pct));
            let mut err = std::io::stderr();
            if tty {
                let _ = write!(err, "\r{label}: {:<9} {pct:>3}%   ", p.phase.label());
            } else {
                let _ = writeln!(err, "{label}: {} {pct}%", p.phase.label());
            }
            let _ = err.flush();
        }
    }
}

fn finish_progress_line() {
    use std::io::IsTerminal;
    if std::io::stderr().is_terminal() {
        eprintln!();
    }
}

fn label_of(path: &Path) -> String {
    path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
}

/// Imports an IFC file with a progress line, as the CLI does.
pub fn import_with_progress(path: &Path) -> Result<BimModel, StartError> {
    let label = label_of(path);
    let mut line = progress_line(&label);
    let r = import::import_ifc_file(path, &mut line);
    finish_progress_line();
    Ok(r?)
}

/// The same, keeping the file's bytes: for the commands that read the
/// records again (`bim progress`), so the file is read once.
pub fn read_and_import(path: &Path) -> Result<(Vec<u8>, BimModel), StartError> {
    let bytes = std::fs::read(path).map_err(|source| StartError::File {
        path: path.to_path_buf(),
        doing: "reading the model",
        source,
    })?;
    let label = label_of(path);
    let mut line = progress_line(&label);
    let r = import::import_ifc(&bytes, &path.display().to_string(), &mut line);
    finish_progress_line();
    Ok((bytes, r?))
}

/// Spawns the model into a headless world, as the app would, and times it.
pub fn time_spawn(model: BimModel) -> (Duration, usize) {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, AssetPlugin::default()))
        .init_asset::<Mesh>()
        .init_asset::<StandardMaterial>()
        .add_plugins(BimPlugin {
            settings: BimSettings {
                spawn_per_frame: usize::MAX,
                ..default()
            },
        });
    app.world_mut().spawn((
        BimLoading::from_model(model),
        Transform::default(),
        Visibility::default(),
    ));
    let t = Instant::now();
    for _ in 0..100 {
        app.update();
        let done = app
            .world()
            .resource::<Messages<BimLoaded>>()
            .iter_current_update_messages()
            .count()
            > 0;
        if done {
            break;
        }
    }
    let elapsed = t.elapsed();
    let entities = app.world().entities().len() as usize;
    (elapsed, entities)
}

/// Peak resident memory of this process, bytes (Linux; 0 elsewhere).
pub fn peak_rss() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

#[derive(Serialize)]
struct Inspect<'a> {
    file: &'a str,
    schema: &'a str,
    length_unit_m: f64,
    entities: usize,
    elements: usize,
    meshed_elements: usize,
    meshes: usize,
    triangles: usize,
    classes: std::collections::BTreeMap<&'a str, usize>,
    storeys: Vec<Storey<'a>>,
    offset_m: [f64; 3],
    skipped: Vec<SkippedOut<'a>>,
    warnings: &'a [String],
    time_ms: TimeMs,
    spawned_entities: usize,
    peak_rss_mb: f64,
}

#[derive(Serialize)]
struct Storey<'a> {
    name: Option<&'a str>,
    elevation_m: Option<f64>,
}

#[derive(Serialize)]
struct SkippedOut<'a> {
    global_id: Option<&'a str>,
    class: &'a str,
    express_id: u32,
    reason: &'a str,
}

#[derive(Serialize)]
struct TimeMs {
    read: f64,
    /// Semantics and geometry run side by side: total < the sum of the phases.
    parse: f64,
    geometry: f64,
    assemble: f64,
    spawn: f64,
    total: f64,
}

fn ms(d: Duration) -> f64 {
    (d.as_secs_f64() * 1e5).round() / 100.0
}

/// `cobuild bim inspect FILE [--json]`.
pub fn inspect(file: &Path, json: bool) -> Result<ExitCode, StartError> {
    let t = Instant::now();
    let model = import_with_progress(file)?;
    let imported = t.elapsed();
    let offset = model.to_source.w_axis.truncate().to_array();
    let file_name = file.display().to_string();
    let report = Inspect {
        file: &file_name,
        schema: &model.schema,
        length_unit_m: model.length_unit,
        entities: model.entity_count,
        elements: model.elements.len(),
        meshed_elements: model.meshed_elements(),
        meshes: model.mesh_count(),
        triangles: model.triangle_count(),
        classes: model.counts(),
        storeys: model
            .storeys()
            .map(|s| Storey {
                name: s.name.as_deref(),
                elevation_m: s.elevation.map(|e| e * model.length_unit),
            })
            .collect(),
        offset_m: offset,
        skipped: model
            .skipped
            .iter()
            .map(|s| SkippedOut {
                global_id: s.global_id.as_deref(),
                class: &s.class,
                express_id: s.express_id,
                reason: &s.reason,
            })
            .collect(),
        warnings: &model.warnings,
        time_ms: TimeMs {
            read: ms(model.timings.read),
            parse: ms(model.timings.parse),
            geometry: ms(model.timings.geometry),
            assemble: ms(model.timings.assemble),
            spawn: 0.0,
            total: 0.0,
        },
        spawned_entities: 0,
        peak_rss_mb: 0.0,
    };
    // What the report says of the model, before the model moves into the world.
    let mut value = serde_json::to_value(&report).expect("report serialises");
    let head = text_report(&report);
    drop(report);
    // Spawn into a headless world (the model moves in: no copy), then the
    // totals: the whole import plus the spawn, and the peak memory of it all.
    let timings = model.timings;
    let (spawn, spawned_entities) = time_spawn(model);
    let total = ms(imported + spawn);
    let peak = (peak_rss() as f64 / 1e6 * 10.0).round() / 10.0;
    value["time_ms"]["spawn"] = ms(spawn).into();
    value["time_ms"]["total"] = total.into();
    value["spawned_entities"] = spawned_entities.into();
    value["peak_rss_mb"] = peak.into();
    let text = if json {
        format!("{}\n", serde_json::to_string_pretty(&value).expect("report serialises"))
    } else {
        format!(
            "{head}time       read {} ms, parse {} ms ∥ geometry {} ms, assemble {} ms, spawn {} ms; \
             total {total} ms\nmemory     peak {peak} MB resident\n",
            ms(timings.read),
            ms(timings.parse),
            ms(timings.geometry),
            ms(timings.assemble),
            ms(spawn)
        )
    };
    // A closed pipe (`| head`) is not an error worth a panic.
    let _ = std::io::Write::write_all(&mut std::io::stdout(), text.as_bytes());
    Ok(ExitCode::SUCCESS)
}

fn text_report(report: &Inspect) -> String {
    let mut out = String::new();
    use std::fmt::Write as _;
    let _ = writeln!(out, "file       {}", report.file);
    let _ = writeln!(out, "schema     {}", report.schema);
    let _ = writeln!(out, "units      1 length unit = {} m", report.length_unit_m);
    let _ = writeln!(out, "entities   {}", report.entities);
    let _ = writeln!(
        out,
        "elements   {} ({} with geometry; {} meshes, {} triangles)",
        report.elements, report.meshed_elements, report.meshes, report.triangles
    );
    let storeys: Vec<String> = report
        .storeys
        .iter()
        .map(|s| match s.elevation_m {
            Some(e) => format!("{} ({e:.2} m)", s.name.unwrap_or("unnamed")),
            None => s.name.unwrap_or("unnamed").to_string(),
        })
        .collect();
    let _ = writeln!(
        out,
        "storeys    {}",
        if storeys.is_empty() {
            "none".into()
        } else {
            storeys.join(", ")
        }
    );
    let offset = report.offset_m;
    if offset.iter().any(|v| *v != 0.0) {
        let _ = writeln!(
            out,
            "offset     {:.3}, {:.3}, {:.3} m taken off (site frame → file coordinates)",
            offset[0], offset[1], offset[2]
        );
    }
    let _ = writeln!(out, "classes");
    let mut classes: Vec<(&&str, &usize)> = report.classes.iter().collect();
    classes.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
    for (c, n) in classes {
        let _ = writeln!(out, "  {n:>6}  {c}");
    }
    let _ = writeln!(out, "skipped    {}", report.skipped.len());
    for s in &report.skipped {
        let _ = writeln!(
            out,
            "  {} {} (#{}): {}",
            s.class,
            s.global_id.unwrap_or("(no GlobalId)"),
            s.express_id,
            s.reason
        );
    }
    for w in report.warnings {
        let _ = writeln!(out, "warning    {w}");
    }
    out
}

/// `cobuild bim generate`.
pub fn generate_site(args: &crate::cli::GenerateArgs) -> Result<ExitCode, StartError> {
    let (text, counts) = if args.ceiling {
        let mut layout = cobuild_bim::ceiling::CeilingLayout::ceiling_lab();
        if let Some(name) = &args.name {
            layout.name = name.clone();
        }
        let site = cobuild_bim::ceiling::generate_ceiling(&layout)?;
        (site.text, format!("{} cells, {} tiles", site.cells.len(), site.tiles.len()))
    } else {
        let mut layout = LabLayout::drywall_lab();
        if let Some(name) = &args.name {
            layout.name = name.clone();
        }
        layout.studs = args.studs;
        layout.walls = args.walls;
        let site = generate::generate(&layout)?;
        (site.text, format!("{} studs, {} panels", site.studs.len(), site.panels.len()))
    };
    std::fs::write(&args.output, &text)
        .map_err(|source| StartError::File { path: args.output.clone(), doing: "write", source })?;
    eprintln!("cobuild: wrote {} ({counts})", args.output.display());
    Ok(ExitCode::SUCCESS)
}

/// `cobuild bim site model.ifc [--json]`: the site the model makes, and how
/// it was found.
pub fn site(config: &crate::config::Config, file: &Path, json: bool) -> Result<ExitCode, StartError> {
    let model = import_with_progress(file)?;
    let crate::FoundSite { site, how, .. } = crate::site_from_bim_explained(&model, &config.bim)?;
    let site = crate::in_configured_trade(site, config)?;
    if json {
        let targets: Vec<_> = site
            .targets()
            .iter()
            .map(|t| serde_json::json!({"id": t.id.as_str(), "name": t.name, "size": t.size, "dimensions": t.dimensions}))
            .collect();
        let destinations: Vec<_> = site
            .destinations()
            .iter()
            .map(|d| serde_json::json!({"id": d.id.as_str(), "name": d.name, "accepts": d.accepts, "area": d.area}))
            .collect();
        let report = serde_json::json!({"site": site.name(), "how": how, "targets": targets, "destinations": destinations});
        println!("{}", serde_json::to_string_pretty(&report).expect("json"));
        return Ok(ExitCode::SUCCESS);
    }
    println!("site {:?} from {}", site.name(), file.display());
    for line in &how {
        println!("  {line}");
    }
    println!("targets ({}):", site.targets().len());
    for t in site.targets() {
        let [w, h, d] = t.dimensions;
        println!("  {} {} ({w:.3} × {h:.3} × {d:.3} m) {}", t.id, t.size, t.name);
    }
    println!("areas ({}):", site.areas().len());
    for d in site.areas() {
        println!("  {} {} — {}: takes {}", site.trade().destination.noun, d.id, d.area.as_deref().unwrap_or("?"), d.accepts.join(", "));
    }
    Ok(ExitCode::SUCCESS)
}
