//! Bad input: the import goes on with what it can and lists what it skipped; a
//! file that is not IFC is one clear error; nothing panics (a mutation fuzzer
//! over the fixtures, and a small corpus kept in tests/bim/corpus/).

use cobuild_bim::import::{import_ifc, import_ifc_file, ImportError};

use crate::{fixture, lab_text};

fn import(bytes: &[u8]) -> Result<cobuild_bim::BimModel, ImportError> {
    import_ifc(bytes, "bad.ifc", &mut |_| {})
}

#[test]
fn a_file_that_is_not_ifc_is_one_clear_error() {
    for (bytes, says) in [
        (&b""[..], "empty"),
        (b"hello world", "ISO-10303-21"),
        (b"glTF\x02\x00\x00\x00", "glTF"),
        (b"{\"asset\": {}}", "JSON"),
        (b"PK\x03\x04....", "ZIP"),
        (b"ISO-10303-21;\nHEADER;\nENDSEC;\n", "FILE_SCHEMA"),
    ] {
        let err = import(bytes).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, ImportError::NotIfc { .. }), "{msg}");
        assert!(msg.starts_with("bad.ifc: not an IFC file") && msg.contains(says), "{msg}");
    }
    let err = import_ifc_file(std::path::Path::new("/nonexistent/site.ifc"), &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(err.contains("/nonexistent/site.ifc") && err.contains("cannot read"), "{err}");
}

#[test]
fn a_truncated_file_imports_what_is_there() {
    let text = lab_text();
    // Cut just before the floor slab: everything written before it comes in.
    let cut = &text[..text.find("IFCSLAB(").unwrap() - 8];
    let m = import(cut.as_bytes()).expect("imports what is there");
    assert!(m.warnings.iter().any(|w| w.contains("truncated")), "{:?}", m.warnings);
    assert_eq!(m.elements.len(), 16, "all but the slab");
    assert!(m.element_by_tag("504").is_some_and(|p| !p.parts.is_empty()));
}

#[test]
fn a_dangling_reference_skips_that_element_only() {
    let text = lab_text();
    // Point stud 603's representation at an entity that does not exist.
    let line = text.lines().find(|l| l.contains("'Stud 603'")).unwrap();
    let pds = line.split(',').nth(6).unwrap(); // "#NNN" of its ProductDefinitionShape
    let broken = text.replace(line, &line.replace(pds, "#999999"));
    let m = import(broken.as_bytes()).unwrap();
    let s603 = m.element_by_tag("603").expect("stud 603 keeps its identity");
    assert!(s603.parts.is_empty());
    let skipped: Vec<_> = m.skipped.iter().filter_map(|s| s.global_id.clone()).collect();
    assert_eq!(skipped, [s603.bim.global_id.clone()], "{:?}", m.skipped);
    assert!(m.skipped[0].reason.contains("meshed"));
    assert_eq!(m.meshed_elements(), 16, "everything else is there");
}

#[test]
fn unknown_entities_and_a_wrong_schema_go_on() {
    let text = lab_text()
        .replace("FILE_SCHEMA(('IFC4'))", "FILE_SCHEMA(('IFC9_EXPERIMENTAL'))")
        .replace("DATA;\n", "DATA;\n#900001=IFCFROBNICATOR('x',$,42);\n");
    let m = import(text.as_bytes()).unwrap();
    assert!(
        m.warnings.iter().any(|w| w.contains("IFC9_EXPERIMENTAL")),
        "{:?}",
        m.warnings
    );
    assert_eq!(m.elements.len(), 17);
}

/// xorshift64*: a fixed, reproducible sequence.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn mutate(rng: &mut Rng, src: &[u8]) -> Vec<u8> {
    let mut b = src.to_vec();
    for _ in 0..1 + rng.below(4) {
        let n = b.len();
        if n < 2 {
            break;
        }
        match rng.below(6) {
            0 => b.truncate(rng.below(n)),
            1 => {
                let i = rng.below(n);
                b[i] = b"#(),;'$*.=0123456789AEX\\\n"[rng.below(25)];
            }
            2 => {
                let i = rng.below(n);
                let j = (i + rng.below(200)).min(n);
                b.drain(i..j);
            }
            3 => {
                let i = rng.below(n);
                let j = (i + rng.below(300)).min(n);
                let chunk = b[i..j].to_vec();
                let k = rng.below(b.len());
                b.splice(k..k, chunk);
            }
            4 => {
                // Renumber a reference: #123 → #<random>.
                if let Some(pos) = b.iter().skip(rng.below(n)).position(|&c| c == b'#') {
                    let at = (n - b[rng.below(n)..].len()).min(n - 1);
                    let _ = at;
                    let digits = format!("{}", rng.next() % 100_000);
                    let p = pos.min(n - 1);
                    b.splice(p + 1..(p + 1).min(b.len()), digits.bytes());
                }
            }
            _ => {
                let i = rng.below(n);
                b.insert(i, rng.next() as u8);
            }
        }
    }
    b
}

#[test]
fn the_import_never_panics_on_mutated_files() {
    let sources = [
        lab_text().into_bytes(),
        std::fs::read(fixture("ifc/Sample_entities.ifc")).unwrap(),
        std::fs::read(fixture("ifc/IfcOpenHouse_IFC4.ifc")).unwrap(),
    ];
    let mut rng = Rng(0x00c0_b0ed_5eed_0001);
    let (mut ok, mut err) = (0, 0);
    let rounds = if cfg!(debug_assertions) { 60 } else { 400 };
    for round in 0..rounds {
        let src = &sources[round % sources.len()];
        let input = mutate(&mut rng, src);
        match import(&input) {
            Ok(_) => ok += 1,
            Err(ImportError::Crashed { message, .. }) => {
                let path = format!("{}/crash-{round}.ifc", std::env::temp_dir().display());
                let _ = std::fs::write(&path, &input);
                panic!("round {round}: the importer crashed ({message}); input kept at {path}");
            }
            Err(_) => err += 1,
        }
    }
    assert!(ok > 0 && ok + err == rounds, "ok {ok}, errors {err}");
}

#[test]
fn the_kept_corpus_imports_without_a_crash() {
    let dir = cobuild_testkit::package_dir().join("tests/bim/corpus");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let r = import_ifc_file(&path, &mut |_| {});
        assert!(!matches!(r, Err(ImportError::Crashed { .. })), "{}: {:?}", path.display(), r.err());
        n += 1;
    }
    assert!(n >= 4, "the corpus has {n} files");
}
