//! Static equilibrium of the coupled system: the state of the track at rest on the settled
//! subgrade under every self-weight (and, when present, the vehicle's weight), before the
//! train moves (the seed's key point, Fig. 1b).
//!
//! The problem is nonlinear (one-sided CA mortar and subgrade springs, Hertz contact). It is
//! solved by a semi-smooth Newton method: at each iterate the tangent stiffness is assembled
//! with the springs that are in compression, the Hertz springs linearised, and the linear step
//! solved with a dense Cholesky factorisation. With a fixed active set the problem is linear,
//! so the iteration ends when the active set stops changing and the residual is below the
//! tolerance.

use nalgebra::{DMatrix, DVector};

use super::integrator::SecondOrderSystem;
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
    /// Springs in compression now (Δ > 0); `boundary` also counts Δ = 0 as active.
    Current {
        /// Count springs exactly at zero extension as active.
        boundary: bool,
    },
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
        let lever = [1.0, vp.half_bogie_spacing_m, 1.0, vp.half_wheelbase_m, 1.0, vp.half_wheelbase_m, 1.0, 1.0, 1.0, 1.0];
        for k in 0..VEHICLE_DOFS {
            r = r.max(f[d.vehicle + k].abs() / lever[k]);
        }
    }
    r
}

/// Add k a aᵀ for a sparse vector a given as (index, value) pairs.
fn add_rank1(kmat: &mut DMatrix<f64>, k: f64, a: &[(usize, f64)]) {
    for &(i, ai) in a {
        for &(j, aj) in a {
            kmat[(i, j)] += k * ai * aj;
        }
    }
}

/// Tangent stiffness K = −∂F/∂x at the state last passed to `accelerations` (its scratch
/// buffers hold the spring extensions).
pub(crate) fn tangent(sys: &System, active: ActiveSet) -> DMatrix<f64> {
    let m = sys.model;
    let d = sys.dofs;
    let n = d.n;
    let mut k = DMatrix::<f64>::zeros(n, n);
    let is_active = |e: f64| match active {
        ActiveSet::All => true,
        ActiveSet::Current { boundary } => e > 0.0 || (boundary && e == 0.0),
    };
    let mut a: Vec<(usize, f64)> = Vec::with_capacity(m.nm + 2 * m.nb.max(m.ns) + 2);
    if sys.config.flexible_track {
        let l = &m.layout;
        let (ns, nb) = (m.ns, m.nb);
        let nt = m.track_dofs();
        let kt = m.track_tangent();
        k.view_mut((0, 0), (nt, nt)).copy_from(kt);
        let ncps = l.ca_local_m.len();
        let nsgp = l.sg_local_m.len();
        let spb = l.slabs_per_base;
        for c in 0..sys.f_ca.len() {
            if !is_active(sys.zs_ca[c] - sys.zb_ca[c]) {
                continue;
            }
            let (s, cl) = (c / ncps, c % ncps);
            let b = s / spb;
            let r = (s % spb) * ncps + cl;
            a.clear();
            a.extend((0..ns).map(|kk| (d.slab + s * ns + kk, m.slab_ca[cl * ns + kk])));
            a.extend((0..nb).map(|kk| (d.base + b * nb + kk, -m.base_ca[r * nb + kk])));
            add_rank1(&mut k, m.kca, &a);
        }
        for jg in 0..sys.f_sg.len() {
            if !is_active(sys.zb_sg[jg] - sys.z_set_sg[jg]) {
                continue;
            }
            let (b, j) = (jg / nsgp, jg % nsgp);
            a.clear();
            a.extend((0..nb).map(|kk| (d.base + b * nb + kk, m.base_sg[j * nb + kk])));
            add_rank1(&mut k, m.ksg, &a);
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
        // Hertz: a floor at the stiffness of the static wheel load keeps the first Newton
        // steps (from a state without contact) well posed.
        let p0 = m.static_wheel_load_n();
        let k0 = m.hertz.stiffness_n_per_m(m.hertz.compression_m(p0));
        for j in 0..4 {
            let kh = match active {
                ActiveSet::All => k0,
                ActiveSet::Current { .. } => {
                    let kt = m.hertz.stiffness_n_per_m(sys.delta[j]);
                    if sys.delta[j] < 0.1 * m.hertz.compression_m(p0) {
                        kt.max(k0)
                    } else {
                        kt
                    }
                }
            };
            a.clear();
            a.push((o + 6 + j, 1.0));
            if sys.config.flexible_track {
                let nm = m.nm;
                a.extend((0..nm).map(|kk| (kk, -sys.yw[j * nm + kk])));
            }
            add_rank1(&mut k, kh, &a);
        }
    }
    k
}

impl super::system::Model {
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

/// Signature of the active set, to detect when it stops changing.
fn active_signature(sys: &System) -> Vec<bool> {
    let mut s = Vec::with_capacity(sys.f_ca.len() + sys.f_sg.len() + 4);
    s.extend((0..sys.f_ca.len()).map(|c| sys.zs_ca[c] - sys.zb_ca[c] > 0.0));
    s.extend((0..sys.f_sg.len()).map(|j| sys.zb_sg[j] - sys.z_set_sg[j] > 0.0));
    if sys.config.vehicle {
        s.extend(sys.delta.iter().map(|&d| d > 0.0));
    }
    s
}

/// Solve F(x) = 0 at time `t` from the initial guess `x0`.
pub fn solve_static(sys: &mut System, t: f64, x0: Vec<f64>) -> Result<StaticSolution, SimError> {
    let n = sys.dofs.n;
    let mass = sys.mass_diag();
    let tol = sys.model.solver.static_tolerance_n;
    let max_it = sys.model.solver.static_max_iterations;
    let mut x = x0;
    let mut f = vec![0.0; n];
    forces(sys, t, &x, &mass, &mut f);
    let mut res = residual_n(sys, &f);
    let mut prev_sig: Option<Vec<bool>> = None;
    for it in 0..max_it {
        let sig = active_signature(sys);
        if res <= tol && prev_sig.as_ref() == Some(&sig) {
            return Ok(StaticSolution { x, residual_n: res, iterations: it });
        }
        let kmat = tangent(sys, ActiveSet::Current { boundary: it == 0 });
        let rhs = DVector::from_column_slice(&f);
        let dx = match kmat.clone().cholesky() {
            Some(ch) => ch.solve(&rhs),
            None => kmat.lu().solve(&rhs).ok_or_else(|| SimError::StaticNotConverged {
                iterations: it,
                residual_n: res,
                reason: "the tangent stiffness is singular: some part of the track (or the vehicle) \
                         has no support"
                    .into(),
            })?,
        };
        for (xi, di) in x.iter_mut().zip(dx.iter()) {
            *xi += di;
        }
        prev_sig = Some(sig);
        forces(sys, t, &x, &mass, &mut f);
        res = residual_n(sys, &f);
        if !res.is_finite() {
            break;
        }
    }
    let sig = active_signature(sys);
    if res <= tol && prev_sig.as_ref() == Some(&sig) {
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
