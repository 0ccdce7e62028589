//! Zhai's new fast explicit two-step integration method (paper ref. [14]; docs/sources.md
//! section 4):
//!
//! ```text
//! X_{n+1} = X_n + V_n Δt + (1/2 + ψ) A_n Δt² − ψ A_{n−1} Δt²
//! V_{n+1} = V_n + (1 + φ) A_n Δt − φ A_{n−1} Δt
//! A_{n+1} = M⁻¹ F(X_{n+1}, V_{n+1}, t_{n+1})
//! ```
//! with ψ = φ = 1/2, and ψ = φ = 0 on the first step (start-up of ROSE's `ZhaiSolver`).

/// A second-order system M ẍ = F(x, ẋ, t) with a diagonal mass matrix: the solver asks for
/// accelerations only.
pub trait SecondOrderSystem {
    /// Number of degrees of freedom.
    fn dofs(&self) -> usize;
    /// Accelerations a = M⁻¹F(x, v, t) written into `a`.
    fn accelerations(&mut self, t: f64, x: &[f64], v: &[f64], a: &mut [f64]);
}

/// Integrator parameters ψ and φ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZhaiParams {
    /// ψ (default 0.5).
    pub psi: f64,
    /// φ (default 0.5).
    pub phi: f64,
}

impl Default for ZhaiParams {
    fn default() -> Self {
        Self { psi: 0.5, phi: 0.5 }
    }
}

/// State of Zhai's two-step method.
#[derive(Debug, Clone)]
pub struct Zhai {
    /// Parameters.
    pub params: ZhaiParams,
    /// Time step (s).
    pub dt: f64,
    /// Start time t0 (s).
    pub t0: f64,
    /// Current time t_n = t0 + n Δt (s).
    pub t: f64,
    /// Steps taken.
    pub steps: u64,
    /// Displacements X_n.
    pub x: Vec<f64>,
    /// Velocities V_n.
    pub v: Vec<f64>,
    /// Accelerations A_n.
    pub a: Vec<f64>,
    /// Accelerations A_{n−1}.
    pub a_prev: Vec<f64>,
}

impl Zhai {
    /// Start from (x0, v0) at t0; A_0 is taken from the equations of motion.
    pub fn new<S: SecondOrderSystem>(
        sys: &mut S,
        params: ZhaiParams,
        dt: f64,
        t0: f64,
        x0: Vec<f64>,
        v0: Vec<f64>,
    ) -> Self {
        let n = sys.dofs();
        assert_eq!(x0.len(), n);
        assert_eq!(v0.len(), n);
        let mut a = vec![0.0; n];
        sys.accelerations(t0, &x0, &v0, &mut a);
        Self { params, dt, t0, t: t0, steps: 0, x: x0, v: v0, a_prev: vec![0.0; n], a }
    }

    /// Advance one step.
    #[inline]
    pub fn step<S: SecondOrderSystem>(&mut self, sys: &mut S) {
        let (psi, phi) = if self.steps == 0 { (0.0, 0.0) } else { (self.params.psi, self.params.phi) };
        let dt = self.dt;
        let dt2 = dt * dt;
        let cx = (0.5 + psi) * dt2;
        let cxp = psi * dt2;
        let cv = (1.0 + phi) * dt;
        let cvp = phi * dt;
        for i in 0..self.x.len() {
            let (a, ap) = (self.a[i], self.a_prev[i]);
            self.x[i] += self.v[i] * dt + cx * a - cxp * ap;
            self.v[i] += cv * a - cvp * ap;
        }
        std::mem::swap(&mut self.a, &mut self.a_prev);
        self.steps += 1;
        self.t = self.t0 + self.steps as f64 * dt;
        sys.accelerations(self.t, &self.x, &self.v, &mut self.a);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Osc(f64);
    impl SecondOrderSystem for Osc {
        fn dofs(&self) -> usize {
            1
        }
        fn accelerations(&mut self, _t: f64, x: &[f64], _v: &[f64], a: &mut [f64]) {
            a[0] = -self.0 * self.0 * x[0];
        }
    }

    #[test]
    fn time_has_no_drift() {
        let mut s = Osc(1.0);
        let mut z = Zhai::new(&mut s, ZhaiParams::default(), 0.1, 0.0, vec![1.0], vec![0.0]);
        for _ in 0..1000 {
            z.step(&mut s);
        }
        assert_eq!(z.t, 100.0);
    }
}
