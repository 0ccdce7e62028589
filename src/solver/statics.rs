//! Static equilibrium of the coupled system: the state of the track at rest on the settled
//! subgrade under every self-weight (and, when present, the vehicle's weight), before the
//! train moves (the paper's key point, Fig. 1b).
//!
//! The problem is nonlinear (one-sided CA mortar and subgrade springs, Hertz contact). It is
//! solved by a semi-smooth Newton method: at each iterate the tangent stiffness is assembled
//! with the springs that are in compression, the Hertz springs linearised, and the linear step
//! solved with a dense Cholesky factorisation. With a fixed active set the problem is linear;
//! the iteration ends when the residual of the true (one-sided) forces is below the
//! tolerance.

use nalgebra::{DMatrix, DVector};

use super::integrator::SecondOrderSystem;
use super::static_basis::StaticBasis;
use super::system::{System, VEHICLE_DOFS};
use crate::error::SimError;

/// Result of a static solve.
#[derive(Debug, Clone)]
pub struct StaticSolution {
    /// Generalised displacements.
    pub x: Vec<f64>,
    /// Largest generalised force residual, scaled to newtons (see [`residual_n`]).
    pub residual_n: f64,
    /// Newton iterations used.
    pub iterations: usize,
}

/// How springs enter the tangent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ActiveSet {
    /// Springs in compression now, or within [`KINK_M`] of their kink (so Δ = 0 counts too).
    Current,
    /// Every support spring active and the Hertz springs linearised at the static wheel load
    /// (the stiffest state: used for the stability limit).
    All,
}

/// Generalised forces F = M a at velocity zero, at time `t`.
pub(crate) fn forces(sys: &mut System, t: f64, x: &[f64], mass: &[f64], out: &mut [f64]) {
    let v = vec![0.0; x.len()];
    sys.accelerations(t, x, &v, out);
    for (f, m) in out.iter_mut().zip(mass) {
        *f *= m;
    }
}

/// Largest residual scaled to newtons: a modal force times sqrt(body mass) (for a free–free
/// translation mode this is exactly the body's net vertical force), vehicle forces in N and
/// moments divided by their lever arm.
pub fn residual_n(sys: &System, f: &[f64]) -> f64 {
    let m = sys.model;
    let d = sys.dofs;
    let l = &m.layout;
    let mut r = 0.0f64;
    if sys.config.flexible_track {
        let sr = (m.rail.mass_per_length_kg_per_m * m.rail.length_m).sqrt();
        let ss = (m.slab.mass_per_length_kg_per_m * m.slab.length_m).sqrt();
        let sb = (m.base.mass_per_length_kg_per_m * m.base.length_m).sqrt();
        for (i, fi) in f.iter().enumerate().take(d.vehicle) {
            let scale = if i < d.slab {
                sr
            } else if i < d.base {
                ss
            } else {
                sb
            };
            r = r.max(fi.abs() * scale);
        }
        let _ = l;
    }
    if sys.config.vehicle {
        let vp = &m.vehicle;
        let lever =
            [1.0, vp.half_bogie_spacing_m, 1.0, vp.half_wheelbase_m, 1.0, vp.half_wheelbase_m, 1.0, 1.0, 1.0, 1.0];
        for k in 0..VEHICLE_DOFS {
            r = r.max(f[d.vehicle + k].abs() / lever[k]);
        }
    }
    r
}

/// Relative stiffness given to slack one-sided springs in the Newton tangent only (never in
/// the forces), so that a body resting on no compressed spring — an unloaded base without
/// self-weight — does not make the tangent singular. The residual is always evaluated with
/// the true forces, so the converged state does not depend on it.
const INACTIVE: f64 = 1e-8;

/// Potential energy Π(x) of the static problem (J): strain energy of beams, fasteners,
/// one-sided supports (½ k max(0, Δ)²), suspensions and Hertz contacts
/// ((2/5) δ^{5/2} / G^{3/2}), minus the work of gravity. Its negative gradient is the force
/// vector [`forces`] computes; `scratch` is overwritten.
pub(crate) fn potential_energy(sys: &mut System, t: f64, x: &[f64], scratch: &mut [f64]) -> f64 {
    let v = vec![0.0; x.len()];
    sys.accelerations(t, x, &v, scratch);
    let m = sys.model;
    let d = sys.dofs;
    let g = m.solver.gravity_m_s2;
    let sw = if sys.config.self_weight { 1.0 } else { 0.0 };
    let mut e = 0.0;
    if sys.config.flexible_track {
        let l = &m.layout;
        for k in 0..m.nm {
            e += 0.5 * m.rail_omega2[k] * x[k] * x[k] - sw * m.rail_grav[k] * x[k];
        }
        let gs = m.slab.gravity_load(0, g);
        for s in 0..l.n_slabs {
            let o = d.slab + s * m.ns;
            for k in 0..m.ns {
                e += 0.5 * m.slab_omega2[k] * x[o + k] * x[o + k];
            }
            e -= sw * gs * x[o];
        }
        let gb = m.base.gravity_load(0, g);
        for b in 0..l.n_bases {
            let o = d.base + b * m.nb;
            for k in 0..m.nb {
                e += 0.5 * m.base_omega2[k] * x[o + k] * x[o + k];
            }
            e -= sw * gb * x[o];
        }
        for i in 0..sys.f_f.len() {
            let dl = sys.zr_f[i] - sys.zs_f[i];
            e += 0.5 * m.kp * dl * dl;
        }
        for c in 0..sys.f_ca.len() {
            let dl = sys.zs_ca[c] - sys.zb_ca[c];
            let dl = if sys.ca_one_sided { dl.max(0.0) } else { dl };
            e += 0.5 * m.kca * dl * dl;
        }
        for j in 0..sys.f_sg.len() {
            let dl = sys.zb_sg[j] - sys.z_set_sg[j];
            let dl = if sys.sg_one_sided[j] { dl.max(0.0) } else { dl };
            e += 0.5 * m.ksg * dl * dl;
        }
    }
    if sys.config.vehicle {
        let vp = &m.vehicle;
        let o = d.vehicle;
        let xv = &x[o..o + VEHICLE_DOFS];
        let (lc, lt) = (vp.half_bogie_spacing_m, vp.half_wheelbase_m);
        for (i, s) in [lc, -lc].into_iter().enumerate() {
            let dl = xv[0] + s * xv[1] - xv[2 + 2 * i];
            e += 0.5 * vp.secondary_stiffness_n_per_m * dl * dl;
            for (jj, r) in [lt, -lt].into_iter().enumerate() {
                let dp = xv[2 + 2 * i] + r * xv[3 + 2 * i] - xv[6 + 2 * i + jj];
                e += 0.5 * vp.primary_stiffness_n_per_m * dp * dp;
            }
        }
        e -= g
            * (vp.car_body_mass_kg * xv[0]
                + vp.bogie_mass_kg * (xv[2] + xv[4])
                + vp.wheelset_mass_kg * (xv[6] + xv[7] + xv[8] + xv[9]));
        let gh = m.hertz.g_m_per_n23;
        for j in 0..4 {
            let dl = sys.delta[j].max(0.0);
            e += 0.4 * dl * dl * dl.sqrt() / (gh * gh.sqrt());
        }
    }
    e
}

/// Springs within this distance (m) of the kink of their one-sided law count as active in
/// the tangent: without self-weight most of the track rests exactly at Δ = 0, and round-off
/// of ±1e-15 m would otherwise flip thousands of springs between iterations.
const KINK_M: f64 = 1e-9;

/// Add k a aᵀ for a sparse vector a given as (index, value) pairs.
fn add_rank1(kmat: &mut DMatrix<f64>, k: f64, a: &[(usize, f64)]) {
    for &(i, ai) in a {
        for &(j, aj) in a {
            kmat[(i, j)] += k * ai * aj;
        }
    }
}

/// Stiffness of every support and contact spring in the tangent for an active-set rule:
/// CA springs, subgrade springs (N/m) and the four Hertz springs.
pub(crate) struct SpringStiffness {
    pub(crate) ca: Vec<f64>,
    pub(crate) sg: Vec<f64>,
    pub(crate) hertz: [f64; 4],
}

pub(crate) fn spring_stiffness(sys: &System, active: ActiveSet) -> SpringStiffness {
    let m = sys.model;
    let is_active = |e: f64| match active {
        ActiveSet::All => true,
        ActiveSet::Current => e > -KINK_M,
    };
    let ca = (0..sys.f_ca.len())
        .map(|c| if !sys.ca_one_sided || is_active(sys.zs_ca[c] - sys.zb_ca[c]) { m.kca } else { INACTIVE * m.kca })
        .collect();
    let sg =
        (0..sys.f_sg.len())
            .map(|j| {
                if !sys.sg_one_sided[j] || is_active(sys.zb_sg[j] - sys.z_set_sg[j]) {
                    m.ksg
                } else {
                    INACTIVE * m.ksg
                }
            })
            .collect();
    // Hertz: a floor at the stiffness of the static wheel load keeps the first Newton
    // steps (from a state without contact) well posed.
    let k0 = hertz_reference_stiffness(sys);
    let mut hertz = [0.0; 4];
    if sys.config.vehicle {
        let p0 = m.static_wheel_load_n();
        for j in 0..4 {
            hertz[j] = match active {
                ActiveSet::All => k0,
                ActiveSet::Current => {
                    let kt = m.hertz.stiffness_n_per_m(sys.delta[j]);
                    if sys.delta[j] < 0.1 * m.hertz.compression_m(p0) {
                        kt.max(k0)
                    } else {
                        kt
                    }
                }
            };
        }
    }
    SpringStiffness { ca, sg, hertz }
}

/// Hertz stiffness at the static wheel load (N/m).
fn hertz_reference_stiffness(sys: &System) -> f64 {
    let m = sys.model;
    m.hertz.stiffness_n_per_m(m.hertz.compression_m(m.static_wheel_load_n()))
}

/// Sparse shape vector of CA spring `c`: +slab modes, −base modes.
fn ca_vector(sys: &System, c: usize, a: &mut Vec<(usize, f64)>) {
    let m = sys.model;
    let l = &m.layout;
    let d = sys.dofs;
    let (ns, nb) = (m.ns, m.nb);
    let ncps = l.ca_local_m.len();
    let spb = l.slabs_per_base;
    let (s, cl) = (c / ncps, c % ncps);
    let b = s / spb;
    let r = (s % spb) * ncps + cl;
    a.clear();
    a.extend((0..ns).map(|kk| (d.slab + s * ns + kk, m.slab_ca[cl * ns + kk])));
    a.extend((0..nb).map(|kk| (d.base + b * nb + kk, -m.base_ca[r * nb + kk])));
}

/// Sparse shape vector of subgrade spring `jg`: base modes.
fn sg_vector(sys: &System, jg: usize, a: &mut Vec<(usize, f64)>) {
    let m = sys.model;
    let nsgp = m.layout.sg_local_m.len();
    let nb = m.nb;
    let (b, j) = (jg / nsgp, jg % nsgp);
    a.clear();
    a.extend((0..nb).map(|kk| (sys.dofs.base + b * nb + kk, m.base_sg[j * nb + kk])));
}

/// Shape vector of Hertz spring `j`: +wheel, −rail modes under the wheel.
fn hertz_vector(sys: &System, j: usize, a: &mut Vec<(usize, f64)>) {
    a.clear();
    a.push((sys.dofs.vehicle + 6 + j, 1.0));
    if sys.config.flexible_track {
        let nm = sys.model.nm;
        a.extend((0..nm).map(|kk| (kk, -sys.yw[j * nm + kk])));
    }
}

/// Tangent stiffness K = −∂F/∂x at the state last passed to `accelerations` (its scratch
/// buffers hold the spring extensions).
pub(crate) fn tangent(sys: &System, active: ActiveSet) -> DMatrix<f64> {
    let m = sys.model;
    let d = sys.dofs;
    let n = d.n;
    let mut k = DMatrix::<f64>::zeros(n, n);
    let st = spring_stiffness(sys, active);
    let mut a: Vec<(usize, f64)> = Vec::with_capacity(m.nm + 2 * m.nb.max(m.ns) + 2);
    if sys.config.flexible_track {
        let nt = m.track_dofs();
        k.view_mut((0, 0), (nt, nt)).copy_from(m.track_tangent());
        for c in 0..sys.f_ca.len() {
            ca_vector(sys, c, &mut a);
            add_rank1(&mut k, st.ca[c], &a);
        }
        for jg in 0..sys.f_sg.len() {
            sg_vector(sys, jg, &mut a);
            add_rank1(&mut k, st.sg[jg], &a);
        }
    }
    if sys.config.vehicle {
        let vp = &m.vehicle;
        let o = d.vehicle;
        let (lc, lt) = (vp.half_bogie_spacing_m, vp.half_wheelbase_m);
        for (i, s) in [lc, -lc].into_iter().enumerate() {
            add_rank1(&mut k, vp.secondary_stiffness_n_per_m, &[(o, 1.0), (o + 1, s), (o + 2 + 2 * i, -1.0)]);
            for (jj, r) in [lt, -lt].into_iter().enumerate() {
                let w = 2 * i + jj;
                add_rank1(
                    &mut k,
                    vp.primary_stiffness_n_per_m,
                    &[(o + 2 + 2 * i, 1.0), (o + 3 + 2 * i, r), (o + 6 + w, -1.0)],
                );
            }
        }
        for j in 0..4 {
            hertz_vector(sys, j, &mut a);
            add_rank1(&mut k, st.hertz[j], &a);
        }
    }
    k
}

/// Damping matrix C (the velocity counterpart of [`tangent`] with every support active):
/// fasteners, CA mortar, subgrade and suspension dampers. Hertz contact has no damping.
pub(crate) fn damping_matrix(sys: &System) -> DMatrix<f64> {
    let m = sys.model;
    let d = sys.dofs;
    let mut c = DMatrix::<f64>::zeros(d.n, d.n);
    let mut a: Vec<(usize, f64)> = Vec::new();
    if sys.config.flexible_track {
        let l = &m.layout;
        let (nm, ns) = (m.nm, m.ns);
        let nfps = l.fastener_local_m.len();
        for i in 0..l.n_fasteners() {
            let (s, p) = (i / nfps, i % nfps);
            a.clear();
            a.extend((0..nm).map(|kk| (kk, m.rail_fast[i * nm + kk])));
            a.extend((0..ns).map(|kk| (d.slab + s * ns + kk, -m.slab_fast[p * ns + kk])));
            add_rank1(&mut c, m.cp, &a);
        }
        for i in 0..sys.f_ca.len() {
            ca_vector(sys, i, &mut a);
            add_rank1(&mut c, m.cca, &a);
        }
        for j in 0..sys.f_sg.len() {
            sg_vector(sys, j, &mut a);
            add_rank1(&mut c, m.csg, &a);
        }
    }
    if sys.config.vehicle {
        let vp = &m.vehicle;
        let o = d.vehicle;
        let (lc, lt) = (vp.half_bogie_spacing_m, vp.half_wheelbase_m);
        for (i, s) in [lc, -lc].into_iter().enumerate() {
            add_rank1(&mut c, vp.secondary_damping_n_s_per_m, &[(o, 1.0), (o + 1, s), (o + 2 + 2 * i, -1.0)]);
            for (jj, r) in [lt, -lt].into_iter().enumerate() {
                add_rank1(
                    &mut c,
                    vp.primary_damping_n_s_per_m,
                    &[(o + 2 + 2 * i, 1.0), (o + 3 + 2 * i, r), (o + 6 + 2 * i + jj, -1.0)],
                );
            }
        }
    }
    c
}

/// The reference tangent K0 of a flexible-track configuration (all supports active, Hertz at
/// the static wheel load, vehicle at `solver.car_start_m`) factorised once per model, with
impl StaticBasis {
    pub(crate) fn new(model: &super::system::Model, vehicle: bool) -> Option<Self> {
        let cfg = super::system::Config { flexible_track: true, vehicle, self_weight: true };
        let car = model.solver.car_start_m;
        let mut sys = System::new(model, cfg, 1.0, car, crate::model::Settlement::None);
        let n = sys.dofs.n;
        let x = vec![0.0; n];
        let mut acc = vec![0.0; n];
        sys.accelerations(0.0, &x, &x.clone(), &mut acc);
        let k0 = tangent(&sys, ActiveSet::All);
        let chol = k0.cholesky()?;
        let t0 = sys.dofs.slab;
        let nt = sys.dofs.vehicle - t0;
        let mut e = DMatrix::<f64>::zeros(n, nt);
        for j in 0..nt {
            e[(t0 + j, j)] = 1.0;
        }
        let w = chol.solve(&e);
        let nh = if vehicle { 4 } else { 0 };
        let mut ah = DMatrix::<f64>::zeros(n, nh);
        let mut a = Vec::new();
        for j in 0..nh {
            hertz_vector(&sys, j, &mut a);
            for &(i, v) in &a {
                ah[(i, j)] += v;
            }
        }
        let wh = chol.solve(&ah);
        Some(Self { chol, t0, w, ah, wh, kh0: hertz_reference_stiffness(&sys), car_x_m: car })
    }

    /// The Newton step K⁻¹ f for the current active set of `sys`, or `None` if the small
    /// system is singular (the caller then factorises K directly).
    fn step(&self, sys: &System, active: ActiveSet, f: &[f64]) -> Option<DVector<f64>> {
        let m = sys.model;
        let st = spring_stiffness(sys, active);
        // Coordinates touched by slack supports, and C_S = ΔK on them.
        let mut pos = vec![usize::MAX; sys.dofs.n];
        let mut sdofs: Vec<usize> = Vec::new();
        let mut terms: Vec<(f64, Vec<(usize, f64)>)> = Vec::new();
        let mut a = Vec::new();
        for c in 0..st.ca.len() {
            if st.ca[c] != m.kca {
                ca_vector(sys, c, &mut a);
                terms.push((st.ca[c] - m.kca, a.clone()));
            }
        }
        for j in 0..st.sg.len() {
            if st.sg[j] != m.ksg {
                sg_vector(sys, j, &mut a);
                terms.push((st.sg[j] - m.ksg, a.clone()));
            }
        }
        for (_, v) in &terms {
            for &(i, _) in v {
                if pos[i] == usize::MAX {
                    pos[i] = sdofs.len();
                    sdofs.push(i);
                }
            }
        }
        let rs = sdofs.len();
        let nh = self.ah.ncols();
        let r = rs + nh;
        let y = self.chol.solve(&DVector::from_column_slice(f));
        if r == 0 {
            return Some(y);
        }
        let mut c = DMatrix::<f64>::zeros(r, r);
        for (dk, v) in &terms {
            for &(i, vi) in v {
                for &(j, vj) in v {
                    c[(pos[i], pos[j])] += dk * vi * vj;
                }
            }
        }
        for j in 0..nh {
            c[(rs + j, rs + j)] = st.hertz[j] - self.kh0;
        }
        // W_U = K0⁻¹ U with U = [E_S, A_H]; G = Uᵀ W_U; z = Uᵀ y.
        let wu = DMatrix::from_fn(self.w.nrows(), r, |i, j| {
            if j < rs {
                self.w[(i, sdofs[j] - self.t0)]
            } else {
                self.wh[(i, j - rs)]
            }
        });
        let mut g = DMatrix::<f64>::zeros(r, r);
        let mut z = DVector::<f64>::zeros(r);
        for i in 0..r {
            if i < rs {
                z[i] = y[sdofs[i]];
                for j in 0..r {
                    g[(i, j)] = wu[(sdofs[i], j)];
                }
            } else {
                let col = self.ah.column(i - rs);
                z[i] = col.dot(&y);
                for j in 0..r {
                    g[(i, j)] = col.dot(&wu.column(j));
                }
            }
        }
        let mut mat = &c * &g;
        for i in 0..r {
            mat[(i, i)] += 1.0;
        }
        let rhs = &c * &z;
        let w = mat.lu().solve(&rhs)?;
        let dx = y - wu * w;
        dx.iter().all(|v| v.is_finite()).then_some(dx)
    }
}

impl super::system::Model {
    /// The factorised reference tangent of the configuration with or without the vehicle
    /// (built on first use, shared by every run of the model).
    pub(crate) fn static_basis(&self, vehicle: bool) -> Option<&StaticBasis> {
        self.static_basis[usize::from(vehicle)].get_or_init(|| StaticBasis::new(self, vehicle)).as_ref()
    }

    /// The constant part of the track tangent stiffness: modal stiffnesses of rail, slabs and
    /// bases, and the bilateral fasteners. Built once per model.
    pub(crate) fn track_tangent(&self) -> &DMatrix<f64> {
        self.track_tangent.get_or_init(|| {
            let m = self;
            let l = &m.layout;
            let (nm, ns, nb) = (m.nm, m.ns, m.nb);
            let nt = m.track_dofs();
            let slab0 = nm;
            let base0 = nm + l.n_slabs * ns;
            let mut k = DMatrix::<f64>::zeros(nt, nt);
            for i in 0..nm {
                k[(i, i)] += m.rail_omega2[i];
            }
            for s in 0..l.n_slabs {
                for j in 0..ns {
                    k[(slab0 + s * ns + j, slab0 + s * ns + j)] += m.slab_omega2[j];
                }
            }
            for b in 0..l.n_bases {
                for j in 0..nb {
                    k[(base0 + b * nb + j, base0 + b * nb + j)] += m.base_omega2[j];
                }
            }
            // Rail–rail block kp Yᵀ Y as one matrix product, the rest rank one per fastener.
            let nf = l.n_fasteners();
            let y = DMatrix::from_row_slice(nf, nm, &m.rail_fast);
            let yty = y.transpose() * &y;
            k.view_mut((0, 0), (nm, nm)).zip_apply(&yty, |a, b| *a += m.kp * b);
            let nfps = l.fastener_local_m.len();
            for i in 0..nf {
                let (s, p) = (i / nfps, i % nfps);
                for kk in 0..ns {
                    let xs = m.slab_fast[p * ns + kk];
                    let col = slab0 + s * ns + kk;
                    for r in 0..nm {
                        let v = -m.kp * m.rail_fast[i * nm + r] * xs;
                        k[(r, col)] += v;
                        k[(col, r)] += v;
                    }
                    for kk2 in 0..ns {
                        k[(col, slab0 + s * ns + kk2)] += m.kp * xs * m.slab_fast[p * ns + kk2];
                    }
                }
            }
            k
        })
    }
}

/// Solve F(x) = 0 at time `t` from the initial guess `x0`.
pub fn solve_static(sys: &mut System, t: f64, x0: Vec<f64>) -> Result<StaticSolution, SimError> {
    solve_static_with(sys, t, x0, true)
}

/// [`solve_static`] with the choice of the low-rank Newton step (`false`: factorise the full
/// tangent at every iteration; the tests compare both).
pub fn solve_static_with(sys: &mut System, t: f64, x0: Vec<f64>, low_rank: bool) -> Result<StaticSolution, SimError> {
    let n = sys.dofs.n;
    let mass = sys.mass_diag();
    let tol = sys.model.solver.static_tolerance_n;
    let max_it = sys.model.solver.static_max_iterations;
    let mut x = x0;
    let mut f = vec![0.0; n];
    forces(sys, t, &x, &mass, &mut f);
    let mut res = residual_n(sys, &f);
    let basis = if low_rank && sys.config.flexible_track && t == 0.0 {
        sys.model.static_basis(sys.config.vehicle).filter(|b| !sys.config.vehicle || b.car_x_m == sys.car_x0_m)
    } else {
        None
    };
    for it in 0..max_it {
        // The residual uses the true one-sided forces: a wrong active set in the last step
        // leaves a residual of k·Δ at every spring it got wrong, so a small residual means
        // an equilibrium.
        if res <= tol {
            return Ok(StaticSolution { x, residual_n: res, iterations: it });
        }
        let active = ActiveSet::Current;
        let low_rank = basis.and_then(|b| b.step(sys, active, &f));
        let dx = if let Some(dx) = low_rank {
            dx
        } else {
            let kmat = tangent(sys, active);
            let rhs = DVector::from_column_slice(&f);
            match kmat.clone().cholesky() {
                Some(ch) => ch.solve(&rhs),
                None => kmat.lu().solve(&rhs).ok_or_else(|| SimError::StaticNotConverged {
                    iterations: it,
                    residual_n: res,
                    reason: "the tangent stiffness is singular: some part of the track (or the vehicle) \
                         has no support"
                        .into(),
                })?,
            }
        };
        // Damped Newton on the potential energy Π (convex: linear springs, max(0,Δ)² for the
        // one-sided supports, δ^{5/2} for Hertz, F = −∇Π): the Newton direction descends Π
        // because K is positive definite, and Armijo backtracking on Π rules out the
        // active-set cycling of plain semi-smooth Newton.
        let pi0 = potential_energy(sys, t, &x, &mut f);
        forces(sys, t, &x, &mass, &mut f);
        let slope: f64 = f.iter().zip(dx.iter()).map(|(a, b)| a * b).sum();
        let res0 = res;
        let x_old = x.clone();
        let mut alpha = 1.0;
        loop {
            for ((xi, xo), di) in x.iter_mut().zip(&x_old).zip(dx.iter()) {
                *xi = xo + alpha * di;
            }
            let pi = potential_energy(sys, t, &x, &mut f);
            forces(sys, t, &x, &mass, &mut f);
            let rounding = 1e-12 * pi0.abs().max(pi.abs());
            let armijo = pi <= pi0 - 1e-4 * alpha * slope;
            let flat = (pi - pi0).abs() <= rounding && residual_n(sys, &f) < res0;
            if armijo || flat || alpha < 1e-6 {
                break;
            }
            alpha *= 0.5;
        }
        res = residual_n(sys, &f);
        if !res.is_finite() {
            break;
        }
    }
    if res <= tol {
        return Ok(StaticSolution { x, residual_n: res, iterations: max_it });
    }
    Err(SimError::StaticNotConverged {
        iterations: max_it,
        residual_n: res,
        reason: "the active set of one-sided supports kept changing or the residual stayed above \
                 solver.static_tolerance_n"
            .into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{CosineTrough, Settlement};
    use crate::solver::system::{Config, Model};

    /// The Woodbury Newton step gives the same static state as factorising the full tangent.
    #[test]
    fn low_rank_step_matches_full_factorisation() {
        let model = Model::default_model();
        let x0 = model.layout.trough_start_for_position(3).unwrap();
        let c = CosineTrough { start_m: x0, wavelength_m: 8.0, amplitude_m: 0.03 };
        for vehicle in [false, true] {
            let cfg = Config { flexible_track: true, vehicle, self_weight: true };
            let mut a = System::new(&model, cfg, 1.0, model.solver.car_start_m, Settlement::Cosine(c));
            let mut b = a.clone();
            let n = a.dofs.n;
            let sa = solve_static_with(&mut a, 0.0, vec![0.0; n], true).unwrap();
            let sb = solve_static_with(&mut b, 0.0, vec![0.0; n], false).unwrap();
            let scale = sb.x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (xa, xb) in sa.x.iter().zip(&sb.x) {
                assert!((xa - xb).abs() < 1e-9 * scale, "{xa} vs {xb}");
            }
            for (fa, fb) in a.f_f.iter().zip(&b.f_f) {
                assert!((fa - fb).abs() < 1e-3, "fastener {fa} vs {fb}");
            }
        }
    }
}
