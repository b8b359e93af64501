//! Real speech for voice tests: commands synthesized with `espeak-ng` (voice
//! and speed varied, `sox` noise mixed in), an ALSA configuration whose default
//! capture device reads a raw file (the `file` plugin), and faster-whisper's
//! tiny.en converted to ggml once per test run.
//!
//! Each helper returns `None` (and says why) when a tool or the model is
//! missing outside CI; in CI (`CI=true`) that is a failure: scripts/setup
//! installs them.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true")
}

/// `None` with a note, or a panic in CI.
pub fn missing<T>(what: &str) -> Option<T> {
    if in_ci() {
        panic!("{what} (scripts/setup --test-peers installs it)");
    }
    eprintln!("skipped: {what} (run scripts/setup --test-peers)");
    None
}

pub(crate) fn on_path(cmd: &str) -> bool {
    std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(cmd).is_file()))
}

pub use crate::fixture;

/// `$XDG_CACHE_HOME/cobuild-models` (or `~/.cache/cobuild-models`), where
/// scripts/setup puts the speech models.
fn models_dir() -> PathBuf {
    std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(std::env::var_os("HOME").unwrap_or_default()).join(".cache"))
        .join("cobuild-models")
}

/// faster-whisper's multilingual base model (CTranslate2), reassembled by
/// `scripts/setup --base-model` (and `--test-peers`).
pub fn base_ct2_dir() -> Option<PathBuf> {
    let dir = models_dir().join("faster-whisper-base");
    if dir.join("model.bin").is_file() {
        Some(dir)
    } else {
        missing(&format!("no faster-whisper base model at {}", dir.display()))
    }
}

/// The faster-whisper tiny.en directory: `COBUILD_CT2_MODEL`, or where
/// scripts/setup puts it.
pub fn ct2_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("COBUILD_CT2_MODEL")
        .map(PathBuf::from)
        .unwrap_or_else(|| models_dir().join("faster-whisper-tiny.en"));
    if dir.join("model.bin").is_file() {
        Some(dir)
    } else {
        missing(&format!("no faster-whisper model at {}", dir.display()))
    }
}

/// tiny.en as ggml: the app's converted copy next to the faster-whisper
/// directory (`ggml-tiny.en.bin`, what `cobuild` makes on first use), made
/// here by `cobuild_voice::ct2` when it is not there yet — converted once,
/// then cached. (The converter's own tests convert afresh.)
pub fn ggml_model() -> Option<&'static Path> {
    static MODEL: OnceLock<Option<PathBuf>> = OnceLock::new();
    MODEL.get_or_init(|| converted(&ct2_dir()?, "tiny.en")).as_deref()
}

/// The multilingual base model as ggml (`ggml-base.bin` beside its
/// faster-whisper directory, what `voice.model = "base"` makes), likewise.
pub fn base_ggml_model() -> Option<&'static Path> {
    static MODEL: OnceLock<Option<PathBuf>> = OnceLock::new();
    MODEL.get_or_init(|| converted(&base_ct2_dir()?, "base")).as_deref()
}

/// `ggml-<name>.bin` beside the faster-whisper directory `dir`, converted
/// from it when it is not there yet.
fn converted(dir: &Path, name: &str) -> Option<PathBuf> {
    let out = dir.with_file_name(format!("ggml-{name}.bin"));
    if !out.is_file() {
        // Written beside and renamed into place: test binaries running at
        // once each get a whole file.
        let tmp = dir.with_file_name(format!("ggml-{name}.{}.bin", std::process::id()));
        cobuild_voice::ct2::convert(dir, &tmp).unwrap_or_else(|e| panic!("convert {name}: {e}"));
        std::fs::rename(&tmp, &out).expect("cache the converted model");
    }
    Some(out)
}

/// tiny.en converted afresh into a temporary file (for the converter's tests).
pub fn fresh_ggml_model(dir: &Path) -> Option<PathBuf> {
    let ct2 = ct2_dir()?;
    let out = dir.join("tiny.en.bin");
    cobuild_voice::ct2::convert(&ct2, &out).expect("convert tiny.en");
    Some(out)
}

/// How a command is spoken.
#[derive(Clone, Copy, Debug)]
pub struct Voice {
    /// An espeak-ng voice: "en-us", "en-gb".
    pub name: &'static str,
    /// Words a minute.
    pub speed: u32,
    /// White noise mixed in, as an amplitude (0: none).
    pub noise: f32,
}

/// `text` spoken by espeak-ng, as 16 kHz mono 16-bit WAV in `dir`, with 0.4 s
/// of silence before and 0.6 s after (and noise all through).
pub fn synthesize(text: &str, voice: Voice, dir: &Path) -> Option<PathBuf> {
    for tool in ["espeak-ng", "sox"] {
        if !on_path(tool) {
            return missing(&format!("`{tool}` is not installed"));
        }
    }
    let stem: String = text
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    let stem = format!("{stem}-{}-{}", voice.name, voice.speed);
    let spoken = dir.join(format!("{stem}.espeak.wav"));
    let out = dir.join(format!("{stem}.wav"));
    let ok = Command::new("espeak-ng")
        .args(["-v", voice.name, "-s", &voice.speed.to_string(), "-w"])
        .arg(&spoken)
        .arg(text)
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    assert!(ok, "espeak-ng failed on {text:?}");
    let padded = dir.join(format!("{stem}.padded.wav"));
    run_sox(&[
        spoken.as_os_str(),
        "-r".as_ref(),
        "16000".as_ref(),
        "-c".as_ref(),
        "1".as_ref(),
        "-b".as_ref(),
        "16".as_ref(),
        padded.as_os_str(),
        "pad".as_ref(),
        "0.4".as_ref(),
        "0.6".as_ref(),
    ]);
    if voice.noise > 0.0 {
        let noise = dir.join(format!("{stem}.noise.wav"));
        let secs = wav_seconds(&padded);
        run_sox(&[
            "-n".as_ref(),
            "-r".as_ref(),
            "16000".as_ref(),
            "-c".as_ref(),
            "1".as_ref(),
            "-b".as_ref(),
            "16".as_ref(),
            noise.as_os_str(),
            "synth".as_ref(),
            format!("{secs}").as_ref(),
            "whitenoise".as_ref(),
            "vol".as_ref(),
            format!("{}", voice.noise).as_ref(),
        ]);
        run_sox(&[
            "-m".as_ref(),
            padded.as_os_str(),
            noise.as_os_str(),
            out.as_os_str(),
        ]);
    } else {
        std::fs::rename(&padded, &out).expect("rename");
    }
    Some(out)
}

fn run_sox(args: &[&std::ffi::OsStr]) {
    // -R: repeatable (the noise generator seeded the same every run).
    let ok = Command::new("sox")
        .arg("-R")
        .args(args)
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    assert!(ok, "sox {args:?} failed");
}

fn wav_seconds(path: &Path) -> f64 {
    // 16-bit mono 16 kHz with a 44-byte header (what sox writes here).
    let len = std::fs::metadata(path).map(|m| m.len()).unwrap_or(44);
    (len.saturating_sub(44)) as f64 / 32_000.0
}

/// The stream cpal opens on the capture device [`alsa_file_home`] makes: a
/// device that takes any configuration gets cpal's default, 44.1 kHz stereo
/// f32. `cobuild voice listen --json` reports what it opened, so a test can
/// check the file matched.
pub const ALSA_FILE_STREAM: (u32, u16, &str) = (44_100, 2, "f32");

/// A HOME whose `.asoundrc` makes ALSA's default capture device read `wav`'s
/// samples through the `file` plugin (over the `null` device), written raw by
/// sox in [`ALSA_FILE_STREAM`]'s format, so the capture path gets a
/// microphone-like 44.1 kHz stereo stream and resamples it itself. (A `plug`
/// in front would convert any format, but drops samples when reading a file
/// faster than real time.) Run the program with `HOME` set to the returned
/// directory.
pub fn alsa_file_home(wav: &Path, dir: &Path) -> PathBuf {
    let raw = dir.join("capture.raw");
    let (rate, channels, _) = ALSA_FILE_STREAM;
    let (rate, channels) = (rate.to_string(), channels.to_string());
    run_sox(&[
        wav.as_os_str(),
        "-t".as_ref(),
        "raw".as_ref(),
        "-e".as_ref(),
        "floating-point".as_ref(),
        "-b".as_ref(),
        "32".as_ref(),
        "-r".as_ref(),
        rate.as_ref(),
        "-c".as_ref(),
        channels.as_ref(),
        raw.as_os_str(),
    ]);
    let home = dir.join("home");
    std::fs::create_dir_all(&home).expect("home");
    let conf = format!(
        r#"pcm.!default {{
    type file
    slave.pcm "null"
    file "/dev/null"
    infile "{}"
    format "raw"
}}
"#,
        raw.display()
    );
    std::fs::write(home.join(".asoundrc"), conf).expect("asoundrc");
    home
}

/// The IDs (runs of digits) in a transcript, in order.
pub fn ids_in(text: &str) -> Vec<String> {
    text.split(|c: char| !c.is_ascii_digit())
        .filter(|s| !s.is_empty())
        .map(str::to_owned)
        .collect()
}

/// One whisper run at a time in a test process: whisper.cpp's worker threads
/// wait for each other spinning, so two transcriptions at once on two cores
/// each take many times as long as one after the other (the app's fifteen
/// spoken commands: 12.6 s alone, 299 s beside the Spanish ones).
static WHISPER: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Held by a test while it runs whisper (in the app's tests, after its CPU
/// lock: always in that order, so no two tests wait on each other).
pub fn whisper_alone() -> std::sync::MutexGuard<'static, ()> {
    WHISPER.lock().unwrap_or_else(|e| e.into_inner())
}
