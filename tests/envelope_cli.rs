//! End-to-end tests of `slabsettle envelope` and `slabsettle standards`: the golden envelope,
//! determinism across thread counts, journal resume (also after kill -9), bad standards.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{tmp, COARSE_SOLVER};

/// The golden grid (also in tests/golden/README.md).
const GRID: &[&str] =
    &["envelope", "--speeds", "300", "--wavelengths", "8,20", "--positions", "1,8", "--amp-max", "40", "--tol", "1"];

fn envelope(out: &Path, threads: &str, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .args(GRID)
        .args(["--out", out.to_str().unwrap()])
        .args(extra)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .unwrap()
}

/// The golden grid with the coarse solver into `out`, on one thread, started and not waited
/// for (to be killed on its way).
fn spawn_coarse_envelope(out: &Path, extra: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .args(GRID)
        .args(["--out", out.to_str().unwrap(), "--solver", COARSE_SOLVER])
        .args(extra)
        .env("RAYON_NUM_THREADS", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

fn ok(o: &Output) {
    assert_eq!(o.status.code(), Some(0), "stderr: {}", String::from_utf8_lossy(&o.stderr));
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Golden envelope: produced by `slabsettle envelope --speeds 300 --wavelengths 8,20
/// --positions 1,8 --amp-max 40 --tol 1` (tests/golden/README.md). Checked within the
/// search tolerance, and the governing criterion must agree.
fn check_golden(csv: &[u8]) {
    // Rows as maps column → cell (by the header: the column order may change).
    let parse = |b: &[u8]| -> Vec<std::collections::HashMap<String, String>> {
        let text = String::from_utf8(b.to_vec()).unwrap();
        let mut lines = text.lines();
        let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
        lines.map(|l| header.iter().cloned().zip(l.split(',').map(String::from)).collect()).collect()
    };
    let golden = parse(&read(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/envelope_small.csv"))));
    let now = parse(csv);
    assert_eq!(golden.len(), now.len());
    for (g, n) in golden.iter().zip(&now) {
        let key = |r: &std::collections::HashMap<String, String>| {
            ["speed_km_h", "wavelength_m", "position"].map(|c| r[c].clone())
        };
        assert_eq!(key(g), key(n), "grid point order");
        let a = |r: &std::collections::HashMap<String, String>| -> f64 { r["allowable_amplitude_mm"].parse().unwrap() };
        let (ag, an) = (a(g), a(n));
        assert!((ag - an).abs() <= 1.0, "A* at {:?}: golden {ag} mm, now {an} mm", key(g));
        assert_eq!(g["governing"], n["governing"], "governing criterion at {:?}", key(g));
    }
}

#[test]
fn envelope_is_golden_deterministic_and_resumable() {
    // The golden envelope, with the default discretisation, 2 threads.
    let g = tmp("golden");
    ok(&envelope(&g, "2", &[]));
    let golden = read(&g.join("envelope.csv"));
    assert!(golden.starts_with(
        b"speed_km_h,wavelength_m,position,allowable_amplitude_mm,allowable_at_least_mm,fails_at_min_mm,governing,runs"
    ));
    check_golden(&golden);
    let design = String::from_utf8(read(&g.join("design_table.csv"))).unwrap();
    assert!(design.starts_with("wavelength_m,a_star_mm_300_km_h,position_300_km_h,governing_300_km_h\n8,"), "{design}");

    // Thread counts, resume and kill -9 with the coarse solver (the same grid; what is
    // compared is bytes between runs of one discretisation, which does not depend on it).
    let coarse = ["--solver", COARSE_SOLVER];
    let resume = ["--resume", "--solver", COARSE_SOLVER];
    let a = tmp("full");
    ok(&envelope(&a, "2", &coarse));
    let full = read(&a.join("envelope.csv"));
    let md = String::from_utf8(read(&a.join("envelope.md"))).unwrap();
    assert!(md.contains("## 300 km/h") && md.contains("design value"), "{md}");
    let json: serde_json::Value = serde_json::from_slice(&read(&a.join("envelope.json"))).unwrap();
    assert_eq!(json["points"].as_array().unwrap().len(), 4);
    assert!(json["definition"].as_str().unwrap().contains("first exceedance"), "envelope.json states what A* means");
    assert!(md.contains("first exceedance"), "envelope.md states what A* means");
    for p in json["points"].as_array().unwrap() {
        assert!(p["max_step_mm"].as_f64().unwrap() > 0.0 && !p["probes"].as_array().unwrap().is_empty());
    }
    assert_eq!(json["provenance"]["inputs"]["solver"]["rail_modes_per_bay"], 2, "the solver file is recorded");

    // One thread: identical bytes.
    let b = tmp("one-thread");
    ok(&envelope(&b, "1", &coarse));
    assert!(read(&b.join("envelope.csv")) == full, "1 vs 2 threads differ");
    // envelope.json is identical except for the command line its provenance records (the
    // output folders differ); the text is compared with that one field blanked.
    let without_command_line = |p: &Path| {
        let mut j: serde_json::Value = serde_json::from_slice(&read(p)).unwrap();
        let cl = &mut j["provenance"]["command_line"];
        assert!(cl.as_array().unwrap().iter().any(|x| x == "envelope"), "the command line is recorded");
        *cl = serde_json::Value::Null;
        serde_json::to_string(&j).unwrap()
    };
    assert_eq!(without_command_line(&b.join("envelope.json")), without_command_line(&a.join("envelope.json")));
    let prov = &json["provenance"];
    assert_eq!(prov["version"], env!("CARGO_PKG_VERSION"));
    assert!(!prov["git_commit"].as_str().unwrap().is_empty());
    for k in ["vehicle", "track", "solver", "standard", "grid", "rail"] {
        assert!(prov["inputs"][k].is_object(), "provenance lacks the effective {k}");
    }
    assert_eq!(prov["inputs"]["grid"]["speeds_km_h"], serde_json::json!([300.0]));

    // A journal cut after two points, with half a third line (as a crash leaves it).
    let c = tmp("cut");
    let journal = String::from_utf8(read(&a.join("journal.jsonl"))).unwrap();
    let lines: Vec<&str> = journal.lines().collect();
    assert_eq!(lines.len(), 5, "header + 4 points");
    let cut = format!("{}\n{}\n{}\n{}", lines[0], lines[1], lines[2], &lines[3][..lines[3].len() / 2]);
    std::fs::write(c.join("journal.jsonl"), cut).unwrap();
    let r = envelope(&c, "2", &resume);
    ok(&r);
    assert!(String::from_utf8_lossy(&r.stderr).contains("resuming: 2 of 4"), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(read(&c.join("envelope.csv")) == full, "resumed result differs");

    // kill -9 during a real run, then resume.
    let d = tmp("kill");
    let mut child = spawn_coarse_envelope(&d, &[]);
    let t0 = Instant::now();
    loop {
        let n = std::fs::read_to_string(d.join("journal.jsonl")).map(|s| s.lines().count()).unwrap_or(0);
        if n >= 2 || t0.elapsed() > Duration::from_secs(120) {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(!d.join("envelope.csv").exists(), "the run was killed before its end");
    // The points the journal holds whole (a line cut by the kill does not count).
    let j = String::from_utf8(read(&d.join("journal.jsonl"))).unwrap();
    let recorded = j.matches('\n').count() - 1;
    assert!((1..4).contains(&recorded), "killed after 1..3 of 4 points, journal: {j}");
    let r = envelope(&d, "2", &resume);
    ok(&r);
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(e.contains(&format!("resuming: {recorded} of 4 points")), "{e}");
    assert!(read(&d.join("envelope.csv")) == full, "result after kill -9 and resume differs");
    // The completed journal holds each point once.
    assert_eq!(std::fs::read_to_string(d.join("journal.jsonl")).unwrap().lines().count(), 5);
}

/// A journal killed before its header was complete is started afresh by --resume.
#[test]
fn resume_restarts_a_journal_without_header() {
    let d = tmp("noheader");
    std::fs::write(d.join("journal.jsonl"), "{\"journal\":\"slabsett").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .args([
            "envelope",
            "--standard",
            "japan-slab",
            "--speeds",
            "300",
            "--wavelengths",
            "20",
            "--positions",
            "1",
            "--resume",
        ])
        .args(["--out", d.to_str().unwrap()])
        .output()
        .unwrap();
    ok(&o);
    let j = std::fs::read_to_string(d.join("journal.jsonl")).unwrap();
    assert_eq!(j.lines().count(), 2, "{j}");
    assert!(std::fs::read_to_string(d.join("envelope.csv")).unwrap().contains("chord-20m"));
}

#[test]
fn resume_refuses_a_journal_of_another_configuration() {
    let d = tmp("other");
    std::fs::write(
        d.join("journal.jsonl"),
        "{\"journal\":\"slabsettle-envelope\",\"version\":1,\"config_hash\":\"0000\"}\n",
    )
    .unwrap();
    let o = envelope(&d, "2", &["--resume"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("belongs to a different run"));
}

#[test]
fn standard_with_unknown_metric_is_rejected() {
    let d = tmp("std");
    let f = d.join("mine.toml");
    std::fs::write(
        &f,
        "name = \"mine\"\n[[criteria]]\nid = \"x\"\nmetric = \"car_body_jerk\"\nlimit = 1.0\nunit = \"m/s2\"\n",
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_slabsettle")).args(["standards", f.to_str().unwrap()]).output().unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("car_body_jerk") && e.contains("line 4") && e.contains("car_body_accel_bogie"), "{e}");
    std::fs::write(&f, "name = \"mine\"\n[[criteria]]\nid = \"x\"\nmetric = \"wheel_force_max\"\nlimit = 1.0\nunit = \"kN\"\ncolour = \"red\"\n").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .args(["envelope", "--standard", f.to_str().unwrap(), "--out", d.join("o").to_str().unwrap()])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("unknown field `colour`"), "{e}");
    assert!(!d.join("o").exists(), "nothing written on bad input");
    let o = Command::new(env!("CARGO_BIN_EXE_slabsettle")).args(["standards"]).output().unwrap();
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("china-hsr")
            && String::from_utf8_lossy(&o.stdout).contains("en14363")
    );
}

/// `standards NAME` shows what a pack applies: each criterion's processing (en14363 filters
/// and takes a percentile; before, it printed the legacy `filter` field as "None" and
/// "Some(None)") and the geometric chord criteria (japan-slab's was not listed at all).
#[test]
fn standards_show_processing_and_chords() {
    let show = |name: &str| {
        let o = Command::new(env!("CARGO_BIN_EXE_slabsettle")).args(["standards", name]).output().unwrap();
        ok(&o);
        String::from_utf8(o.stdout).unwrap()
    };
    let en = show("en14363");
    assert!(en.contains("processing: low-pass 20 Hz") && en.contains("processing: band-pass 0.4–10 Hz"), "{en}");
    assert!(en.contains("99.85th percentile") && en.contains("processing: none: the raw peak"), "{en}");
    assert!(!en.contains("Some(") && !en.contains("None"), "no debug output: {en}");
    let jp = show("japan-slab");
    assert!(jp.contains("chord-20m: mid-chord offset over a 20 m chord <= 12.5 mm"), "{jp}");
    let o = Command::new(env!("CARGO_BIN_EXE_slabsettle")).arg("standards").output().unwrap();
    let list = String::from_utf8(o.stdout).unwrap();
    let row = list.lines().find(|l| l.starts_with("japan-slab")).unwrap();
    assert_eq!(row.split_whitespace().take(3).collect::<Vec<_>>(), ["japan-slab", "0", "1"], "{list}");
}

/// With rail irregularity samples the envelope stays deterministic across thread counts, and
/// the journal of one irregularity configuration is not resumed under another.
#[test]
fn envelope_with_irregularity_is_deterministic_and_journal_guarded() {
    let args = [
        "envelope",
        "--speeds",
        "300",
        "--wavelengths",
        "20",
        "--positions",
        "1,8",
        "--amp-max",
        "30",
        "--tol",
        "3",
        // No near-limit scan: its intervals follow each search's own margins, which differ
        // between the joint search and a sample alone (see below).
        "--scan-step",
        "0",
        "--irregularity",
        "china-ballastless",
        // The coarse solver (CI time): what is compared is runs of one discretisation.
        "--solver",
        COARSE_SOLVER,
    ];
    let run = |d: &Path, threads: &str, extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_slabsettle"))
            .args(args)
            .args(["--out", d.to_str().unwrap()])
            .args(extra)
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap()
    };
    let (a, b) = (tmp("irr-a"), tmp("irr-b"));
    ok(&run(&a, "2", &["--seeds", "2"]));
    ok(&run(&b, "1", &["--seeds", "2"]));
    assert!(read(&a.join("envelope.csv")) == read(&b.join("envelope.csv")), "1 vs 2 threads differ with irregularity");
    // The worst sample governs: an amplitude passes only if it passes on every sample. With
    // --tol 3 mm above the march step every search steps by 3 mm from 0 and probes the same
    // amplitudes, so the first exceedance of the two samples together is exactly that of the
    // worse sample alone.
    let a_star = |d: &Path| -> Vec<f64> {
        let csv = String::from_utf8(read(&d.join("envelope.csv"))).unwrap();
        let mut lines = csv.lines();
        let col = lines.next().unwrap().split(',').position(|h| h == "allowable_amplitude_mm").unwrap();
        lines.map(|l| l.split(',').nth(col).unwrap().parse().unwrap()).collect()
    };
    let (s1, s2) = (tmp("irr-s1"), tmp("irr-s2"));
    ok(&run(&s1, "2", &["--seed", "1"]));
    ok(&run(&s2, "2", &["--seed", "2"]));
    let (both, one, two) = (a_star(&a), a_star(&s1), a_star(&s2));
    assert_eq!(both.len(), 2);
    assert!(one.iter().zip(&two).any(|(x, y)| x != y), "the samples must differ for this test to mean anything");
    for i in 0..both.len() {
        assert_eq!(
            both[i],
            one[i].min(two[i]),
            "point {i}: two samples together vs alone {} and {} mm",
            one[i],
            two[i]
        );
    }
    let o = run(&a, "2", &["--seeds", "2", "--resume", "--seed", "5"]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("belongs to a different run"), "{e}");
    // The refusal names the command line that started the journal and how to continue it;
    // it no longer advises running without --resume (which is refused in turn).
    assert!(e.contains("It was started by `") && e.contains("--seeds 2") && e.contains("with --resume"), "{e}");
    assert!(!e.contains("run without --resume"), "{e}");
}

/// A small grid with converged points (2 points, a few seconds with the coarse solver).
const SMALL: &[&str] = &[
    "envelope",
    "--speeds",
    "300",
    "--wavelengths",
    "8,20",
    "--positions",
    "1",
    "--amp-max",
    "40",
    "--tol",
    "2",
    "--solver",
    COARSE_SOLVER,
];

fn small(out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .args(SMALL)
        .args(["--out", out.to_str().unwrap()])
        .args(extra)
        .output()
        .unwrap()
}

fn refused(o: &Output, needles: &[&str]) {
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    for n in needles {
        assert!(e.contains(n), "expected `{n}` in: {e}");
    }
    assert!(!e.contains("panicked"), "{e}");
}

/// Past results are never replaced without being asked, and a resumed journal is checked
/// record by record: duplicates of one record count once; a record off the grid, two
/// different records of one point, or an A* outside its bracket are refused, naming the line.
#[test]
fn journal_is_guarded_and_checked() {
    let a = tmp("guard");
    ok(&small(&a, &[]));
    let full = read(&a.join("envelope.csv"));
    let journal = String::from_utf8(read(&a.join("journal.jsonl"))).unwrap();
    let lines: Vec<&str> = journal.lines().collect();
    assert_eq!(lines.len(), 3);

    // The same command again into the same folder: refused, nothing touched.
    refused(&small(&a, &[]), &["already holds", "--resume", "--force"]);
    assert!(read(&a.join("journal.jsonl")) == journal.as_bytes() && read(&a.join("envelope.csv")) == full);
    // --force starts afresh (same result), --resume of a complete journal computes nothing.
    ok(&small(&a, &["--force"]));
    assert!(read(&a.join("envelope.csv")) == full);
    let r = small(&a, &["--resume"]);
    ok(&r);
    assert!(String::from_utf8_lossy(&r.stderr).contains("resuming: 2 of 2 points"));
    assert!(read(&a.join("envelope.csv")) == full);

    let resume_with = |name: &str, body: &[String]| {
        let d = tmp(name);
        std::fs::write(d.join("journal.jsonl"), body.join("\n") + "\n").unwrap();
        (small(&d, &["--resume"]), d)
    };
    let edit = |line: &str, f: &dyn Fn(&mut serde_json::Value)| {
        let mut v: serde_json::Value = serde_json::from_str(line).unwrap();
        f(&mut v);
        serde_json::to_string(&v).unwrap()
    };
    let own = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();

    // A duplicated line: counted once, one row per point.
    let (r, d) = resume_with("dup", &own(&[lines[0], lines[1], lines[1]]));
    ok(&r);
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("resuming: 1 of 2 points"),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(read(&d.join("envelope.csv")) == full);

    // Off the grid (250 km/h in a 300 km/h grid).
    let off = edit(lines[1], &|v| v["speed_km_h"] = 250.0.into());
    let (r, d) = resume_with("off", &[lines[0].into(), off]);
    refused(&r, &["line 2", "not a point of this grid"]);
    assert!(!d.join("envelope.csv").exists());

    // Two different records of one point (A* moved down one bracket, still consistent in
    // itself: its probe at the old A* made the failure, the probes above it dropped).
    let other = edit(lines[1], &|v| {
        let lo = v["bracket_lo_mm"].as_f64().unwrap();
        v["allowable_amplitude_mm"] = (lo - 2.0).into();
        v["bracket_lo_mm"] = (lo - 2.0).into();
        v["bracket_hi_mm"] = lo.into();
        let probes: Vec<serde_json::Value> = v["probes"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p[0].as_f64().unwrap() < lo)
            .cloned()
            .chain([serde_json::json!([lo, false])])
            .collect();
        v["probes"] = probes.into();
        v["scan_window_mm"] = serde_json::Value::Null;
    });
    let (r, _) = resume_with("conflict", &[lines[0].into(), lines[1].into(), lines[2].into(), other]);
    refused(&r, &["line 4", "recorded twice with different results (lines 2 and 4)"]);

    // A* edited outside its bracket, and a tampered A* = -1e308.
    for (name, a_star) in [("astar", 39.0), ("huge", -1e308)] {
        let bad = edit(lines[2], &|v| v["allowable_amplitude_mm"] = a_star.into());
        let (r, _) = resume_with(name, &[lines[0].into(), lines[1].into(), bad]);
        refused(&r, &["line 3", "inconsistent"]);
    }

    // A record that contradicts the standard, the grid or itself.
    let converged = |v: &serde_json::Value| v["status"] == "converged";
    let (i, line) =
        lines.iter().enumerate().skip(1).find(|(_, l)| converged(&serde_json::from_str(l).unwrap())).unwrap();
    let line_no = format!("line {}", i + 1);
    let tampered: [(&str, &dyn Fn(&mut serde_json::Value), &str); 4] = [
        ("colour", &|v| v["governing"] = "colour".into(), "governing = \"colour\""),
        ("x0", &|v| v["trough_start_m"] = 99.0.into(), "trough_start_m = 99 m"),
        (
            "low",
            &|v| {
                v["allowable_amplitude_mm"] = 3.0.into();
                v["bracket_lo_mm"] = 3.0.into();
                v["bracket_hi_mm"] = 4.0.into();
            },
            "the probes contradict the result: no failing probe at the bracket's upper end 4 mm",
        ),
        (
            "flipped",
            &|v| {
                let hi = v["bracket_hi_mm"].clone();
                for p in v["probes"].as_array_mut().unwrap() {
                    if p[0] == hi {
                        p[1] = true.into();
                    }
                }
            },
            "no failing probe at the bracket's upper end",
        ),
    ];
    for (name, f, needle) in tampered {
        let mut body = own(&lines);
        body[i] = edit(line, f);
        let (r, d) = resume_with(name, &body);
        refused(&r, &[&line_no, needle, "--force"]);
        assert!(!d.join("envelope.csv").exists());
    }
}

/// A refused envelope creates nothing: no journal, no folder.
#[test]
fn refused_envelope_leaves_no_journal() {
    let d = tmp("refused");
    for flags in [
        &["--speeds", "1e9"][..],
        &["--tol", "1e-300"],
        &["--check-monotone", "1000000"],
        &["--wavelengths", "1000"],
        // The near-limit scan: a step above the tolerance, one that would mean unbounded work
        // (60 mm / 0.001 mm = 60 000 runs per point), a negative step, and a margin outside [0, 1].
        &["--scan-step", "0.3"],
        &["--scan-step", "0.001"],
        &["--scan-step", "-0.05"],
        &["--scan-margin", "1.5"],
        &["--scan-margin", "NaN"],
    ] {
        let out = d.join("o");
        let o = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
            .arg("envelope")
            .args(flags)
            .args(["--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        refused(&o, &[flags[0]]);
        assert!(!out.exists(), "{flags:?} left {}", out.display());
    }
}

/// `envelope --expect FILE` for a user's CI: an unchanged point agrees (exit 0), an edited A*
/// or governing criterion is named with how far it moved and why (exit 1), a bad file is
/// refused naming its line (exit 2), and nothing is written.
#[test]
fn expect_known_points() {
    // The coarse solver (CI time): the file's point is compared with a run of the same settings.
    let flags = ["--amp-max", "30", "--tol", "1", "--solver", COARSE_SOLVER];
    let d = tmp("expect");
    let first = d.join("first");
    let o = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .args(["envelope", "--speeds", "300", "--wavelengths", "8", "--positions", "1", "-o", first.to_str().unwrap()])
        .args(flags)
        .output()
        .unwrap();
    ok(&o);
    let csv = String::from_utf8(read(&first.join("envelope.csv"))).unwrap();
    let expect = |file: &Path| {
        Command::new(env!("CARGO_BIN_EXE_slabsettle"))
            .current_dir(&d)
            .args(["envelope", "--expect", file.to_str().unwrap()])
            .args(flags)
            .output()
            .unwrap()
    };
    let before: Vec<_> = std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name()).collect();
    let o = expect(&first.join("envelope.csv"));
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("| 300 km/h λ 8 m position 1 |") && out.contains("1 of 1 points agree"), "{out}");
    // The same point with A* raised by 3 mm and another governing criterion.
    let header = csv.lines().next().unwrap();
    let cols: Vec<&str> = header.split(',').collect();
    let (ia, ig) = (
        cols.iter().position(|c| *c == "allowable_amplitude_mm").unwrap(),
        cols.iter().position(|c| *c == "governing").unwrap(),
    );
    let mut row: Vec<String> = csv.lines().nth(1).unwrap().split(',').map(str::to_string).collect();
    let a_star: f64 = row[ia].parse().unwrap();
    row[ia] = format!("{}", a_star + 3.0);
    row[ig] = "car-body-acceleration".into();
    let edited = d.join("edited.csv");
    std::fs::write(&edited, format!("{header}\n{}\n", row.join(","))).unwrap();
    let o = expect(&edited);
    let (out, err) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.status.code(), Some(1), "{out}{err}");
    assert!(out.contains("MOVED") && out.contains("0 of 1 points agree"), "{out}");
    assert!(err.contains("moved: 300 km/h λ 8 m position 1 (line 2)"), "{err}");
    assert!(err.contains(&format!("({:+.3} mm, beyond ±1 mm)", -3.0)), "{err}");
    assert!(err.contains("governing criterion") && err.contains("(was car-body-acceleration)"), "{err}");
    // Bad input: the line named; flags that make no sense with --expect refused.
    let bad = d.join("bad.csv");
    std::fs::write(&bad, "speed_km_h,wavelength_m,position,allowable_amplitude_mm\n300,8,9,1\n").unwrap();
    refused(&expect(&bad), &["bad.csv", "line 2", "`position` must be an integer 1..8"]);
    // A governing criterion the standard does not have is refused before any work.
    row[ig] = "car-body-accel".into();
    std::fs::write(&bad, format!("{header}\n{}\n", row.join(","))).unwrap();
    refused(&expect(&bad), &["bad.csv line 2", "governing `car-body-accel` is not a criterion of `china-hsr`"]);
    let o = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .args(["envelope", "--expect", edited.to_str().unwrap(), "--speeds", "300"])
        .output()
        .unwrap();
    refused(&o, &["--speeds"]);
    let after: Vec<_> = std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(before.len() + 2, after.len(), "--expect writes nothing (only the test's two files were added)");
}

/// Genuine records pass the record checks whatever the search flags: monotonicity samples
/// whose last one rounds above the bracket maximum (25.6 mm / 3 gives 25.600000000000005 mm;
/// such a journal was refused on --resume, and its envelope.json by `report`), a bracket
/// minimum above 0, a point failing at the minimum.
#[test]
fn genuine_records_of_every_search_flag_resume_and_report() {
    let d = tmp("flags");
    let base = ["envelope", "--speeds", "300", "--wavelengths", "20", "--positions", "1", "--tol", "1"];
    let cases: [&[&str]; 3] = [
        &["--amp-max", "25.6", "--check-monotone", "3", "--max-step", "5", "--scan-step", "0"],
        &["--amp-min", "2", "--amp-max", "12", "--max-step", "5"],
        &["--amp-min", "30", "--amp-max", "40", "--scan-step", "0"],
    ];
    for (k, extra) in cases.iter().enumerate() {
        let out = d.join(format!("c{k}"));
        let run = |more: &[&str]| {
            Command::new(env!("CARGO_BIN_EXE_slabsettle"))
                .args(base)
                .args(*extra)
                .args(["--solver", COARSE_SOLVER, "-q", "--out", out.to_str().unwrap()])
                .args(more)
                .output()
                .unwrap()
        };
        ok(&run(&[]));
        ok(&run(&["--resume"]));
        let r = Command::new(env!("CARGO_BIN_EXE_slabsettle")).args(["report", "-q", out.to_str().unwrap()]).output();
        ok(&r.unwrap());
    }
    let j: serde_json::Value = serde_json::from_slice(&read(&d.join("c0/envelope.json"))).unwrap();
    let last = j["points"][0]["monotone_samples"].as_array().unwrap().last().unwrap()[0].as_f64().unwrap();
    assert!(last > 25.6, "the case of a sample rounding above the maximum is not made: {last}");
    let j: serde_json::Value = serde_json::from_slice(&read(&d.join("c2/envelope.json"))).unwrap();
    assert_eq!(j["points"][0]["status"], "fails_at_min", "30 mm must fail at 300 km/h λ 20 m (A* ≈ 15 mm)");
    // The failing run at the bracket minimum stopped at its first exceeded limit; the run made
    // again to its end to confirm it gives the row its values there. They are those of an
    // independent `simulate` of the same trough (the same model and solver file), bit for bit.
    let at = &j["points"][0]["at_allowable"];
    assert!(at.is_object(), "a fails_at_min row carries its values at the bracket minimum: {at}");
    let sim = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .args(["simulate", "--speed", "300", "--wavelength", "20", "--position", "1", "--amplitude", "30"])
        .args(["--solver", COARSE_SOLVER, "--json", "--out", d.join("sim").to_str().unwrap()])
        .output()
        .unwrap();
    ok(&sim);
    let s: serde_json::Value = serde_json::from_slice(&sim.stdout).unwrap();
    let pairs = [
        ("car_body_accel_centre_m_s2", "car_body_accel_centre_max_m_s2"),
        ("car_body_accel_bogie_m_s2", "car_body_accel_bogie_max_m_s2"),
        ("wheel_load_reduction", "wheel_load_reduction_max"),
        ("wheel_force_max_kn", "wheel_force_max_kn"),
        ("wheel_force_min_kn", "wheel_force_min_kn"),
        ("fastener_compression_max_kn", "fastener_compression_max_kn"),
        ("fastener_tension_max_kn", "fastener_tension_max_kn"),
        ("ca_pressure_max_mpa", "ca_pressure_max_mpa"),
        ("base_gap_max_mm", "base_gap_max_mm"),
    ];
    for (row, run) in pairs {
        assert_eq!(at[row].as_f64(), s[run].as_f64(), "{row} of the fails_at_min row against simulate's {run}");
    }
    // The governing criterion (car body acceleration above the bogies, 0.13 g) is exceeded in
    // the values shown.
    assert_eq!(j["points"][0]["governing"], "car-body-acceleration");
    assert!(at["car_body_accel_bogie_m_s2"].as_f64().unwrap() > 0.13 * 9.81);
}

/// A run that replaces an earlier set (`--force`) and fails leaves that set as it was: its
/// files are put aside while the run works and put back when it fails (here the static state
/// cannot converge in one Newton iteration: exit 3 at the first run). Before, the results were
/// removed when the run started and a failed run left a journal holding only its header.
#[test]
fn a_failed_forced_run_leaves_the_earlier_results() {
    let d = tmp("force-fails");
    let failing = d.join("fail-solver.toml");
    std::fs::write(&failing, std::fs::read_to_string(COARSE_SOLVER).unwrap() + "static_max_iterations = 1\n").unwrap();
    let out = d.join("env");
    let run = |solver: &str, more: &[&str]| {
        let positions = if more.contains(&"--two-positions") { "1,6" } else { "1" };
        let more: Vec<&str> = more.iter().copied().filter(|m| *m != "--two-positions").collect();
        Command::new(env!("CARGO_BIN_EXE_slabsettle"))
            .args(["envelope", "--speeds", "300", "--wavelengths", "20", "--positions", positions, "--tol", "1"])
            .args(["--solver", solver, "-q", "--out", out.to_str().unwrap()])
            .args(more)
            .output()
            .unwrap()
    };
    ok(&run(COARSE_SOLVER, &["--report"]));
    let files = |dir: &std::path::Path| {
        let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap())
            .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap_or_default()))
            .collect();
        v.sort();
        v
    };
    let before = files(&out);
    assert!(before.iter().any(|(n, _)| n == "report.pdf"), "the earlier set has a report");
    for more in [&["--force"][..], &["--force", "--report"]] {
        let o = run(failing.to_str().unwrap(), more);
        assert_eq!(o.status.code(), Some(3), "{more:?}: {}", String::from_utf8_lossy(&o.stderr));
        let after = files(&out);
        let names = |v: &[(String, Vec<u8>)]| v.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
        assert_eq!(names(&after), names(&before), "{more:?}: the same files, and no .replaced folder left");
        assert!(after == before, "{more:?}: every file byte for byte as before");
    }
    // A forced run that succeeds replaces the set and leaves nothing aside.
    ok(&run(COARSE_SOLVER, &["--force", "--two-positions"])); // the positions 1 and 6
    assert!(!out.join(".replaced").exists());
    assert!(!out.join("report.pdf").exists(), "the earlier report went with its set");
    let j: serde_json::Value = serde_json::from_slice(&read(&out.join("envelope.json"))).unwrap();
    assert_eq!(j["points"].as_array().unwrap().len(), 2, "the new set's two points");
}

/// When the flat track already fails (here a standard whose wheel–rail force limit, 60 kN, lies
/// below the static wheel load of 68.7 kN), the shared zero-amplitude run stops at its first
/// step over the limit; it is made again to its end, and every point of the speed shows that
/// run's values, which are those of `simulate` without settlement.
#[test]
fn a_speed_failing_on_flat_track_shows_the_flat_run() {
    let d = tmp("flat-fails");
    let pack = d.join("low.toml");
    std::fs::write(
        &pack,
        "name = \"low-force\"\ntitle = \"test\"\nedition = \"test\"\nsource = \"test\"\n\n[[criteria]]\n\
         id = \"wheel-rail-force\"\ndescription = \"test\"\nmetric = \"wheel_force_max\"\nlimit = 60.0\n\
         unit = \"kN\"\nmeasured_at = \"every wheel\"\nfilter = \"none\"\nstatus = \"unconfirmed\"\nsource = \"test\"\n",
    )
    .unwrap();
    let out = d.join("env");
    let o = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .args(["envelope", "--standard", pack.to_str().unwrap(), "--speeds", "300", "--wavelengths", "20"])
        .args(["--positions", "1,6", "--solver", COARSE_SOLVER, "-q", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    ok(&o);
    let sim = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .args(["simulate", "--speed", "300", "--solver", COARSE_SOLVER, "--json"])
        .args(["--out", d.join("sim").to_str().unwrap()])
        .output()
        .unwrap();
    ok(&sim);
    let s: serde_json::Value = serde_json::from_slice(&sim.stdout).unwrap();
    let j: serde_json::Value = serde_json::from_slice(&read(&out.join("envelope.json"))).unwrap();
    for p in j["points"].as_array().unwrap() {
        assert_eq!(p["status"], "fails_at_min");
        assert_eq!(p["governing"], "wheel-rail-force");
        let at = &p["at_allowable"];
        for k in ["wheel_force_max_kn", "wheel_force_min_kn", "fastener_compression_max_kn", "ca_pressure_max_mpa"] {
            assert_eq!(at[k].as_f64(), s[k].as_f64(), "{k} at position {}", p["position"]);
        }
        assert!(at["wheel_force_max_kn"].as_f64().unwrap() > 60.0);
    }
}

/// A model that diverges is an error (exit 3, nothing written), not a failing point. The
/// model is legal (within the accepted ranges) but run at 0.95 × its stability limit, with the
/// lightest wheelset allowed and one rail mode per bay: the flat run diverges near t = 0.65 s,
/// after the unloading limit has been exceeded on the way. The early-stopping search used to
/// stop there and report "fails at 0.00 [b]" (at `--amp-min 2`: "fails at 2.00"), exit 0
/// (measured with the build before this test, 2026-12-20); a run that stops at the bracket
/// minimum is now made again to its end.
#[test]
fn a_diverging_model_is_an_error_not_a_failing_point() {
    let d = tmp("diverging");
    let (vehicle, solver) = (d.join("vehicle.toml"), d.join("solver.toml"));
    std::fs::write(&vehicle, "wheelset_mass_kg = 100.0\n").unwrap();
    std::fs::write(
        &solver,
        "discretisation = \"modal\"\nrail_modes_per_bay = 1\nmax_dt_s = 1e-2\ndt_safety_factor = 0.95\n",
    )
    .unwrap();
    for amp_min in ["0", "2"] {
        let out = d.join(format!("o{amp_min}"));
        let o = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
            .args(["envelope", "--speeds", "350", "--wavelengths", "20", "--positions", "1", "--amp-min", amp_min])
            .args(["--vehicle", vehicle.to_str().unwrap(), "--solver", solver.to_str().unwrap()])
            .args(["--out", out.to_str().unwrap(), "-q"])
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(3), "--amp-min {amp_min}: {e}");
        assert!(e.contains("the run diverged at t ="), "--amp-min {amp_min}: {e}");
        assert!(!String::from_utf8_lossy(&o.stdout).contains("fails at"), "--amp-min {amp_min}");
        assert!(!out.join("envelope.csv").exists(), "--amp-min {amp_min}: no result set");
    }
}

/// A forced run killed on its way leaves the earlier results put aside: a run that does not
/// replace them is refused and removes nothing; when the killed run had written nothing of its
/// own, the next run puts them back; a resume of the killed run removes them. A folder of that
/// name that slabsettle did not make is never removed.
#[test]
fn a_killed_forced_run_s_earlier_results_are_kept_until_replaced() {
    let d = tmp("killed-force");
    let coarse = ["--solver", COARSE_SOLVER];
    ok(&envelope(&d, "2", &coarse));
    let old = read(&d.join("envelope.json"));
    let full = read(&d.join("envelope.csv"));
    let kill_after_a_point = || {
        let mut child = spawn_coarse_envelope(&d, &["--force"]);
        let t0 = Instant::now();
        // The earlier journal is put aside first; then the run's own gets its first point.
        while !(d.join(".replaced/journal.jsonl").exists()
            && std::fs::read_to_string(d.join("journal.jsonl")).map_or(0, |s| s.lines().count()) >= 2)
            && t0.elapsed() < Duration::from_secs(120)
        {
            std::thread::sleep(Duration::from_millis(20));
        }
        child.kill().unwrap();
        child.wait().unwrap();
        assert!(!d.join("envelope.json").exists(), "killed before its end");
        assert!(read(&d.join(".replaced/envelope.json")) == old, "the earlier results are put aside");
    };
    kill_after_a_point();
    // Beside the killed run's journal: a run that does not replace is refused.
    let o = envelope(&d, "2", &coarse);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(read(&d.join(".replaced/envelope.json")) == old);
    // Without it (killed before it wrote anything): the earlier results go back.
    std::fs::remove_file(d.join("journal.jsonl")).unwrap();
    let o = envelope(&d, "2", &coarse);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "refused as before the kill: {e}");
    assert!(e.contains("put back the earlier results that a killed run had put aside"), "{e}");
    assert!(read(&d.join("envelope.json")) == old && read(&d.join("envelope.csv")) == full);
    assert!(!d.join(".replaced").exists());
    // A resume of the killed run finishes it and removes what it had put aside.
    kill_after_a_point();
    ok(&envelope(&d, "2", &["--resume", "--solver", COARSE_SOLVER]));
    assert!(!d.join(".replaced").exists());
    assert!(read(&d.join("envelope.csv")) == full, "the same inputs give the same envelope");
    // A folder named .replaced that slabsettle did not make.
    std::fs::create_dir(d.join(".replaced")).unwrap();
    std::fs::write(d.join(".replaced/mine.txt"), "mine").unwrap();
    for more in [&["--force"][..], &["--resume"], &[]] {
        let mut args = coarse.to_vec();
        args.extend_from_slice(more);
        let o = envelope(&d, "2", &args);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{more:?}: {e}");
        assert!(e.contains("that slabsettle did not make"), "{more:?}: {e}");
    }
    assert_eq!(std::fs::read_to_string(d.join(".replaced/mine.txt")).unwrap(), "mine");
    assert!(read(&d.join("envelope.csv")) == full);
}
