//! Nonlinear Hertz wheel–rail contact (Zhai; docs/sources.md section 3).

/// Hertz contact for one wheel: P = (δ/G)^{3/2} for δ > 0, else 0 (the wheel leaves the rail).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hertz {
    /// Contact constant G (m/N^{2/3}).
    pub g_m_per_n23: f64,
}

impl Hertz {
    /// Conical tread: G = 4.57 R^{-0.149} × 10⁻⁸ m/N^{2/3} (R in m).
    pub fn conical(wheel_radius_m: f64) -> Self {
        Self { g_m_per_n23: 4.57e-8 * wheel_radius_m.powf(-0.149) }
    }

    /// Contact force (N) for compression δ (m).
    #[inline]
    pub fn force_n(&self, delta_m: f64) -> f64 {
        if delta_m > 0.0 {
            let r = delta_m / self.g_m_per_n23;
            r * r.sqrt()
        } else {
            0.0
        }
    }

    /// Tangent stiffness dP/dδ = 1.5 δ^{1/2} / G^{3/2} (N/m); 0 without contact.
    pub fn stiffness_n_per_m(&self, delta_m: f64) -> f64 {
        if delta_m > 0.0 {
            1.5 * (delta_m / self.g_m_per_n23).sqrt() / self.g_m_per_n23
        } else {
            0.0
        }
    }

    /// Compression δ = G P^{2/3} (m) under a load P (N).
    pub fn compression_m(&self, force_n: f64) -> f64 {
        self.g_m_per_n23 * force_n.max(0.0).powf(2.0 / 3.0)
    }
}
