//! Stability limit of the explicit integrator for the coupled system.
//!
//! Zhai's method with ψ = φ = ½ is stable for Ω = ω Δt < 2 on an undamped mode and, because
//! the damping force is explicit too, below a smaller Ω_crit(ξ) on a damped one (docs/sources.md
//! §4, docs/model.md §7: 1.810 at ξ = 0.05, 1.640 at ξ = 0.10). The coupled system is
//! linearised with every support spring active and the Hertz springs at the static wheel load
//! (its stiffest state); its modes come from the symmetric eigenproblem of
//! M^{-1/2} K M^{-1/2}, each mode's damping ratio from the Rayleigh quotient
//! ξ_i = v_iᵀ M^{-1/2} C M^{-1/2} v_i / (2 ω_i), and the limit is min_i Ω_crit(ξ_i)/ω_i.

use nalgebra::{DMatrix, Matrix3};

use super::statics::{damping_matrix, tangent, ActiveSet};
use super::system::System;

/// Highest circular frequency ω_max (rad/s) and the damped stability limit Δt_crit (s) of the
/// linearised system. Uses the state last passed to `accelerations` only for the wheel
/// positions.
pub fn stability(sys: &System) -> (f64, f64) {
    let k = tangent(sys, ActiveSet::All);
    let c = damping_matrix(sys);
    let mass = sys.mass_diag();
    let n = k.nrows();
    let s: Vec<f64> = mass.iter().map(|m| 1.0 / m.sqrt()).collect();
    let ks = DMatrix::from_fn(n, n, |i, j| k[(i, j)] * s[i] * s[j]);
    let cs = DMatrix::from_fn(n, n, |i, j| c[(i, j)] * s[i] * s[j]);
    let eig = ks.symmetric_eigen();
    let mut omega_max = 0.0f64;
    let mut dt = f64::INFINITY;
    for (i, &lam) in eig.eigenvalues.iter().enumerate() {
        if lam <= 0.0 {
            continue;
        }
        let w = lam.sqrt();
        omega_max = omega_max.max(w);
        let v = eig.eigenvectors.column(i);
        // ‖C̃ v‖ bounds the Rayleigh quotient vᵀC̃v from above and also counts the damping
        // that couples this mode to its near-degenerate neighbours (the top rail modes are
        // 0.5 % apart): the plain Rayleigh quotient overestimated the limit by 3 %.
        let xi = (&cs * v).norm() / (2.0 * w);
        dt = dt.min(omega_crit(xi.max(0.0)) / w);
    }
    (omega_max, dt)
}

/// Spectral radius of Zhai's amplification matrix (ψ = φ = ½) for ẍ + 2ξẋ + x = 0 at Ω.
pub fn spectral_radius(xi: f64, big_omega: f64) -> f64 {
    let (psi, phi, h) = (0.5, 0.5, big_omega);
    // state (x_n, v_n, a_{n−1}); a_n = −x_n − 2ξ v_n
    let a = [-1.0, -2.0 * xi, 0.0];
    let row_x = [1.0 + (0.5 + psi) * h * h * a[0], h + (0.5 + psi) * h * h * a[1], -psi * h * h];
    let row_v = [(1.0 + phi) * h * a[0], 1.0 + (1.0 + phi) * h * a[1], -phi * h];
    let m = Matrix3::new(row_x[0], row_x[1], row_x[2], row_v[0], row_v[1], row_v[2], a[0], a[1], a[2]);
    m.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max)
}

/// Ω_crit(ξ): the largest Ω below which the spectral radius stays ≤ 1 (bisection; 2 at ξ = 0).
pub fn omega_crit(xi: f64) -> f64 {
    let unstable = |h: f64| spectral_radius(xi, h) > 1.0 + 1e-9;
    let (mut lo, mut hi) = (0.0, 2.0 + 1e-9);
    if !unstable(hi) {
        return 2.0;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if unstable(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

/// Spectral radius of Newmark's average-acceleration rule (β = ¼, γ = ½) with the force of
/// ẍ + 2ξẋ + x = 0 evaluated explicitly at the predictors x̃ = x + Δt v + Δt²/4 a,
/// ṽ = v + Δt/2 a (the explicit part of the implicit–explicit partition), at Ω = ωΔt.
pub fn spectral_radius_predictor(xi: f64, big_omega: f64) -> f64 {
    let h = big_omega;
    let mut cols = [[0.0; 3]; 3];
    for (j, e) in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]].iter().enumerate() {
        let (d, v, a) = (e[0], e[1], e[2]);
        let dp = d + h * v + h * h / 4.0 * a;
        let vp = v + h / 2.0 * a;
        let a1 = -dp - 2.0 * xi * vp;
        cols[j] = [dp + h * h / 4.0 * a1, vp + h / 2.0 * a1, a1];
    }
    let m = Matrix3::new(
        cols[0][0], cols[1][0], cols[2][0], cols[0][1], cols[1][1], cols[2][1], cols[0][2], cols[1][2], cols[2][2],
    );
    m.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max)
}

/// Ω_crit(ξ) of [`spectral_radius_predictor`]: 2 without damping, lower with it.
pub fn omega_crit_predictor(xi: f64) -> f64 {
    let unstable = |h: f64| spectral_radius_predictor(xi, h) > 1.0 + 1e-9;
    // March up to the first unstable Ω (the radius is not monotone near the limit), then bisect.
    let mut lo = 0.0;
    let mut hi = 0.01;
    while hi < 2.0 + 1e-9 && !unstable(hi) {
        lo = hi;
        hi += 0.01;
    }
    if hi >= 2.0 + 1e-9 {
        return 2.0;
    }
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if unstable(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/sources.md §4 (computed): Ω_crit = 2.000, 1.810, 1.640, 1.354 for
    /// ξ = 0, 0.05, 0.10, 0.20.
    #[test]
    fn damped_critical_omega() {
        for (xi, want) in [(0.0, 2.0), (0.05, 1.810), (0.10, 1.640), (0.20, 1.354)] {
            let got = omega_crit(xi);
            assert!((got - want).abs() < 2e-3, "ξ = {xi}: {got}");
        }
        assert!(spectral_radius(0.0, 1.0) < 1.0 + 1e-12);
    }

    /// The predictor-explicit Newmark rule: Ω_crit = 2 undamped; with ξ = 0.2 the limit falls
    /// (values from an independent numerical amplification-matrix scan: 1.9027 at ξ = 0.05,
    /// 1.6403 at ξ = 0.2, resolution 0.001).
    #[test]
    fn predictor_newmark_limits() {
        assert!((omega_crit_predictor(0.0) - 2.0).abs() < 1e-6);
        assert!((omega_crit_predictor(0.05) - 1.9027).abs() < 2e-3, "{}", omega_crit_predictor(0.05));
        assert!((omega_crit_predictor(0.2) - 1.6403).abs() < 2e-3, "{}", omega_crit_predictor(0.2));
    }
}
