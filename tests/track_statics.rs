//! Static equilibrium of the whole track under self-weight and settlement (acceptance 5–7).

use std::ops::ControlFlow;

use slabsettle::model::{CosineTrough, Settlement};
use slabsettle::solver::statics::solve_static;
use slabsettle::solver::{simulate, Config, Model, Observer, Scenario, StepView, System};

fn static_state<'m>(model: &'m Model, vehicle: bool, self_weight: bool, settlement: Settlement) -> (System<'m>, f64) {
    let cfg = Config { flexible_track: true, vehicle, self_weight };
    let mut sys = System::new(model, cfg, 1.0, model.solver.car_start_m, settlement);
    let n = sys.dofs.n;
    let sol = solve_static(&mut sys, 0.0, vec![0.0; n]).expect("static solve");
    (sys, sol.residual_n)
}

/// Fasteners away from the simply supported rail ends: not on the first two or the last two
/// base sections.
fn interior(model: &Model) -> impl Iterator<Item = usize> + '_ {
    let l = &model.layout;
    let (lo, hi) = (l.base_start_m[2], l.base_start_m[l.n_bases - 2]);
    (0..l.n_fasteners()).filter(move |&i| l.fastener_x_m[i] > lo && l.fastener_x_m[i] < hi)
}

/// Reference: rail weight per fastener bay m_r g a = 60.64 × 9.81 × 0.629 = 374.18 N
/// (paper §2.2 (1): "approximately equal to 370 N per fastener, the weight of the rail per
/// fastener"). The subgrade carries the weight of everything above it (global equilibrium,
/// docs/sources.md §10 case 2); the rail's simply supported ends carry the rest.
///
/// The interior fastener forces average to the rail weight per bay (±1 N). Individually they
/// scatter (by about ±1 %, 370–377 N) because the supports are not level: each slab rests on 16
/// discrete, stiff CA springs and bends under its own fastener loads, so the slab level u under
/// the fasteners varies by a fraction of a micrometre. The size of that scatter follows from the
/// rail's equilibrium: with K_r the rail's (symmetric, positive semi-definite) stiffness seen at
/// the fasteners and kp the fastener stiffness, the fastener forces are
/// f = kp (K_r + kp)⁻¹ q − kp (K_r + kp)⁻¹ K_r u, whose first part is the uniform bay weight away
/// from the rail ends and whose second part has operator norm at most kp (the eigenvalues of
/// (K_r + kp)⁻¹ K_r lie in [0, 1)). Hence ‖f − f̄‖₂ ≤ kp ‖u − ū‖₂ over the interior fasteners:
/// a rigid rail would reach the bound, a flexible one stays below it.
#[test]
fn self_weight_fastener_forces_and_weight_balance() {
    let model = Model::default_model();
    let (sys, res) = static_state(&model, false, true, Settlement::None);
    assert!(res < 1e-3, "residual {res} N");
    let bay = 60.64 * 9.81 * 0.629;
    let inner: Vec<usize> = interior(&model).collect();
    let mean = inner.iter().map(|&i| sys.f_f[i]).sum::<f64>() / inner.len() as f64;
    assert!((mean - bay).abs() < 1.0, "mean interior fastener force {mean} N vs {bay} N");
    let kp = model.track.fastener.stiffness_n_per_m;
    let um = inner.iter().map(|&i| sys.zs_f[i]).sum::<f64>() / inner.len() as f64;
    let df = inner.iter().map(|&i| (sys.f_f[i] - mean).powi(2)).sum::<f64>().sqrt();
    let du = inner.iter().map(|&i| (sys.zs_f[i] - um).powi(2)).sum::<f64>().sqrt();
    assert!(df > 0.0 && du > 0.0, "the discrete supports are not level: the forces scatter");
    assert!(df <= kp * du, "fastener scatter ‖f − f̄‖₂ = {df} N above kp ‖u − ū‖₂ = {} N", kp * du);
    let sg: f64 = sys.f_sg.iter().sum();
    let ca: f64 = sys.f_ca.iter().sum();
    let fast: f64 = sys.f_f.iter().sum();
    let l = &model.layout;
    let g = 9.81;
    let slabs = g * model.slab.mass_per_length_kg_per_m * l.slab_length_m * l.n_slabs as f64;
    let bases = g * model.base.mass_per_length_kg_per_m * l.base_length_m * l.n_bases as f64;
    // Exact equilibrium of each body (the slabs and bases carry their weight and the springs'
    // forces, whatever their discretisation).
    assert!((ca - (slabs + fast)).abs() < 1e-6 * ca, "slabs: ΣCA {ca} vs slab weight + Σfasteners {}", slabs + fast);
    assert!((sg - (bases + ca)).abs() < 1e-6 * sg, "bases: Σsubgrade {sg} vs base weight + ΣCA {}", bases + ca);
    // Whole track: all but the share of the rail weight taken by the two rail-end supports,
    // which pin the rail at zero while the track below settles ~61 µm under its weight.
    // Estimate for that share: a semi-infinite beam on elastic foundation with a prescribed
    // end deflection s carries R = (k/2β) s at its end (k = kp/a, β = (k/4EI)^{1/4}), i.e.
    // about 2 × 2.1 kN here; the discrete model gives 3.5 kN (0.17 % of the track weight).
    let total = model.track_weight_n();
    let rail = g * 60.64 * l.rail_length_m;
    let end_share = rail - fast;
    let k: f64 = 60e6 / 0.629;
    let beta = (k / (4.0 * 2.059e11 * 3.217e-5)).powf(0.25);
    let s = sys.zs_f[l.n_fasteners() / 2];
    let boef = 2.0 * k / (2.0 * beta) * s;
    assert!((end_share - boef).abs() < 0.3 * boef, "rail-end reactions {end_share} N vs BOEF estimate {boef} N");
    // (Σ subgrade + rail ends = track weight follows from the two body balances above and the
    // definition of the end share; it is not asserted again.)

    // With the vehicle standing on the track: + its weight (four wheel loads on the rail).
    let (sysv, resv) = static_state(&model, true, true, Settlement::None);
    assert!(resv < 1e-3, "residual {resv} N");
    let sgv: f64 = sysv.f_sg.iter().sum();
    let wheels: f64 = sysv.p.iter().sum();
    let vehicle = model.vehicle.total_mass_kg() * g;
    assert!((wheels - vehicle).abs() < 1e-6 * vehicle, "Σ wheel loads {wheels} vs vehicle weight {vehicle}");
    let end_v = rail + wheels - sysv.f_f.iter().sum::<f64>();
    assert!((end_v - end_share).abs() < 0.01 * end_share, "the vehicle, 10 m from the rail ends, does not load them");
    assert!(
        (sgv + end_v - (total + vehicle)).abs() / (total + vehicle) < 1e-9,
        "Σ subgrade {sgv} vs {}",
        total + vehicle
    );
    assert!(((sgv - sg) - vehicle).abs() < 1e-3 * vehicle, "the vehicle adds its weight: {}", sgv - sg);
}

/// A uniform settlement of the whole subgrade moves the whole track down rigidly: every
/// displacement shifts by the settlement and no force changes (docs/sources.md §10
/// case 4). Checked away from the rail ends, which the simply supported rail pins at zero.
#[test]
fn uniform_settlement_is_a_rigid_shift() {
    let model = Model::default_model();
    let (a, _) = static_state(&model, true, true, Settlement::None);
    let s = 0.005;
    let (b, _) = static_state(&model, true, true, Settlement::Uniform { depth_m: s });
    for i in interior(&model) {
        assert!((b.zr_f[i] - a.zr_f[i] - s).abs() < 1e-9, "rail at fastener {i}");
        assert!((b.zs_f[i] - a.zs_f[i] - s).abs() < 1e-9, "slab at fastener {i}");
        assert!((b.f_f[i] - a.f_f[i]).abs() < 1e-3, "fastener {i}: {} vs {} N", b.f_f[i], a.f_f[i]);
    }
    let l = &model.layout;
    for j in 0..l.sg_x_m.len() {
        let x = l.sg_x_m[j];
        if x > l.base_start_m[2] && x < l.base_start_m[l.n_bases - 2] {
            assert!((b.f_sg[j] - a.f_sg[j]).abs() < 1e-3, "subgrade {j}");
            assert!((b.zb_sg[j] - a.zb_sg[j] - s).abs() < 1e-9);
        }
    }
    for j in 0..4 {
        assert!((b.p[j] - a.p[j]).abs() < 1e-6 * a.p[j], "wheel {j}: {} vs {}", b.p[j], a.p[j]);
    }
}

/// Captures the fastener forces at the step nearest a given time, and every wheel force.
struct Snapshot {
    t: f64,
    taken: Option<(Vec<f64>, [f64; 4])>,
    wheel: Vec<[f64; 4]>,
}

impl Observer for Snapshot {
    fn on_step(&mut self, s: &StepView<'_>) -> ControlFlow<()> {
        if self.taken.is_none() && s.t_s >= self.t {
            self.taken = Some((s.fastener_force_n.to_vec(), s.wheel_force_n));
        }
        self.wheel.push(s.wheel_force_n);
        ControlFlow::Continue(())
    }
}

/// Paper Fig. 2 / §2.2 (1): without settlement, the wheel–rail force is nearly unaffected by
/// the track's self-weight, and fastener forces differ by the rail weight per fastener
/// (≈ 370 N; 374.18 N for 60.64 kg/m and 0.629 m).
#[test]
fn self_weight_changes_fastener_forces_by_rail_weight_only() {
    let model = Model::default_model();
    let mut with = Scenario::new(350.0 / 3.6, Settlement::None);
    with.dt_s = Some(4e-5);
    let mut without = with.clone();
    without.self_weight = false;
    let mut sa = Snapshot { t: 0.3, taken: None, wheel: vec![] };
    let mut sb = Snapshot { t: 0.3, taken: None, wheel: vec![] };
    let ra = simulate(&model, &with, &mut sa).unwrap();
    let rb = simulate(&model, &without, &mut sb).unwrap();
    let (ma, mb) = (ra.maxima, rb.maxima);
    assert!((ma.wheel_force_max_n - mb.wheel_force_max_n).abs() / mb.wheel_force_max_n < 0.01);
    assert!((ma.wheel_force_min_n - mb.wheel_force_min_n).abs() / mb.wheel_force_min_n < 0.01);
    let (fa, pa) = sa.taken.unwrap();
    let (fb, pb) = sb.taken.unwrap();
    for j in 0..4 {
        assert!((pa[j] - pb[j]).abs() / pb[j] < 0.01, "wheel {j}: {} vs {}", pa[j], pb[j]);
    }
    // On level track the wheel force varies only with the discrete supports and slab joints
    // (the fastener-passing excitation); that dynamic part must agree too: the two histories
    // differ by less than 5 % of their range.
    let (lo, hi) = sb.wheel.iter().flatten().fold((f64::MAX, f64::MIN), |(l, h), &p| (l.min(p), h.max(p)));
    let dmax =
        sa.wheel.iter().zip(&sb.wheel).flat_map(|(x, y)| (0..4).map(move |j| (x[j] - y[j]).abs())).fold(0.0, f64::max);
    println!("wheel force range {lo:.1}..{hi:.1} N, largest difference {dmax:.2} N");
    assert!(hi - lo > 1e3, "the fastener-passing excitation moves the wheel force ({lo}..{hi} N)");
    assert!(dmax < 0.05 * (hi - lo), "wheel-force histories differ by {dmax} N over a range of {} N", hi - lo);
    let bay = 60.64 * 9.81 * 0.629;
    let mut worst = 0.0f64;
    for i in interior(&model) {
        let d = fa[i] - fb[i];
        worst = worst.max((d - bay).abs());
    }
    println!("fastener force differences deviate from {bay:.2} N by up to {worst:.3} N");
    // Superposition: with no spring going slack the track is linear, so the self-weight adds
    // each fastener's own static self-weight force (which scatters about the bay weight, see
    // above). Only the Hertz contact is not linear: the wheel forces differ by up to dmax, and
    // a fastener carries at most βa/2 of a wheel-load change at the wheel (Winkler beam, the
    // peak of the influence line P βa/2·e^{−βx}(cos βx + sin βx)), plus the neighbouring wheel
    // of the bogie 2.5 m away (its influence there, |η(2.5 m)| = 0.04).
    let (st, _) = static_state(&model, false, true, Settlement::None);
    let dev = interior(&model).map(|i| (fa[i] - fb[i] - st.f_f[i]).abs()).fold(0.0, f64::max);
    let k: f64 = model.track.fastener.stiffness_n_per_m / model.track.fastener.spacing_m;
    let beta = (k / (4.0 * 2.059e11 * 3.217e-5)).powf(0.25);
    let bx = beta * 2.0 * model.vehicle.half_wheelbase_m;
    let eta = (-bx).exp() * (bx.cos() + bx.sin());
    let bound = beta * model.track.fastener.spacing_m / 2.0 * (1.0 + eta.abs()) * dmax;
    println!("fastener force differences vs superposition: up to {dev:.3} N (bound {bound:.3} N)");
    assert!(dev <= bound, "fastener force difference deviates from superposition by {dev} N, above {bound} N");
}

/// The trough is where the settlement says: a cosine settlement produces a base–subgrade
/// gap only inside the trough, and the static state is converged.
#[test]
fn cosine_settlement_static_state() {
    let model = Model::default_model();
    let x0 = model.layout.trough_start_for_position(1).unwrap();
    let c = CosineTrough { start_m: x0, wavelength_m: 20.0, amplitude_m: 0.02 };
    let (sys, res) = static_state(&model, false, true, Settlement::Cosine(c));
    assert!(res < 1e-3);
    // Base sections that do not overlap the trough stay on the subgrade (the sections that
    // do may tilt and lift an end: the base is stiff).
    let l = &model.layout;
    let mut gap_in_trough = 0.0f64;
    for (j, &x) in l.sg_x_m.iter().enumerate() {
        let gap = sys.z_set_sg[j] - sys.zb_sg[j];
        let b = j / l.sg_local_m.len();
        let (bs, be) = (l.base_start_m[b], l.base_start_m[b] + l.base_length_m);
        if be < x0 || bs > x0 + 20.0 {
            assert!(gap <= 0.0, "gap {gap} m at {x} m in a section outside the trough");
        } else {
            gap_in_trough = gap_in_trough.max(gap);
        }
    }
    assert!(gap_in_trough > 0.0, "a 20 mm / 20 m trough under a stiff base opens a gap");
    // The rail follows the trough: its deepest point is near the trough centre.
    let (imax, _) = sys.zr_f.iter().enumerate().fold((0, f64::MIN), |b, (i, &z)| if z > b.1 { (i, z) } else { b });
    let xm = model.layout.fastener_x_m[imax];
    assert!((xm - (x0 + 10.0)).abs() < 2.0, "deepest rail point at {xm} m");
}

#[test]
#[ignore]
fn print_self_weight_fastener_forces() {
    let model = Model::default_model();
    let (sys, _) = static_state(&model, false, true, Settlement::None);
    for i in 0..model.layout.n_fasteners() {
        println!("{:3} {:8.4} {:10.4}", i, model.layout.fastener_x_m[i], sys.f_f[i]);
    }
}

/// Acceptance 3 through the assembled system (fasteners, FFT rail sums, tangent, static
/// solve): with slabs, bases, mortar and subgrade made ~rigid (×1e3) and no self-weight, the
/// rail under the standing vehicle behaves as a beam on discrete 60 MN/m supports. Reference:
/// beam on elastic foundation (docs/sources.md §9), k = kp/a, β = (k/4EI)^{1/4},
/// w(x) = Σ_j P_j β/(2k) e^{−β r_j}(cos β r_j + sin β r_j) over the four wheels, within 1.5 %.
#[test]
fn rail_under_the_vehicle_on_rigid_supports_matches_beam_on_elastic_foundation() {
    let mut track = slabsettle::model::TrackParams::default();
    track.ca_mortar.stiffness_n_per_m3 *= 1e3;
    track.subgrade.stiffness_n_per_m3 *= 1e3;
    track.slab.youngs_modulus_pa *= 1e3;
    track.base.youngs_modulus_pa *= 1e3;
    let model =
        Model::new(slabsettle::model::VehicleParams::default(), track, slabsettle::solver::SolverParams::default())
            .unwrap();
    let (sys, res) = static_state(&model, true, false, Settlement::None);
    assert!(res < 1e-3);
    let (kp, a, ei) = (60e6, 0.629, 2.059e11 * 3.217e-5);
    let k: f64 = kp / a;
    let beta = (k / (4.0 * ei)).powf(0.25);
    let w = |x: f64| -> f64 {
        (0..4)
            .map(|j| {
                let r = (x - sys.xw[j]).abs() * beta;
                sys.p[j] * beta / (2.0 * k) * (-r).exp() * (r.cos() + r.sin())
            })
            .sum()
    };
    for j in 0..4 {
        let rel = (sys.zrw[j] - w(sys.xw[j])).abs() / w(sys.xw[j]);
        assert!(rel < 0.015, "wheel {j}: rail deflection {} mm vs BOEF {} mm", sys.zrw[j] * 1e3, w(sys.xw[j]) * 1e3);
    }
    let l = &model.layout;
    for (i, &x) in l.fastener_x_m.iter().enumerate() {
        let f = sys.f_f[i];
        let want = kp * w(x);
        if want > 5e3 {
            assert!((f - want).abs() / want < 0.03, "fastener at {x} m: {f} N vs BOEF {want} N");
        }
    }
    // The supports carry the four wheel loads (no self-weight); the pinned rail ends take a
    // few newtons (2.2 N of 275 kN measured), hence 1e-4 rather than round-off.
    let total: f64 = sys.f_f.iter().sum();
    let wheels: f64 = sys.p.iter().sum();
    assert!((total - wheels).abs() < 1e-4 * wheels, "Σ fasteners {total} vs Σ wheel loads {wheels}");
}
