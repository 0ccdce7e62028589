//! The coupled system with finite-element slabs and bases ([`super::fe`]): its static
//! equilibrium and its time step.
//!
//! **Unknowns.** The rail is the paper's simply supported modal beam (eq. 2, mass-normalised
//! modes q_k); each base section with its slabs is a finite-element body (nodal w, θ); the
//! vehicle has Zhai's 10 degrees of freedom. Springs: fasteners between rail and slab (eq. 7),
//! CA mortar between slab and base (eq. 7, no tension), subgrade between base and the settled
//! ground (eq. 8, no tension), Hertz contact between wheels and rail.
//!
//! **Static equilibrium** (the track at rest on the settled subgrade, with or without the
//! vehicle standing on it). The vehicle is statically determinate on its suspension, so every
//! wheel carries P0. The fastener forces f are the unknowns of a dense system of the size of
//! the fastener count: with the rail's static compliance at the fasteners H_r = Y Ω⁻² Yᵀ (exact
//! for the retained modes) and each section's compliance G_s at its fasteners (banded
//! factorisation), compatibility of the fasteners reads (I/k_p + H_r + G) f = z_r⁰ − u_f⁰. The
//! one-sided springs are found by a primal–dual active-set iteration (each iterate linear and
//! solved exactly), which ends when no spring changes state.
//!
//! **Time step.** Newmark's average-acceleration rule (β = ¼, γ = ½, unconditionally stable and
//! without numerical damping) for every body's own stiffness — the rail's modal stiffness ω_k²,
//! the beam elements together with the CA mortar and subgrade springs and dampers, the vehicle
//! suspension — and for the four Hertz contacts, which are solved together with the rail and
//! the vehicle by a 4 × 4 Newton iteration each step. Only the fastener forces are explicit,
//! evaluated from the Newmark predictors (the implicit–explicit partition of Hughes & Liu): the
//! step is then limited only by the fastener springs and dampers on the masses they connect
//! (see [`explicit_limit`]), not by the stiffest beam mode or contact, and it is chosen for
//! accuracy. One-sided springs are switched within the step until their state agrees with the
//! solution at its end.

use nalgebra::{DMatrix, SMatrix, SVector};

use super::config::FeMass;
use super::fe::{Band, Band4, FeData, SectionStatic};
use super::railfft::RailDftBuffers;
use super::stability::omega_crit_predictor;
use super::system::Model;
use crate::error::SimError;
use crate::model::{RailProfile, Settlement};

type M10 = SMatrix<f64, 10, 10>;
type V10 = SVector<f64, 10>;

/// Highest frequency (rad/s) of the explicit part (fastener springs on the rail modes and the
/// slab nodes, with the diagonal of the slab's inverse mass at the fasteners) and the
/// stability limit of the time step (s) with the fastener damping.
pub fn explicit_limit(model: &Model, fe: &FeData) -> (f64, f64) {
    let nf = model.layout.n_fasteners();
    let nm = model.nm;
    let per = fe.mesh.fastener_dof.len();
    // Flexibility of the masses seen by the fastener forces: Y Yᵀ (unit modal masses) plus
    // (M⁻¹)_dd of the slab at each fastener (the coupling between fasteners through a
    // consistent mass is below 1 % of the diagonal on the default slab).
    let y = &model.rail_fast;
    let inv_mass = fastener_inverse_mass(model, fe);
    let mut flex = DMatrix::<f64>::zeros(nf, nf);
    for i in 0..nf {
        for j in 0..=i {
            let s: f64 = (0..nm).map(|k| y[i * nm + k] * y[j * nm + k]).sum();
            flex[(i, j)] = s;
            flex[(j, i)] = s;
        }
        flex[(i, i)] += inv_mass[i % per];
    }
    let lam = flex.symmetric_eigenvalues().iter().cloned().fold(0.0, f64::max);
    let omega = (model.kp * lam).sqrt();
    let xi = model.cp * lam / (2.0 * omega);
    (omega, omega_crit_predictor(xi) / omega)
}

/// (M⁻¹)_dd at the fastener dofs of a section: 1/m of the lumped node, or the diagonal of the
/// inverse consistent mass matrix (larger: a consistent mass resists a point force less).
fn fastener_inverse_mass(model: &Model, fe: &FeData) -> Vec<f64> {
    let mesh = &fe.mesh;
    match model.solver.fe_mass {
        FeMass::Lumped => mesh.fastener_dof.iter().map(|&d| 1.0 / mesh.mass[d]).collect(),
        FeMass::Consistent => {
            let mut m = mesh.m_consistent.clone();
            m.factor().expect("the consistent mass matrix is positive definite");
            mesh.fastener_dof
                .iter()
                .map(|&d| {
                    let mut e = vec![0.0; mesh.n];
                    e[d] = 1.0;
                    m.solve(&mut e);
                    e[d]
                })
                .collect()
        }
    }
}

/// Which loads and springs a scenario has.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeConfig {
    /// Track layers carry their self-weight (else the conventional linear model).
    pub self_weight: bool,
    /// The vehicle stands on / runs over the track.
    pub vehicle: bool,
}

/// Static solve statistics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeStaticInfo {
    /// Largest residual force of the equilibrium equations (N).
    pub residual_n: f64,
    /// Active-set iterations.
    pub iterations: usize,
}

/// Where a section's right-hand side, then its solution, is during a step: lane `l` of the
/// group's side-by-side `rhs4` (its first solve, [`Band4::solve`]) or the single-section
/// `rhs` (its further iterations alone). Entry i is at `i * stride + offset` of the flat
/// buffer.
#[derive(Debug, Clone, Copy)]
enum Slot {
    Four(usize),
    Single,
}

impl Slot {
    /// The flat buffer the slot lies in, its offset and its stride.
    fn of<'b>(self, rhs4: &'b mut [[f64; 4]], rhs: &'b mut [f64]) -> (&'b mut [f64], usize, usize) {
        match self {
            Slot::Four(lane) => (rhs4.as_flattened_mut(), lane, 4),
            Slot::Single => (rhs, 0, 1),
        }
    }
}

/// One scenario on the finite-element track: state, scratch buffers and outputs.
#[derive(Debug, Clone)]
pub struct FeTrack<'m> {
    /// The model.
    pub model: &'m Model,
    fe: &'m FeData,
    cfg: FeConfig,
    n_sec: usize,
    nd: usize,
    /// Self-weight of a section per degree of freedom, g w (N; zero without self-weight).
    weight_load_n: Vec<f64>,
    /// Self-weight load of each rail mode (zero without self-weight).
    rail_weight_load: Vec<f64>,
    /// Settlement at each subgrade spring (m).
    pub z_set_sg: Vec<f64>,
    ca_one_sided: bool,
    sg_one_sided: Vec<bool>,
    /// CA springs in contact.
    pub ca_active: Vec<bool>,
    /// Subgrade springs in contact.
    pub sg_active: Vec<bool>,
    /// Rail modal displacements, velocities, accelerations.
    pub q: Vec<f64>,
    qv: Vec<f64>,
    qa: Vec<f64>,
    /// Section nodal displacements (section-major), velocities, accelerations.
    pub u: Vec<f64>,
    uv: Vec<f64>,
    ua: Vec<f64>,
    /// Vehicle displacements, velocities, accelerations ([`super::system`] order).
    pub xv: [f64; 10],
    vv: [f64; 10],
    /// Vehicle accelerations.
    pub av: [f64; 10],
    // ---- outputs (the names of `System`) ----
    /// Rail displacement at the fasteners (m).
    pub zr_f: Vec<f64>,
    vr_f: Vec<f64>,
    /// Slab displacement at the fasteners (m).
    pub zs_f: Vec<f64>,
    vs_f: Vec<f64>,
    /// Fastener forces, compression positive (N).
    pub f_f: Vec<f64>,
    /// Slab / base displacement at the CA springs (m).
    pub zs_ca: Vec<f64>,
    /// Base displacement at the CA springs (m).
    pub zb_ca: Vec<f64>,
    /// CA forces, compression positive (N).
    pub f_ca: Vec<f64>,
    /// Base displacement at the subgrade springs (m).
    pub zb_sg: Vec<f64>,
    /// Subgrade forces (N).
    pub f_sg: Vec<f64>,
    /// Wheel positions (m).
    pub xw: [f64; 4],
    /// Rail displacement under the wheels (m).
    pub zrw: [f64; 4],
    /// Rail surface profile under the wheels (m).
    pub z0w: [f64; 4],
    /// Hertz compressions (m).
    pub delta: [f64; 4],
    /// Wheel–rail forces (N).
    pub p: [f64; 4],
    // ---- scenario ----
    /// Train speed (m/s).
    pub speed_m_s: f64,
    /// Car-body centre at t = 0 (m).
    pub car_x0_m: f64,
    wheel_offsets_m: [f64; 4],
    /// Rail irregularity / defects under the wheels.
    pub rail_profile: Option<std::sync::Arc<RailProfile>>,
    // ---- time stepping ----
    /// Time step (s).
    pub dt: f64,
    /// Time (s).
    pub t: f64,
    /// Steps taken.
    pub steps: u64,
    /// Per time-step size (0: the step, 1: the substep used while CA springs switch).
    sd: [StepData; 2],
    cur: usize,
    substeps: u64,
    /// Elapsed time in substeps.
    ticks: u64,
    pending_small: u64,
    snap: Option<Box<Snapshot>>,
    rail_w: Vec<f64>,
    av_inv: M10,
    kv: M10,
    cv: M10,
    fv: V10,
    freeze_ahead_m: f64,
    active_sections: usize,
    rail_buf: Option<RailDftBuffers>,
    yw: Vec<f64>,
    tmp_q: Vec<f64>,
    tmp_qv: Vec<f64>,
    /// Right-hand side (then solution) of a section iterating alone ([`Slot::Single`]).
    rhs: Vec<f64>,
    /// Right-hand sides (then solutions) of a group's first solve, four sections side by
    /// side (`rhs4[i][lane]`, [`Slot::Four`]), for [`Band4::solve`].
    rhs4: Vec<[f64; 4]>,
    /// Scratch: a4 u + a2 v + a of four sections side by side, for the mass products.
    mtmp4: Vec<[f64; 4]>,
    /// The step's right-hand sides of up to four sections before the spring dampers and
    /// fastener forces, side by side (`rhs04[i][lane]`).
    rhs04: Vec<[f64; 4]>,
    /// Step the sections in groups of four (true; false steps them one at a time, for the
    /// test that compares the two).
    group_sections: bool,
    /// Step with the AVX2 build of the step (`step_raw_avx2`; true where the processor has
    /// AVX2, false elsewhere and for the test that compares the two builds; never read on
    /// other targets than x86-64).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    wide_simd: bool,
    /// Refactorise a section from the first row a spring switch changed (true; false always
    /// refactorises whole, for the test that compares the two).
    partial_refactor: bool,
    /// Scratch: a section's effective matrix after a spring switch, for the refactorisation.
    k_changed: Band,
    /// Active-set iterations that did not settle within a step (kept as the last iterate).
    pub unsettled_steps: u64,
    /// CA springs that changed state (count over the run).
    pub ca_flips: u64,
    /// Steps redone in substeps because CA springs switched.
    pub substepped: u64,
    last_residual_n: f64,
}

/// Factorisations and constants of one time-step size.
#[derive(Debug, Clone, Default)]
struct StepData {
    dt: f64,
    keff: Vec<Band>,
    /// The rows of section s's factor `keff[s]` from `stale_from[s]` on are out of date
    /// (`usize::MAX`: up to date; 0: all of it).
    stale_from: Vec<usize>,
    /// The factors of sections 4g .. 4g + 3 side by side (group g), for the solves in fours
    /// (a lane without a current factor is never read into a result).
    keff4: Vec<Band4>,
    /// Section s's lane of its group in `keff4` is out of date (its factor was remade).
    stale4: Vec<bool>,
    rail_w: Vec<f64>,
    av_inv: M10,
}

/// The state before a step, to redo it in substeps.
#[derive(Debug, Clone)]
struct Snapshot {
    q: Vec<f64>,
    qv: Vec<f64>,
    qa: Vec<f64>,
    u: Vec<f64>,
    uv: Vec<f64>,
    ua: Vec<f64>,
    xv: [f64; 10],
    vv: [f64; 10],
    av: [f64; 10],
    delta: [f64; 4],
    ca_active: Vec<bool>,
    sg_active: Vec<bool>,
    active_sections: usize,
}

impl<'m> FeTrack<'m> {
    /// A scenario; `car_x0_m` places the vehicle (ignored without one).
    pub fn new(
        model: &'m Model,
        fe: &'m FeData,
        cfg: FeConfig,
        speed_m_s: f64,
        car_x0_m: f64,
        settlement: &Settlement,
    ) -> Self {
        let l = &model.layout;
        let n_sec = l.n_bases;
        let nd = fe.mesh.n;
        let nf = l.n_fasteners();
        let nca = l.ca_x_m.len();
        let nsg = l.sg_x_m.len();
        let nm = model.nm;
        let z_set_sg: Vec<f64> = l.sg_x_m.iter().map(|&x| settlement.depth_m(x)).collect();
        let sg_one_sided = z_set_sg.iter().map(|&z| cfg.self_weight || z > 0.0).collect();
        let sw = if cfg.self_weight { 1.0 } else { 0.0 };
        Self {
            model,
            fe,
            cfg,
            n_sec,
            nd,
            weight_load_n: fe.mesh.weight.iter().map(|w| sw * model.solver.gravity_m_s2 * w).collect(),
            rail_weight_load: model.rail_grav.iter().map(|r| sw * r).collect(),
            z_set_sg,
            ca_one_sided: cfg.self_weight,
            sg_one_sided,
            ca_active: vec![true; nca],
            sg_active: vec![true; nsg],
            q: vec![0.0; nm],
            qv: vec![0.0; nm],
            qa: vec![0.0; nm],
            u: vec![0.0; n_sec * nd],
            uv: vec![0.0; n_sec * nd],
            ua: vec![0.0; n_sec * nd],
            xv: [0.0; 10],
            vv: [0.0; 10],
            av: [0.0; 10],
            zr_f: vec![0.0; nf],
            vr_f: vec![0.0; nf],
            zs_f: vec![0.0; nf],
            vs_f: vec![0.0; nf],
            f_f: vec![0.0; nf],
            zs_ca: vec![0.0; nca],
            zb_ca: vec![0.0; nca],
            f_ca: vec![0.0; nca],
            zb_sg: vec![0.0; nsg],
            f_sg: vec![0.0; nsg],
            xw: [0.0; 4],
            zrw: [0.0; 4],
            z0w: [0.0; 4],
            delta: [0.0; 4],
            p: [0.0; 4],
            speed_m_s,
            car_x0_m,
            wheel_offsets_m: model.vehicle.wheel_offsets_m(),
            rail_profile: None,
            dt: 0.0,
            t: 0.0,
            steps: 0,
            sd: [StepData::default(), StepData::default()],
            cur: 0,
            substeps: 1,
            ticks: 0,
            pending_small: 0,
            snap: None,
            rail_w: vec![0.0; nm],
            av_inv: M10::zeros(),
            kv: M10::zeros(),
            cv: M10::zeros(),
            fv: V10::zeros(),
            freeze_ahead_m: f64::INFINITY,
            active_sections: n_sec,
            rail_buf: model.rail_dft.as_ref().map(|d| d.buffers()),
            yw: vec![0.0; 4 * nm],
            tmp_q: vec![0.0; nm],
            tmp_qv: vec![0.0; nm],
            rhs: vec![0.0; nd],
            rhs4: vec![[0.0; 4]; nd],
            mtmp4: vec![[0.0; 4]; nd],
            rhs04: vec![[0.0; 4]; nd],
            group_sections: true,
            wide_simd: has_avx2(),
            partial_refactor: true,
            k_changed: Band::zeros(0, 0),
            unsettled_steps: 0,
            ca_flips: 0,
            substepped: 0,
            last_residual_n: f64::NAN,
        }
    }

    /// Start from another scenario's static state (same model and settlement), e.g. the track
    /// without the vehicle as the first iterate of the state with it.
    pub fn warm_start_from(&mut self, other: &FeTrack<'_>) {
        self.ca_active.copy_from_slice(&other.ca_active);
        self.sg_active.copy_from_slice(&other.sg_active);
    }

    /// Rail at the fasteners from rail coordinates (dense or FFT).
    #[inline(always)]
    fn rail_at_fasteners(&mut self, q: &[f64], qd: &[f64]) {
        let m = self.model;
        let nm = m.nm;
        match (&m.rail_dft, &mut self.rail_buf) {
            (Some(dft), Some(buf)) => dft.forward(buf, q, qd, &mut self.zr_f, &mut self.vr_f),
            _ => {
                for i in 0..self.zr_f.len() {
                    let row = &m.rail_fast[i * nm..(i + 1) * nm];
                    self.zr_f[i] = row.iter().zip(q).map(|(a, b)| a * b).sum();
                    self.vr_f[i] = row.iter().zip(qd).map(|(a, b)| a * b).sum();
                }
            }
        }
    }

    /// out += scale Σ_i f_i Y_k(x_i) (rail modal loads of fastener forces).
    #[inline(always)]
    fn rail_loads_add(&mut self, scale: f64, out: &mut [f64]) {
        let m = self.model;
        let nm = m.nm;
        match (&m.rail_dft, &mut self.rail_buf) {
            (Some(dft), Some(buf)) => dft.backward_add(buf, &self.f_f, scale, out),
            _ => {
                for i in 0..self.f_f.len() {
                    let fi = scale * self.f_f[i];
                    for (o, y) in out.iter_mut().zip(&m.rail_fast[i * nm..(i + 1) * nm]) {
                        *o += fi * y;
                    }
                }
            }
        }
    }

    #[inline(always)]
    fn wheel_positions(&mut self, t: f64) {
        let xc = self.car_x0_m + self.speed_m_s * t;
        for j in 0..4 {
            self.xw[j] = xc + self.wheel_offsets_m[j];
            self.z0w[j] = self.rail_profile.as_ref().map_or(0.0, |p| p.at(self.xw[j]));
        }
    }

    /// Y_k(x_w) for the four wheels (Chebyshev recurrence, as in `System`).
    fn rail_shapes_at_wheels(&mut self) {
        let m = self.model;
        m.rail.shapes_at4(&self.xw, m.nm, &mut self.yw);
    }

    /// Section stiffness with the active springs, plus `mass_fac` × the mass and the spring
    /// dampers times `cfac` (and the fastener springs if `fasteners`), not factorised.
    fn section_stiffness(&self, s: usize, mass_fac: f64, cfac: f64, fasteners: bool) -> Band {
        let mut k = Band::zeros(0, 0);
        self.assemble_section(s, mass_fac, cfac, fasteners, &mut k);
        k
    }

    /// [`Self::section_stiffness`] into `k`, reusing its storage (no allocation once `k` has
    /// held a section matrix: the time step refactorises after every change of a one-sided
    /// spring). Leaves `k` unfactorised.
    fn assemble_section(&self, s: usize, mass_fac: f64, cfac: f64, fasteners: bool, k: &mut Band) {
        let m = self.model;
        let mesh = &self.fe.mesh;
        k.assign_unfactored(&mesh.k_beam);
        if mass_fac != 0.0 {
            if m.solver.fe_mass == FeMass::Consistent {
                for (kk, mm) in k.a.iter_mut().zip(&mesh.m_consistent.a) {
                    *kk += mass_fac * mm;
                }
            } else {
                for (i, mi) in mesh.mass.iter().enumerate() {
                    k.add(i, i, mass_fac * mi);
                }
            }
        }
        let nca = mesh.ca_dofs.len();
        let nsg = mesh.sg_dof.len();
        let (kc, kg) = (m.kca + cfac * m.cca, m.ksg + cfac * m.csg);
        for (c, &(ds, db)) in mesh.ca_dofs.iter().enumerate() {
            if self.ca_active[s * nca + c] {
                k.add(ds, ds, kc);
                k.add(db, db, kc);
                k.add(ds, db, -kc);
            }
        }
        for (j, &db) in mesh.sg_dof.iter().enumerate() {
            if self.sg_active[s * nsg + j] {
                k.add(db, db, kg);
            }
        }
        if fasteners {
            for &d in &mesh.fastener_dof {
                k.add(d, d, m.kp);
            }
        }
    }

    fn all_active(&self, s: usize) -> bool {
        let nca = self.fe.mesh.ca_dofs.len();
        let nsg = self.fe.mesh.sg_dof.len();
        self.ca_active[s * nca..(s + 1) * nca].iter().all(|&a| a)
            && self.sg_active[s * nsg..(s + 1) * nsg].iter().all(|&a| a)
    }

    /// Static response of section s (free, or `held` by its fasteners to a fixed rail) to unit
    /// loads at the fasteners, with the current active set.
    fn section_static(&self, s: usize, held: bool) -> Result<SectionStatic, SimError> {
        let k = self.section_stiffness(s, 0.0, 0.0, held);
        SectionStatic::new(k, &self.fe.mesh.fastener_dof).map_err(|row| SimError::StaticNotConverged {
            iterations: 0,
            residual_n: f64::NAN,
            reason: format!("base section {} has lost its support (stiffness singular at dof {row})", s + 1),
        })
    }

    /// Solve the static equilibrium (with the vehicle if the configuration has one, standing
    /// at `car_x0_m`), filling the state and the outputs. The active-set iteration starts from
    /// the current contact state; should it cycle, the settlement is applied in increments
    /// (8, then 32), each started from the contact state of the previous one.
    pub fn solve_static(&mut self) -> Result<FeStaticInfo, SimError> {
        let (ca0, sg0) = (self.ca_active.clone(), self.sg_active.clone());
        let first = self.solve_static_once();
        if !matches!(first, Err(SimError::StaticNotConverged { .. })) || self.z_set_sg.iter().all(|&z| z == 0.0) {
            return first;
        }
        let full = self.z_set_sg.clone();
        let mut total = match &first {
            Err(SimError::StaticNotConverged { iterations, .. }) => *iterations,
            _ => 0,
        };
        let mut last = first;
        for n in [8usize, 32] {
            self.ca_active.copy_from_slice(&ca0);
            self.sg_active.copy_from_slice(&sg0);
            let mut ok = true;
            for k in 1..=n {
                let f = k as f64 / n as f64;
                for (z, zf) in self.z_set_sg.iter_mut().zip(&full) {
                    *z = zf * f;
                }
                if k == n {
                    self.z_set_sg.copy_from_slice(&full);
                }
                match self.solve_static_once() {
                    Ok(info) => total += info.iterations,
                    Err(e) => {
                        if let SimError::StaticNotConverged { iterations, .. } = &e {
                            total += iterations;
                        }
                        last = Err(e);
                        ok = false;
                        break;
                    }
                }
            }
            self.z_set_sg.copy_from_slice(&full);
            if ok {
                return Ok(FeStaticInfo { residual_n: self.last_residual_n, iterations: total });
            }
        }
        last
    }

    /// One active-set iteration from the current contact state.
    fn solve_static_once(&mut self) -> Result<FeStaticInfo, SimError> {
        let m = self.model;
        let fe = self.fe;
        let mesh = &fe.mesh;
        let (nd, n_sec, nm) = (self.nd, self.n_sec, m.nm);
        let nf = self.zr_f.len();
        let per = mesh.fastener_dof.len();
        let nca = mesh.ca_dofs.len();
        let nsg = mesh.sg_dof.len();
        let g = m.solver.gravity_m_s2;
        let p0 = m.static_wheel_load_n();
        // The free rail (no fasteners) under its weight and the wheel loads.
        let mut q0: Vec<f64> = self.rail_weight_load.clone();
        if self.cfg.vehicle {
            self.wheel_positions(0.0);
            self.rail_shapes_at_wheels();
            for j in 0..4 {
                for k in 0..nm {
                    q0[k] += p0 * self.yw[j * nm + k];
                }
            }
        }
        for k in 0..nm {
            q0[k] /= m.rail_omega2[k];
        }
        let zero = vec![0.0; nm];
        self.rail_at_fasteners(&q0, &zero);
        // The rail on rigid supports (slabs held fixed): (H_r + I/k_p) f* = z_r⁰, z_r* = f*/k_p.
        // The free rail's deflection z_r⁰ is huge (a 120 m span under its weight); working
        // with corrections to this supported state keeps every number of the order of the
        // result.
        let z0 = nalgebra::DVector::from_column_slice(&self.zr_f);
        let fstar = fe.rail_on_rigid_supports.solve(&z0);
        let zstar = &fstar / m.kp;
        let mut secs: Vec<Option<SectionStatic>> = vec![None; n_sec];
        let mut u0 = vec![0.0; n_sec * nd];
        let mut f = vec![0.0; nf];
        let max_it = m.solver.static_max_iterations;
        let mut iterations = 0;
        let mut converged = false;
        let mut work = Vec::new();
        // Sections are taken free (their supports alone carry them) unless a slab or base has
        // lost every support in an iterate; then they are held by their fasteners.
        let mut held = false;
        while iterations < max_it {
            iterations += 1;
            // Sections: factorisation, unit-load columns and the response to their weight.
            let mut singular = false;
            for s in 0..n_sec {
                if secs[s].is_none() {
                    let r = if self.all_active(s) && !held {
                        // Shared by every section with all springs active; an error (a section
                        // that its springs cannot carry) goes the way of any other section's.
                        match fe.all_active.get() {
                            Some(x) => Ok(x.clone()),
                            None => self.section_static(s, false).map(|x| fe.all_active.get_or_init(|| x).clone()),
                        }
                    } else {
                        self.section_static(s, held)
                    };
                    match r {
                        Ok(x) => secs[s] = Some(x),
                        Err(e) if held => return Err(e),
                        Err(_) => {
                            singular = true;
                            break;
                        }
                    }
                }
                let ss = secs[s].as_ref().expect("set");
                let r = &mut u0[s * nd..(s + 1) * nd];
                r.copy_from_slice(&self.weight_load_n);
                for (j, &db) in mesh.sg_dof.iter().enumerate() {
                    if self.sg_active[s * nsg + j] {
                        r[db] += m.ksg * self.z_set_sg[s * nsg + j];
                    }
                }
                ss.factor.solve_refined(&ss.k, r, &mut work);
            }
            if singular {
                held = true;
                secs.iter_mut().for_each(|x| *x = None);
                iterations -= 1;
                continue;
            }
            if !held {
                // Fastener compatibility (I/k_p + H_r + G) f = z_r⁰ − u_f⁰ (G: compliance of the
                // free sections at their fasteners), symmetric positive definite.
                let mut a = DMatrix::<f64>::zeros(nf, nf);
                let mut b = nalgebra::DVector::<f64>::zeros(nf);
                for i in 0..nf {
                    for j in 0..nf {
                        a[(i, j)] = fe.hr[i * nf + j];
                    }
                    a[(i, i)] += 1.0 / m.kp;
                    let (s, li) = (i / per, i % per);
                    b[i] = z0[i] - u0[s * nd + mesh.fastener_dof[li]];
                }
                for s in 0..n_sec {
                    let ss = secs[s].as_ref().expect("set");
                    for i in 0..per {
                        for j in 0..per {
                            a[(s * per + i, s * per + j)] += ss.g[i * per + j];
                        }
                    }
                }
                match a.cholesky() {
                    Some(ch) => {
                        let fv = ch.solve(&b);
                        f.copy_from_slice(fv.as_slice());
                        for s in 0..n_sec {
                            let ss = secs[s].as_ref().expect("set");
                            let u = &mut self.u[s * nd..(s + 1) * nd];
                            u.copy_from_slice(&u0[s * nd..(s + 1) * nd]);
                            for j in 0..per {
                                let fj = f[s * per + j];
                                for (ui, c) in u.iter_mut().zip(&ss.cols[j * nd..(j + 1) * nd]) {
                                    *ui += fj * c;
                                }
                            }
                        }
                    }
                    None => {
                        held = true;
                        secs.iter_mut().for_each(|x| *x = None);
                        continue;
                    }
                }
            } else {
                // Fastener forces: with the sections' stiffness seen through their fasteners
                // T = k_p I − k_p² G (G: compliance at the fasteners of the section held by its
                // fasteners) and the rail z_r = z_r⁰ − H_r f, f = T z_r − k_p u_f⁰ becomes
                // (I + T H_r) f = T z_r⁰ − k_p u_f⁰ (eigenvalues ≥ 1: T H_r is similar to a PSD matrix).
                let mut t = DMatrix::<f64>::zeros(nf, nf);
                for s in 0..n_sec {
                    let ss = secs[s].as_ref().expect("set");
                    for i in 0..per {
                        for j in 0..per {
                            t[(s * per + i, s * per + j)] = -m.kp * m.kp * ss.g[i * per + j];
                        }
                        t[(s * per + i, s * per + i)] += m.kp;
                    }
                }
                let hr = DMatrix::from_row_slice(nf, nf, &fe.hr);
                let mut a = &t * &hr;
                for i in 0..nf {
                    a[(i, i)] += 1.0;
                }
                // f = f* + δf, z_r = z_r* − H_r δf: (I + T H_r) δf = T z_r* − k_p u_f⁰ − f*.
                let mut b = &t * &zstar - &fstar;
                for i in 0..nf {
                    let (s, li) = (i / per, i % per);
                    b[i] -= m.kp * u0[s * nd + mesh.fastener_dof[li]];
                }
                let dfv = a.lu().solve(&b).ok_or_else(|| SimError::StaticNotConverged {
                    iterations,
                    residual_n: f64::NAN,
                    reason: "the fastener compatibility matrix is singular".into(),
                })?;
                let zr = &zstar - &hr * &dfv;
                // Displacements and fastener forces.
                for s in 0..n_sec {
                    let ss = secs[s].as_ref().expect("set");
                    let u = &mut self.u[s * nd..(s + 1) * nd];
                    u.copy_from_slice(&u0[s * nd..(s + 1) * nd]);
                    for j in 0..per {
                        let zj = m.kp * zr[s * per + j];
                        for (ui, c) in u.iter_mut().zip(&ss.cols[j * nd..(j + 1) * nd]) {
                            *ui += zj * c;
                        }
                    }
                    for j in 0..per {
                        let i = s * per + j;
                        f[i] = m.kp * (zr[i] - u[mesh.fastener_dof[j]]);
                    }
                }
            }
            // New active sets (the next iterate tries the free sections again).
            if held {
                held = false;
                secs.iter_mut().for_each(|x| *x = None);
            }
            let mut changed = false;
            for s in 0..n_sec {
                let u = &self.u[s * nd..(s + 1) * nd];
                let mut sec_changed = false;
                if self.ca_one_sided {
                    for (c, &(ds, db)) in mesh.ca_dofs.iter().enumerate() {
                        let act = u[ds] - u[db] > 0.0;
                        if act != self.ca_active[s * nca + c] {
                            self.ca_active[s * nca + c] = act;
                            sec_changed = true;
                        }
                    }
                }
                for (j, &db) in mesh.sg_dof.iter().enumerate() {
                    let jj = s * nsg + j;
                    if self.sg_one_sided[jj] {
                        let act = u[db] - self.z_set_sg[jj] > 0.0;
                        if act != self.sg_active[jj] {
                            self.sg_active[jj] = act;
                            sec_changed = true;
                        }
                    }
                }
                if sec_changed {
                    secs[s] = None;
                    changed = true;
                }
            }
            if !changed {
                converged = true;
                break;
            }
        }
        // Rail: q = Ω⁻² (loads − Yᵀ f).
        self.f_f.copy_from_slice(&f);
        let mut load = vec![0.0; nm];
        self.rail_loads_add(-1.0, &mut load);
        for k in 0..nm {
            self.q[k] = q0[k] + load[k] / m.rail_omega2[k];
        }
        self.qv.fill(0.0);
        self.qa.fill(0.0);
        self.uv.fill(0.0);
        self.ua.fill(0.0);
        let q = self.q.clone();
        self.rail_at_fasteners(&q, &zero);
        self.update_support_outputs(0..n_sec);
        // Residuals: fastener law and section equilibrium.
        let mut res = 0.0f64;
        for i in 0..nf {
            res = res.max((self.f_f[i] - m.kp * (self.zr_f[i] - self.zs_f[i])).abs());
        }
        for s in 0..n_sec {
            let mut r = vec![0.0; nd];
            mesh.k_beam.mul_add(&self.u[s * nd..(s + 1) * nd], &mut r);
            for i in 0..nd {
                r[i] -= self.weight_load_n[i];
            }
            for (c, &(ds, db)) in mesh.ca_dofs.iter().enumerate() {
                let fc = self.f_ca[s * nca + c];
                r[ds] += fc;
                r[db] -= fc;
            }
            for (j, &db) in mesh.sg_dof.iter().enumerate() {
                r[db] += self.f_sg[s * nsg + j];
            }
            for j in 0..per {
                r[mesh.fastener_dof[j]] -= self.f_f[s * per + j];
            }
            res = res.max(r.iter().step_by(2).fold(0.0, |a: f64, x| a.max(x.abs())));
        }
        // The vehicle on its suspension (statically determinate: every wheel carries P0).
        if self.cfg.vehicle {
            let v = &m.vehicle;
            let dz = m.hertz.compression_m(p0);
            for j in 0..4 {
                self.zrw[j] = (0..nm).map(|k| self.yw[j * nm + k] * self.q[k]).sum();
                self.delta[j] = dz;
                self.p[j] = p0;
                self.xv[6 + j] = self.zrw[j] + self.z0w[j] + dz;
            }
            let fp = p0 - v.wheelset_mass_kg * g;
            let fs = 0.5 * v.car_body_mass_kg * g;
            let (lt, lc) = (v.half_wheelbase_m, v.half_bogie_spacing_m);
            for i in 0..2 {
                let (w0, w1) = (self.xv[6 + 2 * i], self.xv[7 + 2 * i]);
                self.xv[2 + 2 * i] = 0.5 * (w0 + w1) + fp / v.primary_stiffness_n_per_m;
                self.xv[3 + 2 * i] = (w0 - w1) / (2.0 * lt);
            }
            self.xv[0] = 0.5 * (self.xv[2] + self.xv[4]) + fs / v.secondary_stiffness_n_per_m;
            self.xv[1] = (self.xv[2] - self.xv[4]) / (2.0 * lc);
            self.vv = [0.0; 10];
            self.av = [0.0; 10];
        }
        if !converged {
            return Err(SimError::StaticNotConverged {
                iterations,
                residual_n: res,
                reason: "the set of CA mortar and subgrade springs in contact keeps changing".into(),
            });
        }
        self.last_residual_n = res;
        Ok(FeStaticInfo { residual_n: res, iterations })
    }

    /// Spring displacements and forces of sections in `range` from the state.
    #[inline(always)]
    fn update_support_outputs(&mut self, range: std::ops::Range<usize>) {
        let m = self.model;
        let mesh = &self.fe.mesh;
        let nd = self.nd;
        let per = mesh.fastener_dof.len();
        let nca = mesh.ca_dofs.len();
        let nsg = mesh.sg_dof.len();
        for s in range {
            let u = &self.u[s * nd..(s + 1) * nd];
            let v = &self.uv[s * nd..(s + 1) * nd];
            for (j, &d) in mesh.fastener_dof.iter().enumerate() {
                self.zs_f[s * per + j] = u[d];
                self.vs_f[s * per + j] = v[d];
            }
            for (c, &(ds, db)) in mesh.ca_dofs.iter().enumerate() {
                let i = s * nca + c;
                self.zs_ca[i] = u[ds];
                self.zb_ca[i] = u[db];
                self.f_ca[i] = if self.ca_active[i] { m.kca * (u[ds] - u[db]) + m.cca * (v[ds] - v[db]) } else { 0.0 };
            }
            for (j, &db) in mesh.sg_dof.iter().enumerate() {
                let i = s * nsg + j;
                self.zb_sg[i] = u[db];
                self.f_sg[i] = if self.sg_active[i] { m.ksg * (u[db] - self.z_set_sg[i]) + m.csg * v[db] } else { 0.0 };
            }
        }
    }

    /// Prepare the time stepping from the static state: time step `dt`, `substeps` per step
    /// while CA springs switch (1 = never), effective matrices, the implicit vehicle, and the
    /// sections frozen ahead of the train.
    pub fn start_dynamics(&mut self, dt: f64, substeps: usize, freeze_ahead_m: f64) -> Result<(), SimError> {
        let m = self.model;
        self.t = 0.0;
        self.steps = 0;
        self.ticks = 0;
        self.substeps = substeps.max(1) as u64;
        // Vehicle: M, K, C of Zhai's 10-DOF model.
        let v = &m.vehicle;
        let g = m.solver.gravity_m_s2;
        let mass = v.dof_masses();
        let (lc, lt) = (v.half_bogie_spacing_m, v.half_wheelbase_m);
        let mut k = M10::zeros();
        let mut c = M10::zeros();
        let mut add = |b: V10, kk: f64, cc: f64| {
            k += b * b.transpose() * kk;
            c += b * b.transpose() * cc;
        };
        for (i, s) in [lc, -lc].into_iter().enumerate() {
            let mut b = V10::zeros();
            b[0] = 1.0;
            b[1] = s;
            b[2 + 2 * i] = -1.0;
            add(b, v.secondary_stiffness_n_per_m, v.secondary_damping_n_s_per_m);
            for (jj, r) in [lt, -lt].into_iter().enumerate() {
                let mut b = V10::zeros();
                b[2 + 2 * i] = 1.0;
                b[3 + 2 * i] = r;
                b[6 + 2 * i + jj] = -1.0;
                add(b, v.primary_stiffness_n_per_m, v.primary_damping_n_s_per_m);
            }
        }
        let mut fv = V10::zeros();
        for i in 0..10 {
            if i % 2 == 0 || i >= 6 {
                fv[i] = mass[i] * g;
            }
        }
        for (level, h) in [dt, dt / self.substeps as f64].into_iter().enumerate() {
            // (M + h/2 C + h²/4 K)⁻¹ of the vehicle, the rail's implicit factors.
            let mut a = k * (h * h / 4.0) + c * (h / 2.0);
            for i in 0..10 {
                a[(i, i)] += mass[i];
            }
            let av_inv = a
                .try_inverse()
                .ok_or_else(|| SimError::Unstable { time_s: 0.0, what: "vehicle effective matrix singular".into() })?;
            let rail_w = (0..m.nm).map(|kk| 1.0 / (1.0 + m.rail_omega2[kk] * h * h / 4.0)).collect();
            self.sd[level] = StepData {
                dt: h,
                keff: vec![Band::zeros(0, 0); self.n_sec],
                stale_from: vec![0; self.n_sec],
                keff4: vec![Band4::zeros(self.nd, self.fe.mesh.w); self.n_sec.div_ceil(4)],
                stale4: vec![true; self.n_sec],
                rail_w,
                av_inv,
            };
        }
        self.kv = k;
        self.cv = c;
        self.fv = fv;
        self.select(0);
        self.freeze_ahead_m = freeze_ahead_m;
        self.active_sections = self.n_sec;
        if freeze_ahead_m.is_finite() && self.cfg.vehicle {
            self.active_sections = 0;
            self.update_active_sections();
        }
        Ok(())
    }

    /// Use the factors of step size `level`.
    #[inline(always)]
    fn select(&mut self, level: usize) {
        if self.cur != level || self.dt != self.sd[level].dt {
            let sd = &self.sd[level];
            self.dt = sd.dt;
            self.rail_w.copy_from_slice(&sd.rail_w);
            self.av_inv = sd.av_inv;
            self.cur = level;
        }
    }

    /// The effective matrix of section s for the current step size and active set: when a
    /// spring switched, refactorised from the first row it changed ([`Band::refactor_from`],
    /// the bits of a full factorisation).
    fn ensure_keff(&mut self, s: usize) {
        let c = self.cur;
        let r0 = self.sd[c].stale_from[s];
        if r0 != usize::MAX {
            let (mf, cf) = (4.0 / (self.dt * self.dt), 2.0 / self.dt);
            // In place: the matrix's storage is reused (the hot path allocates nothing).
            let mut k = std::mem::replace(&mut self.sd[c].keff[s], Band::zeros(0, 0));
            let ok = if r0 == 0 || k.ut.is_empty() || !self.partial_refactor {
                self.assemble_section(s, mf, cf, false, &mut k);
                k.factor().is_ok()
            } else {
                let mut changed = std::mem::replace(&mut self.k_changed, Band::zeros(0, 0));
                self.assemble_section(s, mf, cf, false, &mut changed);
                let ok = k.refactor_from(r0, &changed).is_ok();
                self.k_changed = changed;
                ok
            };
            if !ok {
                k = Band::zeros(0, 0);
            }
            self.sd[c].keff[s] = k;
            self.sd[c].stale_from[s] = usize::MAX;
            self.sd[c].stale4[s] = true;
        }
    }

    /// Rows `r0` .. of section s's effective matrices changed (at both step sizes).
    #[inline(always)]
    fn invalidate_from(&mut self, s: usize, r0: usize) {
        for sd in &mut self.sd {
            sd.stale_from[s] = sd.stale_from[s].min(r0);
        }
    }

    fn invalidate(&mut self, s: usize) {
        self.invalidate_from(s, 0);
    }

    fn save(&mut self) {
        match self.snap.as_mut() {
            None => {
                self.snap = Some(Box::new(Snapshot {
                    q: self.q.clone(),
                    qv: self.qv.clone(),
                    qa: self.qa.clone(),
                    u: self.u.clone(),
                    uv: self.uv.clone(),
                    ua: self.ua.clone(),
                    xv: self.xv,
                    vv: self.vv,
                    av: self.av,
                    delta: self.delta,
                    ca_active: self.ca_active.clone(),
                    sg_active: self.sg_active.clone(),
                    active_sections: self.active_sections,
                }))
            }
            Some(b) => {
                b.q.copy_from_slice(&self.q);
                b.qv.copy_from_slice(&self.qv);
                b.qa.copy_from_slice(&self.qa);
                b.u.copy_from_slice(&self.u);
                b.uv.copy_from_slice(&self.uv);
                b.ua.copy_from_slice(&self.ua);
                b.xv = self.xv;
                b.vv = self.vv;
                b.av = self.av;
                b.delta = self.delta;
                b.ca_active.copy_from_slice(&self.ca_active);
                b.sg_active.copy_from_slice(&self.sg_active);
                b.active_sections = self.active_sections;
            }
        }
    }

    fn restore(&mut self) {
        let b = self.snap.take().expect("saved state");
        self.q.copy_from_slice(&b.q);
        self.qv.copy_from_slice(&b.qv);
        self.qa.copy_from_slice(&b.qa);
        self.u.copy_from_slice(&b.u);
        self.uv.copy_from_slice(&b.uv);
        self.ua.copy_from_slice(&b.ua);
        self.xv = b.xv;
        self.vv = b.vv;
        self.av = b.av;
        self.delta = b.delta;
        let nca = self.fe.mesh.ca_dofs.len();
        let nsg = self.fe.mesh.sg_dof.len();
        for s in 0..self.n_sec {
            let same = self.ca_active[s * nca..(s + 1) * nca] == b.ca_active[s * nca..(s + 1) * nca]
                && self.sg_active[s * nsg..(s + 1) * nsg] == b.sg_active[s * nsg..(s + 1) * nsg];
            if !same {
                self.invalidate(s);
            }
        }
        self.ca_active.copy_from_slice(&b.ca_active);
        self.sg_active.copy_from_slice(&b.sg_active);
        self.active_sections = b.active_sections;
        self.snap = Some(b);
    }

    /// Advance one step: the full step, or — when a CA spring switches during it — the same
    /// interval redone in `substeps` substeps, one per call (the state after each is a step
    /// the observers see).
    pub fn step(&mut self) {
        if self.pending_small > 0 {
            self.step_raw(1);
            self.pending_small -= 1;
            return;
        }
        if self.substeps == 1 {
            self.step_raw(0);
            return;
        }
        self.save();
        let flips = self.ca_flips;
        let (ticks, steps, t) = (self.ticks, self.steps, self.t);
        self.step_raw(0);
        if self.ca_flips != flips {
            self.restore();
            (self.ticks, self.steps, self.t) = (ticks, steps, t);
            self.substepped += 1;
            self.step_raw(1);
            self.pending_small = self.substeps - 1;
        }
    }

    /// Elapsed time in substeps (dt / substeps).
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    #[inline(always)]
    fn update_active_sections(&mut self) {
        let l = &self.model.layout;
        let reach = self.car_x0_m + self.speed_m_s * self.t + self.wheel_offsets_m[0] + self.freeze_ahead_m;
        let n = l.base_start_m.partition_point(|&s| s <= reach);
        self.active_sections = n.max(self.active_sections).min(self.n_sec);
    }

    /// One step of size `level` (0: dt, 1: dt / substeps): [`Self::step_raw_body`], on x86-64
    /// built for AVX2 where the processor has it (`wide_simd`), else for the target's
    /// baseline (SSE2 on x86-64).
    fn step_raw(&mut self, level: usize) {
        #[cfg(target_arch = "x86_64")]
        if self.wide_simd {
            // SAFETY: `wide_simd` is true only when the processor reports AVX2 (set in
            // `FeTrack::new` from `has_avx2`; the test that compares the builds sets it only
            // after the same check), the one requirement of `step_raw_avx2`.
            unsafe { self.step_raw_avx2(level) };
            return;
        }
        self.step_raw_body(level);
    }

    /// [`Self::step_raw_body`] compiled with AVX2: the step's loops (inlined into it) run four
    /// f64 lanes per instruction instead of two. Without fused multiply-adds (Rust never
    /// contracts a multiply and an add, and FMA is not enabled) every operation is the same
    /// IEEE operation as in the baseline build, so the results are the same bits
    /// (`avx2_step_is_bit_identical_to_the_baseline_step`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn step_raw_avx2(&mut self, level: usize) {
        self.step_raw_body(level);
    }

    #[inline(always)]
    fn step_raw_body(&mut self, level: usize) {
        self.select(level);
        let m = self.model;
        let nm = m.nm;
        let dt = self.dt;
        let (h2, h4) = (dt / 2.0, dt * dt / 4.0);
        let ticks = self.ticks + if level == 0 { self.substeps } else { 1 };
        let t = ticks as f64 * (self.sd[0].dt / self.substeps as f64);
        self.wheel_positions(t);
        if self.freeze_ahead_m.is_finite() {
            self.t = t;
            self.update_active_sections();
        }
        // 1. Predictors of the rail (in tmp) and the slab nodes at the fasteners; in the same
        //    pass, the rail's accelerations start from its weight and stiffness (step 3).
        let mut a0 = std::mem::take(&mut self.qa);
        for k in 0..nm {
            let qk = self.q[k] + dt * self.qv[k] + h4 * a0[k];
            self.tmp_q[k] = qk;
            self.tmp_qv[k] = self.qv[k] + h2 * a0[k];
            a0[k] = self.rail_weight_load[k] - m.rail_omega2[k] * qk;
        }
        let (tq, tv) = (std::mem::take(&mut self.tmp_q), std::mem::take(&mut self.tmp_qv));
        self.rail_at_fasteners(&tq, &tv);
        let fe = self.fe;
        let mesh = &fe.mesh;
        let nd = self.nd;
        let per = mesh.fastener_dof.len();
        for s in 0..self.active_sections {
            let o = s * nd;
            for (j, &d) in mesh.fastener_dof.iter().enumerate() {
                self.zs_f[s * per + j] = self.u[o + d] + dt * self.uv[o + d] + h4 * self.ua[o + d];
                self.vs_f[s * per + j] = self.uv[o + d] + h2 * self.ua[o + d];
            }
        }
        // 2. Explicit fastener forces (eq. 7).
        for i in 0..self.f_f.len() {
            self.f_f[i] = m.kp * (self.zr_f[i] - self.zs_f[i]) + m.cp * (self.vr_f[i] - self.vs_f[i]);
        }
        // 3. Rail accelerations without the wheels: (1 + ω²dt²/4) a = g_k − Σ f Y − ω² q̃
        //    (the last two terms from step 1).
        self.rail_loads_add(-1.0, &mut a0);
        let (mut a0v, tqv, tvv) = (a0, tq, tv);
        let (a0, tq, tv) = (&mut a0v[..nm], &tqv[..nm], &tvv[..nm]);
        let rail_w = &self.rail_w[..nm];
        // 4. Wheels: rail and wheel displacements at the end of the step as functions of the
        //    contact forces, and the 4 × 4 Newton iteration on the Hertz law.
        if self.cfg.vehicle {
            // One pass over the modes: the factor of the implicit rail, the rail's shapes at
            // the wheels (into `yw`), the rail under each wheel without the contact forces
            // (zr0) and the rail's compliance between the wheels over the step (cmat).
            let mut zr0 = [0.0; 4];
            let mut c = [0.0; 10];
            let mut shapes = m.rail.shapes4(&self.xw);
            let (y0, rest) = self.yw.split_at_mut(nm);
            let (y1, rest) = rest.split_at_mut(nm);
            let (y2, y3) = rest.split_at_mut(nm);
            let y3 = &mut y3[..nm];
            for k in 0..nm {
                let w = rail_w[k];
                a0[k] *= w;
                let y = shapes.next_mode();
                (y0[k], y1[k], y2[k], y3[k]) = (y[0], y[1], y[2], y[3]);
                let zk = tq[k] + h4 * a0[k];
                let yw = [y[0] * w, y[1] * w, y[2] * w, y[3] * w];
                zr0[0] += y[0] * zk;
                zr0[1] += y[1] * zk;
                zr0[2] += y[2] * zk;
                zr0[3] += y[3] * zk;
                c[0] += y[0] * yw[0];
                c[1] += y[1] * yw[0];
                c[2] += y[1] * yw[1];
                c[3] += y[2] * yw[0];
                c[4] += y[2] * yw[1];
                c[5] += y[2] * yw[2];
                c[6] += y[3] * yw[0];
                c[7] += y[3] * yw[1];
                c[8] += y[3] * yw[2];
                c[9] += y[3] * yw[3];
            }
            let mut cmat = [[0.0; 4]; 4];
            let mut n = 0;
            for i in 0..4 {
                for j in 0..=i {
                    cmat[i][j] = h4 * c[n];
                    cmat[j][i] = h4 * c[n];
                    n += 1;
                }
            }
            let xv = V10::from_column_slice(&self.xv);
            let vv = V10::from_column_slice(&self.vv);
            let avn = V10::from_column_slice(&self.av);
            let xp = xv + vv * dt + avn * h4;
            let vp = vv + avn * h2;
            let av0 = self.av_inv * (self.fv - self.kv * xp - self.cv * vp);
            let mut d0 = [0.0; 4];
            let mut s = [[0.0; 4]; 4];
            for i in 0..4 {
                d0[i] = xp[6 + i] + h4 * av0[6 + i] - zr0[i] - self.z0w[i];
                for j in 0..4 {
                    s[i][j] = cmat[i][j] + h4 * self.av_inv[(6 + i, 6 + j)];
                }
            }
            let delta = solve_contacts(&m.hertz, &d0, &s, self.delta);
            self.delta = delta;
            for j in 0..4 {
                self.p[j] = m.hertz.force_n(delta[j]);
            }
            // One pass: the contact loads on the rail modes, the rail corrector (step 5) and the
            // rail at the wheels.
            {
                let p = self.p;
                let [y0, y1, y2, y3] = four_rows(&self.yw, nm);
                let (q, qv) = (&mut self.q[..nm], &mut self.qv[..nm]);
                let mut z = [0.0; 4];
                for k in 0..nm {
                    a0[k] += (p[0] * y0[k] + p[1] * y1[k] + p[2] * y2[k] + p[3] * y3[k]) * rail_w[k];
                    let qk = tq[k] + h4 * a0[k];
                    q[k] = qk;
                    qv[k] = tv[k] + h2 * a0[k];
                    z[0] += y0[k] * qk;
                    z[1] += y1[k] * qk;
                    z[2] += y2[k] * qk;
                    z[3] += y3[k] * qk;
                }
                self.zrw = z;
            }
            let mut ep = V10::zeros();
            for j in 0..4 {
                ep[6 + j] = self.p[j];
            }
            let av = av0 - self.av_inv * ep;
            let xn = xp + av * h4;
            let vn = vp + av * h2;
            self.xv.copy_from_slice(xn.as_slice());
            self.vv.copy_from_slice(vn.as_slice());
            self.av.copy_from_slice(av.as_slice());
        } else {
            // 5. Rail corrector (with the vehicle, in its last pass over the modes above).
            for k in 0..nm {
                a0[k] *= rail_w[k];
                self.q[k] = tq[k] + h4 * a0[k];
                self.qv[k] = tv[k] + h2 * a0[k];
            }
        }
        self.qa = a0v;
        self.tmp_q = tqv;
        self.tmp_qv = tvv;
        // 6. Sections (implicit, with the fastener forces as loads).
        // (each commit updates its section's spring outputs)
        self.step_sections();
        self.steps += 1;
        self.ticks = ticks;
        self.t = t;
    }

    /// Newmark steps of the active sections (implicit, with the fastener forces as loads).
    /// The sections are independent within a step; they are taken four at a time (the last
    /// group two or three, a last single section alone), the first solves of a group side by
    /// side ([`Band4::solve`]: a single solve's operations for each section in the same order,
    /// so the bits of one section at a time, with the dependency chains overlapping). A
    /// section whose one-sided springs switch continues alone ([`Self::iterate_section`]).
    #[inline(always)]
    fn step_sections(&mut self) {
        let n = self.active_sections;
        let mut s = 0;
        // Fours: sections 4g .. 4g + 3 (s stays a multiple of 4 here), solved side by side;
        // the last group may fill only two or three of its lanes.
        while self.group_sections && s + 1 < n {
            let lanes = (n - s).min(4);
            self.section_rhs0_four(s, lanes);
            // Every lane at once: the unused lanes of a group of two or three hold leftover
            // values; each lane is solved on its own and theirs are never read.
            self.rhs4.copy_from_slice(&self.rhs04);
            for lane in 0..lanes {
                self.ensure_keff(s + lane);
                self.section_rhs_add(s + lane, Slot::Four(lane));
            }
            self.solve_four(s, lanes);
            for lane in 0..lanes {
                self.settle_section(s + lane, lane);
            }
            s += lanes;
        }
        for s in s..n {
            self.section_rhs0_four(s, 1);
            if !self.iterate_section(s, 0, 0) {
                self.unsettled_steps += 1;
            }
        }
    }

    /// After the first solve of section s (in lane `lane` of `rhs4`): commit it, or, when its
    /// one-sided springs switch, continue its iterations alone.
    #[inline(always)]
    fn settle_section(&mut self, s: usize, lane: usize) {
        let settled = if let Some(r0) = self.section_springs_switch(s, Slot::Four(lane)) {
            self.invalidate_from(s, r0);
            self.iterate_section(s, lane, 1)
        } else {
            self.commit_section(s, Slot::Four(lane));
            true
        };
        if !settled {
            self.unsettled_steps += 1;
        }
    }

    /// Solve lanes 0..`lanes` of `rhs4` in place with the factors of sections s .. s +
    /// `lanes` (s a multiple of 4, 2 ≤ `lanes` ≤ 4) in one [`Band4::solve`], the group's
    /// out-of-date lanes refreshed first.
    #[inline(always)]
    fn solve_four(&mut self, s: usize, lanes: usize) {
        let sd = &mut self.sd[self.cur];
        let g = &mut sd.keff4[s / 4];
        for lane in 0..lanes {
            if sd.stale4[s + lane] {
                g.set_lane(lane, &sd.keff[s + lane]);
                sd.stale4[s + lane] = false;
            }
        }
        g.solve(&mut self.rhs4);
    }

    /// The Newmark step of section s from its active-set iteration `first` on (the step's
    /// weight and inertia in lane `lane` of `rhs04`), alone in `rhs`: solve, switch the
    /// one-sided springs until consistent (at most 10 iterations in all), commit. Returns
    /// whether the active set settled.
    #[inline(always)]
    fn iterate_section(&mut self, s: usize, lane: usize, first: usize) -> bool {
        for _iter in first..10 {
            self.ensure_keff(s);
            for (r, r0) in self.rhs.iter_mut().zip(&self.rhs04) {
                *r = r0[lane];
            }
            self.section_rhs_add(s, Slot::Single);
            self.sd[self.cur].keff[s].solve(&mut self.rhs);
            match self.section_springs_switch(s, Slot::Single) {
                None => {
                    self.commit_section(s, Slot::Single);
                    return true;
                }
                Some(r0) => self.invalidate_from(s, r0),
            }
        }
        self.commit_section(s, Slot::Single);
        false
    }

    /// Weight and inertia of the Newmark predictor of section s with the lumped mass,
    /// g w + M (a4 u + a2 v + a), into lane `lane` of `rhs04`.
    #[inline(always)]
    fn section_rhs0_lumped(&mut self, s: usize, lane: usize) {
        let nd = self.nd;
        let mesh = &self.fe.mesh;
        let (a4, a2) = (4.0 / (self.dt * self.dt), 4.0 / self.dt);
        let o = s * nd;
        let (u, v, a) = (&self.u[o..o + nd], &self.uv[o..o + nd], &self.ua[o..o + nd]);
        let r0 = &mut self.rhs04[..nd];
        for i in 0..nd {
            r0[i][lane] = self.weight_load_n[i] + mesh.mass[i] * (a4 * u[i] + a2 * v[i] + a[i]);
        }
    }

    /// Weight and inertia of the Newmark predictor, g w + M (a4 u + a2 v + a), of sections
    /// s .. s + `lanes` (1 ≤ `lanes` ≤ 4) into lanes 0..`lanes` of `rhs04`; the consistent
    /// mass products of all of them side by side
    /// ([`SectionMesh::consistent_mass_mul_add4`]: the same bits as one after the other).
    #[inline(always)]
    fn section_rhs0_four(&mut self, s: usize, lanes: usize) {
        if self.model.solver.fe_mass != FeMass::Consistent {
            for lane in 0..lanes {
                self.section_rhs0_lumped(s + lane, lane);
            }
            return;
        }
        let nd = self.nd;
        let (a4, a2) = (4.0 / (self.dt * self.dt), 4.0 / self.dt);
        for (i, (x, y)) in self.mtmp4.iter_mut().zip(&mut self.rhs04).enumerate() {
            *x = [0.0; 4];
            for (lane, v) in x.iter_mut().enumerate().take(lanes) {
                let o = (s + lane) * nd + i;
                *v = a4 * self.u[o] + a2 * self.uv[o] + self.ua[o];
            }
            *y = [self.weight_load_n[i]; 4];
        }
        self.fe.mesh.consistent_mass_mul_add4(&self.mtmp4, &mut self.rhs04);
    }

    /// The right-hand side of section s for its current active set, in its slot: add to the
    /// step's weight and inertia already there the fastener forces and the dampers and
    /// settlement of the springs in contact.
    #[inline(always)]
    fn section_rhs_add(&mut self, s: usize, slot: Slot) {
        let m = self.model;
        let mesh = &self.fe.mesh;
        let nd = self.nd;
        let c2 = 2.0 / self.dt;
        let per = mesh.fastener_dof.len();
        let nca = mesh.ca_dofs.len();
        let nsg = mesh.sg_dof.len();
        let o = s * nd;
        let (u, v) = (&self.u[o..o + nd], &self.uv[o..o + nd]);
        let (r, off, st) = slot.of(&mut self.rhs4, &mut self.rhs);
        for j in 0..per {
            r[mesh.fastener_dof[j] * st + off] += self.f_f[s * per + j];
        }
        for (c, &(ds, db)) in mesh.ca_dofs.iter().enumerate() {
            if self.ca_active[s * nca + c] {
                let x = m.cca * (c2 * (u[ds] - u[db]) + (v[ds] - v[db]));
                r[ds * st + off] += x;
                r[db * st + off] -= x;
            }
        }
        for (j, &db) in mesh.sg_dof.iter().enumerate() {
            let jj = s * nsg + j;
            if self.sg_active[jj] {
                r[db * st + off] += m.csg * (c2 * u[db] + v[db]) + m.ksg * self.z_set_sg[jj];
            }
        }
    }

    /// With the solution d_{n+1} of section s in its slot: switch every one-sided
    /// spring whose state at the end of the step differs from the one assumed. Returns the
    /// smallest dof of the springs that switched (the first row of the section's matrix that
    /// changed), None when none did.
    #[inline(always)]
    fn section_springs_switch(&mut self, s: usize, slot: Slot) -> Option<usize> {
        let m = self.model;
        let mesh = &self.fe.mesh;
        let nd = self.nd;
        let dt = self.dt;
        let (a4, a2) = (4.0 / (dt * dt), 4.0 / dt);
        let nca = mesh.ca_dofs.len();
        let nsg = mesh.sg_dof.len();
        let o = s * nd;
        let (u, v, a) = (&self.u[o..o + nd], &self.uv[o..o + nd], &self.ua[o..o + nd]);
        let (r, off, st) = slot.of(&mut self.rhs4, &mut self.rhs);
        let r = |i: usize| r[i * st + off];
        let mut first: Option<usize> = None;
        let vnew = |i: usize| -> f64 { v[i] + 0.5 * dt * (a[i] + (a4 * (r(i) - u[i]) - a2 * v[i] - a[i])) };
        if self.ca_one_sided {
            for (c, &(ds, db)) in mesh.ca_dofs.iter().enumerate() {
                let gap = r(ds) - r(db);
                let f = m.kca * gap + m.cca * (vnew(ds) - vnew(db));
                let act = (gap > 0.0) & (f > 0.0);
                if act != self.ca_active[s * nca + c] {
                    self.ca_active[s * nca + c] = act;
                    first = Some(first.map_or(ds.min(db), |f| f.min(ds.min(db))));
                    self.ca_flips += 1;
                }
            }
        }
        for (j, &db) in mesh.sg_dof.iter().enumerate() {
            let jj = s * nsg + j;
            if self.sg_one_sided[jj] {
                let e = r(db) - self.z_set_sg[jj];
                let f = m.ksg * e + m.csg * vnew(db);
                let act = (e > 0.0) & (f > 0.0);
                if act != self.sg_active[jj] {
                    self.sg_active[jj] = act;
                    first = Some(first.map_or(db, |f| f.min(db)));
                }
            }
        }
        first
    }

    /// Newmark update of section s from the solution in its slot, and the section's spring
    /// outputs from the new state.
    #[inline(always)]
    fn commit_section(&mut self, s: usize, slot: Slot) {
        let nd = self.nd;
        let dt = self.dt;
        let (a4, a2) = (4.0 / (dt * dt), 4.0 / dt);
        let o = s * nd;
        let (r, off, st) = slot.of(&mut self.rhs4, &mut self.rhs);
        for i in 0..nd {
            let dn = r[i * st + off];
            let an = a4 * (dn - self.u[o + i]) - a2 * self.uv[o + i] - self.ua[o + i];
            self.uv[o + i] += 0.5 * dt * (self.ua[o + i] + an);
            self.ua[o + i] = an;
            self.u[o + i] = dn;
        }
        self.update_support_outputs(s..s + 1);
    }

    /// Car body vertical acceleration at the centre and above the two bogies (m/s²).
    pub fn car_accelerations(&self) -> (f64, [f64; 2]) {
        let lc = self.model.vehicle.half_bogie_spacing_m;
        let (ac, ab) = (self.av[0], self.av[1]);
        (ac, [ac + lc * ab, ac - lc * ab])
    }
}

/// Whether the processor has AVX2 (for the AVX2 build of the time step, `step_raw_avx2`).
fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The four wheels' rows (n values each) of a wheel-major table.
#[inline(always)]
fn four_rows(y: &[f64], n: usize) -> [&[f64]; 4] {
    [&y[..n], &y[n..2 * n], &y[2 * n..3 * n], &y[3 * n..4 * n]]
}

/// Solve δ = δ⁰ − S H(δ) for the four Hertz compressions (Newton, from `start`).
#[inline(always)]
fn solve_contacts(h: &super::contact::Hertz, d0: &[f64; 4], s: &[[f64; 4]; 4], start: [f64; 4]) -> [f64; 4] {
    let mut d = start;
    for _ in 0..60 {
        let mut res = [0.0; 4];
        let mut jac = SMatrix::<f64, 4, 4>::identity();
        let mut hv = [0.0; 4];
        let mut hd = [0.0; 4];
        for j in 0..4 {
            hv[j] = h.force_n(d[j]);
            hd[j] = h.stiffness_n_per_m(d[j]);
        }
        for i in 0..4 {
            let mut r = d[i] - d0[i];
            for j in 0..4 {
                r += s[i][j] * hv[j];
                jac[(i, j)] += s[i][j] * hd[j];
            }
            res[i] = r;
        }
        let rv = SVector::<f64, 4>::from_column_slice(&res);
        let step = match jac.lu().solve(&rv) {
            Some(x) => x,
            None => break,
        };
        let mut big = 0.0f64;
        for j in 0..4 {
            d[j] -= step[j];
            big = big.max(step[j].abs());
        }
        if big < 1e-15 {
            break;
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::CosineTrough;

    /// Every state of two tracks, bit for bit: nodes, rail modes and vehicle (displacements,
    /// velocities, accelerations), wheel, mortar and subgrade forces, contact states, counts.
    fn assert_same_state(a: &FeTrack, b: &FeTrack, at: &str) {
        let same =
            |x: &[f64], y: &[f64]| x.len() == y.len() && x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits());
        let arrays: [(&str, &[f64], &[f64]); 14] = [
            ("slab and base nodes", &a.u, &b.u),
            ("their velocities", &a.uv, &b.uv),
            ("their accelerations", &a.ua, &b.ua),
            ("rail modes", &a.q, &b.q),
            ("rail velocities", &a.qv, &b.qv),
            ("rail accelerations", &a.qa, &b.qa),
            ("vehicle", &a.xv, &b.xv),
            ("vehicle velocities", &a.vv, &b.vv),
            ("vehicle accelerations", &a.av, &b.av),
            ("wheel forces", &a.p, &b.p),
            ("mortar forces", &a.f_ca, &b.f_ca),
            ("subgrade forces", &a.f_sg, &b.f_sg),
            ("slab at the fasteners", &a.zs_f, &b.zs_f),
            ("rail at the fasteners", &a.zr_f, &b.zr_f),
        ];
        for (what, x, y) in arrays {
            assert!(same(x, y), "{what} differ at {at}");
        }
        assert_eq!(a.ca_active, b.ca_active, "mortar contact at {at}");
        assert_eq!(a.sg_active, b.sg_active, "subgrade contact at {at}");
        assert_eq!((a.ca_flips, a.unsettled_steps), (b.ca_flips, b.unsettled_steps), "switch counts at {at}");
    }

    /// The track of `model` at rest under the vehicle before a deep trough at a slab joint
    /// (350 km/h, λ 8 m, A 20 mm, position 1), with `set` applied before its statics, ready to
    /// step; and its time step.
    fn deep_trough_track<'m>(model: &'m Model, set: impl FnOnce(&mut FeTrack<'m>)) -> (FeTrack<'m>, f64) {
        let fe = model.fe.as_ref().expect("finite elements");
        let x0 = model.layout.trough_start_for_position(1).unwrap();
        let settlement = Settlement::Cosine(CosineTrough { start_m: x0, wavelength_m: 8.0, amplitude_m: 0.02 });
        let dt = model.default_dt(true);
        let cfg = FeConfig { self_weight: true, vehicle: true };
        let mut t = FeTrack::new(model, fe, cfg, 350.0 / 3.6, 25.0, &settlement);
        set(&mut t);
        t.solve_static().unwrap();
        t.start_dynamics(dt, model.solver.ca_substeps, model.solver.freeze_ahead_m).unwrap();
        (t, dt)
    }

    #[test]
    fn avx2_step_is_bit_identical_to_the_baseline_step() {
        // The step built for AVX2 against the baseline (SSE2) build of the same code, at a
        // deep trough where the mortar opens and closes (350 km/h, λ 8 m, position 1, 20 mm),
        // with the consistent and with the lumped mass: every state, every step. The results
        // must not depend on the processor the product runs on.
        if !has_avx2() {
            eprintln!("this processor has no AVX2: only the baseline step exists here, nothing to compare");
            return;
        }
        for mass in [FeMass::Consistent, FeMass::Lumped] {
            let solver = crate::solver::SolverParams { fe_mass: mass, ..Default::default() };
            let model = Model::new(Default::default(), Default::default(), solver).unwrap();
            let (mut a, dt) = deep_trough_track(&model, |t| t.wide_simd = true);
            let (mut b, _) = deep_trough_track(&model, |t| t.wide_simd = false);
            // 0.4 s: the whole vehicle over the trough and 10 m past it.
            for step in 0..(0.4 / dt) as usize {
                a.step();
                b.step();
                assert_same_state(&a, &b, &format!("{mass:?}, step {step}"));
            }
            // What makes the comparison meaningful: the mortar switched (iterations alone,
            // refactorisations) during the comparison.
            assert!(a.ca_flips > 10, "{mass:?}: {} mortar switches", a.ca_flips);
        }
    }

    /// The sections stepped in groups of four, and refactorised from the first row a spring
    /// switch changes, give the bits of the sections stepped one at a time and refactorised
    /// whole (the code before either), at every step of a deep trough at a
    /// slab joint (350 km/h, λ 8 m, A 20 mm, position 1: mortar springs switch in many
    /// sections, and the number of sections the train has reached leaves a partial group or
    /// a single section part of the time).
    #[test]
    fn grouped_sections_are_bit_identical_to_one_at_a_time() {
        let model = Model::default_model();
        let fe = model.fe.as_ref().expect("the default is finite elements");
        let start =
            |grouped: bool| deep_trough_track(&model, |t| (t.group_sections, t.partial_refactor) = (grouped, grouped));
        let ((mut a, dt), (mut b, _)) = (start(true), start(false));
        let (mut odd, mut pair, mut four, mut flips_later_lanes) = (0, 0, 0, 0);
        let nca = fe.mesh.ca_dofs.len();
        // 0.4 s: the whole vehicle over the trough and 10 m past it.
        for step in 0..(0.4 / dt) as usize {
            let before: Vec<bool> = b.ca_active.clone();
            a.step();
            b.step();
            assert_same_state(&a, &b, &format!("step {step}"));
            let n = a.active_sections;
            odd += usize::from(n % 4 == 1);
            pair += usize::from(n % 4 >= 2);
            four += usize::from(n >= 4);
            // Switches in a section that is not the first of its group.
            flips_later_lanes += (0..b.ca_active.len())
                .filter(|&i| i / nca < n && !(i / nca).is_multiple_of(4) && b.ca_active[i] != before[i])
                .count();
        }
        // What makes the comparison meaningful: contact switches in a later lane of a group
        // (its own iterations after the shared solve), and steps with a full four, with a
        // group of two or three and with a section stepped alone.
        assert!(flips_later_lanes > 0 && a.ca_flips > 10, "{flips_later_lanes} / {}", a.ca_flips);
        assert!(odd > 0 && pair > 0 && four > 0, "steps with a single {odd}, a pair {pair}, a four {four}");
    }
}
