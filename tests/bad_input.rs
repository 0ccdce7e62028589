//! The bad-input corpus `tests/bad/` (parameter files, settlement profiles, standard packs and
//! flag sets, listed in `tests/bad/cases.toml`), run table-driven: every case exits 2, names
//! the culprit (file and line, or field or flag, with its range), never panics, writes nothing
//! into `--out`, and is refused before any work (within seconds).

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[derive(serde::Deserialize)]
struct Manifest {
    case: Vec<Case>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    args: Vec<String>,
    expect: Vec<String>,
    #[serde(default = "yes")]
    out: bool,
    #[serde(default)]
    out_is_file: bool,
}

fn yes() -> bool {
    true
}

/// What a case did wrong, or `None`.
fn run_case(bad: &Path, c: &Case) -> Option<String> {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    if c.out_is_file {
        std::fs::write(&out, "not a folder").unwrap();
    }
    let mut args: Vec<String> = c.args.iter().map(|a| a.replace("{bad}", bad.to_str().unwrap())).collect();
    if c.out {
        args.extend(["--out".into(), out.to_str().unwrap().into()]);
    }
    let mut child = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .args(&args)
        .current_dir(dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Refused before any work: a case still running after 60 s (2 shared cores) is a failure.
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > Duration::from_secs(60) {
            child.kill().ok();
            child.wait().ok();
            return Some("still running after 60 s: not refused before the work".into());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let o = child.wait_with_output().unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    let mut wrong = Vec::new();
    if o.status.code() != Some(2) {
        wrong.push(format!("exit code {:?}, expected 2", o.status.code()));
    }
    for x in &c.expect {
        if !e.contains(x.as_str()) {
            wrong.push(format!("no `{x}` in the message"));
        }
    }
    if e.contains("panicked") {
        wrong.push("panicked".into());
    }
    if c.out_is_file {
        if std::fs::read_to_string(&out).ok().as_deref() != Some("not a folder") {
            wrong.push("the file named by --out was changed".into());
        }
    } else if out.exists() {
        wrong.push("--out was created".into());
    }
    // Nothing else either (the working folder is the temporary folder).
    let extra: Vec<_> =
        std::fs::read_dir(dir.path()).unwrap().filter_map(|e| e.ok()).filter(|e| e.path() != out).collect();
    if !extra.is_empty() {
        wrong.push(format!("wrote {:?}", extra.iter().map(|e| e.file_name()).collect::<Vec<_>>()));
    }
    (!wrong.is_empty()).then(|| format!("{}\n  args: {args:?}\n  stderr: {e}", wrong.join("; ")))
}

#[test]
fn every_bad_input_is_refused_with_its_culprit_named() {
    let bad = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad");
    let m: Manifest = toml::from_str(&std::fs::read_to_string(bad.join("cases.toml")).unwrap()).unwrap();
    assert!(m.case.len() >= 40, "the corpus holds at least 40 cases, found {}", m.case.len());
    let mut names = std::collections::HashSet::new();
    for c in &m.case {
        assert!(names.insert(c.name.as_str()), "case name {} twice", c.name);
        for a in &c.args {
            if let Some(f) = a.strip_prefix("{bad}/") {
                assert!(f.starts_with("no_such") || bad.join(f).exists(), "case {}: {f} is not in tests/bad", c.name);
            }
        }
    }
    // Two at a time (the machine's two cores).
    let failures: Vec<String> = std::thread::scope(|s| {
        let chunks: Vec<&[Case]> = m.case.chunks(m.case.len().div_ceil(2)).collect();
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|chunk| {
                let bad = &bad;
                s.spawn(move || {
                    chunk.iter().filter_map(|c| run_case(bad, c).map(|w| format!("{}: {w}", c.name))).collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    assert!(failures.is_empty(), "{} of {} cases misbehave:\n{}", failures.len(), m.case.len(), failures.join("\n"));
}

/// Every file of the corpus is used by a case (no dead files).
#[test]
fn every_corpus_file_is_used() {
    let bad = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad");
    let manifest = std::fs::read_to_string(bad.join("cases.toml")).unwrap();
    for e in std::fs::read_dir(&bad).unwrap() {
        let n = e.unwrap().file_name().into_string().unwrap();
        if n != "cases.toml" {
            assert!(manifest.contains(&format!("{{bad}}/{n}")), "tests/bad/{n} is used by no case");
        }
    }
}
