//! The cobuild_bim tests: one binary, one module per concern.

mod bad_input;
mod bcf;
mod ceiling;
mod fixtures;
mod gltf;
mod ifcopenshell;
mod infer;
mod lab;
mod progress;
mod spawn;

use std::path::PathBuf;

use cobuild_bim::import::{import_ifc, import_ifc_file, BimModel};

/// `tests/fixtures/<rel>` in the repository (public models, see its README).
pub fn fixture(rel: &str) -> PathBuf {
    repo("tests/fixtures").join(rel)
}

pub fn repo(rel: &str) -> PathBuf {
    cobuild_testkit::repo_root().join(rel)
}

pub fn import_path(p: &std::path::Path) -> BimModel {
    import_ifc_file(p, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"))
}

pub fn import_text(text: &str) -> BimModel {
    import_ifc(text.as_bytes(), "test.ifc", &mut |_| {}).unwrap_or_else(|e| panic!("{e}"))
}

/// The drywall lab as the generator writes it.
pub fn lab_text() -> String {
    cobuild_bim::generate::generate(&cobuild_bim::generate::LabLayout::drywall_lab())
        .expect("the lab layout is valid")
        .text
}
