//! Checking a line, not a window: long profiles in overlapping windows, stitched by chainage.
//! A profile that fits one window gives exactly what a direct run of each alignment gives; a
//! trough in the overlap of two windows is found, with screening on and off; the outputs
//! (exceedances.csv, windows in check.json) through the real binary.

mod common;

use std::process::Command;

use common::{coarse_model, tmp};
use slabsettle::check::line::{plan, ScreenTable};
use slabsettle::check::{run_check, Alignment, LineSettings, Profile};
use slabsettle::criteria::{evaluate, Standard, VehicleHistory};
use slabsettle::solver::{simulate, Model, Scenario};

/// A profile every 0.5 m over [0, length] with cosine troughs (start m, λ m, depth mm).
fn profile(length_m: f64, troughs: &[(f64, f64, f64)]) -> Profile {
    let n = (length_m / 0.5).round() as usize;
    let x: Vec<f64> = (0..=n).map(|i| 0.5 * i as f64).collect();
    let z = x
        .iter()
        .map(|&c| {
            troughs
                .iter()
                .filter(|t| c >= t.0 && c <= t.0 + t.1)
                .map(|t| 0.5 * t.2 / 1e3 * (1.0 - (std::f64::consts::TAU * (c - t.0) / t.1).cos()))
                .sum()
        })
        .collect();
    Profile { chainage_m: x, settlement_m: z }
}

/// Equivalence: a profile that fits one window is checked in one window that owns every step,
/// on the model extended to fit it: each criterion's value is the worst over the 8 alignments
/// of a direct run of the placed profile judged by `evaluate` — every metric to 1e-9
/// relative, the same verdicts.
#[test]
fn a_profile_that_fits_one_window_gives_the_direct_runs() {
    let model = coarse_model();
    let p = profile(40.0, &[(12.0, 8.0, 14.0)]);
    let standards = vec![Standard::builtin("china-hsr").unwrap().unwrap()];
    let settings = LineSettings { screen: None, ..LineSettings::default() };
    let r = run_check(&model, &standards, &p, &[300.0], &Alignment::AllPositions, &settings, &[], &|_, _| {}).unwrap();
    assert_eq!(r.windows.len(), 1);
    assert_eq!(r.runs, 8);
    // Today's single-window check, written out: every alignment run directly and judged.
    let pl = plan(&model, &p, &Alignment::AllPositions, &settings).unwrap();
    let st = &standards[0];
    let mut worst: Vec<Option<(f64, f64)>> = vec![None; st.criteria.len()];
    for &(_, x0) in &pl.placements[0] {
        let sc = Scenario::new(300.0 / 3.6, p.placed(x0));
        let mut h = VehicleHistory::new();
        let run = simulate(&pl.model, &sc, &mut h).unwrap();
        for (i, c) in evaluate(st, &run, 300.0, Some(&h)).into_iter().enumerate() {
            let (v, m) = (c.value.unwrap(), c.margin.unwrap());
            if worst[i].is_none_or(|w| m < w.1) {
                worst[i] = Some((v, m));
            }
        }
    }
    for (d, w) in r.dynamic.iter().zip(&worst) {
        let (v, m) = w.unwrap();
        let got = d.result.value.unwrap();
        assert!((got - v).abs() <= 1e-9 * v.abs(), "{}: windowed {got} vs direct {v}", d.result.id);
        assert_eq!(d.result.pass, m >= 0.0, "{}", d.result.id);
    }
}

/// A trough that sits in the overlap of two windows is found, with screening on (the two
/// windows holding it are simulated, the flat ones screened) and off (every window simulated):
/// the same verdicts and values, and a failing zone over the trough.
#[test]
fn a_trough_in_a_window_overlap_is_found_with_and_without_screening() {
    // The screening table is computed for the default inputs: the default model.
    let model = Model::default_model();
    let standards = vec![Standard::builtin("china-hsr").unwrap().unwrap()];
    // Where two windows overlap on a flat line.
    let flat = profile(400.0, &[]);
    let s0 = LineSettings { joint_chainage_m: Some(3.0), ..LineSettings::default() };
    let pl = plan(&model, &flat, &Alignment::AllPositions, &s0).unwrap();
    let (w1, w2) = (&pl.windows[1], &pl.windows[2]);
    let mid = 0.5 * (w2.from_m + w1.to_m);
    // λ 20 m, 22 mm at 300 km/h: the car body acceleration fails at every position (the
    // envelope's A* there is 15.2–15.6 mm over the 8 positions).
    let t0 = mid - 10.0;
    let p = profile(400.0, &[(t0, 20.0, 22.0)]);
    let screen = ScreenTable::default_for(&model, &standards, true).expect("default inputs: the built-in table");
    let on = LineSettings { screen: Some(screen), ..s0.clone() };
    let off = LineSettings { screen: None, ..s0 };
    let pl = plan(&model, &p, &Alignment::AllPositions, &on).unwrap();
    let holding = pl.windows.iter().filter(|w| w.from_m < t0 && w.to_m > t0 + 20.0).count();
    assert!(holding >= 2, "the premise: the trough lies in an overlap ({holding} windows hold it)");
    let a = run_check(&model, &standards, &p, &[300.0], &Alignment::AllPositions, &on, &[], &|_, _| {}).unwrap();
    let b = run_check(&model, &standards, &p, &[300.0], &Alignment::AllPositions, &off, &[], &|_, _| {}).unwrap();
    assert!(a.windows_screened > 0 && a.windows_simulated >= 2, "{} / {}", a.windows_simulated, a.windows_screened);
    assert_eq!(b.windows_screened, 0);
    assert!(!a.all_pass && !b.all_pass, "the trough fails");
    for (x, y) in a.dynamic.iter().zip(&b.dynamic) {
        assert_eq!(x.result.pass, y.result.pass, "{}", x.result.id);
        assert_eq!(x.result.value, y.result.value, "{}: screening changed the governing value", x.result.id);
    }
    assert!(!a.exceedances.is_empty());
    for e in &a.exceedances {
        assert!(
            e.chainage_to_m >= t0 - 25.0 && e.chainage_from_m <= t0 + 8.0 + 25.0,
            "zone {e:?} far from the trough at {t0} m"
        );
        assert!(e.margin < 0.0);
    }
    assert_eq!(a.exceedances, b.exceedances, "the zones do not depend on the screen");
}

/// Through the binary: a 400 m line with one failing trough (λ 20 m, 22 mm at 300 km/h) writes exceedances.csv with its
/// header and the zone, check.json lists the windows, check.md states the screen's bound;
/// `--joint-chainage` outside the profile is refused (exit 2) before any work.
#[test]
fn line_outputs_through_the_binary() {
    let dir = tmp("line");
    let p = profile(400.0, &[(200.0, 20.0, 22.0)]);
    let mut csv = String::from("chainage_m,settlement_mm\n");
    for (x, z) in p.chainage_m.iter().zip(&p.settlement_m) {
        csv.push_str(&format!("{x},{}\n", z * 1e3));
    }
    let file = dir.join("line.csv");
    std::fs::write(&file, csv).unwrap();
    let out = dir.join("o");
    let o = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .args(["check", "-q", "--speeds", "300", "--joint-chainage", "10", "--standard", "china-hsr", "-o"])
        .arg(&out)
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "the trough fails: {}", String::from_utf8_lossy(&o.stderr));
    let ex = std::fs::read_to_string(out.join("exceedances.csv")).unwrap();
    let mut lines = ex.lines();
    assert_eq!(
        lines.next(),
        Some("chainage_from_m,chainage_to_m,speed_km_h,standard,criterion,value,limit,unit,margin,beyond_profile")
    );
    let row = lines.next().expect("a zone");
    assert!(row.contains(",300.0,china-hsr,car-body-acceleration,"), "{row}");
    let j: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("check.json")).unwrap()).unwrap();
    assert!(j["windows"].as_array().unwrap().len() > 3);
    assert!(j["windows_screened"].as_u64().unwrap() > 0);
    let md = std::fs::read_to_string(out.join("check.md")).unwrap();
    assert!(md.contains("Screening: a window is not simulated") && md.contains("## Zones that fail"), "{md}");
    assert!(md.contains("a base-section joint at chainage 10 m"));
    let o = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .args(["check", "--joint-chainage", "500", "-o"])
        .arg(dir.join("o2"))
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--joint-chainage"));
    assert!(!dir.join("o2").exists());
}

/// `check --seeds K`: per speed and criterion, the fraction of the K rail samples that pass and
/// the median and worst margins — the order statistics of each sample's own verdict, run
/// directly here (3 samples of the German high-interference spectrum on a 14 mm trough).
#[test]
fn check_over_irregularity_samples_reports_pass_fraction_and_margins() {
    use slabsettle::model::irregularity::Spectrum;
    use slabsettle::model::RailProfile;
    use std::sync::Arc;
    let model = coarse_model();
    let p = profile(30.0, &[(10.0, 8.0, 12.0)]);
    let standards = vec![Standard::builtin("china-hsr").unwrap().unwrap()];
    let settings = LineSettings { screen: None, ..LineSettings::default() };
    let pl = plan(&model, &p, &Alignment::Offset(0.0), &settings).unwrap();
    let rails: Vec<Arc<RailProfile>> = (1..=3)
        .map(|seed| {
            let mut r = RailProfile::zeros(0.0, pl.model.layout.rail_length_m, 0.05);
            r.add_random(Spectrum::GermanHigh, (1.0, 120.0), seed, 2000, (30.0, 40.0));
            Arc::new(r)
        })
        .collect();
    let r =
        run_check(&model, &standards, &p, &[300.0], &Alignment::Offset(0.0), &settings, &rails, &|_, _| {}).unwrap();
    let x0 = pl.placements[0][0].1;
    let st = &standards[0];
    let mut margins: Vec<Vec<f64>> = vec![Vec::new(); st.criteria.len()];
    for rail in &rails {
        let mut sc = Scenario::new(300.0 / 3.6, p.placed(x0));
        sc.rail_profile = Some(rail.clone());
        let mut h = VehicleHistory::new();
        let run = simulate(&pl.model, &sc, &mut h).unwrap();
        for (i, c) in evaluate(st, &run, 300.0, Some(&h)).into_iter().enumerate() {
            margins[i].push(c.margin.unwrap());
        }
    }
    for (d, m) in r.dynamic.iter().zip(&mut margins) {
        let s = d.samples.expect("3 samples give statistics");
        m.sort_by(f64::total_cmp);
        assert_eq!(s.count, 3);
        assert!((s.worst_margin - m[0]).abs() < 1e-12, "{}: {} vs {}", d.result.id, s.worst_margin, m[0]);
        assert!((s.median_margin - m[1]).abs() < 1e-12, "{}: median {} vs {}", d.result.id, s.median_margin, m[1]);
        let pass = m.iter().filter(|&&x| x >= 0.0).count() as f64 / 3.0;
        assert_eq!(s.pass_fraction, pass, "{}", d.result.id);
        assert!((d.result.margin.unwrap() - m[0]).abs() < 1e-12, "the worst sample governs");
    }
}

/// A trough that ends 1.5 m before the end of the measured profile (0–60 m; λ 8 m, 15 mm at
/// 51.5–58.5 m) unloads the wheels at 350 km/h a few metres after it, where the track is
/// held at the profile's end value: those zones are reported (the profile fails there too),
/// and marked `beyond_profile`; the zones inside the profile are not. Before, nothing told
/// a zone at 62–63 m past a 60 m survey from one inside it.
#[test]
fn zones_beyond_the_profile_are_marked() {
    let dir = tmp("beyond");
    let mut csv = String::from("chainage_m,settlement_mm\n");
    for i in 0..=120 {
        let x = 0.5 * i as f64;
        let z = if (51.0..=59.0).contains(&x) {
            7.5 * (1.0 - (2.0 * std::f64::consts::PI * (x - 51.0) / 8.0).cos())
        } else {
            0.0
        };
        csv.push_str(&format!("{x},{z}\n"));
    }
    let file = dir.join("end.csv");
    std::fs::write(&file, csv).unwrap();
    let out = dir.join("o");
    let o = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .args(["check", "-q", "--speeds", "350", "--standard", "china-hsr", "--solver", common::COARSE_SOLVER, "-o"])
        .arg(&out)
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "the trough fails: {}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("check.json")).unwrap()).unwrap();
    let zones = j["exceedances"].as_array().unwrap();
    assert!(!zones.is_empty());
    for z in zones {
        let (a, b) = (z["chainage_from_m"].as_f64().unwrap(), z["chainage_to_m"].as_f64().unwrap());
        assert_eq!(z["beyond_profile"].as_bool().unwrap(), !(a >= 0.0 && b <= 60.0), "{z}");
    }
    assert!(zones.iter().any(|z| z["beyond_profile"] == true), "a zone lies past 60 m: {zones:?}");
    assert!(zones.iter().any(|z| z["beyond_profile"] == false), "and one inside: {zones:?}");
    let md = std::fs::read_to_string(out.join("check.md")).unwrap();
    assert!(md.contains(" † |") && md.contains("† The zone reaches beyond the measured profile"), "{md}");
}
