//! The converter and the recognizer on real speech: faster-whisper's tiny.en
//! (from PyPI, see scripts/setup) converted to ggml here, then run by whisper.cpp.

use std::path::{Path, PathBuf};

use cobuild_testkit::speech;
use cobuild_voice::ct2;
use cobuild_voice::recognizer::{self, Recognizer, RecognizerSettings};

pub fn fixture(name: &str) -> PathBuf {
    speech::fixture(&format!("audio/{name}"))
}

pub fn read_wav(path: &Path) -> Vec<f32> {
    let mut r = hound::WavReader::open(path).unwrap();
    let spec = r.spec();
    assert_eq!(
        (spec.sample_rate, spec.channels),
        (16_000, 1),
        "{}",
        path.display()
    );
    r.samples::<i16>()
        .map(|s| s.unwrap() as f32 / 32768.0)
        .collect()
}

/// Word error rate: word-level edit distance / reference words, ignoring
/// case and punctuation.
pub fn wer(reference: &str, heard: &str) -> f64 {
    let words = |s: &str| -> Vec<String> {
        s.split_whitespace()
            .map(|w| {
                w.chars()
                    .filter(|c| c.is_alphanumeric())
                    .collect::<String>()
                    .to_lowercase()
            })
            .filter(|w| !w.is_empty())
            .collect()
    };
    let (r, h) = (words(reference), words(heard));
    let mut prev: Vec<usize> = (0..=h.len()).collect();
    for (i, rw) in r.iter().enumerate() {
        let mut cur = vec![i + 1; h.len() + 1];
        for (j, hw) in h.iter().enumerate() {
            cur[j + 1] = (prev[j] + (rw != hw) as usize)
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[h.len()] as f64 / r.len().max(1) as f64
}

const JFK: &str = "And so my fellow Americans, ask not what your country can do for you, ask what you can do for your country.";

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
        assert!(
            (got - want).abs() < 1e-7,
            "filter {m} bin {k}: {got} vs {want}"
        );
    }
    for (m, k) in [(0, 2), (10, 12), (40, 42 - 1), (79, 200)] {
        assert_eq!(f[m * 201 + k], 0.0, "filter {m} bin {k}");
    }
    assert!(f.iter().all(|&v| v >= 0.0));
}

#[test]
fn faster_whisper_tiny_en_converts_and_transcribes_jfk() {
    let _whisper = cobuild_testkit::speech::whisper_alone();
    let tmp = tempfile::tempdir().unwrap();
    let Some(model) = speech::fresh_ggml_model(tmp.path()) else {
        return;
    };
    let settings = RecognizerSettings {
        threads: 2,
        ..Default::default()
    };
    let mut r = Recognizer::load(&model, settings).expect("whisper.cpp loads the converted model");
    let heard = r
        .transcribe(&read_wav(&fixture("jfk.wav")), "", &[])
        .unwrap();
    eprintln!(
        "jfk: {:?} ({:.2}) in {:?}",
        heard.text, heard.confidence, heard.decode_time
    );
    let e = wer(JFK, &heard.text);
    assert!(e <= 0.1, "WER {e:.2}: {:?}", heard.text);
    assert!(heard.confidence > 0.5, "{}", heard.confidence);
    assert_eq!(heard.duration.as_secs(), 11);
}

/// The converter's `q8_0`: the matrices in ggml's 8-bit blocks, about 56 %
/// of the float16 file, loaded by whisper.cpp, and jfk.wav heard as well.
/// (How much faster: `cobuild voice bench`, in the README.)
#[test]
fn tiny_en_converted_to_q8_0_is_smaller_and_hears_jfk_as_well() {
    let _whisper = cobuild_testkit::speech::whisper_alone();
    let Some(dir) = speech::ct2_dir() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let f16 = tmp.path().join("f16.bin");
    let q8 = tmp.path().join("q8_0.bin");
    let a = ct2::convert_to(&dir, &f16, ct2::Weights::F16).unwrap();
    let b = ct2::convert_to(&dir, &q8, ct2::Weights::Q8_0).unwrap();
    assert_eq!((a.tensors, a.tokens), (b.tensors, b.tokens));
    assert_eq!(b.hparams.ftype, 2007, "ggml's MOSTLY_Q8_0 with the quantization version");
    let ratio = b.bytes as f64 / a.bytes as f64;
    assert!((0.5..0.62).contains(&ratio), "{} vs {} bytes", b.bytes, a.bytes);
    let settings = RecognizerSettings { threads: 2, ..Default::default() };
    let jfk = read_wav(&fixture("jfk.wav"));
    let mut heard = Vec::new();
    for model in [&f16, &q8] {
        let mut r = Recognizer::load(model, settings.clone()).expect("whisper.cpp loads it");
        heard.push(r.transcribe(&jfk, "", &[]).unwrap());
    }
    eprintln!("float16 {:?} in {:?}; q8_0 {:?} in {:?}", heard[0].text, heard[0].decode_time, heard[1].text, heard[1].decode_time);
    let e = wer(JFK, &heard[1].text);
    assert!(e <= wer(JFK, &heard[0].text) + 0.05, "q8_0 WER {e:.2}: {:?}", heard[1].text);
    assert!(heard[1].confidence > 0.5, "{}", heard[1].confidence);
}

#[test]
fn a_missing_or_foreign_model_names_the_file() {
    let gone = Path::new("/nonexistent/ggml-tiny.en.bin");
    let err = Recognizer::load(gone, RecognizerSettings::default())
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("/nonexistent/ggml-tiny.en.bin")
            && err.contains("huggingface.co/ggerganov/whisper.cpp"),
        "{err}"
    );
    let wav = fixture("jfk.wav");
    let err = Recognizer::load(&wav, RecognizerSettings::default())
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("jfk.wav") && err.contains("not a whisper.cpp ggml model"),
        "{err}"
    );
    let _ = recognizer::clean("");
}

#[test]
fn a_decoder_loop_is_cut_where_the_words_start_repeating() {
    use recognizer::trim_repetition as trim;
    assert_eq!(
        trim("Install panel 501 on stud 602, stud 602, stud 603, stud 603, stud 603"),
        "Install panel 501 on stud 602"
    );
    assert_eq!(
        trim("Panel 504, stud 606, stud 606."),
        "Panel 504, stud 606"
    );
    assert_eq!(
        trim("Put this one map, put this one map, put this one map"),
        "Put this one map"
    );
    // A whole command of seven words, twice (base in Spanish does it).
    assert_eq!(
        trim("Pon el panel 503 en el montante 608. Pon el panel 503 en el montante 608. Pon el"),
        "Pon el panel 503 en el montante 608."
    );
    // Nothing repeats: unchanged, punctuation and all.
    let jfk = "And so my fellow Americans, ask not what your country can do for you, ask what you can do for your country.";
    assert_eq!(trim(jfk), jfk);
    assert_eq!(trim("Yes."), "Yes.");
    assert_eq!(trim(""), "");
}

#[test]
fn sound_captions_are_dropped_and_spaces_tidied() {
    assert_eq!(recognizer::clean(" [BLANK_AUDIO] "), "");
    assert_eq!(
        recognizer::clean(" Install (wind blowing) panel  501 "),
        "Install panel 501"
    );
}

#[test]
fn the_site_prompt_names_each_element_after_its_kind() {
    let p = recognizer::site_prompt(
        "Install the drywall panel on the stud.",
        [("Panel", "501"), ("stud", "602")],
    );
    assert_eq!(
        p,
        "Install the drywall panel on the stud. Panel 501, stud 602."
    );
    // A big site is cut at an element boundary, under whisper's prompt budget.
    let ids: Vec<String> = (0..400).map(|i| format!("{}", 1000 + i)).collect();
    let p = recognizer::site_prompt("Lead.", ids.iter().map(|i| ("stud", i.as_str())));
    assert!(
        p.len() <= 601
            && p.ends_with('.')
            && !p.ends_with(", .")
            && p.starts_with("Lead. Stud 1000, stud 1001"),
        "{p}"
    );
}

#[test]
fn audio_ctx_and_token_budget_follow_the_utterance() {
    // 50 encoder frames a second plus a margin, never past whisper's 1500.
    assert_eq!(recognizer::audio_ctx_for(16_000 * 2), 100 + 64);
    assert_eq!(recognizer::audio_ctx_for(16_000 * 5), 250 + 64);
    assert_eq!(recognizer::audio_ctx_for(16_000 * 40), 1500);
    assert_eq!(
        recognizer::max_tokens_for(std::time::Duration::from_secs(5)),
        42
    );
}

#[test]
fn a_truncated_or_foreign_ct2_file_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model.bin");
    std::fs::write(&model, [6u8, 0, 0, 0, 12, 0]).unwrap();
    let err = ct2::convert(dir.path(), &dir.path().join("out.bin"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("model.bin") && err.contains("ends inside"),
        "{err}"
    );
    // A translation model, not a Whisper one.
    let mut bytes = 6u32.to_le_bytes().to_vec();
    bytes.extend(16u16.to_le_bytes());
    bytes.extend(b"TransformerSpec\0");
    bytes.extend(1u32.to_le_bytes());
    bytes.extend(0u32.to_le_bytes());
    std::fs::write(&model, &bytes).unwrap();
    let err = ct2::convert(dir.path(), &dir.path().join("out.bin"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("TransformerSpec"), "{err}");
    assert!(!dir.path().join("out.bin").exists() && !dir.path().join("out.bin.part").exists());
}

#[test]
fn the_gpt2_byte_decoder_covers_every_byte_once() {
    let d = ct2::gpt2_byte_decoder();
    assert_eq!(d.len(), 256);
    assert_eq!(d[&'Ġ'], b' ');
    assert_eq!(d[&'Ċ'], b'\n');
    assert_eq!(d[&'a'], b'a');
    let mut bytes: Vec<u8> = d.values().copied().collect();
    bytes.sort_unstable();
    bytes.dedup();
    assert_eq!(bytes.len(), 256);
}

#[test]
fn the_silero_vad_trims_silence_and_skips_an_empty_utterance() {
    let _whisper = cobuild_testkit::speech::whisper_alone();
    let Some(model) = speech::ggml_model() else {
        return;
    };
    let vad = fixture("silero-v6.2.0-ggml.bin");
    let settings = RecognizerSettings {
        threads: 2,
        vad_model: Some(vad),
        ..Default::default()
    };
    let mut r = Recognizer::load(model, settings).expect("whisper.cpp loads the VAD model too");
    // Three seconds of silence either side of jfk's eleven.
    let silence = vec![0.0f32; 16_000 * 3];
    let jfk = read_wav(&fixture("jfk.wav"));
    let padded: Vec<f32> = silence
        .iter()
        .chain(&jfk)
        .chain(&silence)
        .copied()
        .collect();
    let heard = r.transcribe(&padded, "", &[]).unwrap();
    assert_eq!(heard.duration.as_secs(), 17);
    let speech_s = heard.speech.as_secs_f64();
    assert!(
        (9.5..12.5).contains(&speech_s),
        "the VAD kept {speech_s:.2} s of 17"
    );
    assert!(wer(JFK, &heard.text) <= 0.1, "{:?}", heard.text);
    // Nothing but silence: no decoding at all, nothing heard.
    let quiet = r.transcribe(&vec![0.0; 16_000 * 2], "", &[]).unwrap();
    assert_eq!((quiet.text.as_str(), quiet.passes), ("", 0));
    // A VAD file that isn't there is named.
    let gone = RecognizerSettings {
        vad_model: Some("/nonexistent/silero.bin".into()),
        ..Default::default()
    };
    let err = Recognizer::load(model, gone).err().unwrap().to_string();
    assert!(err.contains("/nonexistent/silero.bin"), "{err}");
}
