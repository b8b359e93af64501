//! The converter and the recognizer on real speech: faster-whisper's tiny.en
//! (from PyPI, see scripts/setup) converted to ggml here, then run by whisper.cpp.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use cobuild_voice::ct2;
use cobuild_voice::recognizer::{self, Recognizer, RecognizerSettings};

pub fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/fixtures/audio").join(name)
}

/// The faster-whisper tiny.en directory: `COBUILD_CT2_MODEL`, or where
/// scripts/setup puts it. `None` (with a note) outside CI when it's absent.
pub fn ct2_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("COBUILD_CT2_MODEL").map(PathBuf::from).unwrap_or_else(|| {
        let cache = std::env::var_os("XDG_CACHE_HOME")
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from(std::env::var_os("HOME").unwrap_or_default()).join(".cache"));
        cache.join("cobuild-models/faster-whisper-tiny.en")
    });
    if dir.join("model.bin").is_file() {
        return Some(dir);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("no faster-whisper model at {} (scripts/setup fetches it)", dir.display());
    }
    eprintln!("skipped: no faster-whisper model at {} (run scripts/setup)", dir.display());
    None
}

/// The converted model, made once per test run.
pub fn ggml_model() -> Option<&'static Path> {
    static MODEL: OnceLock<Option<PathBuf>> = OnceLock::new();
    MODEL
        .get_or_init(|| {
            let dir = ct2_dir()?;
            let out = std::env::temp_dir().join(format!("cobuild-test-{}-tiny.en.bin", std::process::id()));
            let done = ct2::convert(&dir, &out).expect("convert tiny.en");
            assert_eq!(done.hparams.n_audio_layer, 4);
            Some(out)
        })
        .as_deref()
}

pub fn read_wav(path: &Path) -> Vec<f32> {
    let mut r = hound::WavReader::open(path).unwrap();
    let spec = r.spec();
    assert_eq!((spec.sample_rate, spec.channels), (16_000, 1), "{}", path.display());
    r.samples::<i16>().map(|s| s.unwrap() as f32 / 32768.0).collect()
}

/// Word error rate: word-level edit distance / reference words, ignoring
/// case and punctuation.
pub fn wer(reference: &str, heard: &str) -> f64 {
    let words = |s: &str| -> Vec<String> {
        s.split_whitespace()
            .map(|w| w.chars().filter(|c| c.is_alphanumeric()).collect::<String>().to_lowercase())
            .filter(|w| !w.is_empty())
            .collect()
    };
    let (r, h) = (words(reference), words(heard));
    let mut prev: Vec<usize> = (0..=h.len()).collect();
    for (i, rw) in r.iter().enumerate() {
        let mut cur = vec![i + 1; h.len() + 1];
        for (j, hw) in h.iter().enumerate() {
            cur[j + 1] = (prev[j] + (rw != hw) as usize).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[h.len()] as f64 / r.len().max(1) as f64
}

const JFK: &str =
    "And so my fellow Americans, ask not what your country can do for you, ask what you can do for your country.";

#[test]
fn word_error_rate_counts_edits() {
    assert_eq!(wer("a b c d", "a b c d"), 0.0);
    assert_eq!(wer("a b c d", "a x c"), 0.5);
    assert_eq!(wer("Ask not, what", "ask NOT what"), 0.0);
}

#[test]
fn slaney_mel_bank_matches_whisper_s_own() {
    // Reference values from openai-whisper's assets/mel_filters.npz (`mel_80`,
    // made with librosa), the bank whisper was trained with.
    let f = ct2::slaney_mel_filters(16_000.0, 400, 80);
    assert_eq!(f.len(), 80 * 201);
    let reference = [
        ((0, 1), 0.024_862_595),
        ((1, 2), 0.022_871_772),
        ((10, 10), 0.019_908_218),
        ((10, 11), 0.004_954_375),
        ((40, 43), 0.014_735_566),
        ((40, 44), 0.006_518_19),
        ((60, 91), 0.003_441_219),
        ((79, 188), 0.001_299_398),
        ((79, 190), 0.002_232_055),
    ];
    for ((m, k), want) in reference {
        let got = f[m * 201 + k];
        assert!((got - want).abs() < 1e-7, "filter {m} bin {k}: {got} vs {want}");
    }
    for (m, k) in [(0, 2), (10, 12), (40, 42 - 1), (79, 200)] {
        assert_eq!(f[m * 201 + k], 0.0, "filter {m} bin {k}");
    }
    assert!(f.iter().all(|&v| v >= 0.0));
}

#[test]
fn faster_whisper_tiny_en_converts_and_transcribes_jfk() {
    let Some(model) = ggml_model() else { return };
    let settings = RecognizerSettings { threads: 2, ..Default::default() };
    let mut r = Recognizer::load(model, settings).expect("whisper.cpp loads the converted model");
    let heard = r.transcribe(&read_wav(&fixture("jfk.wav")), "").unwrap();
    eprintln!("jfk: {:?} ({:.2}) in {:?}", heard.text, heard.confidence, heard.decode_time);
    let e = wer(JFK, &heard.text);
    assert!(e <= 0.1, "WER {e:.2}: {:?}", heard.text);
    assert!(heard.confidence > 0.5, "{}", heard.confidence);
    assert_eq!(heard.duration.as_secs(), 11);
}

#[test]
fn a_missing_or_foreign_model_names_the_file() {
    let gone = Path::new("/nonexistent/ggml-tiny.en.bin");
    let err = Recognizer::load(gone, RecognizerSettings::default()).err().unwrap().to_string();
    assert!(err.contains("/nonexistent/ggml-tiny.en.bin") && err.contains("huggingface.co/ggerganov/whisper.cpp"), "{err}");
    let wav = fixture("jfk.wav");
    let err = Recognizer::load(&wav, RecognizerSettings::default()).err().unwrap().to_string();
    assert!(err.contains("jfk.wav") && err.contains("not a whisper.cpp ggml model"), "{err}");
    let _ = recognizer::clean("");
}
