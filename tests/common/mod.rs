//! Helpers shared by the end-to-end tests (each test binary uses some of them).
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A fresh, empty folder of its own under the target directory (unique per call: tests run in
/// parallel and must not share one), named after the test binary and `name`.
pub fn tmp(name: &str) -> PathBuf {
    tempfile::Builder::new()
        .prefix(&format!("{}-{name}-", env!("CARGO_CRATE_NAME")))
        .tempdir_in(env!("CARGO_TARGET_TMPDIR"))
        .unwrap()
        .keep()
}

/// Every file of a folder (not its subfolders), by name, with its bytes.
pub fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap()))
        .collect()
}

/// The coarse solver file of the plumbing tests (tests/data/coarse-solver.toml; not converged).
pub const COARSE_SOLVER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/coarse-solver.toml");

/// The default model with the coarse solver file's settings.
pub fn coarse_model() -> slabsettle::solver::Model {
    let text = std::fs::read_to_string(COARSE_SOLVER).unwrap();
    let solver: slabsettle::solver::SolverParams = toml::from_str(&text).unwrap();
    slabsettle::solver::Model::new(Default::default(), Default::default(), solver).unwrap()
}
