//! The envelope as a distribution over rail irregularity samples (`--seeds K`): each sample's
//! A* is a first exceedance of that sample on its own (re-simulated here sample by sample,
//! without the search's shared runs), the worst is exactly the joint search made without any
//! sharing (today's worst-sample envelope), the statistics are ordered, and the outputs are the
//! same whatever the thread count.

mod common;

use std::process::Command;
use std::sync::Arc;

use common::tmp;
use slabsettle::criteria::Standard;
use slabsettle::model::irregularity::Spectrum;
use slabsettle::model::RailProfile;
use slabsettle::search::march::{first_exceedance, near_limit_scan, worst_margin, Probe, SearchStatus};
use slabsettle::search::samples::DesignStatistic;
use slabsettle::search::{model_for_grid, run_envelope, trial, trough_at_position, EnvelopeConfig};
use slabsettle::solver::Model;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slabsettle"))
}

/// Two samples of the German low-interference spectrum: a short-wave trough at 300 km/h
/// (λ 8 m, positions 1 and 6, where the wheel unloading governs), on the default model with
/// the coarse solver.
fn setup() -> (Model, Standard, EnvelopeConfig) {
    let standard = Standard::builtin("china-hsr").unwrap().unwrap();
    let mut cfg = EnvelopeConfig {
        speeds_km_h: vec![300.0],
        wavelengths_m: vec![8.0],
        positions: vec![1, 6],
        amp_max_mm: 30.0,
        // The near-limit scan at the tolerance's step: its code path (the joint search's and
        // each sample's own) is exercised at a fifth of the default's runs (CI time).
        scan_step_mm: 0.25,
        ..EnvelopeConfig::default()
    };
    // The coarse solver (CI time): the statistics and first exceedances checked here are
    // properties of the search, whatever the discretisation.
    let (model, _) = model_for_grid(&common::coarse_model(), &cfg).unwrap();
    let front = model.solver.car_start_m + model.vehicle.wheel_offsets_m()[0];
    cfg.rail_profiles = (1..=2)
        .map(|seed| {
            let mut r = RailProfile::zeros(0.0, model.layout.rail_length_m, 0.01);
            r.add_random(Spectrum::GermanLow, (1.0, 120.0), seed, 2000, (front, front + 10.0));
            Arc::new(r)
        })
        .collect();
    (model, standard, cfg)
}

#[test]
fn per_sample_values_are_first_exceedances_and_the_worst_is_the_joint_search() {
    let (model, standard, cfg) = setup();
    let points = run_envelope(&model, &standard, &cfg, Vec::new(), &|_| {}).unwrap();
    for p in &points {
        let s = p.samples.as_ref().expect("two samples give statistics");
        assert_eq!(s.count, 2);
        // The worst is the joint search made from scratch with plain trials (no shared runs,
        // every sample run at every amplitude): the worst-sample envelope before statistics.
        // Then the near-limit scan of its passes, as the envelope does.
        let passes = std::cell::RefCell::new(Vec::new());
        let plain = |a: f64| {
            let t = trial(
                &model,
                &standard,
                p.speed_km_h,
                trough_at_position(&model, p.wavelength_m, p.position, a)?,
                a,
                &cfg.rail_profiles,
            )?;
            if t.pass {
                passes.borrow_mut().push((a, worst_margin(&t.margins), ()));
            }
            Ok::<_, slabsettle::error::SimError>(Probe { pass: t.pass, margins: t.margins.clone(), payload: () })
        };
        let mut joint = first_exceedance(&cfg.march(), None, plain).unwrap();
        let seen = passes.borrow().clone();
        near_limit_scan(cfg.scan_step_mm, cfg.scan_margin, &seen, &mut joint, plain).unwrap();
        assert_eq!((p.status, p.allowable_amplitude_mm, p.bracket_hi_mm), (joint.status, joint.lo, joint.hi));
        assert_eq!(p.probes, joint.probes, "the joint search's probes");
        // Each sample alone, re-simulated: passes at its A*, fails at its first failure.
        for (k, c) in s.per_sample.iter().enumerate() {
            assert_eq!(c.sample, k);
            assert_eq!(c.status, SearchStatus::Converged, "{p:?}");
            let alone = |a: f64| {
                trial(
                    &model,
                    &standard,
                    p.speed_km_h,
                    trough_at_position(&model, p.wavelength_m, p.position, a).unwrap(),
                    a,
                    &cfg.rail_profiles[k..=k],
                )
                .unwrap()
            };
            assert!(alone(c.allowable_amplitude_mm).pass, "sample {k} at its A* {}", c.allowable_amplitude_mm);
            let f = alone(c.bracket_hi_mm);
            assert!(!f.pass, "sample {k} at its first failure {}", c.bracket_hi_mm);
            assert_eq!(f.failed.as_deref(), Some(c.governing.as_str()));
            assert!(c.bracket_hi_mm - c.allowable_amplitude_mm <= cfg.tol_mm + 1e-9);
            // Every amplitude up to the joint A* passed on every sample.
            assert!(c.allowable_amplitude_mm >= p.allowable_amplitude_mm);
        }
        // K = 2: the median is the mean of the two (Hyndman & Fan 7 at rank 0.5), the
        // 0.05-quantile 5 % of the way from the smaller to the larger.
        let (a0, a1) = (s.per_sample[0].allowable_amplitude_mm, s.per_sample[1].allowable_amplitude_mm);
        let (lo, hi) = (a0.min(a1), a0.max(a1));
        assert!((s.median.allowable_amplitude_mm - 0.5 * (a0 + a1)).abs() < 1e-12);
        assert!((s.quantile_value.allowable_amplitude_mm - (lo + 0.05 * (hi - lo))).abs() < 1e-12);
        assert!(p.allowable_amplitude_mm <= s.quantile_value.allowable_amplitude_mm);
        assert!(s.quantile_value.allowable_amplitude_mm <= s.median.allowable_amplitude_mm);
    }
    // The design views: worst is the points themselves; median replaces A* by the median.
    let view = slabsettle::search::samples::statistic_view(DesignStatistic::Median, &points);
    for (v, p) in view.iter().zip(&points) {
        assert_eq!(v.allowable_amplitude_mm, p.samples.as_ref().unwrap().median.allowable_amplitude_mm);
    }
    assert_eq!(slabsettle::search::samples::statistic_view(DesignStatistic::Worst, &points), points);

    // With --check-monotone, every monotonicity amplitude below a sample's own A* passes on
    // that sample alone (re-simulated here).
    let cfg = EnvelopeConfig { check_monotone: 6, ..cfg };
    let points = run_envelope(&model, &standard, &cfg, Vec::new(), &|_| {}).unwrap();
    let mut checked = 0;
    for p in &points {
        for (k, c) in p.samples.as_ref().unwrap().per_sample.iter().enumerate() {
            for &(a, _) in p.monotone_samples.iter().filter(|m| m.0 < c.allowable_amplitude_mm) {
                let t = trial(
                    &model,
                    &standard,
                    p.speed_km_h,
                    trough_at_position(&model, p.wavelength_m, p.position, a).unwrap(),
                    a,
                    &cfg.rail_profiles[k..=k],
                )
                .unwrap();
                assert!(t.pass, "sample {k} fails at {a} mm below its A* {}", c.allowable_amplitude_mm);
                checked += 1;
            }
        }
    }
    assert!(checked > 0, "no monotonicity amplitude below any A*: the check checked nothing");
}

/// The CLI: the distribution in every output, bit-identical on 1 and 2 threads; `--design
/// median` puts the median in the design table; the flags that need samples are refused
/// without them (exit 2, nothing written).
#[test]
fn cli_statistics_design_choice_and_refusals() {
    let args = |out: &std::path::Path, j: &str, extra: &[&str]| {
        let mut c = bin();
        c.args([
            "envelope",
            "--speeds",
            "300",
            "--wavelengths",
            "20",
            "--positions",
            "1,6",
            "--amp-max",
            "30",
            "--irregularity",
            "german-low",
            "--seeds",
            "2",
            // The scan at the tolerance's step (CI time; see `setup`).
            "--scan-step",
            "0.25",
            "--solver",
            common::COARSE_SOLVER,
            "-q",
            "-j",
            j,
            "--out",
        ])
        .arg(out)
        .args(extra);
        c
    };
    let (d1, d2, dm) = (tmp("samples-j1"), tmp("samples-j2"), tmp("samples-median"));
    for (d, j, extra) in [(&d1, "1", &[][..]), (&d2, "2", &[][..]), (&dm, "2", &["--design", "median", "--report"][..])]
    {
        let o = args(d, j, extra).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let read = |d: &std::path::Path, f: &str| std::fs::read_to_string(d.join(f)).unwrap();
    assert_eq!(read(&d1, "envelope.csv"), read(&d2, "envelope.csv"), "thread count changed envelope.csv");
    let csv = read(&d1, "envelope.csv");
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for col in ["samples", "a_star_median_mm", "a_star_quantile_mm", "quantile", "a_star_per_sample_mm"] {
        assert!(header.contains(&col), "envelope.csv lacks {col}: {header:?}");
    }
    let json: serde_json::Value = serde_json::from_str(&read(&d1, "envelope.json")).unwrap();
    let s = &json["points"][0]["samples"];
    assert_eq!(s["count"], 2);
    assert!(read(&d1, "envelope.md").contains("## The design values over 2 rail irregularity samples"));
    // The worst design table is the joint A*; the median one the median.
    // (Two points on two threads: the design value is the smaller A* of the two positions.)
    let stat = |d: &str| -> Vec<f64> {
        (0..2)
            .map(|i| {
                let p = &json["points"][i];
                if d == "worst" {
                    p["bracket_lo_mm"].as_f64().unwrap()
                } else {
                    p["samples"]["median"]["allowable_amplitude_mm"].as_f64().unwrap()
                }
            })
            .collect()
    };
    let min = |v: Vec<f64>| v.into_iter().fold(f64::INFINITY, f64::min);
    let cell = |d: &std::path::Path| -> f64 {
        let t = read(d, "design_table.csv");
        t.lines().nth(1).unwrap().split(',').nth(1).unwrap().parse().unwrap()
    };
    assert_eq!(cell(&d1), min(stat("worst")));
    assert_eq!(cell(&dm), min(stat("median")));

    assert!(read(&dm, "envelope.md").contains("The design table uses the **median**"));
    let json_m: serde_json::Value = serde_json::from_str(&read(&dm, "envelope.json")).unwrap();
    assert_eq!(json_m["grid"]["design"], "median");
    // The band chart is in the report.
    assert!(dm.join("report.pdf").exists());
    assert!(read(&dm, "report.svg").contains("rail samples: worst to median"), "band chart missing");

    // Refusals, before any work: exit 2, the flag named, nothing written.
    let smooth = |extra: &[&str]| {
        let out = tmp("samples-refused");
        let o = bin()
            .args(["envelope", "--speeds", "300", "--wavelengths", "20", "--positions", "1", "-q", "--out"])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap();
        (o, out)
    };
    for (extra, flag) in [
        (&["--design", "median"][..], "--design"),
        (&["--design", "quantile", "--irregularity", "german-low"][..], "--design"),
        (&["--quantile", "0.1"][..], "--quantile"),
        (&["--quantile", "1.5", "--irregularity", "german-low", "--seeds", "2"][..], "--quantile"),
        (&["--verify", "--design", "median", "--irregularity", "german-low", "--seeds", "2"][..], "--verify"),
        (&["--amp-min", "1", "--irregularity", "german-low", "--seeds", "2"][..], "--amp-min"),
    ] {
        let (o, out) = smooth(extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(flag), "{extra:?}: {err}");
        assert!(std::fs::read_dir(&out).unwrap().next().is_none(), "{extra:?} wrote into {}", out.display());
    }
}
