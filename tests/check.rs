//! `slabsettle check` (issue "Check a measured settlement profile against a standard"):
//! agreement with the envelope, validation of malformed profiles, exit codes.

use std::path::Path;
use std::process::{Command, Output};

use slabsettle::check::{run_check, Alignment, LineSettings, Profile, ProfileRules};
use slabsettle::criteria::Standard;
use slabsettle::model::{CosineTrough, Settlement};
use slabsettle::search::march::SearchStatus;
use slabsettle::search::{run_envelope, EnvelopeConfig};

mod common;
use common::{files, tmp};

fn data(name: &str) -> String {
    format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn check(args: &[&str], out: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .arg("check")
        .args(args)
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap()
}

/// A cosine profile with the envelope's A* − tol passes and with A* + tol fails at the same
/// speed, wavelength and position.
#[test]
fn check_agrees_with_the_envelope() {
    // The coarse solver (CI time): the check and the envelope run the same model.
    let model = common::coarse_model();
    let standard = Standard::builtin("china-hsr").unwrap().unwrap();
    let cfg = EnvelopeConfig {
        speeds_km_h: vec![300.0],
        wavelengths_m: vec![20.0],
        positions: vec![3],
        amp_min_mm: 0.0,
        amp_max_mm: 40.0,
        tol_mm: 0.5,
        check_monotone: 0,
        rail_profiles: vec![],
        ..EnvelopeConfig::default()
    };
    let p = run_envelope(&model, &standard, &cfg, vec![], &|_| {}).unwrap().remove(0);
    assert_eq!(p.status, SearchStatus::Converged);
    let offset = p.trough_start_m - model.layout.base_start_m[model.layout.settlement_section];
    for (amp, expect_pass) in
        [(p.allowable_amplitude_mm - cfg.tol_mm, true), (p.allowable_amplitude_mm + cfg.tol_mm, false)]
    {
        let c = Settlement::Cosine(CosineTrough { start_m: 0.0, wavelength_m: 20.0, amplitude_m: amp / 1e3 });
        let pts: Vec<(usize, f64, f64)> =
            (0..=200).map(|i| (i + 2, i as f64 * 0.1, c.depth_m(i as f64 * 0.1))).collect();
        let profile = Profile::new(&pts, &ProfileRules::default()).unwrap();
        let line = LineSettings::default();
        let r = run_check(
            &model,
            &[standard.clone()],
            &profile,
            &[300.0],
            &Alignment::Offset(offset),
            &line,
            &[],
            &|_, _| {},
        )
        .unwrap();
        assert_eq!(r.all_pass, expect_pass, "A = {amp} mm (A* = {} mm): {:#?}", p.allowable_amplitude_mm, r.dynamic);
        if !expect_pass {
            let failing: Vec<_> = r.dynamic.iter().filter(|d| !d.result.pass).map(|d| d.result.id.clone()).collect();
            assert!(failing.contains(&p.governing), "{failing:?} vs governing {}", p.governing);
        }
    }
}

#[test]
fn malformed_profiles_give_their_message_with_the_line_and_write_nothing() {
    let cases = [
        ("bad_nonnumeric.csv", "line 12: `abc` in column `settlement_mm` is not a number"),
        ("bad_missing.csv", "line 12: missing value in column `settlement_mm`"),
        ("bad_nan.csv", "line 12: `NaN` in column `settlement_mm` is not a finite number"),
        ("bad_decreasing.csv", "line 12: chainage 4 m is not increasing"),
        ("bad_duplicate.csv", "line 12: duplicate chainage 4.5 m (also on line 11)"),
        ("bad_spacing.csv", "line 12: spacing 2.000 m from line 11 is coarser than the allowed 1 m"),
        ("bad_absurd.csv", "line 12: settlement 750.0 mm is beyond ±500 mm"),
        ("bad_short.csv", "shorter than the 20 m needed"),
        ("bad_header.csv", "line 1: no column `chainage_m` in the header (x, z)"),
    ];
    for (file, needle) in cases {
        let out = tmp("bad").join("o");
        let o = check(&[&data(file)], &out);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{file}: {e}");
        assert!(e.contains(needle), "{file}: expected `{needle}` in {e}");
        assert!(!out.exists(), "{file}: nothing may be written");
    }
    let out = tmp("nofile").join("o");
    let o = check(&["/nonexistent.csv"], &out);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn exit_codes_pass_and_fail() {
    // 15 mm over 20 m: passes china-hsr at 200 km/h (A* ≈ 20 mm there) ...
    let out = tmp("pass");
    let o = check(&[&data("cosine_trough.csv"), "--standard", "china-hsr", "--speeds", "200"], &out);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{stdout}{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.contains("PASS")
            && stdout.contains(
                "Highest speed up to which every criterion passes (every checked speed up to it passes): 200 km/h"
            ),
        "{stdout}"
    );
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("check.json")).unwrap()).unwrap();
    assert_eq!(json["all_pass"], true);
    assert!(out.join("check.md").exists());
    // Objects, not arrays of arrays; the profile in mm like the input (15 mm deepest).
    let a = &json["alignments"][0];
    assert!(a["position"].as_u64().is_some() && a["profile_start_m"].as_f64().is_some(), "{a}");
    let z = json["profile"]["settlement_mm"].as_array().unwrap();
    let deepest = z.iter().map(|v| v.as_f64().unwrap()).fold(0.0, f64::max);
    assert!((deepest - 15.0).abs() < 1e-6, "deepest settlement {deepest} mm");
    assert!(json["dynamic"][0]["result"]["id"].is_string());
    // ... but its 20 m mid-chord offset, 15 mm, breaks the Japanese 12.5 mm / 20 m rule.
    let out = tmp("fail");
    let o = check(&[&data("cosine_trough.csv"), "--standard", "japan-slab"], &out);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains("| japan-slab | chord-20m (chord_offset_20m) | 15.000 mm | 12.5 mm |")
            && stdout.contains("FAIL"),
        "{stdout}"
    );
    assert!(stdout.contains("none of the speeds checked"), "{stdout}");
}

/// A reader that goes away (`slabsettle check … | head -1`, or a closed pipe) must not turn a
/// failing check into a success or keep its results from the folder: the exit code stays 1
/// and check.json is written. The read end of the pipe is closed before the check starts, so
/// every write to stdout fails with a broken pipe.
#[test]
fn a_closed_stdout_keeps_the_verdict_and_the_files() {
    let out = tmp("closed_stdout");
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let o = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .args(["check", &data("cosine_trough.csv"), "--standard", "japan-slab", "--out", out.to_str().unwrap()])
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("check.json")).unwrap()).unwrap();
    assert_eq!(json["all_pass"], false);
    assert!(out.join("check.md").exists() && out.join("exceedances.csv").exists());
}

/// The 8 alignments at one speed run in parallel; the result set is bit-identical on 1 and 2
/// threads (determinism: the order of completion must not reach the outputs).
#[test]
fn check_is_bit_identical_across_thread_counts() {
    // The same --out for both runs (the command line is part of the provenance).
    let out = tmp("threads").join("o");
    let run = |threads: &str| {
        let _ = std::fs::remove_dir_all(&out);
        let o = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
            .env("RAYON_NUM_THREADS", threads)
            .args(["check", &data("two_troughs.csv"), "--standard", "china-hsr", "--speeds", "300"])
            .args(["--solver", common::COARSE_SOLVER]) // CI time: runs of one discretisation compared
            .args(["--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(matches!(o.status.code(), Some(0 | 1)), "{}", String::from_utf8_lossy(&o.stderr));
        (files(&out), o.stdout)
    };
    let (one, so1) = run("1");
    let (two, so2) = run("2");
    assert!(one.contains_key("check.json") && one.contains_key("check.md"), "{:?}", one.keys());
    assert_eq!(one.keys().collect::<Vec<_>>(), two.keys().collect::<Vec<_>>());
    for (name, bytes) in &one {
        assert!(bytes == &two[name], "{name} differs between 1 and 2 threads");
    }
    assert_eq!(so1, so2, "the terminal report differs between 1 and 2 threads");
}

/// check.md, exceedances.csv and check.json are written as one set (check.json, the commit,
/// last): an old set
/// is replaced whole and the temporary files of an interrupted earlier run are removed.
#[test]
fn check_replaces_its_result_set_whole() {
    let out = tmp("set");
    std::fs::write(out.join("check.md"), "old").unwrap();
    std::fs::write(out.join("check.json"), "old").unwrap();
    std::fs::write(out.join(".check.json.99999.tmp"), "half").unwrap();
    // check.json there: an earlier check's results, replaced only when asked (--force).
    let args = [&data("cosine_trough.csv"), "--standard", "china-hsr", "--speeds", "200", "--offset", "0"];
    let o = check(&args, &out);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    assert_eq!(std::fs::read_to_string(out.join("check.json")).unwrap(), "old", "refused: nothing replaced");
    let o = check(&[&args[..], &["--force"]].concat(), &out);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("check.md")).unwrap();
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("check.json")).unwrap()).unwrap();
    assert!(md.contains("PASS") && json["all_pass"] == true);
    assert!(!out.join(".check.json.99999.tmp").exists(), "a leftover temporary file stays behind");
    let names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    assert_eq!(names.len(), 3, "{names:?}");
    assert!(names.contains(&"exceedances.csv".to_string()), "{names:?}");
}

/// A check of a long line at slow speeds is bounded before any work: a 200 km profile
/// (4 167 windows, 8 placements each) at 1–5 km/h could take 9.9e11 time steps, above the
/// budget of 1e11 (docs/envelope.md, "Work budget"): refused, exit 2, the bound and the way
/// out named, nothing written. Planning it once took minutes (the profile was copied at every
/// cut); the refusal now comes from the plan, in about a second on the project's machine.
#[test]
fn a_long_slow_check_is_refused_before_any_work() {
    let d = tmp("long-slow");
    let mut csv = String::from("chainage_m,settlement_mm\n");
    for i in 0..=200_000u32 {
        let c = f64::from(i);
        csv.push_str(&format!("{c},{:.4}\n", 5.0 * (1.0 - (std::f64::consts::TAU * c / 20.0).cos())));
    }
    let profile = d.join("long.csv");
    std::fs::write(&profile, csv).unwrap();
    let out = d.join("o");
    let o = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .args(["check", profile.to_str().unwrap(), "--speeds", "1,2,3,4,5", "--screen", "none"])
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("this check could take up to") && e.contains("budget of 1e11"), "{e}");
    assert!(e.contains("--speeds") && e.contains("--allow-long"), "{e}");
    assert!(!out.exists(), "nothing written");
}
