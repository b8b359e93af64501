//! The work done, exported into the site's IFC model from inside the app:
//! F9 (or an [`ExportProgress`] message) writes the model with the session
//! journal's finished tasks, as `cobuild bim export-progress` does, next to
//! the journal, and the status line says where.

use std::path::PathBuf;

use bevy::prelude::*;
use bevy_egui::input::EguiWantsInput;

use cobuild_bim::progress::ModelIds;
use cobuild_session::SessionJournal;

use super::SessionInfo;

/// The key that exports.
pub const EXPORT_KEY: KeyCode = KeyCode::F9;

/// Export the progress now, to `output` (`None`: `<journal>-progress.ifc`
/// beside the session's journal).
#[derive(Message, Clone, Debug, Default)]
pub struct ExportProgress {
    pub output: Option<PathBuf>,
}

/// The site's IFC model, for the export: the file it was read from (`None`:
/// the built-in lab) and its records' IDs (kept from the import: the model
/// itself goes into the scene). No `ids`: the site is not from IFC.
#[derive(Resource, Clone, Debug, Default)]
pub struct SiteModelFile {
    pub path: Option<PathBuf>,
    pub ids: Option<ModelIds>,
}

pub struct ProgressExportPlugin;

impl Plugin for ProgressExportPlugin {
    fn build(&self, app: &mut App) {
        app.add_message::<ExportProgress>()
            .init_resource::<SiteModelFile>()
            .add_systems(Update, (export_key, export).chain());
    }
}

fn export_key(
    keys: Option<Res<ButtonInput<KeyCode>>>,
    typing: Option<Res<EguiWantsInput>>,
    mut out: MessageWriter<ExportProgress>,
) {
    if keys.is_some_and(|k| k.just_pressed(EXPORT_KEY)) && !typing.is_some_and(|t| t.wants_any_keyboard_input()) {
        out.write(ExportProgress::default());
    }
}

fn export(
    mut asks: MessageReader<ExportProgress>,
    journal: Option<Res<SessionJournal>>,
    file: Res<SiteModelFile>,
    site: Res<cobuild_session::SiteTasks>,
    mut session: Option<ResMut<SessionInfo>>,
) {
    for ask in asks.read() {
        let result = (|| {
            let journal = journal.as_ref().ok_or("the session has no journal")?;
            let model = file.ids.as_ref().ok_or("this site is not from an IFC model")?;
            let path = journal.path();
            let output = ask.output.clone().unwrap_or_else(|| super::beside_journal(&path, "-progress.ifc"));
            let bytes = match &file.path {
                Some(p) => std::fs::read(p).map_err(|e| format!("{}: {e}", p.display()))?,
                None => crate::BUILT_IN_SITE.to_vec(),
            };
            let events = journal.events().map_err(|e| e.to_string())?;
            crate::progress_cli::write_export(model, &bytes, &events, site.site().trade(), &output)
                .map(|done| done.summary(&output))
                .map_err(|e| e.to_string())
        })();
        let line = match result {
            Ok(summary) => {
                info!("progress exported: {summary}");
                format!("progress exported: {summary}")
            }
            Err(why) => {
                warn!("progress not exported: {why}");
                format!("progress not exported: {why}")
            }
        };
        if let Some(s) = session.as_mut() {
            s.notice = Some(line);
        }
    }
}
