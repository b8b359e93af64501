//! The repository tests itself on a fresh clone: nothing in it reads the
//! `shared/` folder that sits beside the checkout on the developers' machines,
//! and every fixture the tests name is in `tests/fixtures/`.

use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    cobuild_testkit::repo_root()
}

/// The repository's own text files (sources, scripts, manifests, docs),
/// without build output and git's folder.
fn text_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        let name = e.file_name();
        let name = name.to_string_lossy();
        if p.is_dir() {
            if !matches!(name.as_ref(), "target" | ".git" | "fixtures") {
                text_files(&p, out);
            }
        } else if ["rs", "sh", "py", "toml", "md", "jinja", "txt"]
            .iter()
            .any(|ext| name.ends_with(&format!(".{ext}")))
            || matches!(name.as_ref(), "run" | "setup" | "test")
        {
            out.push(p);
        }
    }
}

#[test]
fn no_file_reads_the_folder_beside_the_checkout() {
    let mut files = Vec::new();
    text_files(&repo(), &mut files);
    assert!(files.len() > 50, "found only {} files under {}", files.len(), repo().display());
    // Spelled in two pieces so that this file does not find itself.
    let needle = format!("../{}/", "shared");
    let offenders: Vec<String> = files
        .iter()
        .filter_map(|f| {
            let text = std::fs::read_to_string(f).ok()?;
            let lines: Vec<String> = text
                .lines()
                .enumerate()
                .filter(|(_, l)| l.contains(&needle))
                .map(|(i, l)| format!("{}:{}: {}", f.display(), i + 1, l.trim()))
                .collect();
            (!lines.is_empty()).then(|| lines.join("\n"))
        })
        .collect();
    assert!(offenders.is_empty(), "these read outside the repository:\n{}", offenders.join("\n"));
}

#[test]
fn every_fixture_the_tests_use_is_in_the_repository() {
    let dir = repo().join("tests/fixtures");
    for rel in [
        "ifc/duplex.ifc",
        "ifc/AC20-FZK-Haus.ifc",
        "ifc/IfcOpenHouse_IFC4.ifc",
        "ifc/tested_sample_project.ifc",
        "ifc/Sample_entities.ifc",
        "gltf/duplex.glb",
        "gltf/IfcOpenHouse_IFC4.glb",
        "audio/jfk.wav",
        "audio/silero-v6.2.0-ggml.bin",
        "audio/LICENSE.whisper.cpp",
        "dialogue/sample-cases.jsonl",
        "README.md",
    ] {
        let p = dir.join(rel);
        let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
        // A Git LFS pointer or an empty placeholder would be a few hundred bytes.
        assert!(len > 1000, "{} is missing or a placeholder ({len} bytes)", p.display());
    }
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    for named in ["Mozilla Public License", "MIT", "LICENSE.whisper.cpp"] {
        assert!(readme.contains(named), "the fixtures README names the licence: {named}");
    }
}
