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

/// Largest input file read (bytes): every input is read whole, so a special file
/// (`/dev/zero`) or a wrong path must not be read without end.
pub const MAX_INPUT_BYTES: u64 = 128 << 20;

/// Read at most [`MAX_INPUT_BYTES`] from `r`; more is an error (`InvalidData`).
pub fn read_capped_from(r: impl std::io::Read) -> std::io::Result<Vec<u8>> {
    let mut b = Vec::new();
    std::io::Read::read_to_end(&mut r.take(MAX_INPUT_BYTES + 1), &mut b)?;
    if b.len() as u64 > MAX_INPUT_BYTES {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than {} MiB, not an input file", MAX_INPUT_BYTES >> 20),
        ));
    }
    Ok(b)
}

/// `fs::read` with the size cap of [`MAX_INPUT_BYTES`].
pub fn read_capped(path: &Path) -> std::io::Result<Vec<u8>> {
    read_capped_from(fs::File::open(path)?)
}

/// `fs::read_to_string` with the size cap of [`MAX_INPUT_BYTES`].
pub fn read_capped_string(path: &Path) -> std::io::Result<String> {
    String::from_utf8(read_capped(path)?)
        .map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidData, "stream did not contain valid UTF-8"))
}

/// Read a TOML parameter file into `T` (unknown fields are errors, missing ones default).
pub fn load_toml<T: DeserializeOwned>(path: &Path, what: &str) -> Result<T> {
    let text =
        read_capped_string(path).map_err(|e| InputError(format!("cannot read {what} file {}: {e}", path.display())))?;
    // A file without a single parameter is a mistake (an empty or truncated file), not a
    // request for the defaults (which is to leave the flag out).
    if text.parse::<toml::Table>().is_ok_and(|t| t.is_empty()) {
        return Err(InputError(format!(
            "{what} file {}: sets no parameter (empty or cut short?); leave the flag out for the defaults, or see \
             `slabsettle params {what}`",
            path.display()
        ))
        .into());
    }
    toml::from_str(&text).map_err(|e| InputError(format!("{what} file {}: {e}", path.display())).into())
}

/// The result files of each command, its commit file last (the set is complete when that is
/// there; see [`write_set`]). This is the one list that every check of a folder reads. `merge`
/// writes an envelope's set; the report files beside a simulation, an envelope or a check
/// belong to all of them ([`REPORT_FILES`]).
pub const SIMULATE_FILES: [&str; 4] = ["timeseries.csv", "static_fasteners.csv", "static_supports.csv", "summary.json"];
/// `check`'s set.
pub const CHECK_FILES: [&str; 3] = ["check.md", "exceedances.csv", "check.json"];
/// `study`'s set (with its charts).
pub const STUDY_FILES: [&str; 3] = ["study.csv", "study.md", "study.json"];
/// `sweep`'s summary (with its charts; the combinations are envelope folders of their own).
pub const SWEEP_FILES: [&str; 3] = ["sweep.csv", "sweep.md", "sweep.json"];
/// An envelope's results besides its journal, envelope.json first (the commit file of a
/// finished set, removed first when a run starts), and a shard's `shard.json`.
pub const ENVELOPE_FILES: [&str; 5] =
    ["envelope.json", "envelope.csv", "design_table.csv", "envelope.md", "shard.json"];
/// The journal of an envelope being computed.
pub const JOURNAL: &str = "journal.jsonl";
/// The report of a folder (`report`, `--report`).
pub const REPORT_FILES: [&str; 2] = ["report.svg", "report.pdf"];

/// Every command's set, by command.
const SETS: [(&str, &[&str]); 6] = [
    ("simulate", &SIMULATE_FILES),
    ("envelope", &ENVELOPE_FILES),
    ("envelope", &[JOURNAL]),
    ("check", &CHECK_FILES),
    ("study", &STUDY_FILES),
    ("sweep", &SWEEP_FILES),
];

/// The result sets in `dir`, each by a file that shows it and its command: any file of a set
/// (its JSON commit file if it is there), whole or cut short, and the combination folders of a sweep that
/// has no summary yet (a sharded or interrupted sweep: a folder named by digits holding an
/// envelope's inputs or results).
fn sets_in(dir: &Path) -> Vec<(String, &'static str)> {
    let mut found: Vec<(String, &'static str)> = Vec::new();
    for (command, files) in SETS {
        // One file per set, its commit file if it is there.
        if let Some(f) = files.iter().filter(|f| dir.join(f).exists()).min_by_key(|f| !is_commit(f)) {
            found.push((f.to_string(), command));
        }
    }
    if let Ok(entries) = fs::read_dir(dir) {
        let mut combos: Vec<String> = entries
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
            .filter(|n| ["track.toml", JOURNAL, "envelope.json"].iter().any(|f| dir.join(n).join(f).exists()))
            .collect();
        combos.sort();
        found.extend(combos.into_iter().take(1).map(|n| (format!("{n}/"), "sweep")));
    }
    found
}

/// Whether `file` is the commit file of its set (written last: the set is complete).
fn is_commit(file: &str) -> bool {
    file.ends_with(".json") || file == JOURNAL
}

/// Refuse to replace the result set of `command` in `dir` without `--force` (`simulate`,
/// `check`, `study`; `envelope`, `merge` and `sweep` check their own sets, with `--resume`).
pub fn check_replace(dir: &Path, command: &str, force: bool) -> Result<()> {
    // A set without its commit file was cut short by an interrupted run: the command replaces
    // it unasked (other commands' files, whole or not, are refused by `check_out`).
    match sets_in(dir).into_iter().find(|(f, c)| *c == command && is_commit(f)) {
        Some((file, _)) if !force => Err(InputError(format!(
            "--out {} already holds the results of an earlier `slabsettle {command}` ({file}): replace them with \
             --force, or choose another --out folder",
            dir.display()
        ))
        .into()),
        _ => Ok(()),
    }
}

/// Refuse, without `--force` (`asked`), a run of `command` into a folder that holds a report
/// (`report.pdf`): the report is made from the results there, a new set would leave it stale,
/// and it goes with the set it covers, so only when asked.
pub fn check_report(dir: &Path, command: &str, asked: bool) -> Result<()> {
    let Some(f) = REPORT_FILES.iter().rev().find(|f| dir.join(f).exists()) else { return Ok(()) };
    if asked {
        return Ok(());
    }
    Err(InputError(format!(
        "--out {} holds a report ({f}) made from the results there: a new `slabsettle {command}` would leave it stale, \
         so it is removed with them only with --force (`slabsettle report {}` then makes it again), or choose another \
         --out folder",
        dir.display(),
        dir.display()
    ))
    .into())
}

/// Whether the results of `a` and `b` may share a folder: `simulate`, `envelope` (and
/// `merge`, which writes an envelope), `check` and `report` may, as one report covers them
/// (`report` refuses them if their inputs disagree; a new set removes the report of the
/// folder, made from the sets before it, when asked: [`check_report`]); a study and a sweep
/// have charts of their own and need a folder of their own.
fn may_share(a: &str, b: &str) -> bool {
    let reported = |c: &str| matches!(c, "simulate" | "envelope" | "merge" | "check" | "report");
    a == b || (reported(a) && reported(b))
}

/// Check an output folder before any work: it must be a folder (or not exist yet, below a
/// folder) that can be written, and hold no results that `command`'s may not share it with
/// ([`may_share`]: their charts and report would be mixed or removed). A probe file is
/// created and removed; nothing else is created. A problem is a usage error (exit code 2),
/// naming `flag`.
pub fn check_out(path: &Path, flag: &str, command: &str) -> Result<()> {
    let bad = |msg: String| InputError(format!("{flag} {}: {msg}", path.display()));
    if let Ok(m) = fs::symlink_metadata(path) {
        if m.file_type().is_symlink() && fs::metadata(path).is_err() {
            return Err(bad(
                "is a symbolic link to nothing (a dangling link): remove it or point it at a folder".into()
            )
            .into());
        }
    }
    if path.is_dir() {
        let theirs = sets_in(path).into_iter().find(|(_, c)| !may_share(command, c));
        if let Some((file, other)) = theirs {
            return Err(bad(format!(
                "holds the results of `slabsettle {other}` ({file}), which the results of `slabsettle {command}` cannot \
                 share a folder with: choose another folder"
            ))
            .into());
        }
    }
    // The folder itself, or the nearest existing ancestor that would hold it.
    let mut probe_dir = path.to_path_buf();
    loop {
        match fs::metadata(&probe_dir) {
            Ok(m) if m.is_dir() => break,
            Ok(_) if probe_dir == path => return Err(bad("is a file, not a folder".into()).into()),
            Ok(_) => {
                return Err(bad(format!("cannot create the folder: {} is a file", probe_dir.display())).into());
            }
            Err(e) if matches!(e.kind(), std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory) => {
                probe_dir = match probe_dir.parent() {
                    Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
                    _ => PathBuf::from("."),
                };
            }
            Err(e) => return Err(bad(format!("cannot be used: {e}")).into()),
        }
    }
    let probe = probe_dir.join(format!(".slabsettle-probe.{}.tmp", std::process::id()));
    match fs::OpenOptions::new().write(true).create_new(true).open(&probe) {
        Ok(_) => {
            fs::remove_file(&probe).ok();
            Ok(())
        }
        Err(e) => Err(bad(format!("cannot write into {}: {e}", probe_dir.display())).into()),
    }
}

/// Write a result set into `dir` as one set: every file first to a temporary file beside it,
/// then the earlier set is removed (its commit file, the last of `files`, first; then every
/// file of `set` and of `files`), the new files renamed into place, and the commit file
/// renamed last. An interrupted write leaves either the old set or the new one whole, or a
/// part of one of them without its commit file (incomplete, never mixed); leftover temporary
/// files of an earlier interrupted run are removed.
pub fn write_set(dir: &Path, files: &[(&str, Vec<u8>)], set: &[&str]) -> Result<()> {
    fs::create_dir_all(dir).with_context(|| format!("cannot create folder {}", dir.display()))?;
    remove_stale_temps(dir, set);
    let pid = std::process::id();
    let tmp = |name: &str| dir.join(format!(".{name}.{pid}.tmp"));
    for (k, (name, bytes)) in files.iter().enumerate() {
        let t = tmp(name);
        let written =
            fs::File::create(&t).with_context(|| format!("cannot create {}", t.display())).and_then(|mut f| {
                f.write_all(bytes).map(|()| drop(f.sync_all())).with_context(|| format!("cannot write {}", t.display()))
            });
        if let Err(e) = written {
            // Nothing of the set has changed yet: the temporary files go, the earlier set stays.
            for (n, _) in &files[..=k] {
                fs::remove_file(tmp(n)).ok();
            }
            return Err(e);
        }
    }
    let Some((commit, _)) = files.last() else { return Ok(()) };
    // The earlier set goes whole before the new one comes (its commit file first): an
    // interruption leaves a part of one set or of the other, never files of both.
    remove_if_present(&dir.join(commit))?;
    for old in set.iter().copied().chain(files.iter().map(|(f, _)| *f)) {
        remove_if_present(&dir.join(old))?;
    }
    // The commit file is the last of `files`: renamed last.
    for (name, _) in files {
        let (t, p) = (tmp(name), dir.join(name));
        fs::rename(&t, &p).with_context(|| format!("cannot rename {} to {}", t.display(), p.display()))?;
    }
    if let Ok(d) = fs::File::open(dir) {
        d.sync_all().ok();
    }
    Ok(())
}

/// Chart files a result folder may hold from an earlier, longer run (removed with a new set).
pub const MAX_CHARTS: usize = 20;

/// The names of the first `n` chart files, `chart-01.svg`, ….
pub fn chart_names(n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("chart-{i:02}.svg")).collect()
}

/// [`write_set`] for a result set with charts: `charts` become `chart-01.svg`, … ahead of
/// `files` (whose last is the commit file), and the charts of an earlier run with more of them
/// are removed with the rest of the set (`set`).
pub fn write_set_with_charts(dir: &Path, charts: &[String], files: Vec<(&str, Vec<u8>)>, set: &[&str]) -> Result<()> {
    let names = chart_names(MAX_CHARTS.max(charts.len()));
    let mut all: Vec<(&str, Vec<u8>)> =
        names.iter().zip(charts).map(|(n, c)| (n.as_str(), c.clone().into_bytes())).collect();
    all.extend(files);
    let mut whole: Vec<&str> = names.iter().map(String::as_str).collect();
    whole.extend_from_slice(set);
    write_set(dir, &all, &whole)
}

/// The folder inside a result folder where [`Stash`] puts an earlier set aside (`envelope`,
/// `merge`).
pub const STASH_DIR: &str = ".replaced";
/// The same for `sweep` (its summary, and each combination's set in the combination's folder):
/// a name of its own, so that the envelope run inside a combination folder does not take the
/// sweep's stash there for a stale one of its own.
pub const SWEEP_STASH_DIR: &str = ".replaced-by-sweep";
/// The file that marks a stash folder as slabsettle's own (a folder of that name without it is
/// the user's, and is never removed).
const STASH_MARK: &str = "put-aside-by-slabsettle.txt";
/// Where a failed run that replaced an envelope keeps the journal of the points it had
/// finished, while the earlier results (and their journal) go back under their own names.
const FAILED_JOURNAL: &str = "journal.failed.jsonl";

/// The files of an earlier result set put aside while a long run replaces it (`envelope
/// --force`, or a `--resume` that rewrites a finished set; `merge --force`; `sweep --force`
/// per combination folder): moved into `DIR/.replaced/` before the run starts, so that the
/// folder never shows them beside the new journal; put back when the run fails; removed when it
/// has written its set. A run killed on the way leaves them there, with a file that marks the
/// folder as slabsettle's: when the killed run had written nothing of its own, the next run
/// there puts them back ([`recover_stash`]); otherwise only a run that replaces or continues
/// the folder's results (`--force`, `--resume`) removes them ([`clear_stale_stash`]). Only the
/// files of the set are moved: anything else in the folder stays where it is.
#[derive(Debug)]
pub struct Stash {
    dir: PathBuf,
    /// The stash folder's name ([`STASH_DIR`] or [`SWEEP_STASH_DIR`]).
    folder: &'static str,
    /// Every name of the set, and those moved aside (all of the set's files that were there: a
    /// put-aside that fails half-way moves its files back itself and yields no stash).
    names: Vec<String>,
    moved: Vec<String>,
    /// `dir` did not exist and is made by the run: a failure that puts an earlier campaign back
    /// removes it ([`Stash::new_folder`]).
    new_folder: bool,
}

/// Remove `path` if it is there (a file).
pub fn remove_if_present(path: &Path) -> Result<()> {
    match fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            Err(anyhow::Error::new(e).context(format!("cannot remove {}", path.display())))
        }
        _ => Ok(()),
    }
}

/// Whether `dir` holds a stash folder `folder` of slabsettle's. An empty folder of that name is
/// removed (a run killed as it made or removed its stash; nothing is lost); a file, or a folder
/// with files but without the mark, of that name is refused (exit 2): it is the user's, and is
/// never removed. Left-overs of a killed run's stash under a temporary name (with the mark) are
/// removed.
pub fn has_stash(dir: &Path, folder: &str) -> Result<bool> {
    remove_stash_leftovers(dir, folder);
    let aside = dir.join(folder);
    if !aside.exists() {
        return Ok(false);
    }
    if aside.is_dir() && aside.join(STASH_MARK).is_file() {
        return Ok(true);
    }
    if aside.is_dir() && fs::remove_dir(&aside).is_ok() {
        return Ok(false); // it was empty
    }
    let what = if aside.is_dir() { "a folder" } else { "a file" };
    Err(InputError(format!(
        "--out {}: holds {what} named {folder} that slabsettle did not make, where slabsettle puts earlier results aside \
         while it replaces them: rename or remove it",
        dir.display()
    ))
    .into())
}

/// The temporary names of a stash folder: being made (`.replaced.PID.new`) or removed
/// (`.replaced.PID.old`).
fn stash_temp(dir: &Path, folder: &str, what: &str) -> PathBuf {
    dir.join(format!("{folder}.{}.{what}", std::process::id()))
}

/// Remove the stash folders under a temporary name ([`stash_temp`]) that a killed run left in
/// `dir`, when they are empty or carry the mark.
fn remove_stash_leftovers(dir: &Path, folder: &str) {
    let Ok(entries) = fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        let ours = n.strip_prefix(&format!("{folder}.")).and_then(|r| r.rsplit_once('.')).is_some_and(|(pid, what)| {
            !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()) && (what == "new" || what == "old")
        });
        let p = e.path();
        if ours
            && p.is_dir()
            && (p.join(STASH_MARK).is_file() || fs::read_dir(&p).is_ok_and(|mut d| d.next().is_none()))
        {
            fs::remove_dir_all(&p).ok();
        }
    }
}

/// The names a stash of `names` covers: the set's files, the report and its charts.
fn stash_names(names: &[&str]) -> Vec<String> {
    let mut all: Vec<String> = names.iter().map(|n| n.to_string()).chain(REPORT_FILES.map(String::from)).collect();
    all.extend(chart_names(MAX_CHARTS));
    all
}

/// What a stash folder left in a folder by a killed run says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StaleStash {
    /// There is none.
    None,
    /// The killed run had not yet written again any of the files it had put aside (it was
    /// killed while it put them aside, or before it began its own, or a `--resume` that
    /// appends nothing to its journal): the earlier set is whole across the folder and the
    /// stash, and can go back ([`recover_stash`]).
    Recoverable,
    /// The killed run had written some of its own files: only a run that replaces or continues
    /// it removes the stash ([`clear_stale_stash`]).
    Superseded,
}

/// The state of the stash `folder` in `dir` (see [`StaleStash`]; a stash the user made is
/// refused, [`has_stash`]). Its mark lists the files the run was to put aside (`present:`) and
/// every name of the set it covers (`covers:`). The killed run has written a file of its own
/// when a covered name is in the folder that is not one of the files still to be put aside: a
/// file that was put aside and is there again, or a file the earlier set did not have (its
/// new journal beside committed results).
pub fn stale_stash(dir: &Path, folder: &str) -> Result<StaleStash> {
    if !has_stash(dir, folder)? {
        return Ok(StaleStash::None);
    }
    let aside = dir.join(folder);
    let mark = read_capped_string(&aside.join(STASH_MARK)).unwrap_or_default();
    let list = |key: &str| -> Option<Vec<String>> {
        mark.lines().find_map(|l| l.strip_prefix(key)).map(|r| r.split_whitespace().map(String::from).collect())
    };
    let (Some(present), Some(covers)) = (list("present:"), list("covers:")) else {
        return Ok(StaleStash::Superseded);
    };
    let written =
        covers.iter().filter(|n| dir.join(n).exists()).any(|n| !present.contains(n) || aside.join(n).exists());
    Ok(if written { StaleStash::Superseded } else { StaleStash::Recoverable })
}

/// Put back the stash `folder` that a killed run left in `dir` when it is
/// [`StaleStash::Recoverable`]: the earlier results go back where they were, and a note says
/// so. Returns whether it did. Called before the folder is checked, so that the checks see the
/// earlier results.
pub fn recover_stash(dir: &Path, folder: &'static str) -> Result<bool> {
    if stale_stash(dir, folder)? != StaleStash::Recoverable {
        return Ok(false);
    }
    let aside = dir.join(folder);
    let moved: Vec<String> = fs::read_dir(&aside)
        .with_context(|| format!("cannot read {}", aside.display()))?
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != STASH_MARK)
        .collect();
    let stash = Stash { dir: dir.to_path_buf(), folder, names: Vec::new(), moved, new_folder: false };
    stash.move_back()?;
    status!("note: put back the earlier results that a killed run had put aside in {}", dir.display());
    Ok(true)
}

/// A stash `folder` left in `dir` by a killed run: removed when this run replaces or continues
/// the folder's results (`replacing`: `--force`, `--resume`), otherwise refused (exit 2),
/// naming the folder.
pub fn clear_stale_stash(dir: &Path, folder: &str, replacing: bool) -> Result<()> {
    if !has_stash(dir, folder)? {
        return Ok(());
    }
    let aside = dir.join(folder);
    if !replacing {
        return Err(InputError(format!(
            "--out {}: {} holds earlier results that a run killed while it replaced them had put aside: replace them \
             with --force (or continue that run with --resume), or move the files back into {} to keep them",
            dir.display(),
            aside.display(),
            dir.display()
        ))
        .into());
    }
    remove_stash_folder(&aside)
}

/// Remove a stash folder: renamed first (so that a kill on the way never leaves a folder of the
/// stash's name without its mark), then removed.
fn remove_stash_folder(aside: &Path) -> Result<()> {
    let (dir, folder) = (aside.parent().unwrap_or(Path::new(".")), aside.file_name().unwrap_or_default());
    let old = stash_temp(dir, &folder.to_string_lossy(), "old");
    match fs::rename(aside, &old) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(anyhow::Error::new(e).context(format!("cannot remove {}", aside.display()))),
        Ok(()) => {}
    }
    fs::remove_dir_all(&old).with_context(|| format!("cannot remove {}", old.display()))
}

/// Where a failed run's journal is kept in `dir`: [`FAILED_JOURNAL`], or, when an earlier
/// failed run's is there, `journal.failed.2.jsonl`, `.3`, … (never replaced).
fn failed_journal_path(dir: &Path) -> PathBuf {
    let first = dir.join(FAILED_JOURNAL);
    if !first.exists() {
        return first;
    }
    (2u32..).map(|k| dir.join(format!("journal.failed.{k}.jsonl"))).find(|p| !p.exists()).expect("a free name")
}

/// Whether the journal `p` holds a finished point (a line after its header).
fn holds_a_point(p: &Path) -> bool {
    read_capped_string(p).is_ok_and(|t| t.lines().filter(|l| !l.trim().is_empty()).count() > 1)
}

impl Stash {
    /// Put aside the files of `names` (and the charts of a report) that `dir` holds, in
    /// [`STASH_DIR`]; a stale stash there is removed when `replacing` ([`clear_stale_stash`]).
    pub fn put_aside(dir: &Path, names: &[&str], replacing: bool) -> Result<Self> {
        Self::put_aside_in(dir, names, STASH_DIR, replacing)
    }

    /// [`Stash::put_aside`] into the stash folder `folder`.
    pub fn put_aside_in(dir: &Path, names: &[&str], folder: &'static str, replacing: bool) -> Result<Self> {
        clear_stale_stash(dir, folder, replacing)?;
        let aside = dir.join(folder);
        let all = stash_names(names);
        let present: Vec<String> = all.iter().filter(|n| dir.join(n).exists()).cloned().collect();
        let mut stash = Self { dir: dir.to_path_buf(), folder, names: all, moved: Vec::new(), new_folder: false };
        if present.is_empty() {
            return Ok(stash);
        }
        // Made under a temporary name with its mark, then renamed: a folder of the stash's name
        // always carries the mark.
        let new = stash_temp(dir, folder, "new");
        fs::create_dir(&new).with_context(|| format!("cannot create {}", new.display()))?;
        let mark = format!(
            "slabsettle {} put the earlier results of this folder here while `{}` (process {}) replaces them: they go \
             back if it fails, and are removed when it has written its own.\npresent: {}\ncovers: {}\n",
            env!("CARGO_PKG_VERSION"),
            std::env::args().collect::<Vec<_>>().join(" "),
            std::process::id(),
            present.join(" "),
            stash.names.join(" ")
        );
        if let Err(e) = fs::write(new.join(STASH_MARK), mark).and_then(|()| fs::rename(&new, &aside)) {
            fs::remove_dir_all(&new).ok();
            return Err(anyhow::Error::new(e).context(format!("cannot make {}", aside.display())));
        }
        for n in present {
            let (from, to) = (dir.join(&n), aside.join(&n));
            if let Err(e) = fs::rename(&from, &to) {
                let err = anyhow::Error::new(e).context(format!("cannot move {} to {}", from.display(), to.display()));
                // Nothing has been written yet: only the files moved go back, nothing is removed.
                return Err(match stash.move_back() {
                    Ok(()) => err,
                    Err(r) => err.context(format!("and putting the earlier results back failed: {r:#}")),
                });
            }
            stash.moved.push(n);
        }
        Ok(stash)
    }

    /// A combination folder `dir` that does not exist yet and that the run makes: when the run
    /// fails and an earlier campaign goes back, the folder goes (it would be a combination the
    /// earlier campaign does not have).
    pub fn new_folder(dir: &Path) -> Self {
        Self { dir: dir.to_path_buf(), folder: SWEEP_STASH_DIR, names: Vec::new(), moved: Vec::new(), new_folder: true }
    }

    /// Whether earlier results were put aside.
    fn holds_results(&self) -> bool {
        !self.moved.is_empty()
    }

    /// Move every file put aside back into place, going on past an error (the first is
    /// returned), and remove the stash folder when it is empty.
    fn move_back(&self) -> Result<()> {
        let aside = self.dir.join(self.folder);
        let mut first: Option<anyhow::Error> = None;
        for n in &self.moved {
            let (from, to) = (aside.join(n), self.dir.join(n));
            if let Err(e) = fs::rename(&from, &to) {
                first.get_or_insert(anyhow::Error::new(e).context(format!(
                    "cannot move {} back to {}",
                    from.display(),
                    to.display()
                )));
            }
        }
        if first.is_none() {
            fs::remove_file(aside.join(STASH_MARK)).ok();
            fs::remove_dir(&aside).ok();
        }
        first.map_or(Ok(()), Err)
    }

    /// Put the earlier set back (the run failed): what this run wrote under the set's names is
    /// removed first, going on past an error. Its journal, when it holds a finished point, is
    /// kept: as [`FAILED_JOURNAL`] when earlier results of the set go back (returned, so that
    /// the caller can say where), under its own name when only a report was put aside, to be
    /// continued with `--resume`. Nothing is touched when nothing was put aside, so that a run
    /// into a folder without earlier results keeps its journal. A [`Stash::new_folder`] is
    /// removed.
    pub fn restore(self) -> Result<Option<PathBuf>> {
        if self.new_folder {
            return match fs::remove_dir_all(&self.dir) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    Err(anyhow::Error::new(e).context(format!("cannot remove {}", self.dir.display())))
                }
                _ => Ok(None),
            };
        }
        if self.moved.is_empty() {
            return Ok(None);
        }
        let earlier_set = self.moved.iter().any(|n| !REPORT_FILES.contains(&n.as_str()) && !n.starts_with("chart-"));
        let mut first: Option<anyhow::Error> = None;
        let mut kept: Option<PathBuf> = None;
        for n in &self.names {
            let p = self.dir.join(n);
            let r = if n == JOURNAL && p.is_file() && holds_a_point(&p) {
                if earlier_set {
                    let to = failed_journal_path(&self.dir);
                    kept = Some(to.clone());
                    fs::rename(&p, &to)
                } else {
                    Ok(())
                }
            } else if p.is_dir() {
                fs::remove_dir_all(&p)
            } else if p.exists() {
                fs::remove_file(&p)
            } else {
                Ok(())
            };
            if let Err(e) = r {
                first.get_or_insert(anyhow::Error::new(e).context(format!("cannot remove {}", p.display())));
            }
        }
        let back = self.move_back();
        match first {
            Some(e) => Err(e),
            None => back.map(|()| kept),
        }
    }

    /// Remove the earlier set for good (the run has written its own).
    pub fn discard(self) -> Result<()> {
        if self.new_folder {
            return Ok(());
        }
        remove_stash_folder(&self.dir.join(self.folder))
    }

    /// Run `f`; put the earlier set back if it fails, remove it if it succeeds. An error in
    /// putting it back is added to the run's error.
    pub fn around<T>(self, f: impl FnOnce() -> Result<T>) -> Result<T> {
        around_all(vec![self], f)
    }
}

/// [`Stash::around`] for several stashes (a sweep's summary and its combination folders). The
/// new folders of a run ([`Stash::new_folder`]) are removed on failure only when earlier results
/// go back (a fresh campaign keeps them, to be continued with `--resume`). After a successful
/// run a stash that cannot be removed is reported and left; the others are removed.
pub fn around_all<T>(stashes: Vec<Stash>, f: impl FnOnce() -> Result<T>) -> Result<T> {
    match f() {
        Ok(v) => {
            for s in stashes {
                let aside = s.dir.join(s.folder);
                if let Err(e) = s.discard() {
                    eprintln!("warning: the results were written, but the earlier ones put aside in {} were not removed: {e:#}", aside.display());
                }
            }
            Ok(v)
        }
        Err(e) => {
            let mut e = e;
            let dirs: Vec<PathBuf> = stashes.iter().filter(|s| s.holds_results()).map(|s| s.dir.clone()).collect();
            let earlier = !dirs.is_empty();
            let mut kept: Vec<String> = Vec::new();
            for s in stashes.into_iter().filter(|s| earlier || !s.new_folder) {
                match s.restore() {
                    Ok(Some(p)) => kept.push(p.display().to_string()),
                    Ok(None) => {}
                    Err(r) => e = e.context(format!("and putting the earlier results back failed: {r:#}")),
                }
            }
            if earlier {
                // Said beside the error (printed after this), not as its context: the run's own
                // error stays the first thing the message says.
                let dirs: Vec<String> = dirs.iter().map(|d| d.display().to_string()).collect();
                eprintln!("note: the run failed; the earlier results were put back in {}", dirs.join(", "));
                if !kept.is_empty() {
                    eprintln!(
                        "note: the points it had finished are kept in {} (an envelope continues them when the file is \
                         renamed to {JOURNAL} and its command is run again with --resume)",
                        kept.join(", ")
                    );
                }
            }
            Err(e)
        }
    }
}

/// Remove the temporary files `.NAME.PID.tmp` of `set` left in `dir` by an interrupted run.
fn remove_stale_temps(dir: &Path, set: &[&str]) {
    let Ok(entries) = fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        let ours = set.iter().any(|s| {
            n.strip_prefix(&format!(".{s}."))
                .and_then(|r| r.strip_suffix(".tmp"))
                .is_some_and(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
        });
        if ours {
            fs::remove_file(e.path()).ok();
        }
    }
}

/// Read a CSV file with a header row into rows of `T` (errors name the file: exit code 2).
pub fn read_csv<T: DeserializeOwned>(p: &Path) -> Result<Vec<T>> {
    let bytes = read_capped(p).map_err(|e| InputError(format!("{}: {e}", p.display())))?;
    let mut r = csv::Reader::from_reader(bytes.as_slice());
    r.deserialize().map(|x| x.map_err(|e| InputError(format!("{}: {e}", p.display())).into())).collect()
}

/// Read a JSON file into `T` (errors name the file: exit code 2).
pub fn read_json<T: DeserializeOwned>(p: &Path) -> Result<T> {
    let t = read_capped_string(p).map_err(|e| InputError(format!("{}: {e}", p.display())))?;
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

#[cfg(test)]
mod tests {
    use super::*;

    fn tempdir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("slabsettle-io-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    /// A result set replaces the old one whole: stale files of the set go, the leftover
    /// temporary file of a killed run goes, files outside the set stay.
    #[test]
    fn write_set_replaces_the_whole_set() {
        let d = tempdir("set");
        let set = ["a.csv", "b.csv", "summary.json"];
        for n in ["a.csv", "b.csv", "summary.json", "mine.txt"] {
            fs::write(d.join(n), "old").unwrap();
        }
        fs::write(d.join(".a.csv.99999.tmp"), "half").unwrap();
        write_set(&d, &[("a.csv", b"new a".to_vec()), ("summary.json", b"new s".to_vec())], &set).unwrap();
        let mut names: Vec<String> =
            fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
        names.sort();
        assert_eq!(names, ["a.csv", "mine.txt", "summary.json"]);
        assert_eq!(fs::read_to_string(d.join("a.csv")).unwrap(), "new a");
        assert_eq!(fs::read_to_string(d.join("summary.json")).unwrap(), "new s");
        fs::remove_dir_all(&d).ok();
    }

    #[test]
    fn check_out_refuses_a_file_and_creates_nothing() {
        let d = tempdir("out");
        fs::write(d.join("f"), "x").unwrap();
        let e = check_out(&d.join("f"), "--out", "simulate").unwrap_err();
        assert!(e.downcast_ref::<InputError>().is_some() && e.to_string().contains("is a file"), "{e}");
        let e = check_out(&d.join("f").join("sub"), "--out", "simulate").unwrap_err();
        assert!(e.to_string().contains("is a file"), "{e}");
        check_out(&d.join("new").join("deeper"), "--out", "simulate").unwrap();
        assert!(!d.join("new").exists(), "the check creates nothing");
        assert_eq!(fs::read_dir(&d).unwrap().count(), 1);
        fs::remove_dir_all(&d).ok();
    }

    /// A folder with results that the command's may not share it with is refused (before any
    /// work, nothing changed); the command's own results are its own rule's (`check_replace`);
    /// a dangling symbolic link is named as such.
    #[test]
    fn check_out_refuses_results_that_cannot_share_and_a_dangling_link() {
        let d = tempdir("foreign");
        fs::write(d.join("summary.json"), "{}").unwrap();
        fs::write(d.join("report.pdf"), "pdf").unwrap();
        for command in ["study", "sweep"] {
            let e = check_out(&d, "--out", command).unwrap_err();
            assert!(e.downcast_ref::<InputError>().is_some(), "{e}");
            assert!(e.to_string().contains("`slabsettle simulate` (summary.json)"), "{e}");
        }
        // One report covers a simulation, an envelope and a check side by side.
        for command in ["simulate", "envelope", "merge", "check"] {
            check_out(&d, "--out", command).unwrap();
        }
        let e = check_replace(&d, "simulate", false).unwrap_err();
        assert!(e.to_string().contains("--force"), "{e}");
        check_replace(&d, "simulate", true).unwrap();
        check_replace(&d, "check", false).unwrap();
        // A study's folder is its own, and a study goes into no other.
        let st = tempdir("foreign-study");
        fs::write(st.join("study.json"), "{}").unwrap();
        for command in ["simulate", "envelope", "merge", "check", "sweep"] {
            assert!(check_out(&st, "--out", command).is_err(), "{command}");
        }
        check_out(&st, "--out", "study").unwrap();
        let env = tempdir("foreign-env");
        fs::write(env.join("envelope.json"), "{}").unwrap();
        assert!(check_out(&env, "--out", "study").is_err());
        let names: Vec<String> =
            fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
        assert_eq!(names.len(), 2, "nothing created or removed: {names:?}");
        #[cfg(unix)]
        {
            let link = d.join("dangling");
            std::os::unix::fs::symlink(d.join("nowhere"), &link).unwrap();
            let e = check_out(&link, "--out", "simulate").unwrap_err();
            assert!(e.to_string().contains("dangling"), "{e}");
        }
        fs::remove_dir_all(&d).ok();
        fs::remove_dir_all(&env).ok();
        fs::remove_dir_all(&st).ok();
    }

    /// Sets without their commit file are seen too: the top folder of a sharded (or
    /// interrupted) sweep before its summary, by its combination folders, and a study summary
    /// cut short. They were taken for empty folders before (an envelope wrote its set beside
    /// a sweep's combinations).
    #[test]
    fn sets_without_their_commit_file_are_seen() {
        let sw = tempdir("sweep-top");
        fs::create_dir(sw.join("0002")).unwrap();
        fs::write(sw.join("0002").join("track.toml"), "").unwrap();
        fs::create_dir(sw.join("notes")).unwrap();
        for command in ["simulate", "envelope", "merge", "check", "study"] {
            let e = check_out(&sw, "--out", command).unwrap_err();
            assert!(e.to_string().contains("`slabsettle sweep` (0002/)"), "{command}: {e}");
        }
        check_out(&sw, "--out", "sweep").unwrap();
        // A digit-named folder without an envelope's files is no combination.
        let plain = tempdir("digits");
        fs::create_dir(plain.join("2026")).unwrap();
        check_out(&plain, "--out", "envelope").unwrap();
        let st = tempdir("study-cut");
        fs::write(st.join("study.csv"), "").unwrap();
        let e = check_out(&st, "--out", "envelope").unwrap_err();
        assert!(e.to_string().contains("`slabsettle study` (study.csv)"), "{e}");
        // Its own command replaces a set cut short unasked, a whole one only with --force.
        check_replace(&st, "study", false).unwrap();
        fs::write(st.join("study.json"), "{}").unwrap();
        assert!(check_replace(&st, "study", false).unwrap_err().to_string().contains("(study.json)"));
        for d in [sw, plain, st] {
            fs::remove_dir_all(&d).ok();
        }
    }

    /// Put aside, restore and discard: the set's files go back byte for byte, what the run
    /// wrote under the set's names goes, other files stay; a name that was there but not moved
    /// (a put-aside that failed half-way) is never removed.
    #[test]
    fn a_stash_puts_back_only_what_it_moved() {
        let d = tempdir("stash");
        fs::write(d.join("envelope.json"), "old json").unwrap();
        fs::write(d.join("journal.jsonl"), "old journal").unwrap();
        fs::write(d.join("notes.txt"), "mine").unwrap();
        let s = Stash::put_aside(&d, &["envelope.json", "envelope.csv", "journal.jsonl"], false).unwrap();
        assert!(!d.join("envelope.json").exists() && d.join(STASH_DIR).join("envelope.json").exists());
        assert!(d.join(STASH_DIR).join(STASH_MARK).is_file());
        fs::write(d.join("journal.jsonl"), "header\npoint\n").unwrap();
        fs::write(d.join("envelope.csv"), "new csv").unwrap();
        // The earlier set goes back; the failed run's journal is kept beside it.
        assert_eq!(s.restore().unwrap(), Some(d.join(FAILED_JOURNAL)));
        assert_eq!(fs::read_to_string(d.join("envelope.json")).unwrap(), "old json");
        assert_eq!(fs::read_to_string(d.join("journal.jsonl")).unwrap(), "old journal");
        assert_eq!(fs::read_to_string(d.join(FAILED_JOURNAL)).unwrap(), "header\npoint\n");
        assert!(!d.join("envelope.csv").exists(), "written by the failed run");
        // A second failure keeps its points beside the first one's.
        let s = Stash::put_aside(&d, &["envelope.json", "journal.jsonl"], false).unwrap();
        fs::write(d.join("journal.jsonl"), "header\nother point\n").unwrap();
        assert_eq!(s.restore().unwrap(), Some(d.join("journal.failed.2.jsonl")));
        assert_eq!(fs::read_to_string(d.join(FAILED_JOURNAL)).unwrap(), "header\npoint\n");
        assert_eq!(fs::read_to_string(d.join("journal.failed.2.jsonl")).unwrap(), "header\nother point\n");
        fs::remove_file(d.join("journal.failed.2.jsonl")).unwrap();
        assert_eq!(fs::read_to_string(d.join("notes.txt")).unwrap(), "mine");
        assert!(!d.join(STASH_DIR).exists());
        fs::remove_file(d.join(FAILED_JOURNAL)).unwrap();
        // A failed run that finished no point leaves no journal of its own.
        let s = Stash::put_aside(&d, &["envelope.json", "journal.jsonl"], false).unwrap();
        fs::write(d.join("journal.jsonl"), "header only\n").unwrap();
        assert_eq!(s.restore().unwrap(), None);
        assert_eq!(fs::read_to_string(d.join("journal.jsonl")).unwrap(), "old journal");
        assert!(!d.join(FAILED_JOURNAL).exists());
        // Discard after a good run.
        let s = Stash::put_aside(&d, &["envelope.json"], false).unwrap();
        fs::write(d.join("envelope.json"), "new json").unwrap();
        s.discard().unwrap();
        assert_eq!(fs::read_to_string(d.join("envelope.json")).unwrap(), "new json");
        assert!(!d.join(STASH_DIR).exists());
        // Half-way: "envelope.json" is moved, then "sub/x" cannot be (no `sub` in the stash
        // folder): the put-aside fails, moves "envelope.json" back and removes nothing.
        fs::create_dir(d.join("sub")).unwrap();
        fs::write(d.join("sub").join("x"), "x").unwrap();
        let e = Stash::put_aside(&d, &["envelope.json", "sub/x", "journal.jsonl"], false).unwrap_err();
        assert!(format!("{e:#}").contains("cannot move"), "{e:#}");
        assert_eq!(fs::read_to_string(d.join("envelope.json")).unwrap(), "new json");
        assert_eq!(fs::read_to_string(d.join("sub").join("x")).unwrap(), "x");
        assert_eq!(fs::read_to_string(d.join("journal.jsonl")).unwrap(), "old journal");
        assert!(!d.join(STASH_DIR).exists());
        // A file, or a folder without the mark, where the stash folder goes is the user's:
        // refused as input, never removed, even when replacing.
        fs::write(d.join(STASH_DIR), "a file of the user's").unwrap();
        let e = Stash::put_aside(&d, &["envelope.json"], true).unwrap_err();
        assert!(e.downcast_ref::<InputError>().is_some() && format!("{e}").contains("a file named .replaced"), "{e}");
        assert_eq!(fs::read_to_string(d.join(STASH_DIR)).unwrap(), "a file of the user's");
        fs::remove_file(d.join(STASH_DIR)).unwrap();
        fs::create_dir(d.join(STASH_DIR)).unwrap();
        fs::write(d.join(STASH_DIR).join("envelope.json"), "the user's own").unwrap();
        for replacing in [false, true] {
            let e = Stash::put_aside(&d, &["envelope.json"], replacing).unwrap_err();
            assert!(format!("{e}").contains("a folder named .replaced that slabsettle did not make"), "{e}");
            let e = recover_stash(&d, STASH_DIR).unwrap_err();
            assert!(e.downcast_ref::<InputError>().is_some(), "{e}");
        }
        assert_eq!(fs::read_to_string(d.join(STASH_DIR).join("envelope.json")).unwrap(), "the user's own");
        fs::remove_dir_all(&d).ok();
    }

    /// A run killed after it put the earlier set aside: with nothing of its own written, the
    /// set goes back; beside files it wrote, only a replacing run removes the stash.
    #[test]
    fn a_killed_run_s_stash_is_recovered_or_kept_until_replaced() {
        let d = tempdir("stale-stash");
        let set = ["envelope.json", "envelope.csv", "journal.jsonl"];
        fs::write(d.join("envelope.json"), "old json").unwrap();
        fs::write(d.join("envelope.csv"), "old csv").unwrap();
        let s = Stash::put_aside(&d, &set, true).unwrap();
        std::mem::forget(s); // killed: neither restored nor discarded
        assert!(recover_stash(&d, STASH_DIR).unwrap());
        assert_eq!(fs::read_to_string(d.join("envelope.json")).unwrap(), "old json");
        assert_eq!(fs::read_to_string(d.join("envelope.csv")).unwrap(), "old csv");
        assert!(!d.join(STASH_DIR).exists());
        assert!(!recover_stash(&d, STASH_DIR).unwrap(), "nothing left to recover");
        // Killed after it began its journal: the stash stays, a run that does not replace is
        // refused, a replacing one removes it.
        std::mem::forget(Stash::put_aside(&d, &set, true).unwrap());
        fs::write(d.join("journal.jsonl"), "new journal").unwrap();
        assert!(!recover_stash(&d, STASH_DIR).unwrap());
        let e = Stash::put_aside(&d, &set, false).unwrap_err();
        assert!(e.downcast_ref::<InputError>().is_some() && format!("{e}").contains("--force"), "{e}");
        assert!(d.join(STASH_DIR).join("envelope.json").exists());
        let s = Stash::put_aside(&d, &set, true).unwrap();
        assert!(!d.join(STASH_DIR).join("envelope.json").exists(), "the stale stash was replaced");
        assert!(d.join(STASH_DIR).join("journal.jsonl").exists());
        s.discard().unwrap();
        // A resume that rewrites a finished set puts aside its results, not its journal: killed
        // before it wrote them again, the results go back beside the journal.
        fs::write(d.join("envelope.json"), "json").unwrap();
        fs::write(d.join("journal.jsonl"), "journal").unwrap();
        std::mem::forget(Stash::put_aside(&d, &["envelope.json", "envelope.csv"], true).unwrap());
        assert_eq!(stale_stash(&d, STASH_DIR).unwrap(), StaleStash::Recoverable);
        assert!(recover_stash(&d, STASH_DIR).unwrap());
        assert_eq!(fs::read_to_string(d.join("envelope.json")).unwrap(), "json");
        // Killed half-way through putting the set aside: what was moved goes back.
        fs::write(d.join("envelope.csv"), "csv").unwrap();
        let s = Stash::put_aside(&d, &set, true).unwrap();
        let mark = fs::read_to_string(d.join(STASH_DIR).join(STASH_MARK)).unwrap();
        assert!(mark.contains("present: envelope.json envelope.csv journal.jsonl\n"), "{mark}");
        std::mem::forget(s);
        fs::rename(d.join(STASH_DIR).join("envelope.csv"), d.join("envelope.csv")).unwrap(); // not yet moved
        assert_eq!(stale_stash(&d, STASH_DIR).unwrap(), StaleStash::Recoverable);
        assert!(recover_stash(&d, STASH_DIR).unwrap());
        for (f, t) in [("envelope.json", "json"), ("envelope.csv", "csv"), ("journal.jsonl", "journal")] {
            assert_eq!(fs::read_to_string(d.join(f)).unwrap(), t);
        }
        // Killed as it made or removed a stash: an empty folder of its name goes, and so do the
        // temporary names with the mark; a temporary name without it stays.
        fs::create_dir(d.join(STASH_DIR)).unwrap();
        let tmp_ours = d.join(format!("{STASH_DIR}.123.old"));
        fs::create_dir(&tmp_ours).unwrap();
        fs::write(tmp_ours.join(STASH_MARK), "").unwrap();
        let tmp_theirs = d.join(format!("{STASH_DIR}.123.new"));
        fs::create_dir(&tmp_theirs).unwrap();
        fs::write(tmp_theirs.join("x"), "x").unwrap();
        assert_eq!(stale_stash(&d, STASH_DIR).unwrap(), StaleStash::None);
        assert!(!d.join(STASH_DIR).exists() && !tmp_ours.exists() && tmp_theirs.join("x").exists());
        fs::remove_dir_all(&tmp_theirs).unwrap();
        for f in set {
            fs::remove_file(d.join(f)).unwrap();
        }
        // A report alone put aside: the failed run's journal stays under its own name.
        fs::write(d.join("report.pdf"), "report").unwrap();
        let s = Stash::put_aside(&d, &set, false).unwrap();
        fs::write(d.join("journal.jsonl"), "header\npoint\n").unwrap();
        assert_eq!(s.restore().unwrap(), None);
        assert_eq!(fs::read_to_string(d.join("journal.jsonl")).unwrap(), "header\npoint\n");
        assert_eq!(fs::read_to_string(d.join("report.pdf")).unwrap(), "report");
        fs::remove_dir_all(&d).ok();
    }

    /// A folder a failed run made goes only when earlier results go back.
    #[test]
    fn new_folders_go_only_when_an_earlier_campaign_goes_back() {
        let d = tempdir("new-folder");
        let (old, new) = (d.join("001"), d.join("002"));
        fs::create_dir(&old).unwrap();
        fs::write(old.join("envelope.json"), "old").unwrap();
        let stashes = vec![
            Stash::put_aside_in(&old, &["envelope.json"], SWEEP_STASH_DIR, true).unwrap(),
            Stash::new_folder(&new),
        ];
        let r: Result<()> = around_all(stashes, || {
            fs::create_dir(&new)?;
            fs::write(new.join("journal.jsonl"), "new")?;
            anyhow::bail!("failed")
        });
        assert!(r.is_err());
        assert_eq!(fs::read_to_string(old.join("envelope.json")).unwrap(), "old");
        assert!(!new.exists());
        // A fresh campaign keeps what it made, to be resumed.
        let r: Result<()> = around_all(vec![Stash::new_folder(&new)], || {
            fs::create_dir(&new)?;
            fs::write(new.join("journal.jsonl"), "new")?;
            anyhow::bail!("failed")
        });
        assert!(r.is_err() && new.join("journal.jsonl").exists());
        fs::remove_dir_all(&d).ok();
    }
}
