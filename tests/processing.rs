//! Criteria processed as a standard prescribes (filters, sliding means, percentiles) on real
//! runs: the dipped joint with and without the 20 Hz low-pass of EN 14363's Q, the identity of
//! a processing that changes nothing, the early-stop watch, and the outputs that show raw and
//! processed side by side; determinism across thread counts.

mod common;

use std::process::Command;
use std::sync::Arc;

use common::{tmp, COARSE_SOLVER};
use slabsettle::criteria::{evaluate, Standard, VehicleHistory};
use slabsettle::model::{CosineTrough, RailProfile, Settlement};
use slabsettle::search::trial;
use slabsettle::solver::{simulate, Model, RunResult, Scenario};

fn pack(criteria: &str) -> Standard {
    Standard::from_toml(&format!("name = \"t\"\n{criteria}"), "test pack").unwrap()
}

/// A criterion on `metric` with `processing` (TOML lines of `[criteria.processing]`).
fn criterion(id: &str, metric: &str, limit: f64, unit: &str, processing: &str) -> String {
    let p = if processing.is_empty() { String::new() } else { format!("[criteria.processing]\n{processing}\n") };
    format!("[[criteria]]\nid = \"{id}\"\nmetric = \"{metric}\"\nlimit = {limit}\nunit = \"{unit}\"\n{p}")
}

fn run(model: &Model, sc: &Scenario) -> (RunResult, VehicleHistory) {
    let mut h = VehicleHistory::new();
    let r = simulate(model, sc, &mut h).unwrap();
    (r, h)
}

/// A dipped welded joint (2α = 0.005 rad, 0.5 m each side) at 300 km/h: the P1 force (the
/// wheel and rail masses on the contact spring, several hundred Hz) and the P2 force (the
/// unsprung mass on the track, some 30–100 Hz) are both above 20 Hz, so EN 14363's 20 Hz
/// low-pass removes nearly all of the dynamic increment Q − Q0 that the raw peak shows. The
/// filtered peak must keep less than a quarter of the raw increment (measured: raw
/// 177.0 kN, filtered 71.2 kN with Q0 = 68.75 kN, i.e. 2 % of the increment of 108.3 kN).
#[test]
fn dipped_joint_with_and_without_the_20_hz_filter() {
    let model = Model::default_model();
    let mut prof = RailProfile::zeros(0.0, model.layout.rail_length_m, 0.01);
    prof.add_dipped_joint(50.0, 0.005, 0.5);
    let mut sc = Scenario::new(300.0 / 3.6, Settlement::None);
    sc.rail_profile = Some(Arc::new(prof));
    let lp = "filter = \"low_pass\"\ncutoff_hz = 20.0\norder = 4\nphase = \"zero_phase\"";
    let st = pack(&format!(
        "{}{}",
        criterion("raw", "wheel_force_max", 500.0, "kN", ""),
        criterion("q20", "wheel_force_max", 500.0, "kN", lp)
    ));
    let (r, h) = run(&model, &sc);
    let v = evaluate(&st, &r, 300.0, Some(&h));
    let q0 = r.static_wheel_load_n / 1e3;
    let raw = v[0].value.unwrap();
    let filtered = v[1].value.unwrap();
    assert_eq!(v[1].raw_value, Some(raw), "the processed criterion reports the raw peak beside it");
    assert!(v[0].raw_value.is_none() && v[0].processing.is_none());
    assert!(raw - q0 > 50.0, "the joint gives a large raw impact: {raw} kN (Q0 {q0} kN)");
    assert!(
        filtered - q0 < 0.25 * (raw - q0),
        "20 Hz low-pass: {filtered} kN keeps more than a quarter of the raw increment ({raw} kN, Q0 {q0} kN)"
    );
    assert!(filtered > q0 - 1.0, "the filtered peak is at least about the static load: {filtered} kN");
    println!("dipped joint 300 km/h: raw {raw:.2} kN, 20 Hz low-pass {filtered:.2} kN, Q0 {q0:.2} kN");
}

/// A processing that changes nothing (a sliding mean shorter than one step, the maximum) gives
/// the raw peak exactly, for every vehicle metric: the pipeline (recorded history, counted
/// steps, |a|, (P0 − Q)/P0, the largest over the signals) is the solver's own maxima.
#[test]
fn an_identity_processing_gives_the_raw_peak() {
    let model = Model::default_model();
    let trough = CosineTrough { start_m: 45.288, wavelength_m: 8.0, amplitude_m: 0.015 };
    let sc = Scenario::new(300.0 / 3.6, Settlement::Cosine(trough));
    let id = "sliding_mean_m = 0.0001";
    let mut text = String::new();
    for (m, u) in [
        ("car_body_accel_bogie", "m/s2"),
        ("car_body_accel_centre", "m/s2"),
        ("wheel_force_max", "kN"),
        ("wheel_load_reduction", "-"),
    ] {
        // Limits far above the response (PD is at most 1, so its limit is below 1).
        let limit = if m == "wheel_load_reduction" { 0.99 } else { 1e6 };
        text.push_str(&criterion(m, m, limit, u, id));
    }
    let st = pack(&text);
    let (r, h) = run(&model, &sc);
    for c in evaluate(&st, &r, 300.0, Some(&h)) {
        assert!(c.processing.is_some());
        assert_eq!(c.value, c.raw_value, "{}: processed {:?} vs raw {:?}", c.id, c.value, c.raw_value);
    }
    // The 100th percentile is the maximum, the 0th of PD the smallest unloading.
    let st = pack(&criterion("p100", "wheel_force_max", 1e6, "kN", "statistic = \"percentile\"\npercentile = 100.0"));
    let c = &evaluate(&st, &r, 300.0, Some(&h))[0];
    assert_eq!(c.value, c.raw_value);
    let st = pack(&criterion("p50", "wheel_force_max", 1e6, "kN", "statistic = \"percentile\"\npercentile = 50.0"));
    let c = &evaluate(&st, &r, 300.0, Some(&h))[0];
    assert!(c.value.unwrap() < c.raw_value.unwrap());
}

/// The early-stop watch stays conservative: it does not stop a run on a processed criterion
/// (whose value is known only from the whole history). A limit between the processed value and
/// the raw peak passes when processed and fails (stopping the run early) when raw.
#[test]
fn the_watch_does_not_stop_on_a_processed_criterion() {
    let model = Model::default_model();
    let x0 = 45.288;
    let settle =
        |a_mm: f64| Settlement::Cosine(CosineTrough { start_m: x0, wavelength_m: 8.0, amplitude_m: a_mm / 1e3 });
    let lp = "filter = \"low_pass\"\ncutoff_hz = 20.0\norder = 4\nphase = \"zero_phase\"";
    // At 20 mm, 300 km/h, λ 8 m: raw peak 127.2 kN, 20 Hz low-pass about 106 kN (measured).
    let processed = pack(&criterion("q", "wheel_force_max", 115.0, "kN", lp));
    let raw = pack(&criterion("q", "wheel_force_max", 115.0, "kN", ""));
    let t = trial(&model, &processed, 300.0, settle(20.0), 20.0, &[]).unwrap();
    assert!(t.pass, "processed value below 115 kN: {t:?}");
    assert_eq!(t.processed.len(), 1);
    let c = &t.processed[0];
    assert!(c.value.unwrap() < 115.0 && c.raw_value.unwrap() > 115.0, "{c:?}");
    let t = trial(&model, &raw, 300.0, settle(20.0), 20.0, &[]).unwrap();
    assert!(!t.pass && t.metrics.is_none(), "the raw criterion fails and the run stops early: {t:?}");
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slabsettle"))
}

/// `simulate --json` judges the run against the standard: the en14363 pack's processed Q and
/// z* carry their raw peak and processing, its unprocessed PD does not.
#[test]
fn simulate_reports_raw_and_processed_side_by_side() {
    let out = tmp("sim").join("o");
    let o = bin()
        .args(["simulate", "-q", "--json", "--standard", "en14363", "--amplitude", "20", "--wavelength", "8", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["standard"], "en14363");
    let crit = j["criteria"].as_array().unwrap();
    assert_eq!(crit.len(), 3);
    let q = &crit[0];
    assert_eq!(q["id"], "max-dynamic-wheel-force");
    assert!(q["processing"].as_str().unwrap().contains("low-pass 20 Hz"));
    let (v, raw) = (q["value"].as_f64().unwrap(), q["raw_value"].as_f64().unwrap());
    assert!(v < raw, "filtered {v} below raw {raw}");
    assert!((raw - j["wheel_force_max_kn"].as_f64().unwrap()).abs() < 1e-9, "raw is the summary's peak");
    assert!(crit[2].get("raw_value").is_none(), "PD is not processed");
    // The terminal table shows both.
    let o = bin()
        .args(["simulate", "--standard", "en14363", "--amplitude", "20", "--wavelength", "8", "--force", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("raw peak") && text.contains("processed: band-pass 0.4–10 Hz"), "{text}");
}

/// `check` with a processed pack: raw and processed in check.json and check.md, and the
/// result set bit-identical on 1 and 2 threads.
#[test]
fn check_with_processing_is_deterministic_and_shows_both() {
    let dir = tmp("check");
    let profile = dir.join("p.csv");
    let mut csv = String::from("chainage_m,settlement_mm\n");
    // 30 m with a 12 mm-deep, 10 m long cosine trough in the middle.
    for i in 0..=120 {
        let x = 0.25 * f64::from(i);
        let z = if (10.0..=20.0).contains(&x) {
            6.0 * (1.0 - (std::f64::consts::TAU * (x - 10.0) / 10.0).cos())
        } else {
            0.0
        };
        csv.push_str(&format!("{x},{z}\n"));
    }
    std::fs::write(&profile, csv).unwrap();
    let go = |jobs: &str| {
        let out = dir.join(format!("o{jobs}"));
        let o = bin()
            .args(["check", "-q", "--standard", "en14363", "--speeds", "300", "-j", jobs])
            .args(["--solver", COARSE_SOLVER, "-o"])
            .arg(&out)
            .arg(&profile)
            .output()
            .unwrap();
        assert!(o.status.code().is_some_and(|c| c <= 1), "{}", String::from_utf8_lossy(&o.stderr));
        (common::files(&out), o.stdout)
    };
    let (one, so1) = go("1");
    let (two, so2) = go("2");
    assert_eq!(so1, so2);
    for (name, bytes) in &one {
        if name == "check.json" {
            // The command line (-j 1 / -j 2) is part of the provenance; compare the results.
            let strip = |b: &[u8]| {
                let mut v: serde_json::Value = serde_json::from_slice(b).unwrap();
                v.as_object_mut().unwrap().remove("provenance");
                v
            };
            assert_eq!(strip(bytes), strip(&two[name]), "check.json differs between 1 and 2 threads");
        } else {
            assert!(bytes == &two[name], "{name} differs between 1 and 2 threads");
        }
    }
    let j: serde_json::Value = serde_json::from_slice(&one["check.json"]).unwrap();
    let q = j["dynamic"].as_array().unwrap().iter().find(|d| d["result"]["id"] == "max-dynamic-wheel-force");
    let res = &q.expect("Q in check.json")["result"];
    assert!(res["raw_value"].as_f64().unwrap() > res["value"].as_f64().unwrap(), "{res}");
    let md = String::from_utf8_lossy(&one["check.md"]);
    assert!(md.contains("raw peak") && md.contains("processed: low-pass 20 Hz"), "{md}");
}

/// A one-point envelope (300 km/h, λ 20 m, position 1) into `out`, with `extra` flags.
fn envelope_point(out: &std::path::Path, extra: &[&str]) -> std::process::Output {
    bin()
        .args([
            "envelope",
            "-q",
            "--speeds",
            "300",
            "--wavelengths",
            "20",
            "--positions",
            "1",
            "--tol",
            "1",
            "--max-step",
            "5",
            "--solver",
            COARSE_SOLVER,
        ])
        .args(extra)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap()
}

/// An envelope point with a processed pack: `envelope.csv` gets its `processed` column,
/// `envelope.json` the processed criteria at A* (each passing there), `envelope.md` their
/// table.
#[test]
fn envelope_with_processing() {
    let out = tmp("env").join("o");
    let o = envelope_point(&out, &["--standard", "en14363", "--amp-max", "30"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("envelope.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.ends_with(",processed"), "{header}");
    assert!(csv.lines().nth(1).unwrap().contains("max-dynamic-wheel-force: processed"), "{csv}");
    let j: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("envelope.json")).unwrap()).unwrap();
    let p = &j["points"][0];
    let proc = p["processed_at_allowable"].as_array().unwrap();
    assert_eq!(proc.len(), 2, "Q and z* are processed");
    for c in proc {
        assert!(c["pass"].as_bool().unwrap(), "{c}");
        assert!(c["raw_value"].is_number() && c["value"].is_number());
    }
    let md = std::fs::read_to_string(out.join("envelope.md")).unwrap();
    assert!(md.contains("## Processed criteria at the design values"), "{md}");
    // The china-hsr envelope (nothing processed) has no such column.
    let out2 = tmp("env2").join("o");
    let o = envelope_point(&out2, &["--amp-max", "5"]);
    assert!(o.status.success());
    let csv = std::fs::read_to_string(out2.join("envelope.csv")).unwrap();
    assert!(!csv.lines().next().unwrap().contains("processed"));
}
