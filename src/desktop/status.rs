//! The status line along the bottom of the window: the site, how many panels
//! are installed (the session's state), the mode, the journal, what the mouse
//! points at, BIM loads in progress, and the start-up notice.

use bevy::prelude::*;
use bevy_egui::input::EguiWantsInput;
use bevy_egui::{EguiContexts, egui};

use cobuild_pointer::{Hover, PointerSource};
use cobuild_session::SiteTasks;

use super::SessionInfo;
use crate::camera::PointerOverUi;

pub(super) fn track_ui_pointer(wants: Option<Res<EguiWantsInput>>, mut over: ResMut<PointerOverUi>) {
    over.0 = wants.is_some_and(|w| w.wants_any_pointer_input());
}

pub(super) fn status_line(
    mut contexts: EguiContexts,
    tasks: Res<SiteTasks>,
    session: Res<SessionInfo>,
    hover: Option<Res<Hover>>,
    loads: Query<&cobuild_bim::BimLoading>,
    authority: Option<Res<cobuild_plugins::authority::SiteAuthority>>,
) -> Result {
    let mut root = cobuild_chat::viewport_ui(contexts.ctx_mut()?, "cobuild-desktop");
    egui::Panel::bottom("status").show(&mut root, |ui| {
        ui.horizontal(|ui| {
            let site = tasks.site();
            let installed = tasks.state().installed_count();
            ui.strong(format!("Site {}", site.name()));
            ui.separator();
            ui.label(format!(
                "{installed} of {} {} installed · {} {}",
                site.targets().len(),
                site.trade().target.plural,
                site.areas().len(),
                site.trade().destination.plural
            ));
            ui.separator();
            ui.label(&session.mode);
            ui.separator();
            ui.label(format!("journal {}", session.journal.display()));
            if let Some((_, p)) = hover.as_ref().and_then(|h| h.0.get(&PointerSource::Mouse)) {
                ui.separator();
                ui.strong(format!("pointing at {} {}", site.trade().noun(p.role), p.id));
            }
            for l in &loads {
                ui.separator();
                let name = std::path::Path::new(&l.source)
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| l.source.clone());
                ui.add(
                    egui::ProgressBar::new(l.progress.overall())
                        .desired_width(220.0)
                        .text(format!("{name}: {}", l.progress.phase.label())),
                );
            }
            if let Some(a) = &authority {
                ui.separator();
                match a.problem() {
                    Some(p) => {
                        ui.colored_label(egui::Color32::from_rgb(200, 120, 0), p);
                    }
                    None => {
                        let held = a.summary(site.trade());
                        let text = if held.is_empty() { "site authority: nothing under way".into() } else { held.join(" · ") };
                        ui.label(format!("{} · {text}", a.worker));
                    }
                }
            }
            if let Some(n) = &session.notice {
                ui.separator();
                ui.colored_label(egui::Color32::from_rgb(200, 120, 0), n);
            }
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                ui.weak("click select · Esc clear · F3 stop robot · right-drag orbit · middle-drag pan · wheel zoom · Home reset");
            });
        });
    });
    Ok(())
}
