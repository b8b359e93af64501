//! The status line along the bottom of the window: the site, how many panels
//! are installed (the session's state), the mode, the journal, what the mouse
//! points at, BIM loads in progress, each robot's people monitor (RUNNING,
//! SLOWED n %, STOPPED: person …, with Resume enabled only when it is clear),
//! and the start-up notice.

use bevy::prelude::*;
use bevy_egui::input::EguiWantsInput;
use bevy_egui::{EguiContexts, egui};

use cobuild_pointer::{Hover, PointerSource};
use cobuild_session::SiteTasks;

use cobuild_robot::people::{ResumeRobot, SafetyMonitor};
use cobuild_robot::separation::SafetyState;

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
    monitors: Query<(Entity, &SafetyMonitor, Option<&cobuild_session::RobotName>)>,
    conflicts: Query<&cobuild_plugins::robot::conflict::PathConflict>,
    mut resume: MessageWriter<ResumeRobot>,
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
            people_states(ui, &monitors, &conflicts, &mut resume);
            if let Some(n) = &session.notice {
                ui.separator();
                ui.colored_label(egui::Color32::from_rgb(200, 120, 0), n);
            }
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                // Cut short where the line is full (never drawn over the states).
                let hint = "click select · Esc clear · F3 stop robot · right-drag orbit · middle-drag pan · wheel zoom · Home reset";
                ui.add(egui::Label::new(egui::RichText::new(hint).weak()).truncate());
            });
        });
    });
    Ok(())
}

/// Each robot's people monitor: "nobody tracked" where no source of people
/// is configured; else its state, coloured, and after a protective stop a
/// Resume enabled only once everyone is clear for long enough.
fn people_states(
    ui: &mut egui::Ui,
    monitors: &Query<(Entity, &SafetyMonitor, Option<&cobuild_session::RobotName>)>,
    conflicts: &Query<&cobuild_plugins::robot::conflict::PathConflict>,
    resume: &mut MessageWriter<ResumeRobot>,
) {
    if monitors.iter().all(|(_, m, _)| *m.state() == SafetyState::Untracked) {
        if !monitors.is_empty() {
            ui.separator();
            ui.weak("people: nobody tracked");
        }
        return;
    }
    let several = monitors.iter().count() > 1;
    for (e, m, name) in monitors {
        ui.separator();
        let who = name.filter(|_| several).map_or(String::new(), |n| format!("{}: ", n.0));
        let color = match m.state() {
            SafetyState::Running | SafetyState::Untracked => egui::Color32::from_rgb(40, 140, 60),
            SafetyState::Slowed { .. } => egui::Color32::from_rgb(200, 120, 0),
            SafetyState::Stopped(_) => egui::Color32::from_rgb(190, 30, 30),
        };
        ui.colored_label(color, format!("{who}{}", m.state().line()));
        if let Ok(c) = conflicts.get(e) {
            ui.colored_label(
                egui::Color32::from_rgb(200, 120, 0),
                format!("path passes {:.1} m from {} (needs {:.1} m)", c.distance, c.person, c.needed),
            );
        }
        if m.state().is_stopped()
            && ui
                .add_enabled(m.can_resume(), egui::Button::new("Resume"))
                .on_disabled_hover_text("not while anyone is near the robot, nor before a second clear")
                .clicked()
        {
            resume.write(ResumeRobot(Some(e)));
        }
    }
}
