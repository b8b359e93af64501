//! The capture thread on a fed source: push-to-talk, the longest utterance, and
//! a source that fails or falls silent mid-utterance (what was said is kept).

use std::time::{Duration, Instant};

use cobuild_voice::mic::{MicEvent, MicSettings, Microphone, STALL};

const RATE: u32 = 48_000;

fn tone(secs: f32) -> Vec<f32> {
    let n = (RATE as f32 * secs) as usize;
    (0..n)
        .flat_map(|i| {
            let v = 0.3 * (2.0 * std::f32::consts::PI * 300.0 * i as f32 / RATE as f32).sin();
            [v, v]
        })
        .collect()
}

/// Events until one matches (or the time is up).
fn wait_for(mic: &Microphone, within: Duration, want: impl Fn(&MicEvent) -> bool) -> Vec<MicEvent> {
    let until = Instant::now() + within;
    let mut seen = Vec::new();
    while Instant::now() < until {
        if let Some(e) = mic.next_event(Duration::from_millis(20)) {
            let done = want(&e);
            seen.push(e);
            if done {
                return seen;
            }
        }
    }
    panic!("not within {within:?}: {seen:?}");
}

fn utterance_secs(events: &[MicEvent]) -> Option<f64> {
    events.iter().find_map(|e| match e {
        MicEvent::Utterance { utterance, .. } => Some(utterance.samples.len() as f64 / 16_000.0),
        _ => None,
    })
}

#[test]
fn a_fed_source_records_between_press_and_release() {
    let settings = MicSettings {
        pre_roll: Duration::ZERO,
        ..Default::default()
    };
    let (mic, feed) = Microphone::from_source("test source", RATE, 2, settings);
    let opened = wait_for(&mic, Duration::from_secs(5), |e| {
        matches!(e, MicEvent::Opened { .. })
    });
    assert!(
        matches!(&opened[0], MicEvent::Opened { device, rate: RATE, channels: 2, .. } if device == "test source")
    );
    mic.press();
    // The press reaches the thread before the samples do.
    std::thread::sleep(Duration::from_millis(50));
    assert!(feed.samples(tone(1.5)));
    std::thread::sleep(Duration::from_millis(100));
    mic.release();
    let events = wait_for(&mic, Duration::from_secs(5), |e| {
        matches!(e, MicEvent::Utterance { .. })
    });
    let secs = utterance_secs(&events).unwrap();
    assert!((secs - 1.5).abs() < 0.02, "{secs} s");
    assert!(
        events
            .iter()
            .any(|e| matches!(e, MicEvent::Level(l) if *l > 0.5)),
        "a level while the tone plays: {events:?}"
    );
}

#[test]
fn a_source_that_fails_mid_utterance_keeps_what_was_said() {
    let (mic, feed) = Microphone::from_source("usb mic", RATE, 2, MicSettings::default());
    wait_for(&mic, Duration::from_secs(5), |e| {
        matches!(e, MicEvent::Opened { .. })
    });
    mic.press();
    std::thread::sleep(Duration::from_millis(50));
    feed.samples(tone(0.8));
    feed.fail("the device was unplugged");
    let events = wait_for(&mic, Duration::from_secs(5), |e| {
        matches!(e, MicEvent::Lost(_))
    });
    let secs = utterance_secs(&events).expect("the partial utterance comes before the loss");
    assert!((secs - 0.8).abs() < 0.02, "{secs} s");
    let MicEvent::Lost(why) = events.last().unwrap() else {
        unreachable!()
    };
    assert!(
        why.contains("usb mic") && why.contains("unplugged"),
        "{why}"
    );
}

#[test]
fn a_source_that_falls_silent_is_lost_after_the_stall_time() {
    let (mic, feed) = Microphone::from_source("bluetooth headset", RATE, 2, MicSettings::default());
    wait_for(&mic, Duration::from_secs(5), |e| {
        matches!(e, MicEvent::Opened { .. })
    });
    mic.press();
    std::thread::sleep(Duration::from_millis(50));
    feed.samples(tone(0.5));
    let t = Instant::now();
    let events = wait_for(&mic, STALL * 3, |e| matches!(e, MicEvent::Lost(_)));
    assert!(t.elapsed() >= STALL, "lost after {:?}", t.elapsed());
    assert!(
        utterance_secs(&events).is_some_and(|s| (s - 0.5).abs() < 0.02),
        "{events:?}"
    );
    assert!(
        matches!(events.last(), Some(MicEvent::Lost(why)) if why.contains("stopped delivering audio"))
    );
}

#[test]
fn the_longest_utterance_ends_itself_while_still_held() {
    let settings = MicSettings {
        max_utterance: Duration::from_secs(1),
        ..Default::default()
    };
    let (mic, feed) = Microphone::from_source("src", RATE, 2, settings);
    wait_for(&mic, Duration::from_secs(5), |e| {
        matches!(e, MicEvent::Opened { .. })
    });
    mic.press();
    std::thread::sleep(Duration::from_millis(50));
    feed.samples(tone(2.5));
    let events = wait_for(&mic, Duration::from_secs(5), |e| {
        matches!(e, MicEvent::Utterance { .. })
    });
    let Some(MicEvent::Utterance { utterance, .. }) = events.last() else {
        unreachable!()
    };
    assert!(utterance.truncated);
    assert!((utterance.samples.len() as f64 / 16_000.0 - 1.0).abs() < 0.01);
}

#[test]
fn a_named_device_that_is_not_there_is_refused_by_name() {
    let mic = Microphone::open(MicSettings {
        device: Some("no-such-mic-4821".into()),
        ..Default::default()
    });
    let events = wait_for(&mic, Duration::from_secs(10), |e| {
        matches!(e, MicEvent::Failed(_))
    });
    let Some(MicEvent::Failed(why)) = events.last() else {
        unreachable!()
    };
    assert!(
        why.contains("no-such-mic-4821")
            || why.contains("no microphone")
            || why.contains("input devices"),
        "{why}"
    );
}

#[test]
fn packed_24_bit_devices_are_refused_by_name() {
    use cobuild_voice::mic::{supported, unsupported_format};
    use cpal::SampleFormat;
    for f in [
        SampleFormat::I16,
        SampleFormat::F32,
        SampleFormat::U8,
        SampleFormat::I32,
        SampleFormat::F64,
    ] {
        assert!(supported(f), "{f}");
    }
    assert!(!supported(SampleFormat::I24) && !supported(SampleFormat::U24));
    let why = unsupported_format("Scarlett 2i2", SampleFormat::I24);
    assert!(why.contains("Scarlett 2i2") && why.contains("i24"), "{why}");
}
