//! Installation progress written back into the model, and read from it again.
//!
//! [`write_progress`] appends, to an IFC4 (or IFC4X3) file's DATA section,
//! what was done on site, the way IFC4's process concepts put it:
//!
//! - one `IfcTask` per finished attempt, PredefinedType `.INSTALLATION.`,
//!   `Status` `COMPLETED`, `FAILED` or `INTERRUPTED`, named
//!   in the trade's words ([`TaskRecord::name`], "Install panel 501 on stud 602"), the robot's reason as its Description,
//!   with an `IfcTaskTime` (DataOrigin `.MEASURED.`): ActualStart (the
//!   approval), ActualFinish, ActualDuration, and Completion 1 when done
//!   (*Process Time*);
//! - the panel it moves as the task's input, `IfcRelAssignsToProcess`
//!   (*Process Assignment*: products consumed or handled by a process), and
//!   the stud it goes on as the product the task is for,
//!   `IfcRelAssignsToProduct` (*Product Assignment*);
//! - all of them in one `IfcWorkSchedule` "Cobuild progress" of
//!   PredefinedType `.ACTUAL.` (`IfcRelAssignsToControl`, *Control
//!   Assignment*), declared in the project (`IfcRelDeclares`, *Project
//!   Declaration*).
//!
//! Nothing of the original changes: its records keep their numbers, text and
//! GlobalIds, byte for byte; the new records are numbered after the highest.
//! The new GlobalIds come from the model and the work, so exporting the same
//! work twice gives the same file.
//!
//! [`read_progress`] finds the installation tasks of a model (Cobuild's or
//! another tool's, linked the same way) and what they concern, through those
//! relationships rather than the names.

use std::collections::HashMap;
use std::fmt::Write as _;

use ifc_lite_core::{AttributeValue, DecodedEntity, EntityDecoder, EntityScanner};

use crate::import::BimModel;
use crate::semantics::{refs, text as attribute};
use crate::step::{guid_of, text};

/// The schedule's name; a model that has one already has Cobuild's progress.
pub const SCHEDULE_NAME: &str = "Cobuild progress";

/// How an attempt ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TaskStatus {
    Completed,
    Failed,
    Interrupted,
}

impl TaskStatus {
    /// The `IfcTask.Status` label.
    pub fn label(self) -> &'static str {
        match self {
            TaskStatus::Completed => "COMPLETED",
            TaskStatus::Failed => "FAILED",
            TaskStatus::Interrupted => "INTERRUPTED",
        }
    }

    pub fn parse(label: &str) -> Option<TaskStatus> {
        [TaskStatus::Completed, TaskStatus::Failed, TaskStatus::Interrupted]
            .into_iter()
            .find(|s| s.label().eq_ignore_ascii_case(label.trim()))
    }
}

/// One finished attempt at a task, as the journal has it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TaskRecord {
    /// The IfcTask's name, in the trade's words ("Install panel 501 on stud 602").
    pub name: String,
    /// The panel, by the ID the site uses (its Tag, else its GlobalId).
    pub target: String,
    /// The stud.
    pub destination: String,
    pub status: TaskStatus,
    /// When it was approved (milliseconds since the Unix epoch), if known.
    pub started_ms: Option<i64>,
    pub finished_ms: i64,
    /// Why it failed or was interrupted; empty when done.
    pub detail: String,
}

/// An installation task read from a model.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReadTask {
    pub global_id: String,
    pub name: Option<String>,
    /// The panel and the stud, by the IDs the site uses.
    pub target: String,
    pub destination: String,
    pub status: Option<TaskStatus>,
    pub actual_start: Option<String>,
    pub actual_finish: Option<String>,
}

#[derive(Debug, thiserror::Error)]
pub enum ProgressError {
    #[error(
        "{path}: schema {schema}: Cobuild writes progress as IFC4 tasks (IfcTaskTime is IFC4's); convert the model to IFC4 first"
    )]
    Schema { path: String, schema: String },
    #[error("{path}: no DATA section ending in ENDSEC; to add the progress to")]
    NoData { path: String },
    #[error("{path}: no IfcProject to declare the work schedule in")]
    NoProject { path: String },
    #[error("{path}: the task {task} names {id}, which is not an element of this model (is it the model the journal's site came from?)")]
    UnknownElement { path: String, task: String, id: String },
    #[error(
        "{path}: it already holds Cobuild's progress (an IfcWorkSchedule {SCHEDULE_NAME:?}); export from the model without it"
    )]
    AlreadyExported { path: String },
}

/// What of an imported model the progress needs: its schema, its project,
/// and which record each element is. Small enough to keep for the whole
/// session once the model itself has gone into the scene.
#[derive(Clone, Debug, Default)]
pub struct ModelIds {
    pub source: String,
    pub schema: String,
    pub project: Option<u32>,
    /// Record number → the ID the site uses (the Tag, else the GlobalId).
    pub element_ids: HashMap<u32, String>,
    /// Tags and GlobalIds → record number.
    pub records: HashMap<String, u32>,
    /// The ID the site uses → the element's GlobalId.
    pub global_ids: HashMap<String, String>,
    /// The IfcProject's GlobalId.
    pub project_guid: Option<String>,
}

impl ModelIds {
    pub fn of(model: &BimModel) -> ModelIds {
        let mut records = HashMap::new();
        // GlobalIds first, so a tag that happens to equal another element's
        // GlobalId still finds its own element.
        for e in &model.elements {
            records.insert(e.bim.global_id.clone(), e.express_id);
        }
        for e in &model.elements {
            if let Some(tag) = &e.bim.tag {
                records.insert(tag.clone(), e.express_id);
            }
        }
        let project = model.spatial.iter().find(|n| n.class.eq_ignore_ascii_case("IfcProject"));
        ModelIds {
            source: model.source.clone(),
            schema: model.schema.clone(),
            project: project.map(|n| n.express_id),
            element_ids: model.elements.iter().map(|e| (e.express_id, e.bim.element_id().to_owned())).collect(),
            records,
            global_ids: model.elements.iter().map(|e| (e.bim.element_id().to_owned(), e.bim.global_id.clone())).collect(),
            project_guid: project.and_then(|n| n.global_id.clone()),
        }
    }
}

/// `original` (the model's file, which `model` was imported from) with
/// `records` appended as IFC4 tasks. `now_ms` dates the schedule.
pub fn write_progress(
    model: &ModelIds,
    original: &[u8],
    records: &[TaskRecord],
    now_ms: i64,
) -> Result<String, ProgressError> {
    let path = model.source.clone();
    let schema = model.schema.to_ascii_uppercase();
    if !schema.starts_with("IFC4") {
        return Err(ProgressError::Schema { path, schema: model.schema.clone() });
    }
    let file = String::from_utf8_lossy(original);
    let end = data_end(&file).ok_or_else(|| ProgressError::NoData { path: path.clone() })?;
    let project = model.project.ok_or_else(|| ProgressError::NoProject { path: path.clone() })?;
    // Records of the original: the highest number, and any schedule of ours.
    let mut next = 0u32;
    let mut scanner = EntityScanner::new(original);
    let mut decoder = EntityDecoder::new(original);
    while let Some((id, class, start, stop)) = scanner.next_entity() {
        next = next.max(id);
        if class.eq_ignore_ascii_case("IFCWORKSCHEDULE")
            && decoder.decode_at(start, stop).ok().and_then(|e| attribute(&e, Some(2))).as_deref() == Some(SCHEDULE_NAME)
        {
            return Err(ProgressError::AlreadyExported { path });
        }
    }
    let express_of = |task: &str, id: &str| {
        model
            .records
            .get(id)
            .copied()
            .ok_or_else(|| ProgressError::UnknownElement { path: path.clone(), task: task.to_owned(), id: id.to_owned() })
    };

    let seed = format!("{:016x}/{}", crate::step::fnv1a(0, original), records.len());
    let mut out = String::new();
    let mut add = |entity: String| {
        next += 1;
        let _ = writeln!(out, "#{next}={entity};");
        next
    };
    let mut tasks = Vec::new();
    for (i, r) in records.iter().enumerate() {
        let name = r.name.clone();
        let panel = express_of(&name, &r.target)?;
        let stud = express_of(&name, &r.destination)?;
        let key = format!("{seed}/{i}/{}/{}/{}/{}", r.target, r.destination, r.status.label(), r.finished_ms);
        let start = r.started_ms.map(date_time);
        let duration = r.started_ms.map(|s| iso_duration((r.finished_ms - s).max(0) / 1000));
        let completion = if r.status == TaskStatus::Completed { "1." } else { "$" };
        // StatusTime and ActualFinish: when it ended.
        let finish = text(&date_time(r.finished_ms));
        let time = add(format!(
            "IFCTASKTIME('Actual',.MEASURED.,$,.ELAPSEDTIME.,$,$,$,$,$,$,$,$,$,$,{finish},{},{},{finish},$,{completion})",
            duration.as_deref().map_or("$".into(), text),
            start.as_deref().map_or("$".into(), text),
        ));
        let description = if r.detail.trim().is_empty() { "$".to_owned() } else { text(r.detail.trim()) };
        let task = add(format!(
            "IFCTASK('{}',$,{},{description},$,{},$,{},$,.F.,$,#{time},.INSTALLATION.)",
            guid_of(&format!("{key}/task")),
            text(&name),
            text(&(i + 1).to_string()),
            text(r.status.label()),
        ));
        add(format!(
            "IFCRELASSIGNSTOPROCESS('{}',$,'Moved by the task',$,(#{panel}),$,#{task},$)",
            guid_of(&format!("{key}/input")),
        ));
        add(format!(
            "IFCRELASSIGNSTOPRODUCT('{}',$,'Installed on',$,(#{task}),$,#{stud})",
            guid_of(&format!("{key}/product")),
        ));
        tasks.push(task);
    }
    let first = records.iter().filter_map(|r| r.started_ms.or(Some(r.finished_ms))).min();
    let last = records.iter().map(|r| r.finished_ms).max();
    let schedule = add(format!(
        "IFCWORKSCHEDULE('{}',$,{},$,$,$,{},$,'Installation progress recorded by Cobuild',$,$,{},{},.ACTUAL.)",
        guid_of(&format!("{seed}/schedule")),
        text(SCHEDULE_NAME),
        text(&date_time(now_ms)),
        text(&date_time(first.unwrap_or(now_ms))),
        last.map_or("$".into(), |l| text(&date_time(l))),
    ));
    if !tasks.is_empty() {
        let list: Vec<String> = tasks.iter().map(|t| format!("#{t}")).collect();
        add(format!(
            "IFCRELASSIGNSTOCONTROL('{}',$,'Tasks done',$,({}),$,#{schedule})",
            guid_of(&format!("{seed}/control")),
            list.join(","),
        ));
    }
    add(format!(
        "IFCRELDECLARES('{}',$,'Cobuild progress',$,#{project},(#{schedule}))",
        guid_of(&format!("{seed}/declares")),
    ));
    Ok(format!("{}{out}{}", &file[..end], &file[end..]))
}

/// The installation tasks `bytes` (the file `model` was imported from)
/// holds, with the panel each moved (its process input) and the stud it was
/// for (its product), in the order of the file.
pub fn read_progress(model: &ModelIds, bytes: &[u8]) -> Vec<ReadTask> {
    let mut decoder = EntityDecoder::new(bytes);
    let mut scanner = EntityScanner::new(bytes);
    let mut tasks: Vec<(u32, DecodedEntity)> = Vec::new();
    let mut times: HashMap<u32, DecodedEntity> = HashMap::new();
    let mut input_of: HashMap<u32, u32> = HashMap::new();
    let mut product_of: HashMap<u32, u32> = HashMap::new();
    const WANTED: [&str; 4] = ["IFCTASK", "IFCTASKTIME", "IFCRELASSIGNSTOPROCESS", "IFCRELASSIGNSTOPRODUCT"];
    while let Some((id, class, start, stop)) = scanner.next_entity() {
        let Some(kind) = WANTED.iter().position(|w| w.eq_ignore_ascii_case(class)) else { continue };
        let Ok(e) = decoder.decode_at(start, stop) else { continue };
        match kind {
            0 => tasks.push((id, e)),
            1 => {
                times.insert(id, e);
            }
            // RelatedObjects (the products), RelatingProcess (the task).
            2 => {
                if let Some(task) = e.get(6).and_then(AttributeValue::as_entity_ref) {
                    for p in refs(&e, 4) {
                        input_of.insert(task, p);
                    }
                }
            }
            // RelatedObjects (the tasks), RelatingProduct.
            _ => {
                if let Some(product) = e.get(6).and_then(AttributeValue::as_entity_ref) {
                    for t in refs(&e, 4) {
                        product_of.insert(t, product);
                    }
                }
            }
        }
    }
    let id_of = &model.element_ids;
    tasks
        .into_iter()
        .filter(|(_, e)| e.get(12).and_then(AttributeValue::as_enum).is_some_and(|v| v.trim_matches('.') == "INSTALLATION"))
        .filter_map(|(id, e)| {
            let target = id_of.get(input_of.get(&id)?)?.to_string();
            let destination = id_of.get(product_of.get(&id)?)?.to_string();
            let time = e.get(11).and_then(AttributeValue::as_entity_ref).and_then(|t| times.get(&t));
            Some(ReadTask {
                global_id: attribute(&e, Some(0)).unwrap_or_default(),
                name: attribute(&e, Some(2)),
                target,
                destination,
                status: attribute(&e, Some(7)).as_deref().and_then(TaskStatus::parse),
                actual_start: time.and_then(|t| attribute(t, Some(16))),
                actual_finish: time.and_then(|t| attribute(t, Some(17))),
            })
        })
        .collect()
}

/// Where the DATA section's `ENDSEC;` starts (keywords in any case; the
/// file is searched in place, not copied).
fn data_end(file: &str) -> Option<usize> {
    let bytes = file.as_bytes();
    let find = |needle: &str, from: usize| {
        bytes[from..].windows(needle.len()).position(|w| w.eq_ignore_ascii_case(needle.as_bytes())).map(|i| from + i)
    };
    let data = find("\nDATA;", 0).or_else(|| find("DATA;", 0))?;
    let end = find("ENDSEC;", data)?;
    // At the start of its line, after the last record.
    Some(file[..end].rfind('\n').map_or(end, |n| n + 1))
}

/// An `IfcDateTime` in UTC: `2026-12-18T08:30:05Z`.
pub fn date_time(ms: i64) -> String {
    let secs = ms.div_euclid(1000);
    let (days, rest) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let (y, m, d) = civil(days);
    format!("{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z", rest / 3600, rest % 3600 / 60, rest % 60)
}

/// An `IfcDuration` (ISO 8601) of whole seconds: `PT1M5S`.
pub fn iso_duration(secs: i64) -> String {
    let (h, m, s) = (secs / 3600, secs % 3600 / 60, secs % 60);
    let mut out = String::from("PT");
    if h > 0 {
        let _ = write!(out, "{h}H");
    }
    if m > 0 {
        let _ = write!(out, "{m}M");
    }
    if s > 0 || (h == 0 && m == 0) {
        let _ = write!(out, "{s}S");
    }
    out
}

/// Days since 1970-01-01 as a proleptic Gregorian date (H. Hinnant's
/// `civil_from_days`).
fn civil(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}
