//! Benchmark of the reference run: 300 km/h, λ = 20 m, A = 20 mm, position 1, default model.
//! `cargo bench --bench simulate`. The whole run (both static solves and the dynamic
//! passage) and the model set-up with its stability limit (done once per envelope), with the
//! default finite-element discretisation; then the same run, set-up and one time step with the
//! paper's modal discretisation as it was the default until 2026-12-15
//! (`reports/studies/convergence-modal/solver.toml`: 8 slab and 14 base modes, 2 rail modes per
//! fastener bay).

use criterion::{criterion_group, criterion_main, Criterion};
use slabsettle::model::{CosineTrough, Settlement};
use slabsettle::model::{TrackParams, VehicleParams};
use slabsettle::solver::config::Discretisation;
use slabsettle::solver::integrator::{SecondOrderSystem, Zhai, ZhaiParams};
use slabsettle::solver::{simulate, Config, Model, Scenario, SolverParams, System};

fn modal_model() -> Model {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/reports/studies/convergence-modal/solver.toml"))
            .expect("the modal discretisation's solver file");
    let s: SolverParams = toml::from_str(&text).expect("a valid solver file");
    assert_eq!(s.discretisation, Discretisation::Modal);
    Model::new(VehicleParams::default(), TrackParams::default(), s).unwrap()
}

fn reference(model: &Model) -> Scenario {
    let x0 = model.layout.trough_start_for_position(1).unwrap();
    Scenario::new(300.0 / 3.6, Settlement::Cosine(CosineTrough { start_m: x0, wavelength_m: 20.0, amplitude_m: 0.02 }))
}

fn bench(c: &mut Criterion) {
    let model = Model::default_model();
    assert_eq!(model.solver.discretisation, Discretisation::FiniteElement);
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
    let modal = modal_model();
    let mut g = c.benchmark_group("modal");
    g.sample_size(10);
    g.bench_function("simulate_300kmh_20m_20mm", |b| b.iter(|| simulate(&modal, &sc, &mut ()).unwrap()));
    g.bench_function("model_setup_and_stability_limit", |b| {
        b.iter(|| {
            let m = modal_model();
            m.stability(true)
        })
    });
    g.finish();
    let cfg = Config { flexible_track: true, vehicle: true, self_weight: true };
    let mut sys = System::new(&modal, cfg, 300.0 / 3.6, 25.0, sc.settlement.clone());
    let n = sys.dofs();
    let mut z = Zhai::new(&mut sys, ZhaiParams::default(), 4.8e-5, 0.0, vec![0.0; n], vec![0.0; n]);
    c.bench_function("modal_time_step", |b| b.iter(|| z.step(&mut sys)));
}

criterion_group!(benches, bench);
criterion_main!(benches);
