//! Convergence of the reference case in time step and resolution (acceptance 8):
//! 300 km/h, λ = 20 m, A = 20 mm, position 1. Halving Δt, and the refined discretisation
//! (twice the resolution of every body, half the step), must each change the max wheel force,
//! PD and the car body accelerations by less than 1 %. The short-wavelength rows where the
//! envelope is decided are `slabsettle study convergence` and `tests/fe_track.rs`.

use slabsettle::model::{CosineTrough, Settlement, TrackParams, VehicleParams};
use slabsettle::solver::{simulate, Maxima, Model, RunResult, Scenario, SolverParams};

fn case(model: &Model, dt: Option<f64>) -> RunResult {
    let x0 = model.layout.trough_start_for_position(1).unwrap();
    let mut sc = Scenario::new(
        300.0 / 3.6,
        Settlement::Cosine(CosineTrough { start_m: x0, wavelength_m: 20.0, amplitude_m: 0.02 }),
    );
    sc.dt_s = dt;
    simulate(model, &sc, &mut ()).unwrap()
}

fn compare(label: &str, a: &Maxima, b: &Maxima, p0: f64) {
    let pairs = [
        ("max wheel force", a.wheel_force_max_n, b.wheel_force_max_n),
        ("PD", a.wheel_load_reduction(p0), b.wheel_load_reduction(p0)),
        ("car body accel centre", a.car_accel_centre_m_s2, b.car_accel_centre_m_s2),
        ("car body accel above bogies", a.car_accel_bogie_m_s2, b.car_accel_bogie_m_s2),
    ];
    for (name, x, y) in pairs {
        let rel = (x - y).abs() / y.abs();
        println!("{label}: {name} {x:.6} vs {y:.6} ({:.4} %)", 100.0 * rel);
        assert!(rel < 0.01, "{label}: {name} changes by {:.3} %", 100.0 * rel);
    }
}

#[test]
fn reference_case_converges_in_time_step_and_resolution() {
    let base = Model::default_model();
    let r0 = case(&base, None);
    let p0 = base.static_wheel_load_n();
    let r_dt = case(&base, Some(r0.dt_s / 2.0));
    compare("dt/2", &r_dt.maxima, &r0.maxima, p0);
    let fine = Model::new(VehicleParams::default(), TrackParams::default(), SolverParams::default().refined()).unwrap();
    assert!(fine.solver.rail_modes_per_bay > base.solver.rail_modes_per_bay);
    let r_fine = case(&fine, None);
    compare("refined", &r_fine.maxima, &r0.maxima, p0);
}

/// Freezing the base sections the train has not reached yet (solver.freeze_ahead_m = 15 m)
/// changes no maximum by more than 1e-4 relative against computing every body every step:
/// a hundredth of the tightest tolerance of the convergence study (1 %), so the freeze is
/// negligible beside the discretisation error. Measured 2026-12-15 with the finite-element
/// default: CA pressure 1.9e-5 (3.6 Pa of 0.19 MPa); the modal expansion met the former 1e-5.
#[test]
fn freezing_sections_ahead_of_the_train_is_exact_enough() {
    let base = Model::default_model();
    let all = Model::new(
        VehicleParams::default(),
        TrackParams::default(),
        SolverParams { freeze_ahead_m: f64::INFINITY, ..SolverParams::default() },
    )
    .unwrap();
    let (a, b) = (case(&base, None).maxima, case(&all, None).maxima);
    let pairs = [
        (a.car_accel_centre_m_s2, b.car_accel_centre_m_s2),
        (a.car_accel_bogie_m_s2, b.car_accel_bogie_m_s2),
        (a.wheel_force_max_n, b.wheel_force_max_n),
        (a.wheel_force_min_n, b.wheel_force_min_n),
        (a.fastener_compression_max_n, b.fastener_compression_max_n),
        (a.fastener_tension_max_n, b.fastener_tension_max_n),
        (a.ca_pressure_max_pa, b.ca_pressure_max_pa),
        (a.base_gap_max_m, b.base_gap_max_m),
    ];
    for (i, (x, y)) in pairs.into_iter().enumerate() {
        println!("metric {i}: {x} frozen vs {y} all ({:.2e} relative)", (x - y).abs() / y.abs());
        assert!((x - y).abs() <= 1e-4 * y.abs(), "metric {i}: {x} frozen vs {y} all");
        assert!(x != 0.0);
    }
}
