//! Validation of the solver's building blocks against closed-form results
//! (issue "Coupled vehicle–slab-track solver…", acceptance 1–4).

use nalgebra::{DMatrix, DVector};
use slabsettle::solver::contact::Hertz;
use slabsettle::solver::integrator::{SecondOrderSystem, Zhai, ZhaiParams};
use slabsettle::solver::modes::{free_free_c, free_free_root, FreeFreeBeam, SimplySupportedBeam};

struct Oscillator {
    omega: f64,
}

impl SecondOrderSystem for Oscillator {
    fn dofs(&self) -> usize {
        1
    }
    fn accelerations(&mut self, _t: f64, x: &[f64], _v: &[f64], a: &mut [f64]) {
        a[0] = -self.omega * self.omega * x[0];
    }
}

/// Integrate ẍ + ω²x = 0 from x = 1, v = 0 to time `t_end`; returns x(t_end) and max |x|.
fn oscillate(omega: f64, dt: f64, t_end: f64) -> (f64, f64) {
    let mut s = Oscillator { omega };
    let mut z = Zhai::new(&mut s, ZhaiParams::default(), dt, 0.0, vec![1.0], vec![0.0]);
    let n = (t_end / dt).round() as u64;
    let mut amax = 1.0f64;
    for _ in 0..n {
        z.step(&mut s);
        amax = amax.max(z.x[0].abs());
    }
    (z.x[0], amax)
}

/// Reference: docs/sources.md §4 / §10 case 1 (computed): f = 1 Hz, Δt = 0.01 s,
/// x(20 s) = 0.99979 (exact solution cos(2π·20) = 1).
#[test]
fn zhai_sdof_accuracy() {
    let w = std::f64::consts::TAU;
    let (x, amax) = oscillate(w, 0.01, 20.0);
    println!("x(20 s) = {x:.6}, max |x| = {amax:.6}");
    assert!((x - 0.99979).abs() < 1e-5, "x(20 s) = {x}");
    assert!(amax < 1.0 + 1e-3, "no amplitude growth: max |x| = {amax}");
}

/// Second order: the error of x(t) against cos(ωt) falls by ~4 when Δt is halved.
#[test]
fn zhai_second_order_convergence() {
    let w = std::f64::consts::TAU;
    let t = 2.3;
    let exact = (w * t).cos();
    let e1 = (oscillate(w, 0.01, t).0 - exact).abs();
    let e2 = (oscillate(w, 0.005, t).0 - exact).abs();
    let e3 = (oscillate(w, 0.0025, t).0 - exact).abs();
    let (r1, r2) = (e1 / e2, e2 / e3);
    println!("error ratios on halving dt: {r1:.3}, {r2:.3}");
    assert!((3.6..4.4).contains(&r1) && (3.6..4.4).contains(&r2), "ratios {r1} {r2} ({e1:e} {e2:e} {e3:e})");
}

/// Stability limit ωΔt = 2 for ψ = φ = ½ (docs/sources.md §4, computed): bounded just
/// below, exponential growth just above.
#[test]
fn zhai_stability_limit() {
    let w = 1.0;
    let (_, below) = oscillate(w, 1.98, 1.98 * 2000.0);
    assert!(below < 20.0, "ωΔt = 1.98 must stay bounded, max |x| = {below}");
    let (_, above) = oscillate(w, 2.05, 2.05 * 400.0);
    assert!(above > 1e6, "ωΔt = 2.05 must grow, max |x| = {above}");
}

/// Reference: docs/sources.md §3 (computed): G(0.43 m) = 5.1824e-8 m/N^(2/3) for the
/// conical tread; δ0 = G P0^(2/3) = 86.97 µm at 68.75 kN; k_H = 1.185e9 N/m.
#[test]
fn hertz_constants() {
    let h = Hertz::conical(0.43);
    assert!((h.g_m_per_n23 - 5.1824e-8).abs() < 5e-13, "G = {:e}", h.g_m_per_n23);
    let d0 = h.compression_m(68.75e3);
    assert!((d0 * 1e6 - 86.97).abs() < 0.01, "δ0 = {} µm", d0 * 1e6);
    assert!((h.force_n(d0) - 68.75e3).abs() < 1e-6 * 68.75e3);
    assert!((h.stiffness_n_per_m(d0) - 1.185e9).abs() < 0.002e9);
    assert_eq!(h.force_n(-1e-6), 0.0, "no tension: the wheel leaves the rail");
}

/// Rail on discrete rigid supports (modal rail of eq. 2 with kp = 60 MN/m under each
/// fastener, nothing else), P = 70 kN over a fastener in the middle of the default rail.
/// Reference: beam on elastic foundation (Winkler, docs/sources.md §9):
/// k = kp/a, β = (k/4EI)^{1/4}, w0 = Pβ/(2k), F_max ≈ kp w0 — 0.505 mm and 30.33 kN for
/// a = 0.629 m; the discrete-support values of §10 case 3 are 0.500 mm and 30.0 kN (a = 0.625).
#[test]
fn rail_on_discrete_supports_matches_beam_on_elastic_foundation() {
    let (kp, p, a, ei, mr) = (60e6, 70e3, 0.629, 2.059e11 * 3.217e-5, 60.64);
    let n_f = 192;
    let l = n_f as f64 * a;
    let rail = SimplySupportedBeam { length_m: l, mass_per_length_kg_per_m: mr, bending_stiffness_n_m2: ei };
    let nm = 2 * n_f;
    let xf: Vec<f64> = (0..n_f).map(|i| 0.2795 + i as f64 * a).collect();
    let i_load = 96;
    let y = DMatrix::from_fn(n_f, nm, |i, k| rail.shape(k + 1, xf[i]));
    let mut kmat = y.transpose() * &y * kp;
    for k in 0..nm {
        kmat[(k, k)] += rail.omega_sq(k + 1);
    }
    let f = DVector::from_fn(nm, |k, _| p * rail.shape(k + 1, xf[i_load]));
    let q = kmat.cholesky().unwrap().solve(&f);
    let w = &y * &q;
    let forces: Vec<f64> = w.iter().map(|wi| kp * wi).collect();
    let w0 = w[i_load];
    let fmax = forces.iter().cloned().fold(0.0, f64::max);
    let sum: f64 = forces.iter().sum();
    let k = kp / a;
    let beta = (k / (4.0 * ei)).powf(0.25);
    let w_boef = p * beta / (2.0 * k);
    println!(
        "w0 = {:.4} mm (BOEF {:.4} mm), F_max = {:.3} kN (BOEF {:.3} kN), ΣF = {:.6} kN",
        w0 * 1e3,
        w_boef * 1e3,
        fmax / 1e3,
        kp * w_boef / 1e3,
        sum / 1e3
    );
    assert!((w0 - w_boef).abs() / w_boef < 0.015, "w0 = {} mm vs BOEF {} mm", w0 * 1e3, w_boef * 1e3);
    assert!((w0 * 1e3 - 0.500).abs() / 0.500 < 0.015, "w0 = {} mm", w0 * 1e3);
    assert!((fmax - 30.0e3).abs() / 30.0e3 < 0.015, "F_max = {} kN", fmax / 1e3);
    assert!((fmax - kp * w_boef).abs() / (kp * w_boef) < 0.015);
    assert!((sum - p).abs() / p < 1e-6, "Σ fastener forces = {sum} N");
}

/// Reference: docs/sources.md §5b table (computed): β_kL and C_k of the first four
/// elastic free–free modes.
#[test]
fn free_free_roots_and_coefficients() {
    let want = [(4.730041, 0.98250221), (7.853205, 1.00077731), (10.995608, 0.99996645), (14.137165, 1.00000145)];
    for (n, &(bl, c)) in want.iter().enumerate() {
        let r = free_free_root(n + 1);
        assert!((r - bl).abs() < 1e-6, "β{}L = {r}", n + 1);
        assert!((free_free_c(r) - c).abs() < 1e-8, "C{} = {}", n + 1, free_free_c(r));
    }
}

/// Composite Simpson rule on [0, L] with n (even) intervals.
fn simpson(f: impl Fn(f64) -> f64, l: f64, n: usize) -> f64 {
    let h = l / n as f64;
    let mut s = f(0.0) + f(l);
    for i in 1..n {
        s += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

/// Mass-orthonormality ∫ m X_j X_k dx = δ_jk and ∫ m g X_k dx = library gravity load, which
/// is non-zero only for the translation mode (eq. 5: GS(2) = 0 and GS(k>2) = 0 since
/// cos βL cosh βL = 1). Also the first elastic frequency of a 4.93 × 2.4 × 0.19 m C60 slab:
/// 30.5 Hz (docs/sources.md §5b, computed).
#[test]
fn free_free_modes_are_mass_orthonormal_and_gravity_loads_translation_only() {
    let (l, m, ei) = (15.026, 1125.0, 1.097e8);
    let nmodes = 12;
    let b = FreeFreeBeam::new(l, m, ei, nmodes);
    for j in 0..nmodes {
        for k in 0..=j {
            let v = simpson(|x| m * b.shape(j, x) * b.shape(k, x), l, 4000);
            let want = if j == k { 1.0 } else { 0.0 };
            assert!((v - want).abs() < 1e-6, "∫mX{j}X{k} = {v}");
        }
        let g = simpson(|x| m * 9.81 * b.shape(j, x), l, 4000);
        assert!((g - b.gravity_load(j, 9.81)).abs() < 1e-6 * (m * l).sqrt() * 9.81, "mode {j}: {g}");
    }
    assert!(b.gravity_load(0, 9.81) > 0.0);
    let slab = FreeFreeBeam::new(4.93, 2500.0 * 2.4 * 0.19, 3.6e10 * 2.4 * 0.19f64.powi(3) / 12.0, 3);
    let f1 = slab.omega_sq(2).sqrt() / std::f64::consts::TAU;
    assert!((f1 - 30.5).abs() < 0.1, "f1 = {f1} Hz");
}
