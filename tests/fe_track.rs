//! The finite-element track (`solver.discretisation = "finite_element"`, the default) against
//! physical laws and closed forms: equilibrium of the static state, a uniform settlement as a
//! rigid shift, and the vehicle's statically determinate wheel loads; and its convergence at
//! short-wavelength joint rows against a refined discretisation.

use slabsettle::model::{CosineTrough, Settlement, TrackParams, VehicleParams};
use slabsettle::solver::config::Discretisation;
use slabsettle::solver::{simulate, Model, Observer, RunResult, Scenario, StepView};
use std::ops::ControlFlow;

/// The default model (finite-element slabs and bases, consistent mass, one element per spring
/// interval, 5e-5 s step, 4 rail modes per bay): the laws below hold for any resolution.
fn fe_model() -> Model {
    let m = Model::default_model();
    assert_eq!(m.solver.discretisation, Discretisation::FiniteElement);
    m
}

fn run(model: &Model, s: Settlement, observer: &mut impl Observer) -> RunResult {
    simulate(model, &Scenario::new(300.0 / 3.6, s), observer).unwrap()
}

/// Equilibrium of every slab and base section: the subgrade carries the fastener forces plus
/// the weight of the slabs and bases (each section is in equilibrium on its own, so the sums
/// must agree to the solver's residual), with and without a settlement trough.
#[test]
fn subgrade_carries_fasteners_and_concrete() {
    let model = fe_model();
    let l = &model.layout;
    let g = model.solver.gravity_m_s2;
    let t = &model.track;
    let concrete = g
        * (t.slab.density_kg_per_m3 * t.slab.half_width_m * t.slab.thickness_m * l.slab_length_m * l.n_slabs as f64
            + t.base.density_kg_per_m3 * t.base.half_width_m * t.base.thickness_m * l.base_length_m * l.n_bases as f64);
    for s in
        [Settlement::None, Settlement::Cosine(CosineTrough { start_m: 50.0, wavelength_m: 8.0, amplitude_m: 0.02 })]
    {
        let r = run(&model, s, &mut ());
        let st = r.static_track.unwrap();
        let fasteners: f64 = st.fastener_force_n.iter().sum();
        let subgrade: f64 = st.sg_force_n.iter().sum();
        let want = fasteners + concrete;
        println!("subgrade {subgrade:.3} N, fasteners + concrete {want:.3} N, residual {:.2e} N", st.residual_n);
        // Each of the ~400 subgrade springs may be off by the residual.
        assert!((subgrade - want).abs() < 400.0 * st.residual_n.max(1e-6), "{subgrade} vs {want}");
        // The rail weight is carried by the fasteners and the two rail-end supports, which
        // the simply supported rail pins at zero while the track under it settles by δ. A
        // semi-infinite beam on an elastic foundation k = k_p/a with its end held δ above the
        // foundation and no end moment needs R = k δ / (2β), β = (k / 4EI)^¼, at each end
        // (Hetényi). The estimate ignores the discrete supports and the give of the slab under
        // the end fasteners: within 25 %.
        let rail = g * t.rail.mass_per_length_kg_per_m * l.rail_length_m;
        let k = t.fastener.stiffness_n_per_m / t.fastener.spacing_m;
        let ei = t.rail.youngs_modulus_pa * t.rail.second_moment_m4;
        let beta = (k / (4.0 * ei)).powf(0.25);
        let mid = l.fastener_x_m.partition_point(|&x| x < 15.0); // level track, clear of the end zone
        let delta = st.rail_disp_m[mid] - g * t.rail.mass_per_length_kg_per_m / k;
        let ends = 2.0 * k * delta / (2.0 * beta);
        println!(
            "rail weight {rail:.1} N, fasteners {fasteners:.1} N, ends {:.1} N (estimate {ends:.1} N)",
            rail - fasteners
        );
        assert!(((rail - fasteners) - ends).abs() < 0.25 * ends, "end reactions {} N vs {ends} N", rail - fasteners);
    }
}

/// A uniform settlement of the whole track is a rigid shift: no force changes, every
/// displacement moves by the settlement (docs/sources.md case 4), away from the rail ends
/// that the simply supported rail pins at zero.
#[test]
fn uniform_settlement_is_a_rigid_shift() {
    let model = fe_model();
    let s = 0.005;
    let a = run(&model, Settlement::None, &mut ()).static_track.unwrap();
    let b = run(&model, Settlement::Uniform { depth_m: s }, &mut ()).static_track.unwrap();
    let l = &model.layout;
    let (lo, hi) = (l.base_start_m[2], l.base_start_m[l.n_bases - 2]);
    let mut n = 0;
    for i in 0..l.n_fasteners() {
        let x = l.fastener_x_m[i];
        if x > lo && x < hi {
            n += 1;
            assert!((b.rail_disp_m[i] - a.rail_disp_m[i] - s).abs() < 1e-8, "rail at {x}");
            assert!((b.slab_disp_m[i] - a.slab_disp_m[i] - s).abs() < 1e-8, "slab at {x}");
            assert!((b.fastener_force_n[i] - a.fastener_force_n[i]).abs() < 0.5, "fastener at {x}");
        }
    }
    assert!(n > 50);
}

/// The vehicle is statically determinate on its suspension: in the initial state every wheel
/// carries P0 = (M_c/4 + M_t/2 + M_w) g, and the first steps start from rest (no jump of the
/// wheel forces beyond what the discrete supports make).
#[test]
fn initial_wheel_loads_are_the_static_load() {
    struct First(Option<[f64; 4]>);
    impl Observer for First {
        fn on_step(&mut self, s: &StepView<'_>) -> ControlFlow<()> {
            self.0.get_or_insert(s.wheel_force_n);
            ControlFlow::Break(())
        }
    }
    let model = fe_model();
    let v = &model.vehicle;
    let g = model.solver.gravity_m_s2;
    let p0 = (v.car_body_mass_kg / 4.0 + v.bogie_mass_kg / 2.0 + v.wheelset_mass_kg) * g;
    assert!((model.static_wheel_load_n() - p0).abs() < 1e-9 * p0);
    let mut f = First(None);
    run(&model, Settlement::None, &mut f);
    for p in f.0.unwrap() {
        // One step (dt ≤ 5e-5 s, 4 mm at 300 km/h) moves the wheel over the discrete supports.
        assert!((p - p0).abs() < 0.01 * p0, "first-step wheel force {p} vs P0 {p0}");
    }
}

/// The default discretisation (consistent mass, one element per spring interval, 4 rail modes
/// per bay, 5e-5 s) against its refinement (every body at twice the resolution, half the step)
/// at two short-wavelength joint rows of `slabsettle study convergence` — 350 km/h, 5 mm
/// troughs at λ 8 m position 1 and λ 10 m position 8 — where the former lumped-mass candidate
/// (2 elements per interval, 3 rail modes per bay) erred in PD by 1.8 and 1.7 times the
/// tolerance against the finest step (docs/convergence.md). Every metric must meet the study's
/// acceptance against the refinement (on the default track, which both troughs fit).
#[test]
fn default_discretisation_converges_at_short_wavelength_joints() {
    use slabsettle::study::convergence::{self, Case};
    let model = Model::default_model();
    assert_eq!(model.solver.fe_mass, slabsettle::solver::config::FeMass::Consistent);
    let fine = Model::new(VehicleParams::default(), TrackParams::default(), model.solver.refined()).unwrap();
    let cases = [
        Case { speed_km_h: 350.0, wavelength_m: 8.0, position: 1, amplitude_mm: 5.0 },
        Case { speed_km_h: 350.0, wavelength_m: 10.0, position: 8, amplitude_mm: 5.0 },
    ];
    for c in cases {
        let d = convergence::metrics(&model, &c).unwrap();
        let r = convergence::metrics(&fine, &c).unwrap();
        let (ratio, worst) = convergence::worst_difference(&d, &r);
        println!("{c:?}: worst {} at {ratio:.3} of its tolerance", convergence::METRICS[worst].0);
        assert!(ratio <= 1.0, "{c:?}: {} differs by {ratio:.2} × its tolerance", convergence::METRICS[worst].0);
    }
}

/// The three rows of the committed convergence table (`reports/studies/convergence/study.csv`,
/// made by `slabsettle study convergence`) that are furthest from its acceptance, re-run with
/// the default discretisation and its refinement on the study's own track: every value the
/// table shows there (default, refined and the ±0.02 mm conditioning runs) must be what the
/// solver gives today, and so must the table's verdict (worst metric, pass, ill-conditioned).
///
/// These rows do **not** meet the acceptance (docs/convergence.md, "The five rows it fails"):
/// the test does not pretend they do. It makes sure that the table a reader sees where the
/// acceptance is decided is the solver's own — a change of the discretisation that moves them
/// must come with a regenerated table — and the rows are picked from the table, not named here,
/// so the test follows the table when it is regenerated.
#[test]
fn the_three_worst_rows_of_the_committed_convergence_table_are_reproduced() {
    use slabsettle::study::convergence::{self, Case, METRICS};
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/reports/studies/convergence/study.csv");
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 72, "the study has 72 rows");
    let num = |r: &Vec<&str>, name: &str| -> f64 { r[col(name)].parse().unwrap() };
    let mut order: Vec<usize> = (0..rows.len()).collect();
    order.sort_by(|&a, &b| {
        num(&rows[b], "worst_fraction_of_tolerance").total_cmp(&num(&rows[a], "worst_fraction_of_tolerance"))
    });
    let worst: Vec<&Vec<&str>> = order[..3].iter().map(|&i| &rows[i]).collect();
    let cases: Vec<Case> = worst
        .iter()
        .map(|r| Case {
            speed_km_h: num(r, "speed_km_h"),
            wavelength_m: num(r, "wavelength_m"),
            position: r[col("position")].parse().unwrap(),
            amplitude_mm: num(r, "amplitude_mm"),
        })
        .collect();
    // The study's track: lengthened to fit all 72 cases (the table was made on it).
    let model = convergence::fit(&Model::default_model(), &convergence::default_cases()).unwrap();
    let got = convergence::run(&model, &cases).unwrap();
    for (r, g) in worst.iter().zip(&got) {
        let c = g.case;
        let (ratio, w) = g.worst_ratio();
        println!(
            "{c:?}: worst {} at {ratio:.2} of its tolerance (table {}), ill-conditioned {}",
            METRICS[w].0,
            r[col("worst_fraction_of_tolerance")],
            g.ill_conditioned()
        );
        for (i, (name, unit, _)) in METRICS.iter().enumerate() {
            let (d, f) = g.values()[i];
            for (label, v) in [("default", d), ("refined", f)] {
                let t = num(r, &format!("{name}_{label}_{unit}"));
                // Same code, same inputs: the same number. The solver is deterministic; the
                // 1e-6 slack (far below any tolerance of the study) is for last-digit
                // differences of another processor's floating point (e.g. the FFT's code path),
                // which these ill-conditioned rows may amplify. A change of the discretisation
                // moves them by percent: regenerate the table with it.
                assert!((v - t).abs() <= 1e-6 * t.abs().max(1e-3), "{c:?} {name} {label}: {v} against the table's {t}");
            }
            let s = num(r, &format!("{name}_amplitude_sensitivity"));
            assert!((g.conditioning()[i] - s).abs() <= 1e-4 * s.abs().max(1e-2), "{c:?} {name} sensitivity");
        }
        assert_eq!(METRICS[w].0, r[col("worst_metric")], "{c:?}: worst metric");
        assert_eq!((ratio <= 1.0).to_string(), r[col("pass")], "{c:?}: verdict");
        assert_eq!(g.ill_conditioned().to_string(), r[col("ill_conditioned")], "{c:?}: ill-conditioned");
    }
}
