//! `cobuild bim export-bcf`: the session's issues as BCF 2.1 topics — the
//! refusals the worker marked and the failures the app recorded (with the
//! camera that showed them and a snapshot, [`crate::desktop::issues`]), and
//! every failed or interrupted task of the journal (with a camera looking at
//! its panel and stud where none was recorded).

use std::path::Path;
use std::process::ExitCode;

use cobuild_bim::bcf::{uuid_of, write_bcf, Camera, Topic};
use cobuild_bim::progress::ModelIds;
use cobuild_task::{EventKind, Journal, Site};

use crate::config::Config;
use crate::desktop::issues::{issues_dir, read_records};
use crate::StartError;

/// The topics of a site's journal and issue records.
pub fn topics(site: &Site, ids: &ModelIds, events: &[cobuild_task::Event], records_dir: &Path) -> Vec<Topic> {
    let at = |id: &str| {
        site.target(id)
            .map(|t| t.pose.translation)
            .or_else(|| site.destination(id).map(|d| d.pose.translation))
    };
    let guids = |components: &[String]| -> Vec<String> {
        components.iter().filter_map(|c| ids.global_ids.get(c).cloned()).collect()
    };
    let records = read_records(records_dir);
    let mut topics = Vec::new();
    for r in &records {
        let points: Vec<[f64; 3]> = r.components.iter().filter_map(|c| at(c)).collect();
        let camera = r
            .camera
            .map(|(position, direction, up, fov_deg)| Camera { position, direction, up, fov_deg })
            .unwrap_or_else(|| Camera::looking_at(&points));
        topics.push(Topic {
            guid: uuid_of(&format!("{}/{}/{}/{}", site.name(), r.kind, r.at_ms, r.title)),
            title: r.title.clone(),
            description: r.description.clone(),
            topic_type: if r.kind == "failed" { "Error".into() } else { "Issue".into() },
            labels: vec!["Cobuild".into(), r.kind.clone()],
            created_ms: r.at_ms,
            components: guids(&r.components),
            camera,
            snapshot: r.snapshot.as_ref().and_then(|s| std::fs::read(records_dir.join(s)).ok()),
        });
    }
    for e in events {
        let kind = match e.kind {
            EventKind::Failed => "failed",
            EventKind::Interrupted => "interrupted",
            _ => continue,
        };
        let (target, destination) = (e.task.target.to_string(), e.task.destination.to_string());
        // Recorded by the app as it happened: that topic has its camera.
        let recorded = records.iter().any(|r| {
            r.kind == "failed"
                && r.task.as_ref() == Some(&(target.clone(), destination.clone()))
                && (r.at_ms - e.at_ms).abs() < 60_000
        });
        if recorded {
            continue;
        }
        let components = vec![target.clone(), destination.clone()];
        let points: Vec<[f64; 3]> = components.iter().filter_map(|c| at(c)).collect();
        let why = if e.detail.trim().is_empty() {
            format!("open when the app stopped: check the robot and the {} before trying again", site.trade().target.noun)
        } else {
            e.detail.clone()
        };
        let verb = if kind == "failed" { "Failed" } else { "Interrupted" };
        topics.push(Topic {
            guid: uuid_of(&format!("{}/{kind}/{}", site.name(), e.seq)),
            title: format!("{verb}: {}", site.trade().task_words(&e.task)),
            description: why,
            topic_type: "Error".into(),
            labels: vec!["Cobuild".into(), kind.into()],
            created_ms: e.at_ms,
            components: guids(&components),
            camera: Camera::looking_at(&points),
            snapshot: None,
        });
    }
    topics
}

/// `cobuild [--site model.ifc] [--journal FILE] bim export-bcf -o issues.bcf`.
pub fn export(config: &Config, output: &Path) -> Result<ExitCode, StartError> {
    let loaded = crate::load_site(config)?;
    let Some(model) = loaded.bim.as_ref() else {
        return Err(StartError::Progress(
            "export-bcf names the elements by their IFC GlobalIds: the site must come from an IFC model (--site model.ifc)"
                .into(),
        ));
    };
    let ids = ModelIds::of(model);
    let path = crate::progress_cli::existing_journal(config, &loaded.site)?;
    let events = Journal::open(&path, &loaded.site)?.events()?;
    let topics = topics(&loaded.site, &ids, &events, &issues_dir(&path));
    let file = config
        .site
        .as_ref()
        .and_then(|p| p.file_name())
        .map_or("drywall-lab.ifc".into(), |n| n.to_string_lossy().into_owned());
    let zip = write_bcf(loaded.site.name(), &file, ids.project_guid.as_deref(), &topics);
    let part = output.with_extension("bcf.part");
    std::fs::write(&part, &zip)
        .and_then(|()| std::fs::rename(&part, output))
        .map_err(|source| StartError::File { path: output.to_path_buf(), doing: "writing the BCF file", source })?;
    let count = |label: &str| topics.iter().filter(|t| t.labels.iter().any(|l| l == label)).count();
    println!(
        "{}: {} topic(s): {} refused, {} failed, {} interrupted; {} with a snapshot",
        output.display(),
        topics.len(),
        count("refused"),
        count("failed"),
        count("interrupted"),
        topics.iter().filter(|t| t.snapshot.is_some()).count()
    );
    Ok(ExitCode::SUCCESS)
}
