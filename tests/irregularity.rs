//! Track irregularities and local defects (issue "Track irregularities, local defects and the
//! paper's studies"): spectrum samples, reproducibility, the dipped joint.

use std::sync::Arc;

use slabsettle::model::{RailProfile, Settlement, Spectrum};
use slabsettle::solver::{simulate, Model, Scenario};

/// Reference: docs/sources.md §6a (computed): σ = 2.570 mm for the German
/// low-interference vertical spectrum over 1–120 m. A 4 km random-phase sample (4 000 terms)
/// must match within 3 %. With fixed amplitudes the sample variance is Σa_k²/2 up to the
/// window's cross terms, so this checks the amplitude formula sqrt(2 S ΔΩ) (a factor-2 slip
/// would give 1.82 or 3.63 mm) and the discretisation of the band, not the phases.
#[test]
fn sample_standard_deviation_matches_the_spectrum() {
    let mut p = RailProfile::zeros(0.0, 4000.0, 0.25);
    p.add_random(Spectrum::GermanLow, (1.0, 120.0), 7, 4000, (-1.0, 0.0));
    let s = p.std_dev_m(0.0, 4000.0) * 1e3;
    println!("sample σ = {s:.4} mm (spectrum 2.570 mm)");
    assert!((s - 2.570).abs() < 0.03 * 2.570, "σ = {s} mm");
}

#[test]
fn same_seed_same_profile() {
    let make = |seed| {
        let mut p = RailProfile::zeros(0.0, 200.0, 0.05);
        p.add_random(Spectrum::ChinaBallastless, (2.0, 120.0), seed, 500, (10.0, 20.0));
        p
    };
    assert!(make(42) == make(42), "same seed must give the identical profile");
    assert!(make(42) != make(43));
    let p = make(42);
    assert!(p.z_m[..200].iter().all(|&z| z == 0.0), "faded in: zero before 10 m");
}

fn joint_peak(model: &Model, speed_kmh: f64, dt: Option<f64>) -> f64 {
    let mut prof = RailProfile::zeros(0.0, model.layout.rail_length_m, 0.01);
    prof.add_dipped_joint(60.0, 0.005, 0.5);
    let mut sc = Scenario::new(speed_kmh / 3.6, Settlement::None);
    sc.rail_profile = Some(Arc::new(prof));
    sc.dt_s = dt;
    simulate(model, &sc, &mut ()).unwrap().maxima.wheel_force_max_n
}

/// The dipped joint (2α = 5 ‰): the wheel-force peak converges with Δt and rises with speed
/// (Jenkins' P2 grows linearly with 2αV; docs/sources.md §7).
#[test]
fn dipped_joint_peak_converges_and_rises_with_speed() {
    let model = Model::default_model();
    let (_, limit) = model.stability(true);
    let dt = 0.8 * limit;
    let p1 = joint_peak(&model, 100.0, Some(dt));
    let p2 = joint_peak(&model, 100.0, Some(dt / 2.0));
    println!("100 km/h: {:.3} kN at dt, {:.3} kN at dt/2", p1 / 1e3, p2 / 1e3);
    assert!((p1 - p2).abs() / p2 < 0.01, "{p1} vs {p2}");
    let p200 = joint_peak(&model, 200.0, None);
    println!("200 km/h: {:.3} kN", p200 / 1e3);
    assert!(p200 > p2 + 5e3, "the peak must rise with speed: {p2} → {p200}");
    assert!(p2 > 1.2 * model.static_wheel_load_n(), "a 5 ‰ dip at 100 km/h loads the wheel well above static");
}
