//! File input and output for the binary: parameter files, result files read back, atomic writes.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::de::DeserializeOwned;

/// An input error (bad file, bad value): exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

/// Read a TOML parameter file into `T` (unknown fields are errors, missing ones default).
pub fn load_toml<T: DeserializeOwned>(path: &Path, what: &str) -> Result<T> {
    let text =
        fs::read_to_string(path).map_err(|e| InputError(format!("cannot read {what} file {}: {e}", path.display())))?;
    toml::from_str(&text).map_err(|e| InputError(format!("{what} file {}: {e}", path.display())).into())
}

/// Write `bytes` to `path` atomically: a temporary file in the same folder, then a rename, so
/// an interrupted run never leaves a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    fs::create_dir_all(dir).with_context(|| format!("cannot create folder {}", dir.display()))?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp: PathBuf = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    {
        let mut f = fs::File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        f.write_all(bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
        f.sync_all().ok();
    }
    fs::rename(&tmp, path).with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))?;
    Ok(())
}

/// Read a CSV file with a header row into rows of `T` (errors name the file: exit code 2).
pub fn read_csv<T: DeserializeOwned>(p: &Path) -> Result<Vec<T>> {
    let mut r = csv::Reader::from_path(p).map_err(|e| InputError(format!("{}: {e}", p.display())))?;
    r.deserialize().map(|x| x.map_err(|e| InputError(format!("{}: {e}", p.display())).into())).collect()
}

/// Read a JSON file into `T` (errors name the file: exit code 2).
pub fn read_json<T: DeserializeOwned>(p: &Path) -> Result<T> {
    let t = fs::read_to_string(p).map_err(|e| InputError(format!("{}: {e}", p.display())))?;
    serde_json::from_str(&t).map_err(|e| InputError(format!("{}: {e}", p.display())).into())
}

/// Serialise rows to CSV bytes.
pub fn csv_bytes<R: serde::Serialize>(rows: impl IntoIterator<Item = R>) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)?;
    }
    Ok(w.into_inner().map_err(|e| anyhow::anyhow!("csv: {e}"))?)
}
