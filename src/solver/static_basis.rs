//! The factorised reference tangent K0 of the static solves (data only: it is built and used
//! by [`super::statics`]). A separate module so that the model's cache (in
//! [`super::system::Model`]) and the static solver can both name it without importing each
//! other.

use nalgebra::DMatrix;

/// K0⁻¹ applied to every slab and base coordinate and to the four Hertz vectors. A Newton
/// step then differs from K0 only by the slack supports (which act on slab and base
/// coordinates only) and the change of the Hertz stiffnesses, so the step is solved exactly by
/// the Woodbury identity at a cost of one K0 solve and a small dense system instead of a new
/// factorisation.
#[derive(Clone)]
pub(crate) struct StaticBasis {
    pub(crate) chol: nalgebra::Cholesky<f64, nalgebra::Dyn>,
    /// First slab coordinate and number of slab + base coordinates.
    pub(crate) t0: usize,
    /// K0⁻¹ E_T (n × nt).
    pub(crate) w: DMatrix<f64>,
    /// Hertz vectors (n × 4) and K0⁻¹ times them; empty without the vehicle.
    pub(crate) ah: DMatrix<f64>,
    pub(crate) wh: DMatrix<f64>,
    /// Hertz stiffness in K0.
    pub(crate) kh0: f64,
    /// Car-body position the Hertz vectors belong to.
    pub(crate) car_x_m: f64,
}

impl std::fmt::Debug for StaticBasis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StaticBasis").field("t0", &self.t0).field("nt", &self.w.ncols()).finish()
    }
}
