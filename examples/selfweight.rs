use slabsettle::model::*;
use slabsettle::solver::statics::solve_static;
use slabsettle::solver::*;
fn run(label: &str, v: VehicleParams, t: TrackParams, s: SolverParams) {
    let model = Model::new(v, t, s).unwrap();
    let cfg = Config {
        flexible_track: true,
        vehicle: false,
        self_weight: true,
    };
    let mut sys = System::new(&model, cfg, 1.0, 25.0, Settlement::None);
    let n = sys.dofs.n;
    let sol = solve_static(&mut sys, 0.0, vec![0.0; n]).unwrap();
    let l = &model.layout;
    let (lo, hi) = (l.base_start_m[1], l.base_start_m[l.n_bases - 1]);
    let mut mn = f64::MAX;
    let mut mx = f64::MIN;
    for i in 0..l.n_fasteners() {
        let x = l.fastener_x_m[i];
        if x > lo && x < hi {
            mn = mn.min(sys.f_f[i]);
            mx = mx.max(sys.f_f[i]);
        }
    }
    let zs: Vec<f64> = (48..56).map(|i| sys.zs_f[i] * 1e6).collect();
    println!(
        "{label:30} min {mn:.3} max {mx:.3}  its {} slab6 zs um {:?}",
        sol.iterations,
        zs.iter().map(|z| format!("{z:.4}")).collect::<Vec<_>>()
    );
}
fn main() {
    let d = || {
        (
            VehicleParams::default(),
            TrackParams::default(),
            SolverParams::default(),
        )
    };
    let (v, t, s) = d();
    run("default", v, t, s);
    let (v, t, mut s) = d();
    s.base_modes = 28;
    run("base 28", v, t, s);
    let (v, t, mut s) = d();
    s.slab_modes = 20;
    run("slab 20", v, t, s);
    let (v, t, mut s) = d();
    s.rail_modes_per_bay = 4;
    run("rail 4/bay", v, t, s);
    let (v, mut t, s) = d();
    t.base.youngs_modulus_pa *= 1e3;
    run("base stiff", v, t, s);
    let (v, mut t, s) = d();
    t.slab.youngs_modulus_pa *= 1e3;
    run("slab stiff", v, t, s);
    let (v, mut t, s) = d();
    t.subgrade.springs_per_section = 480;
    run("sg 480", v, t, s);
}
