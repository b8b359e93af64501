//! The plugin's systems: the microphone and transcriber threads, driven from
//! [`PushToTalk`] and polled each frame (never blocking the frame).

use std::time::Instant;

use bevy::prelude::*;

use crate::mic::{MicEvent, MicSettings, Microphone};
use crate::recognizer::RecognizerSettings;
use crate::worker::{Job, Outcome, Transcriber};
use crate::{
    PushToTalk, TalkMode, Transcript, VoiceNotice, VoicePause, VoicePrompt, VoiceSet,
    VoiceSettings, VoiceStatus,
};

#[derive(Resource, Default)]
struct Engine {
    transcriber: Option<Transcriber>,
    model_ready: bool,
    model_error: Option<String>,
    mic: Option<Microphone>,
    mic_open: bool,
    mic_error: Option<String>,
    /// The microphone was lost; try again then.
    reopen_at: Option<Instant>,
    recording: bool,
    level: f32,
    /// Utterances sent to the transcriber and not yet back.
    pending: usize,
}

pub(crate) fn build(app: &mut App) {
    app.init_resource::<Engine>()
        .add_systems(Startup, start)
        .add_systems(Update, run.in_set(VoiceSet::Transcribe));
}

fn mic_settings(s: &VoiceSettings) -> MicSettings {
    MicSettings {
        device: s.device.clone(),
        pre_roll: s.pre_roll,
        max_utterance: s.max_utterance,
    }
}

fn start(
    settings: Res<VoiceSettings>,
    external: Option<Res<crate::ExternalMicrophone>>,
    mut engine: ResMut<Engine>,
    mut status: ResMut<VoiceStatus>,
) {
    let Some(model) = settings.model.clone() else {
        *status = VoiceStatus::Unavailable(settings.no_model_reason.clone().unwrap_or_else(|| {
            "no whisper model configured (a whisper.cpp ggml model); type instead".into()
        }));
        return;
    };
    let r = RecognizerSettings {
        language: settings.language.clone(),
        threads: settings.threads,
        trim_audio_ctx: true,
        min_audio_ctx: settings.min_audio_ctx,
        beam_size: settings.beam_size,
        vad_model: settings.vad_model.clone(),
    };
    engine.transcriber = Some(Transcriber::spawn(model, r));
    let given = external.and_then(|e| e.0.lock().ok().and_then(|mut m| m.take()));
    engine.mic = Some(given.unwrap_or_else(|| Microphone::open(mic_settings(&settings))));
    *status = VoiceStatus::Loading;
}

fn run(
    settings: Res<VoiceSettings>,
    prompt: Res<VoicePrompt>,
    pause: Res<VoicePause>,
    mut engine: ResMut<Engine>,
    mut status: ResMut<VoiceStatus>,
    mut talk: MessageReader<PushToTalk>,
    mut heard: MessageWriter<Transcript>,
    mut notes: MessageWriter<VoiceNotice>,
) {
    let e = &mut *engine;
    if e.transcriber.is_none() {
        // No model: voice stays off with the reason `start` gave.
        talk.clear();
        return;
    }
    let outcomes = e
        .transcriber
        .as_ref()
        .map(Transcriber::outcomes)
        .unwrap_or_default();
    for o in outcomes {
        match o {
            Outcome::Ready { model, load_time } => {
                info!("voice: {} loaded in {load_time:.1?}", model.display());
                e.model_ready = true;
            }
            Outcome::LoadFailed(why) => {
                warn!("voice off: {why}");
                e.model_error = Some(why);
                e.mic = None;
            }
            Outcome::Heard { heard: h, latency } => {
                e.pending = e.pending.saturating_sub(1);
                info!(
                    "voice: {:?} ({:.0} % sure) from {:.1?} of audio, {latency:.0?} after release",
                    h.text,
                    h.confidence * 100.0,
                    h.duration
                );
                if h.text.is_empty() {
                    notes.write(VoiceNotice(
                        "didn't catch any words; hold Talk while you speak".into(),
                    ));
                } else {
                    heard.write(Transcript {
                        text: h.text,
                        confidence: h.confidence,
                        duration: h.duration,
                    });
                }
            }
            Outcome::Failed(why) => {
                e.pending = e.pending.saturating_sub(1);
                warn!("voice: {why}");
                notes.write(VoiceNotice(format!("couldn't transcribe that: {why}")));
            }
        }
    }

    let events = e.mic.as_ref().map(Microphone::events).unwrap_or_default();
    for ev in events {
        match ev {
            MicEvent::Opened {
                device,
                rate,
                channels,
                format,
            } => {
                info!("voice: listening on {device} ({rate} Hz, {channels} ch, {format})");
                if e.mic_error.take().is_some() {
                    notes.write(VoiceNotice(format!("microphone back: {device}")));
                }
                e.mic_open = true;
            }
            MicEvent::Failed(why) | MicEvent::Lost(why) => {
                if e.mic_error.is_none() {
                    warn!("voice: {why}");
                    if e.recording {
                        notes.write(VoiceNotice(format!("{why}; what you said so far is kept")));
                    }
                }
                e.mic_error = Some(why);
                e.mic = None;
                e.mic_open = false;
                e.recording = false;
                e.reopen_at = Some(Instant::now() + settings.reopen_every);
            }
            MicEvent::Level(l) => e.level = l,
            MicEvent::Utterance { utterance, ended } => {
                e.recording = false;
                if utterance.truncated {
                    notes.write(VoiceNotice(format!(
                        "stopped listening at {} s (the longest utterance)",
                        settings.max_utterance.as_secs()
                    )));
                }
                if let Some(t) = &e.transcriber {
                    t.submit(Job {
                        samples: utterance.samples,
                        ended,
                        prompt: prompt.text.clone(),
                        ids: prompt.ids.clone(),
                    });
                    e.pending += 1;
                }
            }
        }
    }
    if e.mic.is_none()
        && e.model_error.is_none()
        && e.transcriber.is_some()
        && e.reopen_at.is_some_and(|t| Instant::now() >= t)
    {
        e.reopen_at = None;
        e.mic = Some(Microphone::open(mic_settings(&settings)));
    }

    if let Some(why) = &pause.0 {
        talk.clear();
        if e.recording {
            // What was said up to here is kept and transcribed.
            if let Some(mic) = e.mic.as_ref() {
                mic.release();
            }
            e.recording = false;
            notes.write(VoiceNotice(format!("stopped listening: {why}")));
        }
    }
    for p in talk.read() {
        // Not waiting for the device to open or the model to load: what is said
        // meanwhile is recorded and transcribed once the model is there.
        let Some(mic) = e.mic.as_ref() else { continue };
        let start = match settings.mode {
            TalkMode::Hold => p.pressed,
            TalkMode::Toggle if p.pressed => !e.recording,
            TalkMode::Toggle => continue,
        };
        if start && !e.recording {
            mic.press();
            e.recording = true;
        } else if !start && e.recording {
            mic.release();
            e.recording = false;
        }
    }

    let now = if let Some(why) = &e.model_error {
        VoiceStatus::Unavailable(why.clone())
    } else if let Some(why) = &e.mic_error {
        VoiceStatus::Unavailable(format!("{why}; type instead"))
    } else if let Some(why) = &pause.0 {
        VoiceStatus::Paused(why.clone())
    } else if e.recording {
        VoiceStatus::Listening { level: e.level }
    } else if !e.model_ready || !e.mic_open {
        VoiceStatus::Loading
    } else if e.pending > 0 {
        VoiceStatus::Transcribing
    } else {
        VoiceStatus::Idle
    };
    status.set_if_neq(now);
}
