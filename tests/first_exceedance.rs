//! The envelope's A* is the first exceedance, where the response is not monotone in the
//! amplitude (issue "The envelope is unsafe where the response is not monotone").
//!
//! Reference: direct simulation of the same cases, at amplitudes the search did not visit.

use rayon::prelude::*;
use slabsettle::criteria::{evaluate, Standard};
use slabsettle::model::{CosineTrough, Settlement};
use slabsettle::search::march::SearchStatus;
use slabsettle::search::{model_for_grid, run_envelope, EnvelopeConfig, PointResult};
use slabsettle::solver::{simulate, Model, Scenario};

fn passes(model: &Model, standard: &Standard, p: &PointResult, a_mm: f64) -> bool {
    let sc = Scenario::new(
        p.speed_km_h / 3.6,
        Settlement::Cosine(CosineTrough {
            start_m: p.trough_start_m,
            wavelength_m: p.wavelength_m,
            amplitude_m: a_mm / 1e3,
        }),
    );
    let r = simulate(model, &sc, &mut ()).unwrap();
    evaluate(standard, &r, p.speed_km_h, None).iter().all(|c| c.pass)
}

/// 250 km/h, λ 5 m, position 6: PD rises from 0.59 at 27.5 mm to 0.61 at 28.0 mm, falls to
/// 0.50 at 30 mm and stays below its limit up to about 36 mm (0.56), then fails again (0.64 at
/// 40 mm; `slabsettle simulate --speed 250 --wavelength 5 --position 6 --amplitude A`,
/// 2026-12-15). A failure window about 0.7 mm wide below a long passing stretch: the former
/// modal envelope's march stepped over its (then 0.4 mm) window and reported 36.13 mm. The
/// first exceedance must lie below the window, and the point's non-monotone shape is
/// confirmed by simulating 30 mm (passes) and 40 mm (fails) directly. (The case tested here
/// before, 350 km/h λ 7 m position 2, fails all the way to 60 mm with the finite-element
/// default: PD 0.63 there.)
#[test]
fn non_monotone_point_reports_the_first_exceedance() {
    // The model of the default envelope (extended by one base section for λ 30 m at
    // position 8), as the envelope runs it.
    let (model, _) = model_for_grid(&Model::default_model(), &EnvelopeConfig::default()).unwrap();
    let standard = Standard::builtin("china-hsr").unwrap().unwrap();
    let cfg =
        EnvelopeConfig { speeds_km_h: vec![250.0], wavelengths_m: vec![5.0], positions: vec![6], ..Default::default() };
    let p = run_envelope(&model, &standard, &cfg, Vec::new(), &|_| {}).unwrap().remove(0);
    eprintln!(
        "250/5/6: A* = {} mm, first failure {} mm, {} runs, probes {:?}",
        p.allowable_amplitude_mm, p.bracket_hi_mm, p.runs, p.probes
    );
    assert_eq!(p.status, SearchStatus::Converged);
    // The window lies at about 27.6–28.3 mm: the first failure found lies in it (below
    // 28.5 mm, where PD is 0.578 again), not at the 36 mm of a march that steps over the
    // window; it is within one tolerance above A* and fails.
    assert!(p.bracket_hi_mm < 28.5, "{p:?}");
    assert!(p.bracket_hi_mm - p.bracket_lo_mm <= cfg.tol_mm * (1.0 + 1e-12));
    assert!(!passes(&model, &standard, &p, p.bracket_hi_mm), "the first failure found fails when re-simulated");
    assert!(passes(&model, &standard, &p, p.allowable_amplitude_mm), "A* passes when re-simulated");
    // Nothing above the first failure found (plus one step) was simulated.
    assert!(p.probes.iter().all(|&(a, _)| a <= p.bracket_hi_mm + cfg.max_step_mm), "{:?}", p.probes);
    assert!(passes(&model, &standard, &p, 30.0), "30 mm passes: the point is not monotone, which is the case tested");
    assert!(!passes(&model, &standard, &p, 40.0), "40 mm fails (the second failure region)");
}

/// At the short-wavelength points where a sampled scan found failures below the bisected A*
/// (350/5/7, 300/10/4, 300/8/4, 200/5/6), and where the march once stepped over a failure
/// window narrower than its step (300/8/8: window 17.7–18.4 mm; 350/10/4: a failure at 6.2 mm
/// between passes at 5.2 and 7.8 mm; 350/10/1: a window at 6.5–7.8 mm that a 2.5 mm step with
/// the per-criterion bound stepped over — all measured with the modal discretisation, the
/// default until 2026-12-15; the points stay the hard ones to check, whatever the model), every
/// amplitude sampled below the new A* passes. The
/// samples lie between the march's own probes (odd multiples of 0.625 mm, off its 1.25 mm grid), so
/// they are independent of the search.
#[test]
fn no_sample_below_the_allowable_amplitude_fails() {
    let model = Model::default_model();
    let standard = Standard::builtin("china-hsr").unwrap().unwrap();
    // The cases in parallel (each is sequential; the result does not depend on the order).
    let cases = [
        (350.0, 5.0, 7),
        (300.0, 10.0, 4),
        (300.0, 8.0, 4),
        (200.0, 5.0, 6),
        (300.0, 8.0, 8),
        (350.0, 10.0, 4),
        (350.0, 10.0, 1),
    ];
    cases.par_iter().for_each(|&(v, l, pos)| {
        let cfg =
            EnvelopeConfig { speeds_km_h: vec![v], wavelengths_m: vec![l], positions: vec![pos], ..Default::default() };
        let p = run_envelope(&model, &standard, &cfg, Vec::new(), &|_| {}).unwrap().remove(0);
        eprintln!("{v}/{l}/{pos}: A* = {} mm ({:?}), {} runs", p.allowable_amplitude_mm, p.status, p.runs);
        let mut a = 0.625;
        while a < p.allowable_amplitude_mm {
            assert!(
                passes(&model, &standard, &p, a),
                "{v}/{l}/{pos}: {a} mm fails below A* = {}",
                p.allowable_amplitude_mm
            );
            a += 1.25;
        }
    });
}

/// 250 km/h, λ 10 m, position 6: the PD is jagged close to its limit 0.6: 0.5800 at 14.00 mm,
/// 0.6019 at 14.10, 0.5964 at 14.14, 0.5910 at 14.16, 0.6016 at 14.20, 0.5995 at 14.24 and
/// 0.5895 at 14.50 mm (`slabsettle simulate --speed 250 --wavelength 10 --position 6
/// --amplitude A`, 2026-12-15; the refined discretisation gives 0.6011 at 14.10 mm). Two
/// failure windows about 0.04 mm wide, which the march steps over (passes at 13.33 and
/// 14.50 mm) to report 15.72 mm; the near-limit scan of that interval (14.50 mm is within 3 %
/// of the limit) must find them. Reference: the direct simulation at 14.10 mm, which fails.
#[test]
fn the_near_limit_scan_finds_a_window_the_march_steps_over() {
    let (model, _) = model_for_grid(&Model::default_model(), &EnvelopeConfig::default()).unwrap();
    let standard = Standard::builtin("china-hsr").unwrap().unwrap();
    let cfg = EnvelopeConfig {
        speeds_km_h: vec![250.0],
        wavelengths_m: vec![10.0],
        positions: vec![6],
        ..Default::default()
    };
    let p = run_envelope(&model, &standard, &cfg, Vec::new(), &|_| {}).unwrap().remove(0);
    eprintln!(
        "250/10/6: A* = {} mm, window {:?}, {} runs ({} scan)",
        p.allowable_amplitude_mm, p.scan_window_mm, p.runs, p.scan_runs
    );
    assert!(!passes(&model, &standard, &p, 14.10), "the reference failure at 14.10 mm");
    assert!(p.allowable_amplitude_mm < 14.10, "A* must lie below the failure at 14.10 mm: {p:?}");
    let w = p.scan_window_mm.expect("the scan found the window");
    assert!((14.0..=14.25).contains(&w) && p.bracket_hi_mm == w, "{p:?}");
    assert_eq!(p.monotone, Some(false));
    assert!(passes(&model, &standard, &p, p.allowable_amplitude_mm), "A* passes when re-simulated");
    // Without the scan the march reports a value above the window: the hazard is real. The
    // scan runs after the march and appends its probes, so the march's own probes are the
    // first ones (a search with `scan_step_mm = 0` makes exactly these: runs are
    // deterministic). What the march alone reports is its largest pass, at least the last
    // pass before its first failing probe (the steps by the tolerance after that failure can
    // only add passes above it): that one must lie above the window.
    let march = &p.probes[..p.probes.len() - p.scan_runs as usize];
    let first_fail = march.iter().position(|&(_, pass)| !pass).unwrap_or(march.len());
    let march_lo = march[..first_fail].iter().map(|&(a, _)| a).fold(f64::NEG_INFINITY, f64::max);
    assert!(march_lo > 14.5, "the march alone passes above the window: {march:?}");
    assert!(march[..first_fail].iter().any(|&(a, _)| (14.4..14.6).contains(&a)), "{march:?}");
}
