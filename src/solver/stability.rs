//! Stability limit of the explicit integrator for the coupled system.
//!
//! Zhai's method with ψ = φ = ½ is stable for ω Δt < 2 on an undamped mode (physics reference
//! section 4). The highest circular frequency ω_max of the linearised system — every support
//! spring active, Hertz springs linearised at the static wheel load — is the square root of the
//! largest eigenvalue of M^{-1/2} K M^{-1/2}; the limit is Δt < 2/ω_max.

use nalgebra::DMatrix;

use super::statics::{tangent, ActiveSet};
use super::system::System;

/// Highest circular frequency (rad/s) of the linearised system. Uses the state last passed
/// to `accelerations` only for the wheel positions.
pub fn omega_max(sys: &System) -> f64 {
    let k = tangent(sys, ActiveSet::All);
    let mass = sys.mass_diag();
    let n = k.nrows();
    let inv_sqrt: Vec<f64> = mass.iter().map(|m| 1.0 / m.sqrt()).collect();
    let s = DMatrix::from_fn(n, n, |i, j| k[(i, j)] * inv_sqrt[i] * inv_sqrt[j]);
    let lmax = s
        .symmetric_eigenvalues()
        .iter()
        .cloned()
        .fold(0.0f64, f64::max);
    lmax.sqrt()
}

/// Stability limit 2/ω_max (s).
pub fn dt_limit_s(omega_max_rad_s: f64) -> f64 {
    2.0 / omega_max_rad_s
}
