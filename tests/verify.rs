//! `slabsettle envelope --verify [all]`: the design values (or every grid point) re-simulated
//! with the refined discretisation. The certificate is checked against independent `simulate` runs made with a
//! solver file that spells the refined discretisation out (twice the rail modes per bay, two
//! finite elements per spring interval instead of one, half the time-step bound), judged
//! against the china-hsr limits read from the standard pack, not through the search's own
//! trial code. The envelope runs with a coarse solver file written here (2 rail modes per
//! fastener bay, `max_dt_s` 1e-4 s; CI time): what is checked is that the certificate reports
//! the refinement of the solver the envelope ran with, whatever that is; whether the default's
//! design values agree with their refinement is the committed envelope's certificate
//! (reports/china-hsr/envelope.md). The step bound of that file and of its refinement lies
//! below the stability limit, so the bound sets the step: a refinement that did not halve it
//! would run another step than the independent runs, and the margins would differ.

use std::process::Command;

mod common;
use common::tmp;

fn run(args: &[&str]) -> std::process::Output {
    let o = Command::new(env!("CARGO_BIN_EXE_slabsettle")).args(args).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    o
}

/// china-hsr limits: car body acceleration above the bogies ≤ 0.13 g, PD ≤ 0.6, wheel force
/// ≤ 250 kN (standards/china-hsr.toml).
fn margins(summary: &serde_json::Value) -> Vec<f64> {
    let g = 9.80665; // standard gravity, the pack's unit g
    let v = |k: &str| summary[k].as_f64().unwrap_or_else(|| panic!("{k} in summary.json"));
    vec![
        (0.13 * g - v("car_body_accel_bogie_max_m_s2")) / (0.13 * g),
        (0.6 - v("wheel_load_reduction_max")) / 0.6,
        (250.0 - v("wheel_force_max_kn")) / 250.0,
    ]
}

/// `--verify all` certifies every grid point, each against an independent `simulate` run of
/// the refined discretisation at its A* and A* + tol; the design value's certificate is the
/// one `--verify` (scope design) gives when the finished envelope is resumed.
#[test]
fn verify_certifies_every_grid_point_with_the_refined_model() {
    let d = tmp("grid");
    let out = d.join("env");
    let coarse = d.join("coarse.toml");
    std::fs::write(&coarse, "rail_modes_per_bay = 2\nmax_dt_s = 1e-4\n").unwrap();
    let envelope = |verify: &[&str], resume: bool| {
        let mut args = vec![
            "envelope",
            "--speeds",
            "300",
            "--wavelengths",
            "20",
            "--positions",
            "1,5",
            "--amp-max",
            "40",
            "--tol",
            "0.5",
            "--solver",
            coarse.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(verify);
        if resume {
            args.push("--resume");
        }
        let o = run(&args);
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("envelope.json")).unwrap()).unwrap();
        (String::from_utf8_lossy(&o.stdout).into_owned(), json)
    };
    let (stdout, json) = envelope(&["--verify", "all"], false);
    assert!(stdout.contains("verify: ") && stdout.contains("grid points"), "{stdout}");
    let points = json["points"].as_array().unwrap();
    // The model block states the discretisation; finite elements have no slab or base modes.
    let m = &json["model"];
    assert!(m["discretisation"].as_str().unwrap().starts_with("finite-element slabs and bases"), "{m}");
    assert!(m["slab_modes"].is_null() && m["base_modes"].is_null(), "{m}");
    let v = &json["verification"];
    assert_eq!(v["scope"], "all");
    let all = v["points"].as_array().unwrap();
    assert_eq!(all.len(), 2, "one certificate per grid point");
    let certs = v["design_values"].as_array().unwrap();
    assert_eq!(certs.len(), 1, "one speed × one wavelength: one design value");
    let c = &certs[0];
    // The design value is the minimum over the positions, and its certificate is among all.
    let min = points.iter().map(|p| p["allowable_amplitude_mm"].as_f64().unwrap()).fold(f64::INFINITY, f64::min);
    assert_eq!(c["allowable_amplitude_mm"].as_f64().unwrap(), min);
    assert!(all.contains(c), "{c} among {all:?}");

    // Independent re-simulation with the refinement of the coarse file written out by hand
    // (2 rail modes per bay and max_dt_s 1e-4 s over the defaults: finite elements with
    // consistent mass, 1 element per spring interval).
    let solver = d.join("refined.toml");
    std::fs::write(
        &solver,
        "discretisation = \"finite_element\"\nfe_mass = \"consistent\"\nfe_subdivisions = 2\nrail_modes_per_bay = 4\nmax_dt_s = 5e-5\n",
    )
    .unwrap();
    let judge = |pos: &str, a: f64, name: &str| -> (bool, f64) {
        let dir = d.join(name);
        run(&[
            "simulate",
            "--speed",
            "300",
            "--wavelength",
            "20",
            "--position",
            pos,
            "--amplitude",
            &format!("{a}"),
            "--solver",
            solver.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
        ]);
        let s: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
        // The halved bound sets the step (the stability limit allows a longer one).
        assert_eq!(s["dt_s"].as_f64().unwrap(), 5e-5, "{s}");
        let worst = margins(&s).into_iter().fold(f64::INFINITY, f64::min);
        (worst >= 0.0, worst)
    };
    let csv = std::fs::read_to_string(out.join("envelope.csv")).unwrap();
    for (k, p) in points.iter().enumerate() {
        let c = &all[k];
        let pos = p["position"].as_u64().unwrap().to_string();
        assert_eq!(c["position"].as_u64().unwrap().to_string(), pos, "certificates in the order of the points");
        assert_eq!(c["pass_amplitude_mm"], p["bracket_lo_mm"]);
        assert_eq!(c["fail_amplitude_mm"], p["bracket_hi_mm"]);
        let (pass_lo, margin_lo) = judge(&pos, c["pass_amplitude_mm"].as_f64().unwrap(), &format!("lo{pos}"));
        assert_eq!(c["refined_passes"].as_bool().unwrap(), pass_lo);
        if pass_lo {
            let m = c["refined_margin"].as_f64().unwrap();
            assert!((m - margin_lo).abs() < 1e-9, "refined margin {m} vs independent {margin_lo}");
        }
        let (pass_hi, _) = judge(&pos, c["fail_amplitude_mm"].as_f64().unwrap(), &format!("hi{pos}"));
        assert_eq!(c["refined_fails"].as_bool().unwrap(), !pass_hi);
        assert_eq!(c["agrees"].as_bool().unwrap(), pass_lo && !pass_hi);
        // Shown in every row of the CSV.
        let verdict = if pass_lo && !pass_hi { "agrees" } else { "DISAGREES" };
        let row = csv.lines().find(|l| l.starts_with(&format!("300.0,20.0,{pos},"))).unwrap();
        assert!(row.contains(&format!(",{verdict},")), "{row}");
    }
    let md = std::fs::read_to_string(out.join("envelope.md")).unwrap();
    let agree = all.iter().filter(|c| c["agrees"].as_bool().unwrap()).count();
    assert!(
        md.contains("## Certificate: the design values")
            && md.contains("## Certificate: every grid point")
            && md.contains(&format!("{agree} of 2 grid points agree"))
            && md.contains(&format!("| 300 | {agree}/2 |")),
        "{md}"
    );

    // The finished envelope resumed with `--verify` (scope design): the same design value
    // certificate, no certificate of the other point, and only the design row verified.
    let (stdout, json) = envelope(&["--verify"], true);
    assert!(stdout.contains("design values") && !stdout.contains("grid points"), "{stdout}");
    let v = &json["verification"];
    assert_eq!(v["scope"], "design");
    assert!(v.get("points").is_none(), "{v}");
    assert_eq!(v["design_values"].as_array().unwrap(), &vec![c.clone()]);
    let csv = std::fs::read_to_string(out.join("envelope.csv")).unwrap();
    assert_eq!(csv.lines().filter(|l| l.contains(",agrees,") || l.contains(",DISAGREES,")).count(), 1, "{csv}");
    assert!(!std::fs::read_to_string(out.join("envelope.md")).unwrap().contains("every grid point"));
}

#[test]
fn without_verify_there_is_no_certificate() {
    let d = tmp("plain");
    run(&[
        "envelope",
        "--speeds",
        "300",
        "--wavelengths",
        "20",
        "--positions",
        "1",
        "--amp-max",
        "10",
        "--tol",
        "2",
        "--solver",
        common::COARSE_SOLVER,
        "--out",
        d.to_str().unwrap(),
    ]);
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("envelope.json")).unwrap()).unwrap();
    assert!(json.get("verification").is_none());
    assert!(!std::fs::read_to_string(d.join("envelope.md")).unwrap().contains("Certificate"));
}
