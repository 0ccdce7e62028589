//! The coupled vehicle–slab-track system of paper section 2.1: assembly of every force and the
//! equations of motion in the form the explicit integrator needs (accelerations only).
//!
//! Generalised coordinates, displacements positive **downward**:
//! `[rail q_1..q_NM | slab 0: T_1..T_NS | … | base 0: B_1..B_NB | … | vehicle]`, the vehicle being
//! `[Z_c, β_c, Z_t1, β_t1, Z_t2, β_t2, Z_w1, Z_w2, Z_w3, Z_w4]` (bogie 1 and wheel 1 lead; a pitch
//! β moves the point at offset s forward of the centre by s·β). Beam modes are mass-normalised,
//! so the modal masses are 1 and the vehicle masses are the physical ones.
//!
//! [`Model`] holds everything that depends only on the parameters (mode tables, spring
//! constants) and is shared by every run; [`System`] adds one scenario (speed, settlement,
//! switches) and the scratch buffers of the time-step loop, which allocates nothing.

use std::sync::OnceLock;

use nalgebra::DMatrix;

use super::config::SolverParams;
use super::contact::Hertz;
use super::integrator::SecondOrderSystem;
use super::linalg::{axpy, axpy2, dot, dot2};
use super::modes::{FreeFreeBeam, SimplySupportedBeam};
use super::railfft::{RailDft, RailDftBuffers};
use crate::error::ParamError;
use crate::model::{Settlement, TrackLayout, TrackParams, VehicleParams};

/// Number of vehicle degrees of freedom.
pub const VEHICLE_DOFS: usize = 10;

/// Everything that depends only on the vehicle, track and solver parameters.
#[derive(Debug, Clone)]
pub struct Model {
    /// Vehicle parameters.
    pub vehicle: VehicleParams,
    /// Track parameters.
    pub track: TrackParams,
    /// Solver parameters.
    pub solver: SolverParams,
    /// Track geometry.
    pub layout: TrackLayout,
    /// Rail beam (eq. 2).
    pub rail: SimplySupportedBeam,
    /// Slab beam (eq. 3, 5), identical for every slab.
    pub slab: FreeFreeBeam,
    /// Base beam (eq. 4, 6), identical for every section.
    pub base: FreeFreeBeam,
    /// Wheel–rail contact.
    pub hertz: Hertz,
    /// Rail modes NM.
    pub nm: usize,
    /// Modes per slab NS.
    pub ns: usize,
    /// Modes per base section NB.
    pub nb: usize,
    /// ω_k² of the rail modes.
    pub(crate) rail_omega2: Vec<f64>,
    /// Rail modal self-weight loads (eq. 2, last term), with g.
    pub(crate) rail_grav: Vec<f64>,
    /// Y_k(x_i): fastener i × rail mode k, row-major.
    pub(crate) rail_fast: Vec<f64>,
    /// X_k at the fasteners of one slab: point × mode.
    pub(crate) slab_fast: Vec<f64>,
    /// X_k at the CA springs of one slab: point × mode.
    pub(crate) slab_ca: Vec<f64>,
    /// D_k at the CA springs of one base section (slab by slab): point × mode.
    pub(crate) base_ca: Vec<f64>,
    /// D_k at the subgrade springs of one base section: point × mode.
    pub(crate) base_sg: Vec<f64>,
    /// X_k at all points of one slab, mode-major: [mode][fasteners…, CA springs…].
    pub(crate) slab_pts: Vec<f64>,
    /// D_k at all points of one base section, mode-major: [mode][CA springs…, subgrade springs…].
    pub(crate) base_pts: Vec<f64>,
    /// Fast rail sums when the fasteners are equally spaced (else the dense `rail_fast`).
    pub(crate) rail_dft: Option<RailDft>,
    /// Constant part of the track tangent stiffness (beam modes and fasteners), built on demand.
    pub(crate) track_tangent: OnceLock<DMatrix<f64>>,
    /// (ω_max, damped Δt limit) for rigid / flexible track, built on demand.
    pub(crate) stability_cache: [OnceLock<(f64, f64)>; 2],
    /// Factorised reference tangents for the static solves without / with the vehicle.
    pub(crate) static_basis: [OnceLock<Option<super::static_basis::StaticBasis>>; 2],
    /// ω_k² of the slab modes.
    pub(crate) slab_omega2: Vec<f64>,
    /// ω_k² of the base modes.
    pub(crate) base_omega2: Vec<f64>,
    /// Fastener stiffness (N/m) and damping (N·s/m).
    pub kp: f64,
    /// Fastener damping (N·s/m).
    pub cp: f64,
    /// CA spring stiffness per spring (N/m).
    pub kca: f64,
    /// CA spring damping per spring (N·s/m).
    pub cca: f64,
    /// Subgrade spring stiffness per spring (N/m).
    pub ksg: f64,
    /// Subgrade spring damping per spring (N·s/m).
    pub csg: f64,
    /// Area of one CA spring: half-width × tributary length (m²).
    pub ca_area_m2: f64,
    /// Finite-element slabs and bases (`solver.discretisation = finite_element`).
    pub fe: Option<super::fe::FeData>,
}

impl Model {
    /// Validate the parameters and build the mode tables.
    pub fn new(vehicle: VehicleParams, track: TrackParams, solver: SolverParams) -> Result<Self, ParamError> {
        vehicle.validate()?;
        track.validate()?;
        solver.validate()?;
        let layout = TrackLayout::new(&track)?;
        let rail = SimplySupportedBeam {
            length_m: layout.rail_length_m,
            mass_per_length_kg_per_m: track.rail.mass_per_length_kg_per_m,
            bending_stiffness_n_m2: track.rail.youngs_modulus_pa * track.rail.second_moment_m4,
        };
        let s = &track.slab;
        let slab_m = s.density_kg_per_m3 * s.half_width_m * s.thickness_m;
        let slab_ei = s.youngs_modulus_pa * s.half_width_m * s.thickness_m.powi(3) / 12.0;
        let slab = FreeFreeBeam::new(s.length_m, slab_m, slab_ei, solver.slab_modes);
        let b = &track.base;
        let base_m = b.density_kg_per_m3 * b.half_width_m * b.thickness_m;
        let base_ei = b.youngs_modulus_pa * b.half_width_m * b.thickness_m.powi(3) / 12.0;
        let base = FreeFreeBeam::new(layout.base_length_m, base_m, base_ei, solver.base_modes);
        let nm = solver.rail_modes_per_bay * layout.n_fasteners();
        let (ns, nb) = (solver.slab_modes, solver.base_modes);
        let g = solver.gravity_m_s2;
        let rail_omega2: Vec<f64> = (1..=nm).map(|k| rail.omega_sq(k)).collect();
        let rail_grav = (1..=nm).map(|k| rail.gravity_load(k, g)).collect();
        let mut rail_fast = Vec::with_capacity(layout.n_fasteners() * nm);
        for &x in &layout.fastener_x_m {
            rail_fast.extend((1..=nm).map(|k| rail.shape(k, x)));
        }
        let table = |beam: &FreeFreeBeam, xs: &[f64]| -> Vec<f64> {
            xs.iter().flat_map(|&x| (0..beam.n_modes()).map(move |k| beam.shape(k, x))).collect()
        };
        let slab_fast = table(&slab, &layout.fastener_local_m);
        let slab_ca = table(&slab, &layout.ca_local_m);
        let base_ca = table(&base, &layout.ca_base_local_m);
        let base_sg = table(&base, &layout.sg_local_m);
        let mode_major = |beam: &FreeFreeBeam, xs: &[f64]| -> Vec<f64> {
            (0..beam.n_modes()).flat_map(|k| xs.iter().map(move |&x| beam.shape(k, x))).collect()
        };
        let slab_points: Vec<f64> = layout.fastener_local_m.iter().chain(&layout.ca_local_m).cloned().collect();
        let base_points: Vec<f64> = layout.ca_base_local_m.iter().chain(&layout.sg_local_m).cloned().collect();
        let slab_pts = mode_major(&slab, &slab_points);
        let base_pts = mode_major(&base, &base_points);
        let rail_dft = RailDft::plan(layout.rail_length_m, rail.amplitude(), nm, &layout.fastener_x_m);
        let slab_omega2 = (0..ns).map(|k| slab.omega_sq(k)).collect();
        let base_omega2 = (0..nb).map(|k| base.omega_sq(k)).collect();
        let ca = &track.ca_mortar;
        let sg = &track.subgrade;
        let ca_area = ca.half_width_m * layout.ca_tributary_m;
        let fe = (solver.discretisation == super::config::Discretisation::FiniteElement).then(|| {
            let mesh = super::fe::SectionMesh::new(&layout, slab_m, slab_ei, base_m, base_ei, solver.fe_subdivisions);
            super::fe::FeData::new(
                mesh,
                &rail_fast,
                layout.n_fasteners(),
                &rail_omega2,
                track.fastener.stiffness_n_per_m,
            )
        });
        let sg_area = sg.half_width_m * layout.sg_tributary_m;
        Ok(Self {
            hertz: Hertz::conical(vehicle.wheel_radius_m),
            kp: track.fastener.stiffness_n_per_m,
            cp: track.fastener.damping_n_s_per_m,
            kca: ca.stiffness_n_per_m3 * ca_area,
            cca: ca.damping_n_s_per_m3 * ca_area,
            ksg: sg.stiffness_n_per_m3 * sg_area,
            csg: sg.damping_n_s_per_m3 * sg_area,
            ca_area_m2: ca_area,
            fe,
            vehicle,
            track,
            solver,
            layout,
            rail,
            slab,
            base,
            nm,
            ns,
            nb,
            rail_omega2,
            rail_grav,
            rail_fast,
            slab_fast,
            slab_ca,
            base_ca,
            base_sg,
            slab_pts,
            base_pts,
            rail_dft,
            track_tangent: OnceLock::new(),
            static_basis: [OnceLock::new(), OnceLock::new()],
            stability_cache: [OnceLock::new(), OnceLock::new()],
            slab_omega2,
            base_omega2,
        })
    }

    /// The default model (half CRH380A on the default CRTS I track).
    pub fn default_model() -> Self {
        Self::new(VehicleParams::default(), TrackParams::default(), SolverParams::default())
            .expect("defaults are valid")
    }

    /// Number of track degrees of freedom (rail + slabs + bases).
    pub fn track_dofs(&self) -> usize {
        self.nm + self.layout.n_slabs * self.ns + self.layout.n_bases * self.nb
    }

    /// Modes per slab and per base section (NS, NB) when the slabs and bases are modal; `None`
    /// with finite elements, which have no such modes.
    pub fn body_modes(&self) -> Option<(usize, usize)> {
        (self.fe.is_none()).then_some((self.ns, self.nb))
    }

    /// Static wheel load P0 (N).
    pub fn static_wheel_load_n(&self) -> f64 {
        self.vehicle.static_wheel_load_n(self.solver.gravity_m_s2)
    }

    /// Total self-weight of rail, slabs and bases (N).
    pub fn track_weight_n(&self) -> f64 {
        let l = &self.layout;
        let g = self.solver.gravity_m_s2;
        g * (self.rail.mass_per_length_kg_per_m * l.rail_length_m
            + self.slab.mass_per_length_kg_per_m * l.slab_length_m * l.n_slabs as f64
            + self.base.mass_per_length_kg_per_m * l.base_length_m * l.n_bases as f64)
    }
}

/// What a [`System`] contains and which loads act.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Config {
    /// The flexible track is modelled (false: rigid track, settlement = rail surface profile).
    pub flexible_track: bool,
    /// The vehicle is present.
    pub vehicle: bool,
    /// The track layers carry their self-weight (false: the conventional model, paper Fig. 1a).
    pub self_weight: bool,
}

/// Offsets of the coordinate groups in the state vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dofs {
    /// First slab coordinate.
    pub slab: usize,
    /// First base coordinate.
    pub base: usize,
    /// First vehicle coordinate (== `n` without a vehicle).
    pub vehicle: usize,
    /// Total number of coordinates.
    pub n: usize,
}

/// One scenario of the coupled system with the scratch buffers of the time-step loop.
#[derive(Debug, Clone)]
pub struct System<'m> {
    /// Shared model.
    pub model: &'m Model,
    /// What is modelled.
    pub config: Config,
    /// Coordinate offsets.
    pub dofs: Dofs,
    /// Train speed (m/s).
    pub speed_m_s: f64,
    /// Car-body centre at t = 0 (m).
    pub car_x0_m: f64,
    /// Settlement (used directly as the rail profile on rigid track).
    pub settlement: Settlement,
    /// Settlement at the foot of each subgrade spring (m).
    pub z_set_sg: Vec<f64>,
    /// Rail surface irregularity and local defects under the wheels (Z_0 of the Hertz law).
    pub rail_profile: Option<std::sync::Arc<crate::model::RailProfile>>,
    /// The CA mortar carries no tension (true with self-weight; the conventional model
    /// without self-weight uses linear springs, as VICT does).
    pub ca_one_sided: bool,
    /// Per subgrade spring: no tension (eq. 8). Always with self-weight; without it only in
    /// the settled zone, where the conventional model has no support until the base reaches
    /// the settled surface (paper §1: "the subgrade stiffness and damping is zero in the area
    /// where the differential settlement takes place").
    pub sg_one_sided: Vec<bool>,
    /// Wheel offsets from the car centre (m).
    pub wheel_offsets_m: [f64; 4],
    /// Freeze the base sections (with their slabs) lying wholly more than this far ahead of the
    /// leading wheel: they are still at rest in their static equilibrium, so their modal
    /// accelerations are zero and their spring forces unchanged; the time-step work is then
    /// proportional to the part of the track that moves. `None` (static solves) computes every
    /// body. Sections once active stay active.
    pub freeze_ahead_m: Option<f64>,
    /// Base sections 0..active_bases are computed; the rest are frozen at rest.
    pub(crate) active_bases: usize,
    /// Fasteners, CA springs and subgrade springs outside the rail-end zones
    /// (`solver.end_zone_m`): the ones the track maxima look at.
    pub window: [std::ops::Range<usize>; 3],
    // ---- scratch, filled by `accelerations` ----
    /// Rail displacement at the fasteners (m).
    pub zr_f: Vec<f64>,
    pub(crate) vr_f: Vec<f64>,
    /// Slab displacement under the fasteners (m).
    pub zs_f: Vec<f64>,
    pub(crate) vs_f: Vec<f64>,
    /// Fastener forces, compression positive (N).
    pub f_f: Vec<f64>,
    /// Slab displacement at the CA springs (m).
    pub zs_ca: Vec<f64>,
    pub(crate) vs_ca: Vec<f64>,
    /// Base displacement at the CA springs (m).
    pub zb_ca: Vec<f64>,
    pub(crate) vb_ca: Vec<f64>,
    /// CA spring forces, compression positive (N); never negative when one-sided.
    pub f_ca: Vec<f64>,
    /// Base displacement at the subgrade springs (m).
    pub zb_sg: Vec<f64>,
    pub(crate) vb_sg: Vec<f64>,
    /// Subgrade spring forces, compression positive (N); never negative when one-sided.
    pub f_sg: Vec<f64>,
    /// Y_k at the four wheels: wheel × mode.
    pub(crate) yw: Vec<f64>,
    /// FFT work buffers of the rail sums.
    rail_buf: Option<RailDftBuffers>,
    /// Work buffers for one slab or base: displacements, velocities, point forces.
    tmp_z: Vec<f64>,
    tmp_v: Vec<f64>,
    tmp_f: Vec<f64>,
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
}

impl<'m> System<'m> {
    /// Build a scenario. Positions and speed are checked by the run driver.
    pub fn new(model: &'m Model, config: Config, speed_m_s: f64, car_x0_m: f64, settlement: Settlement) -> Self {
        let l = &model.layout;
        let (nm, ns, nb) = if config.flexible_track { (model.nm, model.ns, model.nb) } else { (0, 0, 0) };
        let (n_slabs, n_bases) = if config.flexible_track { (l.n_slabs, l.n_bases) } else { (0, 0) };
        let slab = nm;
        let base = slab + n_slabs * ns;
        let vehicle = base + n_bases * nb;
        let n = vehicle + if config.vehicle { VEHICLE_DOFS } else { 0 };
        let nf = if config.flexible_track { l.n_fasteners() } else { 0 };
        let nca = n_slabs * l.ca_local_m.len();
        let nsg = n_bases * l.sg_local_m.len();
        let z_set_sg: Vec<f64> =
            if config.flexible_track { l.sg_x_m.iter().map(|&x| settlement.depth_m(x)).collect() } else { vec![] };
        let sg_one_sided = z_set_sg.iter().map(|&z| config.self_weight || z > 0.0).collect();
        Self {
            model,
            config,
            dofs: Dofs { slab, base, vehicle, n },
            speed_m_s,
            car_x0_m,
            settlement,
            z_set_sg,
            rail_profile: None,
            ca_one_sided: config.self_weight,
            sg_one_sided,
            wheel_offsets_m: model.vehicle.wheel_offsets_m(),
            freeze_ahead_m: None,
            active_bases: n_bases,
            window: if config.flexible_track {
                let (lo, hi) = (model.solver.end_zone_m, l.rail_length_m - model.solver.end_zone_m);
                let range = |xs: &[f64]| xs.partition_point(|&x| x < lo)..xs.partition_point(|&x| x <= hi);
                [range(&l.fastener_x_m), range(&l.ca_x_m), range(&l.sg_x_m)]
            } else {
                [0..0, 0..0, 0..0]
            },
            zr_f: vec![0.0; nf],
            vr_f: vec![0.0; nf],
            zs_f: vec![0.0; nf],
            vs_f: vec![0.0; nf],
            f_f: vec![0.0; nf],
            zs_ca: vec![0.0; nca],
            vs_ca: vec![0.0; nca],
            zb_ca: vec![0.0; nca],
            vb_ca: vec![0.0; nca],
            f_ca: vec![0.0; nca],
            zb_sg: vec![0.0; nsg],
            vb_sg: vec![0.0; nsg],
            f_sg: vec![0.0; nsg],
            yw: vec![0.0; 4 * nm],
            rail_buf: if config.flexible_track { model.rail_dft.as_ref().map(|d| d.buffers()) } else { None },
            tmp_z: vec![
                0.0;
                2 * (l.slabs_per_base * l.ca_local_m.len() + l.sg_local_m.len() + l.fastener_local_m.len())
            ],
            tmp_v: vec![
                0.0;
                2 * (l.slabs_per_base * l.ca_local_m.len() + l.sg_local_m.len() + l.fastener_local_m.len())
            ],
            tmp_f: vec![
                0.0;
                2 * (l.slabs_per_base * l.ca_local_m.len() + l.sg_local_m.len() + l.fastener_local_m.len())
            ],
            xw: [0.0; 4],
            zrw: [0.0; 4],
            z0w: [0.0; 4],
            delta: [0.0; 4],
            p: [0.0; 4],
        }
    }

    /// Freeze the base sections lying more than `ahead_m` ahead of the leading wheel (see
    /// [`System::freeze_ahead_m`]); call after the static solve, whose final state the frozen
    /// bodies keep. An infinite distance computes every body.
    pub fn freeze_sections_ahead(&mut self, ahead_m: f64) {
        if ahead_m.is_finite() {
            self.freeze_ahead_m = Some(ahead_m);
            self.active_bases = 0;
        }
    }

    /// Diagonal of the mass matrix (1 for modal coordinates).
    pub fn mass_diag(&self) -> Vec<f64> {
        let mut m = vec![1.0; self.dofs.n];
        if self.config.vehicle {
            let v = &self.model.vehicle;
            let o = self.dofs.vehicle;
            let masses = v.dof_masses();
            m[o..o + VEHICLE_DOFS].copy_from_slice(&masses);
        }
        m
    }

    /// Car-body centre position at time t (m).
    #[inline]
    pub fn car_position_m(&self, t: f64) -> f64 {
        self.car_x0_m + self.speed_m_s * t
    }

    /// Rail displacement at an arbitrary point (m), from the rail coordinates in `x`.
    pub fn rail_displacement_at(&self, x: &[f64], pos_m: f64) -> f64 {
        let r = &self.model.rail;
        (1..=self.model.nm).map(|k| r.shape(k, pos_m) * x[k - 1]).sum()
    }

    /// Track forces: fasteners (eq. 7), CA mortar (eq. 7, no tension), subgrade (eq. 8), and
    /// the track's modal accelerations except the wheel loads.
    fn track_forces(&mut self, x: &[f64], v: &[f64], a: &mut [f64]) {
        let m = self.model;
        let l = &m.layout;
        let (nm, ns, nb) = (m.nm, m.ns, m.nb);
        let d = self.dofs;
        let (q, qd) = (&x[..nm], &v[..nm]);
        let g = m.solver.gravity_m_s2;
        let sw = if self.config.self_weight { 1.0 } else { 0.0 };
        let nfps = l.fastener_local_m.len();
        let ncps = l.ca_local_m.len();
        let nsgp = l.sg_local_m.len();
        let spb = l.slabs_per_base;
        let (n_bases, n_slabs) = (self.active_bases, self.active_bases * spb);
        // Rail at the fasteners: z_r(x_i) = Σ_k Y_k(x_i) q_k.
        match (&m.rail_dft, &mut self.rail_buf) {
            (Some(dft), Some(buf)) => dft.forward(buf, q, qd, &mut self.zr_f, &mut self.vr_f),
            _ => {
                for i in 0..l.n_fasteners() {
                    let (z, zd) = dot2(&m.rail_fast[i * nm..(i + 1) * nm], q, qd);
                    self.zr_f[i] = z;
                    self.vr_f[i] = zd;
                }
            }
        }
        // Slabs under the fasteners and over the CA springs: Σ_k X_k(x) T_k.
        let ps = nfps + ncps;
        for s in 0..n_slabs {
            let o = d.slab + s * ns;
            let (zt, vt) = (&mut self.tmp_z[..ps], &mut self.tmp_v[..ps]);
            zt.fill(0.0);
            vt.fill(0.0);
            for k in 0..ns {
                axpy2(x[o + k], v[o + k], &m.slab_pts[k * ps..(k + 1) * ps], zt, vt);
            }
            self.zs_f[s * nfps..(s + 1) * nfps].copy_from_slice(&zt[..nfps]);
            self.vs_f[s * nfps..(s + 1) * nfps].copy_from_slice(&vt[..nfps]);
            self.zs_ca[s * ncps..(s + 1) * ncps].copy_from_slice(&zt[nfps..]);
            self.vs_ca[s * ncps..(s + 1) * ncps].copy_from_slice(&vt[nfps..]);
        }
        // Bases under the CA springs and over the subgrade springs: Σ_k D_k(x) B_k.
        let nbc = spb * ncps;
        let pb = nbc + nsgp;
        for b in 0..n_bases {
            let o = d.base + b * nb;
            let (zt, vt) = (&mut self.tmp_z[..pb], &mut self.tmp_v[..pb]);
            zt.fill(0.0);
            vt.fill(0.0);
            for k in 0..nb {
                axpy2(x[o + k], v[o + k], &m.base_pts[k * pb..(k + 1) * pb], zt, vt);
            }
            self.zb_ca[b * nbc..(b + 1) * nbc].copy_from_slice(&zt[..nbc]);
            self.vb_ca[b * nbc..(b + 1) * nbc].copy_from_slice(&vt[..nbc]);
            self.zb_sg[b * nsgp..(b + 1) * nsgp].copy_from_slice(&zt[nbc..]);
            self.vb_sg[b * nsgp..(b + 1) * nsgp].copy_from_slice(&vt[nbc..]);
        }
        // Eq. (7): fasteners act in tension and compression.
        for i in 0..self.f_f.len() {
            self.f_f[i] = m.kp * (self.zr_f[i] - self.zs_f[i]) + m.cp * (self.vr_f[i] - self.vs_f[i]);
        }
        // Eq. (7) with the paper's no-tension rule: zero force once the mortar would be pulled;
        // in contact the total force is clamped at zero too, so the damper cannot pull.
        for c in 0..n_slabs * ncps {
            let gap = self.zs_ca[c] - self.zb_ca[c];
            let f = m.kca * gap + m.cca * (self.vs_ca[c] - self.vb_ca[c]);
            self.f_ca[c] = if !self.ca_one_sided {
                f
            } else if gap > 0.0 {
                f.max(0.0)
            } else {
                0.0
            };
        }
        // Eq. (8): zero force when the base is above the settled subgrade; in contact the total
        // force is clamped at zero (a contact cannot pull, whatever the damper does).
        for j in 0..n_bases * nsgp {
            let e = self.zb_sg[j] - self.z_set_sg[j];
            let f = m.ksg * e + m.csg * self.vb_sg[j];
            self.f_sg[j] = if !self.sg_one_sided[j] {
                f
            } else if e > 0.0 {
                f.max(0.0)
            } else {
                0.0
            };
        }
        // Rail modal equations (eq. 2) without the wheel term.
        let ar = &mut a[..nm];
        for k in 0..nm {
            ar[k] = -m.rail_omega2[k] * q[k] + sw * m.rail_grav[k];
        }
        match (&m.rail_dft, &mut self.rail_buf) {
            (Some(dft), Some(buf)) => dft.backward_add(buf, &self.f_f, -1.0, ar),
            _ => {
                for i in 0..l.n_fasteners() {
                    axpy(-self.f_f[i], &m.rail_fast[i * nm..(i + 1) * nm], ar);
                }
            }
        }
        // Slab modal equations (eq. 3): + fastener forces − CA forces.
        let gs = sw * m.slab.gravity_load(0, g);
        a[d.slab + n_slabs * ns..d.base].fill(0.0);
        a[d.base + n_bases * nb..d.vehicle].fill(0.0);
        for s in 0..n_slabs {
            let o = d.slab + s * ns;
            let fp = &mut self.tmp_f[..ps];
            fp[..nfps].copy_from_slice(&self.f_f[s * nfps..(s + 1) * nfps]);
            for c in 0..ncps {
                fp[nfps + c] = -self.f_ca[s * ncps + c];
            }
            for k in 0..ns {
                a[o + k] = -m.slab_omega2[k] * x[o + k] + dot(&m.slab_pts[k * ps..(k + 1) * ps], fp);
            }
            a[o] += gs;
        }
        // Base modal equations (eq. 4): + CA forces − subgrade forces.
        let gb = sw * m.base.gravity_load(0, g);
        for b in 0..n_bases {
            let o = d.base + b * nb;
            let fp = &mut self.tmp_f[..pb];
            fp[..nbc].copy_from_slice(&self.f_ca[b * nbc..(b + 1) * nbc]);
            for j in 0..nsgp {
                fp[nbc + j] = -self.f_sg[b * nsgp + j];
            }
            for k in 0..nb {
                a[o + k] = -m.base_omega2[k] * x[o + k] + dot(&m.base_pts[k * pb..(k + 1) * pb], fp);
            }
            a[o] += gb;
        }
    }

    /// Rail mode shapes at the wheels, Y_k(x_w) for k = 1..NM, by the Chebyshev recurrence
    /// sin(kθ) = 2 cos θ sin((k−1)θ) − sin((k−2)θ) (no trigonometric call per mode).
    fn rail_shapes_at_wheels(&mut self) {
        let m = self.model;
        m.rail.shapes_at4(&self.xw, m.nm, &mut self.yw);
    }

    /// Vehicle equations (Zhai's 10-DOF vertical model) given the wheel–rail forces in `self.p`.
    fn vehicle_accelerations(&self, x: &[f64], v: &[f64], a: &mut [f64]) {
        let vp = &self.model.vehicle;
        let g = self.model.solver.gravity_m_s2;
        let (lc, lt) = (vp.half_bogie_spacing_m, vp.half_wheelbase_m);
        let (ks, cs, kp, cp) = (
            vp.secondary_stiffness_n_per_m,
            vp.secondary_damping_n_s_per_m,
            vp.primary_stiffness_n_per_m,
            vp.primary_damping_n_s_per_m,
        );
        let (zc, bc, zcd, bcd) = (x[0], x[1], v[0], v[1]);
        let mut fs = [0.0; 2];
        for (i, s) in [lc, -lc].into_iter().enumerate() {
            let (zt, ztd) = (x[2 + 2 * i], v[2 + 2 * i]);
            fs[i] = ks * (zc + s * bc - zt) + cs * (zcd + s * bcd - ztd);
        }
        a[0] = g - (fs[0] + fs[1]) / vp.car_body_mass_kg;
        a[1] = -(lc * fs[0] - lc * fs[1]) / vp.car_body_pitch_inertia_kg_m2;
        for i in 0..2 {
            let (zt, bt, ztd, btd) = (x[2 + 2 * i], x[3 + 2 * i], v[2 + 2 * i], v[3 + 2 * i]);
            let mut fp = [0.0; 2];
            for (jj, r) in [lt, -lt].into_iter().enumerate() {
                let w = 2 * i + jj;
                fp[jj] = kp * (zt + r * bt - x[6 + w]) + cp * (ztd + r * btd - v[6 + w]);
                a[6 + w] = g + (fp[jj] - self.p[w]) / vp.wheelset_mass_kg;
            }
            a[2 + 2 * i] = g + (fs[i] - fp[0] - fp[1]) / vp.bogie_mass_kg;
            a[3 + 2 * i] = -(lt * fp[0] - lt * fp[1]) / vp.bogie_pitch_inertia_kg_m2;
        }
    }
}

impl SecondOrderSystem for System<'_> {
    fn dofs(&self) -> usize {
        self.dofs.n
    }

    fn accelerations(&mut self, t: f64, x: &[f64], v: &[f64], a: &mut [f64]) {
        if self.config.vehicle {
            let xc = self.car_position_m(t);
            for j in 0..4 {
                self.xw[j] = xc + self.wheel_offsets_m[j];
            }
        }
        if self.config.flexible_track {
            let l = &self.model.layout;
            self.active_bases = match (self.freeze_ahead_m, self.config.vehicle) {
                (Some(w), true) => {
                    let reach = self.xw[0] + w;
                    let n = l.base_start_m.partition_point(|&s| s <= reach);
                    n.max(self.active_bases.min(l.n_bases)).min(l.n_bases)
                }
                _ => l.n_bases,
            };
            self.track_forces(x, v, a);
        }
        if !self.config.vehicle {
            return;
        }
        let nm = self.model.nm;
        let o = self.dofs.vehicle;
        if self.config.flexible_track {
            self.rail_shapes_at_wheels();
            for j in 0..4 {
                self.zrw[j] = dot(&self.yw[j * nm..(j + 1) * nm], &x[..nm]);
                self.z0w[j] = self.rail_profile.as_ref().map_or(0.0, |p| p.at(self.xw[j]));
            }
        } else {
            for j in 0..4 {
                self.zrw[j] = 0.0;
                self.z0w[j] =
                    self.settlement.depth_m(self.xw[j]) + self.rail_profile.as_ref().map_or(0.0, |p| p.at(self.xw[j]));
            }
        }
        for j in 0..4 {
            // δZ = Z_w − Z_r(x_w) − Z_0(x_w), P = (δZ/G)^{3/2} (Hertz).
            self.delta[j] = x[o + 6 + j] - self.zrw[j] - self.z0w[j];
            self.p[j] = self.model.hertz.force_n(self.delta[j]);
        }
        if self.config.flexible_track {
            // + Σ_j P_j Y_k(x_wj) of eq. (2).
            let (ar, _) = a.split_at_mut(nm);
            for j in 0..4 {
                if self.p[j] != 0.0 {
                    axpy(self.p[j], &self.yw[j * nm..(j + 1) * nm], ar);
                }
            }
        }
        let (xv, vv) = (&x[o..o + VEHICLE_DOFS], &v[o..o + VEHICLE_DOFS]);
        let mut av = [0.0; VEHICLE_DOFS];
        self.vehicle_accelerations(xv, vv, &mut av);
        a[o..o + VEHICLE_DOFS].copy_from_slice(&av);
    }
}
