//! # cobuild_chat — the chat panel
//!
//! The paper's chat panel, drawn with egui: a time bar at the top (session time
//! and the current task's time), the message area (worker and robot bubbles,
//! auto-scroll, the robot's reply as it streams, "thinking…"), the selection
//! chips ("panel 501", "stud 602", each removable), the input field (typed, or
//! filled by a transcript, always editable), and **Send** and **Approve** at the
//! lower right. Approve is disabled, visibly, unless the dialogue is confirmed.
//! Keys: Enter sends, F2 approves, F1 held talks (configurable). The Talk button
//! (held) and the key send `cobuild_voice::PushToTalk`; the line beside it shows
//! `VoiceStatus` ("listening…" with a level meter, "transcribing…", or why voice
//! is unavailable), and a `Transcript` fills the input, still editable.
//!
//! The panel takes its data from `cobuild_dialogue`'s [`Dialogue`] resource and
//! messages, and writes [`SendMessage`] and [`ApproveRequested`]; nothing in it
//! knows how replies are made. Its state logic ([`ChatState`], [`bubbles`],
//! [`time_bar`]) is plain and tested without rendering.
//!
//! Docked beside the 3D view on the desktop; in VR the same contents (plus a
//! keypad) on a world-space quad ([`world`]): egui renders it to a texture, and
//! a controller ray hitting the quad becomes egui pointer events.

pub mod world;

use std::time::Duration;

use bevy::prelude::*;
use bevy_egui::{EguiContexts, EguiPrimaryContextPass, egui};
use cobuild_dialogue::composer::Selection;
use cobuild_dialogue::conversation::Speaker;
use cobuild_dialogue::{
    ApprovalState, ApproveRequested, Dialogue, DialogueSystems, SendMessage, StopRequested,
    TaskApproved, TaskEnded,
};
use cobuild_pointer::{ClearSelection, Selected};
use cobuild_task::Task;
use cobuild_voice::{PushToTalk, Transcript, VoiceNotice, VoiceStatus};

#[derive(Clone, Debug, Resource)]
pub struct ChatSettings {
    /// Width of the docked panel, in logical pixels.
    pub panel_width: f32,
    pub approve_key: KeyCode,
    /// Held to talk (push-to-talk).
    pub talk_key: KeyCode,
    /// The words for the site's elements on chips and labels ("panel 501",
    /// "stud 602" in drywall); the session sets the site's.
    pub trade: cobuild_task::Trade,
}

impl Default for ChatSettings {
    fn default() -> Self {
        ChatSettings {
            panel_width: 380.0,
            approve_key: KeyCode::F2,
            talk_key: KeyCode::F1,
            trade: cobuild_task::Trade::default(),
        }
    }
}

#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub enum ChatSystems {
    /// The world panel follows its anchor and takes the controllers' rays
    /// that hit it (before the pointer selects what is behind it).
    Panel,
    /// Selections become chips; keys become actions (before the dialogue answers).
    Input,
    /// The panel is drawn (egui pass).
    Ui,
}

/// What the panel holds between frames.
#[derive(Resource, Debug)]
pub struct ChatState {
    /// The input field: typed, or filled by a transcript.
    pub input: String,
    /// What was pointed at, shown as chips, sent with the next message.
    pub chips: Vec<Selection>,
    /// The Talk button is held down.
    pub talk_held: bool,
    /// When the current task was approved (app time).
    task_started: Option<(Task, Duration)>,
    /// Show the planned motion as a ghost before approval (the toggle).
    pub preview_motion: bool,
    /// A line about the robot (planning, under way, why it can't): the
    /// latest a robot said (its `cobuild_session::RobotLine`); shown under
    /// the time bar.
    pub robot_status: Option<String>,
    /// What the other workers' robots are doing (`cobuild_session::SiteActivity`);
    /// shown under the robot's line.
    pub site_activity: Vec<String>,
    /// The voice input's last notice ("didn't catch that") and when (app
    /// time); shown under the Talk row for a few seconds.
    pub voice_note: Option<(String, Duration)>,
}

/// How long a [`VoiceNotice`] stays under the Talk row.
pub const VOICE_NOTE_FOR: Duration = Duration::from_secs(8);

impl Default for ChatState {
    fn default() -> Self {
        ChatState {
            input: String::new(),
            chips: Vec::new(),
            talk_held: false,
            task_started: None,
            preview_motion: true,
            robot_status: None,
            site_activity: Vec::new(),
            voice_note: None,
        }
    }
}

impl ChatState {
    /// A selection: adds a chip (once); a deselection removes it.
    pub fn select(&mut self, selection: Selection, selected: bool) {
        self.chips.retain(|c| c.element_id != selection.element_id);
        if selected {
            self.chips.push(selection);
        }
    }

    pub fn remove_chip(&mut self, index: usize) {
        if index < self.chips.len() {
            self.chips.remove(index);
        }
    }

    /// "panel 501", "stud 602", in the trade's nouns.
    pub fn chip_label(s: &Selection, trade: &cobuild_task::Trade) -> String {
        match s.role {
            // A robot by its name ("robot2").
            cobuild_task::Role::Robot => s.element_id.to_string(),
            role => format!("{} {}", trade.noun(role), s.element_id),
        }
    }

    /// Send: the input and the chips go out; both are cleared. An empty message
    /// goes too (the robot asks how it can help).
    pub fn take_message(&mut self) -> SendMessage {
        SendMessage {
            text: std::mem::take(&mut self.input).trim().to_owned(),
            selections: std::mem::take(&mut self.chips),
        }
    }

    /// A transcript fills the input, where the worker can still edit it.
    pub fn set_transcript(&mut self, text: &str) {
        self.input = text.trim().to_owned();
    }
}

/// One bubble of the message area.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Bubble {
    pub speaker: Speaker,
    pub text: String,
    /// Still coming in (or "thinking…").
    pub live: bool,
}

/// The message area's bubbles: the conversation, then the reply being made.
pub fn bubbles(d: &Dialogue) -> Vec<Bubble> {
    let mut out: Vec<Bubble> = d
        .messages
        .iter()
        .map(|m| Bubble {
            speaker: m.speaker,
            text: m.text.clone(),
            live: false,
        })
        .collect();
    if d.thinking() {
        let text = match d.streaming.as_deref() {
            Some(s) if !s.is_empty() => s.to_owned(),
            _ => "thinking…".to_owned(),
        };
        out.push(Bubble {
            speaker: Speaker::Robot,
            text,
            live: true,
        });
    }
    out
}

fn clock(d: Duration) -> String {
    let s = d.as_secs();
    if s >= 3600 {
        format!("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60)
    } else {
        format!("{:02}:{:02}", s / 60, s % 60)
    }
}

/// The step of an approved sequence: "Step 2 of 3: panel 503 → stud 608",
/// and "stopped" while it waits for resume, skip or cancel; `None` for a
/// sequence not approved yet (its list is in the chat) or none.
pub fn sequence_line(sequence: Option<&cobuild_dialogue::sequence::Sequence>, trade: &cobuild_task::Trade) -> Option<String> {
    let s = sequence.filter(|s| s.approved)?;
    let t = s.current()?;
    let line = format!(
        "Step {} of {}: {} {} → {} {}",
        s.at + 1,
        s.steps.len(),
        trade.target.noun,
        t.target,
        trade.destination.noun,
        t.destination
    );
    Some(if s.paused { format!("{line} — stopped: say resume, skip or cancel") } else { line })
}

/// The time bar: "Session 03:12 · Task 00:41" (no task: "Task —").
pub fn time_bar(session: Duration, task: Option<Duration>) -> String {
    format!(
        "Session {} · Task {}",
        clock(session),
        task.map(clock).unwrap_or_else(|| "—".into())
    )
}

#[derive(Default)]
pub struct ChatPlugin {
    pub settings: ChatSettings,
}

impl Plugin for ChatPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(self.settings.clone())
            .init_resource::<ChatState>()
            .add_message::<Selected>()
            .add_message::<PushToTalk>()
            .add_message::<Transcript>()
            .add_message::<VoiceNotice>()
            .add_message::<SendMessage>()
            .add_message::<ClearSelection>()
            .add_message::<FlagRequested>()
            .add_message::<ApproveRequested>()
            .add_message::<StopRequested>()
            // The chips of a frame are what the pointer selected in it.
            .configure_sets(
                Update,
                (
                    ChatSystems::Panel.before(cobuild_pointer::PointerSystems::Select),
                    ChatSystems::Input
                        .after(cobuild_pointer::PointerSystems::Select)
                        .before(DialogueSystems::Respond),
                ),
            )
            .add_systems(
                Update,
                (
                    collect_selections,
                    approve_key,
                    talk_key,
                    take_transcripts,
                    take_voice_notes,
                    task_clock,
                    follow_robot_lines,
                    follow_site_activity,
                    clear_after_send,
                )
                    .in_set(ChatSystems::Input),
            )
            .add_systems(
                EguiPrimaryContextPass,
                chat_panel
                    .in_set(ChatSystems::Ui)
                    .run_if(resource_exists::<Dialogue>),
            )
            .add_systems(
                EguiPrimaryContextPass,
                hover_label
                    .in_set(ChatSystems::Ui)
                    .run_if(resource_exists::<cobuild_pointer::Hover>),
            );
        world::build(app);
    }
}

/// The label beside the mouse over a pointable element: its ID, role and name
/// ("panel 501 · Drywall panel 501"), in the trade's nouns.
pub fn hover_label_text(p: &cobuild_pointer::Pointable, name: Option<&str>, trade: &cobuild_task::Trade) -> String {
    let head = format!("{} {}", trade.noun(p.role), p.id);
    match name {
        Some(n) if !n.is_empty() && n != p.id => format!("{head} · {n}"),
        _ => head,
    }
}

fn hover_label(
    mut contexts: EguiContexts,
    hover: Res<cobuild_pointer::Hover>,
    names: Query<&Name>,
    settings: Res<ChatSettings>,
) -> Result {
    let Some((entity, p)) = hover.0.get(&cobuild_pointer::PointerSource::Mouse) else {
        return Ok(());
    };
    let ctx = contexts.ctx_mut()?;
    let Some(at) = ctx.pointer_hover_pos() else {
        return Ok(());
    };
    let text = hover_label_text(p, names.get(*entity).ok().map(|n| n.as_str()), &settings.trade);
    egui::Area::new(egui::Id::new("cobuild-hover-label"))
        .fixed_pos(at + egui::vec2(16.0, 12.0))
        .order(egui::Order::Tooltip)
        .interactable(false)
        .show(ctx, |ui| {
            egui::Frame::popup(ui.style()).show(ui, |ui| {
                ui.label(egui::RichText::new(text).strong());
            });
        });
    Ok(())
}

fn collect_selections(
    mut selected: MessageReader<Selected>,
    mut chat: ResMut<ChatState>,
    settings: Res<ChatSettings>,
) {
    for s in selected.read() {
        let selection = Selection::new(s.element_id.as_str(), s.role);
        let label = ChatState::chip_label(&selection, &settings.trade);
        chat.select(selection, s.selected);
        debug!("chat: {label} {} the message", if s.selected { "joins" } else { "leaves" });
    }
}

/// The talk key, held: push-to-talk down and up (not while voice is unavailable).
fn talk_key(
    keys: Option<Res<ButtonInput<KeyCode>>>,
    settings: Res<ChatSettings>,
    status: Option<Res<VoiceStatus>>,
    mut out: MessageWriter<PushToTalk>,
) {
    let Some(keys) = keys else { return };
    if matches!(
        status.as_deref(),
        Some(VoiceStatus::Unavailable(_) | VoiceStatus::Paused(_))
    ) {
        return;
    }
    if keys.just_pressed(settings.talk_key) {
        out.write(PushToTalk { pressed: true });
    }
    if keys.just_released(settings.talk_key) {
        out.write(PushToTalk { pressed: false });
    }
}

/// A message sent with chips takes the selection with it: what was pointed at
/// is cleared, so the next pointing starts afresh (clicking 501 again selects
/// it, rather than deselecting a selection that is no longer on screen).
fn clear_after_send(mut sent: MessageReader<SendMessage>, mut clear: MessageWriter<ClearSelection>) {
    if sent.read().fold(false, |any, m| any | !m.selections.is_empty()) {
        clear.write(ClearSelection { pointer: cobuild_pointer::PointerSource::Mouse });
    }
}

/// What was heard fills the input, to be read, edited and sent — but a stop
/// ("stop", "wait!", in the worker's language) is sent at once, the input
/// left as it was: the robots halt now, not once the worker presses Send.
fn take_transcripts(
    mut heard: MessageReader<Transcript>,
    mut chat: ResMut<ChatState>,
    dialogue: Option<Res<Dialogue>>,
    mut send: MessageWriter<SendMessage>,
) {
    for t in heard.read() {
        if dialogue.as_ref().is_some_and(|d| d.hears_stop(&t.text)) {
            info!("chat: heard {:?}: sent at once", t.text);
            send.write(SendMessage { text: t.text.clone(), selections: Vec::new() });
            continue;
        }
        chat.set_transcript(&t.text);
        debug!("chat: the input is now {:?}", chat.input);
    }
}

fn take_voice_notes(mut notes: MessageReader<VoiceNotice>, mut chat: ResMut<ChatState>, time: Res<Time>) {
    for n in notes.read() {
        chat.voice_note = Some((n.0.clone(), time.elapsed()));
    }
}

/// The talk control's line: what the voice input is doing, and the level meter
/// (0..1) while listening.
pub fn voice_line(status: Option<&VoiceStatus>, talk_key: KeyCode) -> (String, Option<f32>, bool) {
    let key = format!("{talk_key:?}");
    match status {
        None => ("voice off".into(), None, false),
        Some(VoiceStatus::Unavailable(why)) => (format!("voice unavailable: {why}"), None, false),
        // What is said while the model loads is kept and transcribed after.
        Some(VoiceStatus::Loading) => ("loading the speech model…".into(), None, true),
        Some(VoiceStatus::Idle) => (format!("hold Talk or {key} to speak"), None, true),
        Some(VoiceStatus::Listening { level }) => {
            ("listening…".into(), Some(level.clamp(0.0, 1.0)), true)
        }
        Some(VoiceStatus::Transcribing) => ("transcribing…".into(), None, true),
        Some(VoiceStatus::Paused(why)) => (format!("voice paused: {why}"), None, false),
    }
}

fn approve_key(
    keys: Option<Res<ButtonInput<KeyCode>>>,
    settings: Res<ChatSettings>,
    dialogue: Option<Res<Dialogue>>,
    mut approve: MessageWriter<ApproveRequested>,
) {
    if let (Some(keys), Some(d)) = (keys, dialogue)
        && keys.just_pressed(settings.approve_key)
        && d.can_approve()
    {
        approve.write(ApproveRequested);
    }
}

/// The robots' lines as they change: with one robot, its latest; with
/// several, each robot's, a line each, by name in name order ("robot2:
/// Installing …").
fn follow_robot_lines(
    mut chat: ResMut<ChatState>,
    changed: Query<(), Changed<cobuild_session::RobotLine>>,
    lines: Query<(Entity, &cobuild_session::RobotLine, Option<&cobuild_session::RobotName>)>,
) {
    if changed.is_empty() {
        return;
    }
    let mut all: Vec<(Entity, &cobuild_session::RobotLine, Option<&cobuild_session::RobotName>)> = lines.iter().collect();
    let status = if all.len() > 1 {
        // By name, so each keeps its place.
        all.sort_by(|a, b| (a.2.is_none(), a.2.map(|n| &n.0), a.0).cmp(&(b.2.is_none(), b.2.map(|n| &n.0), b.0)));
        let named: Vec<String> = all
            .iter()
            .filter_map(|(_, line, name)| {
                let said = line.0.as_deref()?;
                Some(match name {
                    Some(n) => format!("{}: {said}", n.0),
                    None => said.to_owned(),
                })
            })
            .collect();
        (!named.is_empty()).then(|| named.join("\n"))
    } else {
        all.first().and_then(|(_, line, _)| line.0.clone())
    };
    if chat.robot_status != status {
        chat.robot_status = status;
    }
}

/// The other robots' lines, as the site authority's glue keeps them.
fn follow_site_activity(mut chat: ResMut<ChatState>, activity: Option<Res<cobuild_session::SiteActivity>>) {
    let Some(a) = activity.filter(|a| a.is_changed()) else { return };
    if chat.site_activity != a.0 {
        chat.site_activity = a.0.clone();
    }
}

fn task_clock(
    mut chat: ResMut<ChatState>,
    time: Res<Time>,
    mut approved: MessageReader<TaskApproved>,
    mut ended: MessageReader<TaskEnded>,
) {
    for a in approved.read() {
        chat.task_started = Some((a.task.clone(), time.elapsed()));
    }
    let done: Vec<Task> = ended.read().map(|e| e.task.clone()).collect();
    if chat
        .task_started
        .as_ref()
        .is_some_and(|(t, _)| done.contains(t))
    {
        chat.task_started = None;
    }
}

fn chat_panel(
    mut contexts: EguiContexts,
    mut chat: ResMut<ChatState>,
    dialogue: Res<Dialogue>,
    settings: Res<ChatSettings>,
    time: Res<Time>,
    voice: Option<Res<VoiceStatus>>,
    mut out: ChatOut,
) -> Result {
    let mut root = viewport_ui(contexts.ctx_mut()?, "cobuild-chat");
    let now = time.elapsed();
    let mut actions = ChatActions::default();
    egui::Panel::right("chat")
        .default_size(settings.panel_width)
        .resizable(true)
        .show(&mut root, |ui| {
            actions = chat_contents(
                ui,
                &mut chat,
                &dialogue,
                (voice.as_deref(), &settings),
                now,
                false,
            );
        });
    actions.write(&mut out);
    Ok(())
}

/// What the worker did in the panel this frame.
#[derive(Default, Debug)]
pub struct ChatActions {
    pub send: Option<SendMessage>,
    pub approve: bool,
    /// Stop was pressed.
    pub stop: bool,
    /// Flag was pressed: the robot's last refusal is to be an issue.
    pub flag: bool,
    /// Where Flag was drawn, in egui points.
    pub flag_rect: Option<egui::Rect>,
    /// The Talk button went down (`Some(true)`) or up (`Some(false)`).
    pub talk: Option<bool>,
    /// Where Approve was drawn, in egui points.
    pub approve_rect: Option<egui::Rect>,
    /// How big the text that has to be read was drawn.
    pub text: TextSizes,
}

/// The font sizes (egui points, the em of the font) the panel's text was
/// drawn at last frame: what a legibility check needs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TextSizes {
    /// The time bar ("Session 00:42 · Task 00:10").
    pub time_bar: Option<f32>,
    /// The robot's status line under it (what the arm is doing).
    pub robot_status: Option<f32>,
    /// The robot's latest reply in the message area.
    pub reply: Option<f32>,
}

/// `text` laid out as a label would be, at the width left in `ui`.
fn laid_out(ui: &egui::Ui, text: egui::RichText, wrap: egui::TextWrapMode) -> std::sync::Arc<egui::Galley> {
    egui::WidgetText::from(text).into_galley(
        ui,
        Some(wrap),
        ui.available_width(),
        egui::TextStyle::Body,
    )
}

fn font_size(galley: &egui::Galley) -> Option<f32> {
    galley.job.sections.first().map(|s| s.format.font_id.size)
}

/// The worker flagged the robot's last refusal (the chat's Flag button):
/// whoever keeps issues records it (the Cobuild app: for BCF).
#[derive(Message, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FlagRequested;

/// Where the panel's actions go.
#[derive(bevy::ecs::system::SystemParam)]
pub struct ChatOut<'w> {
    send: MessageWriter<'w, SendMessage>,
    approve: MessageWriter<'w, ApproveRequested>,
    talk: MessageWriter<'w, PushToTalk>,
    stop: MessageWriter<'w, StopRequested>,
    flag: MessageWriter<'w, FlagRequested>,
}

impl ChatActions {
    pub fn write(self, out: &mut ChatOut) {
        if let Some(m) = self.send {
            out.send.write(m);
        }
        if self.approve {
            out.approve.write(ApproveRequested);
        }
        if self.stop {
            out.stop.write(StopRequested);
        }
        if self.flag {
            out.flag.write(FlagRequested);
        }
        if let Some(pressed) = self.talk {
            out.talk.write(PushToTalk { pressed });
        }
    }
}

/// Whether the robot's last answer is a refusal (what Flag marks).
pub fn last_is_refusal(dialogue: &Dialogue) -> bool {
    dialogue
        .messages
        .iter()
        .rev()
        .find(|m| m.speaker == Speaker::Robot)
        .is_some_and(|m| matches!(m.verdict, Some(cobuild_dialogue::conversation::Verdict::Reject(_))))
}

/// The panel's contents, for the docked desktop panel and the world-space one
/// (which adds a keypad: there is no keyboard in VR), with the voice input's
/// state and the chat's settings (the talk key, the trade's nouns).
pub fn chat_contents(
    ui: &mut egui::Ui,
    chat: &mut ChatState,
    dialogue: &Dialogue,
    (voice, settings): (Option<&VoiceStatus>, &ChatSettings),
    now: Duration,
    keypad: bool,
) -> ChatActions {
    let mut actions = ChatActions::default();
    // Time bar.
    let task = chat
        .task_started
        .as_ref()
        .map(|(_, at)| now.saturating_sub(*at));
    ui.horizontal(|ui| {
        ui.strong("Robot assistant");
        ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
            let bar = laid_out(
                ui,
                egui::RichText::new(time_bar(now, task)).monospace(),
                egui::TextWrapMode::Extend,
            );
            actions.text.time_bar = font_size(&bar);
            ui.label(bar);
        });
    });
    if let Some(step) = sequence_line(dialogue.sequence.as_ref(), &settings.trade) {
        ui.label(egui::RichText::new(step).strong());
    }
    if let Some(line) = &chat.robot_status {
        let status = laid_out(ui, egui::RichText::new(line).small(), egui::TextWrapMode::Wrap);
        actions.text.robot_status = font_size(&status);
        ui.label(status);
    }
    for other in &chat.site_activity {
        ui.label(egui::RichText::new(format!("On the site: {other}")).small().weak());
    }
    ui.separator();
    // Bottom: chips, input, buttons (laid out first so the messages take the rest).
    egui::Panel::bottom("chat-input").show(ui, |ui| {
        if !chat.chips.is_empty() {
            ui.horizontal_wrapped(|ui| {
                let mut remove = None;
                for (i, c) in chat.chips.iter().enumerate() {
                    if ui
                        .button(format!("{} ×", ChatState::chip_label(c, &settings.trade)))
                        .on_hover_text("remove")
                        .clicked()
                    {
                        remove = Some(i);
                    }
                }
                if let Some(i) = remove {
                    chat.remove_chip(i);
                }
            });
        }
        let input = ui.add(
            egui::TextEdit::singleline(&mut chat.input)
                .hint_text("Say or type an instruction…")
                .desired_width(f32::INFINITY),
        );
        let enter = input.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
        if keypad {
            ui.horizontal_wrapped(|ui| {
                for key in KEYPAD {
                    if ui.button(key).clicked() {
                        press_key(&mut chat.input, key);
                    }
                }
            });
        }
        // Push-to-talk: held down while speaking, with what the voice input does.
        let (line, level, enabled) = voice_line(voice, settings.talk_key);
        ui.horizontal(|ui| {
            let talk = ui.add_enabled(enabled, egui::Button::new("🎤 Talk").sense(egui::Sense::drag()));
            let held = talk.is_pointer_button_down_on();
            if held != chat.talk_held {
                chat.talk_held = held;
                actions.talk = Some(held);
            }
            match level {
                Some(l) => {
                    ui.add(egui::ProgressBar::new(l).desired_width(80.0).text(line));
                }
                None => {
                    // Truncated to the panel's width; the whole line on hover.
                    ui.add(egui::Label::new(egui::RichText::new(&line).weak()).truncate())
                        .on_hover_text(&line);
                }
            }
        });
        if let Some((note, at)) = &chat.voice_note
            && now.saturating_sub(*at) < VOICE_NOTE_FOR
        {
            ui.add(egui::Label::new(egui::RichText::new(note).small().italics()).wrap());
        }
        ui.horizontal(|ui| {
            ui.checkbox(&mut chat.preview_motion, "Preview motion")
                .on_hover_text("Show the planned motion as a ghost of the robot before you approve");
            let moving = matches!(
                dialogue.approval,
                ApprovalState::Approved { .. } | ApprovalState::Executing { .. }
            );
            let stop = ui
                .add_enabled(moving, egui::Button::new("■ Stop").fill(egui::Color32::from_rgb(150, 30, 30)))
                .on_hover_text("Halt the robot now (F3)");
            if stop.clicked() {
                actions.stop = true;
            }
            let flag = ui
                .add_enabled(last_is_refusal(dialogue), egui::Button::new("⚑ Flag"))
                .on_hover_text("Keep this refusal as an issue for the BIM team (F10)")
                .on_disabled_hover_text("Flag marks a refusal of the robot's as an issue");
            if flag.clicked() {
                actions.flag = true;
            }
            actions.flag_rect = Some(flag.rect);
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                let can_approve = dialogue.can_approve();
                let approve_btn = ui
                    .add_enabled(can_approve, egui::Button::new("Approve"))
                    .on_disabled_hover_text("Approve is possible after the robot says OKAY!!!");
                if approve_btn.clicked() {
                    actions.approve = true;
                }
                actions.approve_rect = Some(approve_btn.rect);
                let send_btn = ui.add_enabled(!dialogue.thinking(), egui::Button::new("Send"));
                if (send_btn.clicked() || enter) && !dialogue.thinking() {
                    actions.send = Some(chat.take_message());
                    if !keypad {
                        input.request_focus();
                    }
                }
            });
        });
    });
    // Messages.
    egui::ScrollArea::vertical()
        .stick_to_bottom(true)
        .auto_shrink([false, false])
        .show(ui, |ui| {
            for b in bubbles(dialogue) {
                let (align, fill) = match b.speaker {
                    Speaker::Worker => (egui::Align::Max, egui::Color32::from_rgb(40, 90, 160)),
                    Speaker::Robot => (egui::Align::Min, egui::Color32::from_rgb(60, 60, 66)),
                };
                ui.with_layout(egui::Layout::top_down(align), |ui| {
                    egui::Frame::new()
                        .fill(fill)
                        .corner_radius(8.0)
                        .inner_margin(8.0)
                        .show(ui, |ui| {
                            ui.set_max_width(ui.available_width() * 0.85);
                            let text = egui::RichText::new(&b.text).color(egui::Color32::WHITE);
                            let text = if b.live { text.italics() } else { text };
                            if b.speaker == Speaker::Robot {
                                // Left-aligned, as the label would lay it out.
                                let text = laid_out(ui, text, egui::TextWrapMode::Wrap);
                                actions.text.reply = font_size(&text);
                                ui.label(text);
                            } else {
                                ui.label(text);
                            }
                        });
                });
                ui.add_space(4.0);
            }
        });
    actions
}

/// The world-space panel's keypad: digits for IDs, a space, a backspace, "yes"
/// and "no" for confirmations.
pub const KEYPAD: [&str; 15] = [
    "1", "2", "3", "4", "5", "6", "7", "8", "9", "0", "space", "⌫", "clear", "yes", "no",
];

/// What a keypad key does to the input text.
pub fn press_key(input: &mut String, key: &str) {
    match key {
        "⌫" => {
            input.pop();
        }
        "clear" => input.clear(),
        "space" => input.push(' '),
        "yes" | "no" => {
            if !input.is_empty() && !input.ends_with(' ') {
                input.push(' ');
            }
            input.push_str(key);
        }
        digit => input.push_str(digit),
    }
}

/// A `Ui` over the whole window, for docking panels into (egui 0.36 shows panels
/// inside a `Ui`). Each caller names its own `id`.
pub fn viewport_ui(ctx: &egui::Context, id: &str) -> egui::Ui {
    egui::Ui::new(
        ctx.clone(),
        egui::Id::new(id),
        egui::UiBuilder::new()
            .layer_id(egui::LayerId::background())
            .max_rect(ctx.viewport_rect()),
    )
}

pub mod prelude {
    pub use crate::world::{Legibility, WorldChatPanel, WorldChatPass, spawn_world_panel};
    pub use crate::{Bubble, ChatPlugin, ChatSystems, ChatSettings, ChatState, FlagRequested, TextSizes, bubbles, time_bar};
}
