//! Benchmark of the reference run: 300 km/h, λ = 20 m, A = 20 mm, position 1, default model.
//! `cargo bench --bench simulate`. Three measurements: the whole run (both static solves and
//! the dynamic passage), the model setup with its stability limit (done once per envelope),
//! and one time step; then the same run and set-up with the finite-element candidate of
//! docs/convergence.md (`reports/studies/convergence-fe/solver.toml`: consistent mass, one
//! element per spring interval, 4 rail modes per bay, Δt 5e-5 s).

use criterion::{criterion_group, criterion_main, Criterion};
use slabsettle::model::{CosineTrough, Settlement};
use slabsettle::model::{TrackParams, VehicleParams};
use slabsettle::solver::config::Discretisation;
use slabsettle::solver::integrator::{SecondOrderSystem, Zhai, ZhaiParams};
use slabsettle::solver::{simulate, Config, Model, Scenario, SolverParams, System};

fn fe_model() -> Model {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/reports/studies/convergence-fe/solver.toml"))
            .expect("the finite-element candidate's solver file");
    let s: SolverParams = toml::from_str(&text).expect("a valid solver file");
    assert_eq!(s.discretisation, Discretisation::FiniteElement);
    Model::new(VehicleParams::default(), TrackParams::default(), s).unwrap()
}

fn reference(model: &Model) -> Scenario {
    let x0 = model.layout.trough_start_for_position(1).unwrap();
    Scenario::new(300.0 / 3.6, Settlement::Cosine(CosineTrough { start_m: x0, wavelength_m: 20.0, amplitude_m: 0.02 }))
}

fn bench(c: &mut Criterion) {
    let model = Model::default_model();
    let sc = reference(&model);
    let mut g = c.benchmark_group("reference");
    g.sample_size(10);
    g.bench_function("simulate_300kmh_20m_20mm", |b| b.iter(|| simulate(&model, &sc, &mut ()).unwrap()));
    g.bench_function("model_setup_and_stability_limit", |b| {
        b.iter(|| {
            let m = Model::default_model();
            m.stability(true)
        })
    });
    g.finish();
    let cfg = Config { flexible_track: true, vehicle: true, self_weight: true };
    let mut sys = System::new(&model, cfg, 300.0 / 3.6, 25.0, sc.settlement.clone());
    let n = sys.dofs();
    let mut z = Zhai::new(&mut sys, ZhaiParams::default(), 4.8e-5, 0.0, vec![0.0; n], vec![0.0; n]);
    c.bench_function("time_step", |b| b.iter(|| z.step(&mut sys)));
    let fe = fe_model();
    let mut g = c.benchmark_group("finite_element");
    g.sample_size(10);
    g.bench_function("simulate_300kmh_20m_20mm", |b| b.iter(|| simulate(&fe, &sc, &mut ()).unwrap()));
    g.bench_function("model_setup_and_stability_limit", |b| {
        b.iter(|| {
            let m = fe_model();
            m.stability(true)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
