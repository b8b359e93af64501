//! `cobuild bim export-progress` and `cobuild bim progress`: the journal's
//! finished tasks written into the site's IFC model as IFC4 tasks
//! ([`cobuild_bim::progress`]), and a model's tasks read back as the
//! installed state they make.

use std::path::Path;
use std::process::ExitCode;

use cobuild_bim::progress::{read_progress, write_progress, ModelIds, ReadTask, TaskRecord, TaskStatus};
use cobuild_task::{EventKind, Journal, Task, TaskState};

use crate::config::Config;
use crate::{StartError, BUILT_IN_SITE};

/// The attempts the journal's events end: each terminal event, with the
/// approval (or start) that opened it. Tasks still open are counted apart.
pub fn records_of(events: &[cobuild_task::Event], trade: &cobuild_task::Trade) -> (Vec<TaskRecord>, Vec<Task>) {
    let mut open: Vec<(Task, i64)> = Vec::new();
    let mut records = Vec::new();
    for e in events {
        let status = match e.kind {
            EventKind::Approved | EventKind::Started => {
                if !open.iter().any(|(t, _)| t == &e.task) {
                    open.push((e.task.clone(), e.at_ms));
                }
                continue;
            }
            EventKind::Completed => TaskStatus::Completed,
            EventKind::Failed => TaskStatus::Failed,
            EventKind::Interrupted => TaskStatus::Interrupted,
        };
        let started = open.iter().position(|(t, _)| t == &e.task).map(|i| open.remove(i).1);
        records.push(TaskRecord {
            name: format!("Install {}", trade.task_words(&e.task)),
            target: e.task.target.to_string(),
            destination: e.task.destination.to_string(),
            status,
            started_ms: started,
            finished_ms: e.at_ms,
            detail: e.detail.clone(),
        });
    }
    (records, open.into_iter().map(|(t, _)| t).collect())
}

/// `cobuild [--site model.ifc] [--journal FILE] bim export-progress -o out.ifc`.
pub fn export(config: &Config, output: &Path) -> Result<ExitCode, StartError> {
    let loaded = crate::load_site(config)?;
    let (Some(model), bytes) = (
        loaded.bim.as_ref(),
        match &config.site {
            Some(p) => std::fs::read(p).map_err(|source| StartError::File {
                path: p.clone(),
                doing: "reading the model",
                source,
            })?,
            None => BUILT_IN_SITE.to_vec(),
        },
    ) else {
        return Err(StartError::Progress(
            "export-progress writes into the site's IFC model: give it with --site model.ifc (this site is not IFC)"
                .into(),
        ));
    };
    let path = existing_journal(config, &loaded.site)?;
    let journal = Journal::open(&path, &loaded.site)?;
    let exported = write_export(&ModelIds::of(model), &bytes, &journal.events()?, loaded.site.trade(), output)?;
    println!("{} (from {})", exported.summary(output), path.display());
    Ok(ExitCode::SUCCESS)
}

/// The site's journal (`--journal`, else the site's), which must exist: an
/// export never makes an empty one.
pub fn existing_journal(config: &Config, site: &cobuild_task::Site) -> Result<std::path::PathBuf, StartError> {
    let path = config.journal_path(site.name());
    if path.is_file() {
        Ok(path)
    } else {
        Err(StartError::Progress(format!(
            "no journal at {}: nothing has been done on site {:?} yet (--journal names another)",
            path.display(),
            site.name()
        )))
    }
}

/// What [`write_export`] wrote.
pub struct Exported {
    pub records: Vec<TaskRecord>,
    /// Tasks still open (approved or running), not written.
    pub open: Vec<Task>,
    /// The trade whose words name them.
    pub trade: cobuild_task::Trade,
}

impl Exported {
    /// "out.ifc: 3 task(s) in IfcWorkSchedule "Cobuild progress": 2 completed, …".
    pub fn summary(&self, output: &Path) -> String {
        let count = |s: TaskStatus| self.records.iter().filter(|r| r.status == s).count();
        let mut line = format!(
            "{}: {} task(s) in IfcWorkSchedule {:?}: {} completed, {} failed, {} interrupted",
            output.display(),
            self.records.len(),
            cobuild_bim::progress::SCHEDULE_NAME,
            count(TaskStatus::Completed),
            count(TaskStatus::Failed),
            count(TaskStatus::Interrupted),
        );
        if !self.open.is_empty() {
            let names: Vec<String> = self.open.iter().map(|t| self.trade.task_words(t)).collect();
            line.push_str(&format!("; still open, not exported: {}", names.join(", ")));
        }
        line
    }
}

/// `model` (imported from `bytes`) with the work `events` record, written to
/// `output` whole or not at all (the command and the app's export key).
pub fn write_export(
    model: &ModelIds,
    bytes: &[u8],
    events: &[cobuild_task::Event],
    trade: &cobuild_task::Trade,
    output: &Path,
) -> Result<Exported, StartError> {
    let (records, open) = records_of(events, trade);
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64);
    let text = write_progress(model, bytes, &records, now).map_err(StartError::IfcProgress)?;
    // A half-written model is worse than none.
    let part = output.with_extension("ifc.part");
    std::fs::write(&part, text.as_bytes())
        .and_then(|()| std::fs::rename(&part, output))
        .map_err(|source| StartError::File { path: output.to_path_buf(), doing: "writing the model", source })?;
    Ok(Exported { records, open, trade: trade.clone() })
}

/// `cobuild bim progress model.ifc [--json]`: the installation tasks the
/// model holds, and the installed state its completed ones make on the site
/// the model is (with the configuration's `[bim]` mapping).
pub fn show(config: &Config, file: &Path, json: bool) -> Result<ExitCode, StartError> {
    let (bytes, model) = crate::bim_cli::read_and_import(file)?;
    let site = crate::in_configured_trade(crate::site_from_bim(&model, &config.bim)?, config)?;
    let tasks = read_progress(&ModelIds::of(&model), &bytes);
    let mut state = TaskState::new(site);
    let mut refused = Vec::new();
    for t in tasks.iter().filter(|t| t.status == Some(TaskStatus::Completed)) {
        let task = Task { target: t.target.as_str().into(), destination: t.destination.as_str().into() };
        if let Err(why) = state.install(&task) {
            let words = cobuild_task::ReasonWords::on(state.site().trade());
            refused.push(format!("{}: {}", state.site().trade().task_words(&task), why.told(&words)));
        }
    }
    let installed: std::collections::BTreeMap<String, String> = state
        .installed()
        .map(|t| (t.target.to_string(), t.destination.to_string()))
        .collect();
    if json {
        let row = |t: &ReadTask| {
            serde_json::json!({
                "global_id": t.global_id, "name": t.name, "target": t.target,
                "destination": t.destination, "status": t.status.map(TaskStatus::label),
                "actual_start": t.actual_start, "actual_finish": t.actual_finish,
            })
        };
        let report = serde_json::json!({
            "tasks": tasks.iter().map(row).collect::<Vec<_>>(),
            "installed": installed,
            "refused": refused,
        });
        println!("{}", serde_json::to_string_pretty(&report).expect("json"));
    } else {
        println!("{}: {} installation task(s)", file.display(), tasks.len());
        for t in &tasks {
            println!(
                "  {} on {}: {} ({} → {})",
                t.target,
                t.destination,
                t.status.map_or("no status", TaskStatus::label),
                t.actual_start.as_deref().unwrap_or("?"),
                t.actual_finish.as_deref().unwrap_or("?"),
            );
        }
        let list: Vec<String> = installed.iter().map(|(t, d)| format!("{t} on {d}")).collect();
        println!("installed: {}", if list.is_empty() { "nothing".into() } else { list.join(", ") });
        for r in &refused {
            println!("not replayed: {r}");
        }
    }
    Ok(ExitCode::SUCCESS)
}
