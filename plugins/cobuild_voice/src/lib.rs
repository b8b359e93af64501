//! # cobuild_voice — push-to-talk speech, transcribed locally
//!
//! The voice side of Cobuild: the [`Transcript`] message that fills the chat
//! input, the [`VoiceStatus`] the chat panel shows, and the settings (model file,
//! language, push-to-talk key, longest utterance).
//!
//! What is here now: those types, the plugin, and [`capture`]: push-to-talk
//! utterances with a pre-roll and a longest length, downmixed and resampled to
//! 16 kHz, with a live level. The plugin still reports voice as unavailable,
//! with the reason, so the rest of the app keeps working by typing; the
//! microphone (cpal), VAD and whisper transcription arrive with the voice issue.

pub mod capture;
#[cfg(feature = "whisper")]
pub mod ct2;
#[cfg(feature = "whisper")]
pub mod recognizer;

use std::path::PathBuf;
use std::time::Duration;

use bevy::prelude::*;

/// What the recogniser heard.
#[derive(Message, Clone, Debug, PartialEq)]
pub struct Transcript {
    pub text: String,
    /// 0..1, from the decoder's token probabilities.
    pub confidence: f32,
    /// Length of the utterance.
    pub duration: Duration,
}

/// The push-to-talk control went down (`pressed`) or up: from the chat panel's
/// Talk button, its key, or a controller button. Capture runs while it is held.
#[derive(Message, Clone, Copy, Debug, PartialEq, Eq)]
pub struct PushToTalk {
    pub pressed: bool,
}

/// What the voice input is doing, for the chat panel.
#[derive(Resource, Clone, Debug, PartialEq)]
pub enum VoiceStatus {
    /// Voice input can't be used; the reason is shown to the worker.
    Unavailable(String),
    Idle,
    Listening {
        level: f32,
    },
    Transcribing,
}

#[derive(Clone, Debug, Resource)]
pub struct VoiceSettings {
    /// A whisper.cpp ggml model file.
    pub model: Option<PathBuf>,
    /// Spoken language (ISO 639-1).
    pub language: String,
    /// The push-to-talk key (held). Not Space: the worker may be typing.
    pub push_to_talk: KeyCode,
    pub max_utterance: Duration,
}

impl Default for VoiceSettings {
    fn default() -> Self {
        VoiceSettings {
            model: None,
            language: "en".into(),
            push_to_talk: KeyCode::F1,
            max_utterance: Duration::from_secs(15),
        }
    }
}

#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub enum VoiceSet {
    /// Where [`Transcript`]s are written.
    Transcribe,
}

#[derive(Default)]
pub struct VoicePlugin {
    pub settings: VoiceSettings,
}

impl Plugin for VoicePlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(self.settings.clone())
            .insert_resource(VoiceStatus::Unavailable(
                "not in this build yet; type instead".into(),
            ))
            .add_message::<Transcript>()
            .add_message::<PushToTalk>();
    }
}

pub mod prelude {
    pub use crate::{PushToTalk, Transcript, VoicePlugin, VoiceSet, VoiceSettings, VoiceStatus};
}
