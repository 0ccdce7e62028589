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
    let mut m: Manifest = toml::from_str(&std::fs::read_to_string(bad.join("cases.toml")).unwrap()).unwrap();
    assert!(m.case.len() >= 40, "the corpus holds at least 40 cases, found {}", m.case.len());
    // `BAD_CASES=word`: only the cases whose name contains it (to try a new case alone).
    if let Ok(only) = std::env::var("BAD_CASES") {
        m.case.retain(|c| c.name.contains(only.as_str()));
        assert!(!m.case.is_empty(), "no case name contains `{only}`");
    }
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
                    chunk
                        .iter()
                        .filter_map(|c| run_case(bad, c).map(|w| format!("{}: {w}", c.name)))
                        .collect::<Vec<_>>()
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

mod loaders {
    //! proptest on the TOML loaders: arbitrary text and arbitrary numbers in any field of the
    //! vehicle, track, solver and standard files never panic, and a model that is accepted
    //! has finite derived values (wheel load, rail length, stability limit).

    use proptest::prelude::*;
    use slabsettle::criteria::Standard;
    use slabsettle::model::{TrackParams, VehicleParams};
    use slabsettle::solver::{Model, SolverParams};

    /// Dotted paths of every numeric field of a parameter set, with whether it is an integer.
    fn numeric_fields(v: &toml::Value, prefix: &str, out: &mut Vec<(String, bool)>) {
        if let toml::Value::Table(t) = v {
            for (k, x) in t {
                let p = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                match x {
                    toml::Value::Float(_) => out.push((p, false)),
                    toml::Value::Integer(_) => out.push((p, true)),
                    toml::Value::Table(_) => numeric_fields(x, &p, out),
                    _ => {}
                }
            }
        }
    }

    fn set(v: &mut toml::Value, path: &str, x: toml::Value) {
        let mut cur = v;
        let parts: Vec<&str> = path.split('.').collect();
        for p in &parts[..parts.len() - 1] {
            cur = cur.get_mut(*p).unwrap();
        }
        cur.as_table_mut().unwrap().insert(parts[parts.len() - 1].to_string(), x);
    }

    /// Any f64 as TOML writes it (nan, ±inf included).
    fn number() -> impl Strategy<Value = f64> {
        prop_oneof![
            any::<f64>(),
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(0.0),
            Just(-0.0),
            Just(f64::MIN_POSITIVE),
            Just(1e300),
            -10.0f64..10.0,
        ]
    }

    fn try_model(which: usize, text: &str) -> Option<Model> {
        let (mut v, mut t, mut s) = (VehicleParams::default(), TrackParams::default(), SolverParams::default());
        match which {
            0 => v = toml::from_str(text).ok()?,
            1 => t = toml::from_str(text).ok()?,
            _ => s = toml::from_str(text).ok()?,
        }
        Model::new(v, t, s).ok()
    }

    fn defaults(which: usize) -> toml::Value {
        match which {
            0 => toml::Value::try_from(VehicleParams::default()).unwrap(),
            1 => toml::Value::try_from(TrackParams::default()).unwrap(),
            _ => toml::Value::try_from(SolverParams::default()).unwrap(),
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

        /// One field of one file set to an arbitrary number: never a panic; an accepted model
        /// has finite derived values.
        #[test]
        fn arbitrary_numbers_in_parameter_files(which in 0usize..3, pick in any::<prop::sample::Index>(), x in number(), n in any::<i64>()) {
            let mut v = defaults(which);
            let mut fields = Vec::new();
            numeric_fields(&v, "", &mut fields);
            let (path, int) = pick.get(&fields).clone();
            set(&mut v, &path, if int { toml::Value::Integer(n % 100_000) } else { toml::Value::Float(x) });
            let text = toml::to_string(&v).unwrap();
            if let Some(m) = try_model(which, &text) {
                prop_assert!(m.static_wheel_load_n().is_finite() && m.static_wheel_load_n() > 0.0, "{path} = {x}/{n}");
                prop_assert!(m.layout.rail_length_m.is_finite() && m.layout.rail_length_m > 0.0, "{path} = {x}/{n}");
                let (omega, limit) = m.stability(true);
                prop_assert!(omega.is_finite() && limit.is_finite() && limit > 0.0, "{path} = {x}/{n}: ω {omega}, Δt {limit}");
            }
        }

        /// Arbitrary text in a parameter file or a standard pack: never a panic.
        #[test]
        fn arbitrary_text_in_parameter_files(text in "[a-z_\\[\\]=\". 0-9\\-\\n]{0,200}", which in 0usize..4) {
            if which == 3 {
                if let Ok(s) = Standard::from_toml(&text, "p.toml") {
                    prop_assert!(s.criteria.iter().all(|c| c.limit.is_finite()));
                }
            } else {
                let _ = try_model(which, &text);
            }
        }
    }
}
