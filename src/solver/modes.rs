//! Beam mode shapes of the Ritz (modal) method.
//!
//! * Rail: simply supported Euler beam, paper eq. (2).
//! * Track slab and concrete base: free–free Euler beams, paper eq. (3)–(6).
//!
//! All shapes here are **mass-normalised** (∫ m φ_k² dx = 1), so every modal mass is 1. The paper
//! writes eq. (3)–(4) with unnormalised shapes (modal mass m l); dividing its equations by m l
//! gives exactly the form used here. Formulas and constants: docs/sources.md section 5.

use std::f64::consts::PI;

/// Simply supported Euler beam (the rail), modes Y_k(x) = sqrt(2/(m l)) sin(kπx/l), k = 1..
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimplySupportedBeam {
    /// Length l (m).
    pub length_m: f64,
    /// Mass per length m (kg/m).
    pub mass_per_length_kg_per_m: f64,
    /// Bending stiffness EI (N·m²).
    pub bending_stiffness_n_m2: f64,
}

impl SimplySupportedBeam {
    /// Amplitude sqrt(2/(m l)) of the mass-normalised shapes (kg^-1/2).
    pub fn amplitude(&self) -> f64 {
        (2.0 / (self.mass_per_length_kg_per_m * self.length_m)).sqrt()
    }

    /// Y_k(x) for mode k ≥ 1 (kg^-1/2).
    pub fn shape(&self, k: usize, x_m: f64) -> f64 {
        self.amplitude() * (k as f64 * PI * x_m / self.length_m).sin()
    }

    /// Y_k(x_j) for k = 1..n at four points, into `out` (point-major, n per point), by the
    /// Chebyshev recurrence of [`Shapes4`].
    pub fn shapes_at4(&self, x_m: &[f64; 4], n: usize, out: &mut [f64]) {
        let mut r = self.shapes4(x_m);
        for k in 0..n {
            let y = r.next_mode();
            for j in 0..4 {
                out[j * n + k] = y[j];
            }
        }
    }

    /// The shapes at four points mode by mode, k = 1, 2, … ([`Shapes4::next_mode`]).
    pub fn shapes4(&self, x_m: &[f64; 4]) -> Shapes4 {
        let mut two_c = [0.0; 4];
        let mut sm1 = [0.0; 4];
        for j in 0..4 {
            let th = PI * x_m[j] / self.length_m;
            let (s1, c1) = th.sin_cos();
            two_c[j] = 2.0 * c1;
            sm1[j] = s1;
        }
        Shapes4 { amp: self.amplitude(), two_c, sm1, sm2: [0.0; 4] }
    }

    /// ω_k² = (EI/m)(kπ/l)⁴ (rad²/s²), eq. (2).
    pub fn omega_sq(&self, k: usize) -> f64 {
        let kl = k as f64 * PI / self.length_m;
        self.bending_stiffness_n_m2 / self.mass_per_length_kg_per_m * kl.powi(4)
    }

    /// Modal self-weight load g sqrt(2 m l)(1 − cos kπ)/(kπ), the last term of eq. (2).
    pub fn gravity_load(&self, k: usize, g: f64) -> f64 {
        let kpi = k as f64 * PI;
        let one_minus_cos = if k % 2 == 1 { 2.0 } else { 0.0 };
        g * (2.0 * self.mass_per_length_kg_per_m * self.length_m).sqrt() * one_minus_cos / kpi
    }
}

/// Y_k(x_j) = amp · sin(kθ_j), θ_j = πx_j/l, at four points, one mode after the other by the
/// Chebyshev recurrence sin(kθ) = 2 cos θ sin((k−1)θ) − sin((k−2)θ): no trigonometric call
/// per mode, and the four serial chains run interleaved. A caller can fuse it into its own
/// pass over the modes, where the recurrence's latency hides behind the pass's other work.
#[derive(Debug, Clone, Copy)]
pub struct Shapes4 {
    amp: f64,
    two_c: [f64; 4],
    /// sin(kθ) of the mode the next call returns.
    sm1: [f64; 4],
    /// sin((k−1)θ).
    sm2: [f64; 4],
}

impl Shapes4 {
    /// Y_k at the four points for the next mode k (1 at the first call).
    #[inline(always)]
    pub fn next_mode(&mut self) -> [f64; 4] {
        let y = [self.amp * self.sm1[0], self.amp * self.sm1[1], self.amp * self.sm1[2], self.amp * self.sm1[3]];
        for j in 0..4 {
            let s = self.two_c[j] * self.sm1[j] - self.sm2[j];
            self.sm2[j] = self.sm1[j];
            self.sm1[j] = s;
        }
        y
    }
}

/// Root β_n L of cos x cosh x = 1 for the n-th elastic free–free mode (n ≥ 1).
///
/// Newton on the well-scaled form cos x − 1/cosh x from (n + ½)π.
pub fn free_free_root(n: usize) -> f64 {
    let mut x = (n as f64 + 0.5) * PI;
    for _ in 0..100 {
        let f = x.cos() - 1.0 / x.cosh();
        let df = -x.sin() + x.sinh() / (x.cosh() * x.cosh());
        let dx = f / df;
        x -= dx;
        if dx.abs() < 1e-15 * x {
            break;
        }
    }
    x
}

/// C_k = (cosh βL − cos βL)/(sinh βL − sin βL) of the free–free mode with root `bl` = βL.
pub fn free_free_c(bl: f64) -> f64 {
    (bl.cosh() - bl.cos()) / (bl.sinh() - bl.sin())
}

/// Free–free Euler beam (slab or base section) with `n_modes` modes: rigid translation,
/// rigid rotation, then elastic modes (docs/sources.md section 5b).
#[derive(Debug, Clone, PartialEq)]
pub struct FreeFreeBeam {
    /// Length L (m).
    pub length_m: f64,
    /// Mass per length m (kg/m).
    pub mass_per_length_kg_per_m: f64,
    /// Bending stiffness EI (N·m²).
    pub bending_stiffness_n_m2: f64,
    /// β_k (1/m) of each retained mode (0 for the two rigid modes).
    pub beta_per_m: Vec<f64>,
    /// C_k of each elastic mode (unused, 0, for the rigid modes).
    pub c: Vec<f64>,
    /// 1 − C_k computed without cancellation (used for a stable shape evaluation).
    one_minus_c: Vec<f64>,
}

impl FreeFreeBeam {
    /// A beam with `n_modes` ≥ 2 modes.
    pub fn new(length_m: f64, mass_per_length: f64, ei: f64, n_modes: usize) -> Self {
        assert!(n_modes >= 2, "a free-free beam needs at least its two rigid modes");
        let mut beta = vec![0.0, 0.0];
        let mut c = vec![0.0, 0.0];
        let mut omc = vec![0.0, 0.0];
        for n in 1..=n_modes - 2 {
            let bl = free_free_root(n);
            beta.push(bl / length_m);
            c.push(free_free_c(bl));
            // C − 1 = (e^{-βL} − cos βL + sin βL)/(sinh βL − sin βL), exact algebra.
            let c_minus_1 = ((-bl).exp() - bl.cos() + bl.sin()) / (bl.sinh() - bl.sin());
            omc.push(-c_minus_1);
        }
        Self {
            length_m,
            mass_per_length_kg_per_m: mass_per_length,
            bending_stiffness_n_m2: ei,
            beta_per_m: beta,
            c,
            one_minus_c: omc,
        }
    }

    /// Number of retained modes.
    pub fn n_modes(&self) -> usize {
        self.beta_per_m.len()
    }

    /// Mass-normalised shape X_k(x) (kg^-1/2), k = 0 translation, 1 rotation, ≥ 2 elastic,
    /// x from the beam start. Elastic shapes
    /// (cosh βx + cos βx − C (sinh βx + sin βx))/sqrt(mL) are evaluated in the cancellation-free
    /// form ((1−C)/2) e^{βx} + ((1+C)/2) e^{−βx} + cos βx − C sin βx.
    pub fn shape(&self, k: usize, x_m: f64) -> f64 {
        let ml = self.mass_per_length_kg_per_m * self.length_m;
        match k {
            0 => 1.0 / ml.sqrt(),
            1 => (3.0 / ml).sqrt() * (1.0 - 2.0 * x_m / self.length_m),
            _ => {
                let u = self.beta_per_m[k] * x_m;
                let omc = self.one_minus_c[k];
                let c = self.c[k];
                (0.5 * omc * u.exp() + 0.5 * (2.0 - omc) * (-u).exp() + u.cos() - c * u.sin()) / ml.sqrt()
            }
        }
    }

    /// Modal stiffness ω_k² = (EI/m) β_k⁴ (rad²/s²); 0 for the rigid modes.
    pub fn omega_sq(&self, k: usize) -> f64 {
        self.bending_stiffness_n_m2 / self.mass_per_length_kg_per_m * self.beta_per_m[k].powi(4)
    }

    /// Modal self-weight load g ∫ m X_k dx (N·kg^-1/2): g sqrt(mL) for the translation mode and
    /// zero for the others. Eq. (5)/(6): GS(2) = 0, and for k > 2 GS(k) reduces to
    /// [sinh βL + sin βL − C (cosh βL − cos βL)]/β = 0 because cos βL cosh βL = 1.
    pub fn gravity_load(&self, k: usize, g: f64) -> f64 {
        if k == 0 {
            g * (self.mass_per_length_kg_per_m * self.length_m).sqrt()
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_and_c() {
        // docs/sources.md §5b table (computed)
        let want = [(4.730041, 0.98250221), (7.853205, 1.00077731), (10.995608, 0.99996645), (14.137165, 1.00000145)];
        for (n, &(bl, c)) in want.iter().enumerate() {
            let r = free_free_root(n + 1);
            assert!((r - bl).abs() < 1e-6, "{r}");
            assert!((free_free_c(r) - c).abs() < 1e-8);
        }
    }

    #[test]
    fn end_values_are_two() {
        let b = FreeFreeBeam::new(4.962, 570.0, 2.469e7, 12);
        let ml: f64 = 570.0 * 4.962;
        for k in 2..12 {
            assert!((b.shape(k, 0.0) * ml.sqrt() - 2.0).abs() < 1e-9);
            assert!((b.shape(k, 4.962).abs() * ml.sqrt() - 2.0).abs() < 1e-7, "mode {k}");
        }
    }
}
