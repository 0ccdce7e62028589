//! The envelope's answers re-checked by direct simulation: at A* every criterion passes, at the
//! first failure (within the tolerance above A*) the governing one fails.

use slabsettle::criteria::{evaluate, Standard};
use slabsettle::model::{CosineTrough, Settlement};
use slabsettle::search::march::SearchStatus;
use slabsettle::search::{model_for_grid, run_envelope, EnvelopeConfig};
use slabsettle::solver::{simulate, Model, Scenario};

#[test]
fn allowable_amplitude_passes_and_one_tolerance_more_fails() {
    let standard = Standard::builtin("china-hsr").unwrap().unwrap();
    // 350 km/h at λ 8 m (governed by the wheel unloading) and 20 m (by the car body
    // acceleration), at a slab joint (position 1) and mid-section (6).
    let cfg = EnvelopeConfig {
        speeds_km_h: vec![350.0],
        wavelengths_m: vec![8.0, 20.0],
        positions: vec![1, 6],
        amp_min_mm: 0.0,
        amp_max_mm: 40.0,
        tol_mm: 0.5,
        // The near-limit scan at a 0.25 mm step (a tenth of the default's runs here, CI time):
        // A* must pass and the first failure fail also where the scan moved them.
        scan_step_mm: 0.25,
        check_monotone: 0,
        rail_profiles: vec![],
        ..EnvelopeConfig::default()
    };
    let (model, added) = model_for_grid(&Model::default_model(), &cfg).unwrap();
    assert_eq!(added, 0);
    let points = run_envelope(&model, &standard, &cfg, Vec::new(), &|_| {}).unwrap();
    assert_eq!(points.len(), 4);
    let mut converged = 0;
    for p in &points {
        let x0 = model.layout.trough_start_for_position(p.position).unwrap();
        let judge = |a_mm: f64| {
            let sc = Scenario::new(
                p.speed_km_h / 3.6,
                Settlement::Cosine(CosineTrough { start_m: x0, wavelength_m: p.wavelength_m, amplitude_m: a_mm / 1e3 }),
            );
            let r = simulate(&model, &sc, &mut ()).unwrap();
            evaluate(&standard, &r, p.speed_km_h, None)
        };
        if p.status != SearchStatus::Converged {
            continue;
        }
        converged += 1;
        assert!(p.bracket_hi_mm - p.bracket_lo_mm <= cfg.tol_mm);
        let at = judge(p.allowable_amplitude_mm);
        assert!(at.iter().all(|c| c.pass), "{p:?}: at A* {at:?}");
        // The first failure found lies within tol above A*, and the governing criterion fails there.
        let above = judge(p.bracket_hi_mm);
        let gov = above.iter().find(|c| c.id == p.governing).expect("governing criterion");
        assert!(!gov.pass, "{p:?}: at the first failure the governing criterion passes: {gov:?}");
        // The metrics recorded at A* are those of the run at A*.
        let m = p.at_allowable.unwrap();
        let acc = at.iter().find(|c| c.metric == "car_body_accel_bogie").unwrap().value.unwrap() * 9.80665;
        assert!((m.car_body_accel_bogie_m_s2 - acc).abs() < 1e-12);
    }
    assert!(converged >= 3, "most points should converge inside 0–40 mm: {points:#?}");
}

/// The envelope machinery against a closed form: with a chord-only standard (Japanese
/// 12.5 mm per 20 m chord) A* must bracket the amplitude whose mid-chord offset reaches the
/// limit — A for λ ≤ c, (A/2)(1 − cos πc/λ) for λ > c — and pass/fail must be monotone.
#[test]
fn chord_only_envelope_matches_the_closed_form() {
    let standard = Standard::builtin("japan-slab").unwrap().unwrap();
    let cfg = EnvelopeConfig {
        speeds_km_h: vec![300.0],
        wavelengths_m: vec![8.0, 20.0, 30.0],
        positions: vec![1],
        amp_min_mm: 0.0,
        amp_max_mm: 40.0,
        tol_mm: 0.1,
        check_monotone: 5,
        rail_profiles: vec![],
        ..EnvelopeConfig::default()
    };
    let points = run_envelope(&Model::default_model(), &standard, &cfg, Vec::new(), &|_| {}).unwrap();
    for p in &points {
        let c: f64 = 20.0;
        let factor =
            if p.wavelength_m <= c { 1.0 } else { 0.5 * (1.0 - (std::f64::consts::PI * c / p.wavelength_m).cos()) };
        let want = 12.5 / factor;
        assert_eq!(p.status, SearchStatus::Converged);
        assert!(
            p.bracket_lo_mm <= want + 1e-6 && want <= p.bracket_hi_mm + 1e-6,
            "λ {}: [{}, {}] vs {want}",
            p.wavelength_m,
            p.bracket_lo_mm,
            p.bracket_hi_mm
        );
        assert_eq!(p.governing, "chord-20m");
        assert_eq!(p.monotone, Some(true));
        assert_eq!(p.monotone_samples.len(), 5);
    }
}

/// The default grid's longest trough at the far end of the settlement section (λ 30 m,
/// position 8) with its 12 m run-out does not fit the default 8-section model: the model is
/// lengthened by whole base sections at its end, the settlement section and the trough stay
/// where they were, and the run that the default model refuses (naming the settlement) runs.
#[test]
fn the_model_is_lengthened_for_a_trough_that_does_not_fit() {
    let base = Model::default_model();
    let cfg = EnvelopeConfig { wavelengths_m: vec![30.0], positions: vec![8], ..EnvelopeConfig::default() };
    let (model, added) = model_for_grid(&base, &cfg).unwrap();
    assert!(added >= 1, "λ 30 m at position 8 needs more rail than {} m", base.layout.rail_length_m);
    let l = (&base.layout, &model.layout);
    let pitch = l.0.base_start_m[1] - l.0.base_start_m[0]; // a base section and its joint
    assert!((l.1.rail_length_m - l.0.rail_length_m - added as f64 * pitch).abs() < 1e-9);
    assert_eq!(l.1.n_bases, l.0.n_bases + added);
    let x0 = l.0.trough_start_for_position(8).unwrap();
    assert_eq!(l.1.trough_start_for_position(8).unwrap(), x0, "the trough moved");
    let sc = Scenario::new(
        350.0 / 3.6,
        Settlement::Cosine(CosineTrough { start_m: x0, wavelength_m: 30.0, amplitude_m: 0.01 }),
    );
    let e = slabsettle::solver::run::car_path(&base, &sc).unwrap_err().to_string();
    assert!(e.contains("settlement") && e.contains("beyond the modelled rail"), "{e}");
    let r = simulate(&model, &sc, &mut ()).unwrap();
    assert!(r.maxima.wheel_force_max_n > model.static_wheel_load_n());
}
