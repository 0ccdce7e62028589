//! Discretisation and run-control parameters (not physics).

use serde::{Deserialize, Serialize};

use crate::error::ParamError;
use crate::model::{at_least, count_in, positive, within};

/// Train speeds the model is run at (km/h): above 600 km/h no slab track line exists and the
/// run would be shorter than the start-up transient; below 1 km/h a passage needs millions of
/// time steps for a quasi-static answer.
pub const SPEED_RANGE_KM_H: (f64, f64) = (1.0, 600.0);

/// Most time steps one run may take (about 20 minutes of work on the default model): a bound
/// on the work of a run whatever the speed, time step and trough length ask for.
pub const MAX_STEPS: u64 = 20_000_000;

/// Most base sections a model may be lengthened by to fit a trough with its run-out (each
/// section adds its slabs, springs and modes: 20 more sections is ~3.5 × the default model).
pub const MAX_ADDED_SECTIONS: usize = 20;

/// Refuse a speed outside [`SPEED_RANGE_KM_H`], naming `field` (a flag or a field).
pub fn check_speed_km_h(field: &str, v: f64) -> Result<(), ParamError> {
    let (lo, hi) = SPEED_RANGE_KM_H;
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(ParamError::new(field, format!("must be a speed in {lo}..{hi} km/h, got {} km/h", crate::error::show(v))))
    }
}

/// How the slabs and concrete bases are discretised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Discretisation {
    /// Beam finite elements with a node at every spring, Newmark time step with only the
    /// fasteners explicit (spring forces converge by construction; see docs/convergence.md).
    /// Default.
    FiniteElement,
    /// The paper's free–free modal expansion (eq. 3–6) with Zhai's explicit method: the
    /// paper's own method, kept for comparison; its spring forces converge slowly with the
    /// number of modes (docs/convergence.md).
    Modal,
}

/// How the finite-element slabs and bases carry their mass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeMass {
    /// Diagonal (HRZ): m h/2 at each end of an element, rotary m h³/78.
    Lumped,
    /// The consistent mass of the Hermite cubic (m h/420 × [156, 22h, 54, −13h; …]): the
    /// kinetic energy of the same shape functions as the stiffness, so a slab's local
    /// dynamics near its ends converge with fewer elements (default).
    Consistent,
}

/// Smallest `solver.freeze_ahead_m` accepted (m): the default, the distance at which
/// `tests/convergence.rs` holds every maximum within 1e-4 of never freezing. Measured against
/// never freezing (`slabsettle simulate … --solver` with `freeze_ahead_m` = inf, 2026-12-15):
/// the largest change of any maximum is 1.9e-5 at 15 m, 1.1e-4 at 10 m, 7e-4 at 7.5 m, 2.7e-3
/// at 5 m and 1.4e-2 at 3 m (300 km/h, λ 20 m, A 20 mm; 350 km/h, λ 5 m, position 8, A 5 mm
/// changes less).
pub const MIN_FREEZE_AHEAD_M: f64 = 15.0;

/// Solver parameters. SI units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverParams {
    /// Slab and base discretisation: `finite_element` (default: beam elements with a node at
    /// every spring and a Newmark step; see docs/convergence.md) or `modal` (the paper's
    /// free–free modes, `slab_modes`/`base_modes`, with Zhai's explicit integrator).
    pub discretisation: Discretisation,
    /// Finite elements per interval between two spring nodes (default 1: the element is then
    /// exact for the static response to the spring forces; 2 halves every element).
    pub fe_subdivisions: usize,
    /// Finite-element mass matrix: `consistent` (default) or `lumped` (needs two elements per
    /// interval and a smaller step for the same accuracy; docs/convergence.md).
    pub fe_mass: FeMass,
    /// Finite-element solver: a step in which a CA mortar spring opens or closes is redone in
    /// this many substeps (the slab–base contact rings near 700 Hz). 1 = never. Default 1.
    pub ca_substeps: usize,
    /// Rail modes per fastener bay; NM = this × number of fasteners. Default 4 (768 modes on
    /// the default track; docs/sources.md §10 case 3: one mode per bay errs by ~1.2 %; the
    /// small PD at λ 30 m needs 4, docs/convergence.md).
    pub rail_modes_per_bay: usize,
    /// Modal discretisation only: modes per track slab, including its 2 rigid modes (NS of
    /// eq. 3). Default 8.
    pub slab_modes: usize,
    /// Modal discretisation only: modes per concrete base section, including its 2 rigid
    /// modes (NB of eq. 4). Default 14.
    pub base_modes: usize,
    /// Gravity g (m/s²). Default 9.81.
    pub gravity_m_s2: f64,
    /// Automatic time step = this × the damped stability limit (see `solver::stability`).
    /// Default 0.8: margin for the Hertz stiffness above the static wheel load.
    pub dt_safety_factor: f64,
    /// Upper bound of the automatic time step (s). Default 5e-5: the finite-element solver
    /// needs it for converged wheel forces over deep troughs (the mortar's contact events ring
    /// near 700 Hz; docs/convergence.md). The modal discretisation's own stability limit is
    /// lower (5.8e-5 s × `dt_safety_factor`).
    pub max_dt_s: f64,
    /// Car-body centre position at t = 0 (m). Default 25.
    pub car_start_m: f64,
    /// The run ends when the rear wheel is this far past the end of the trough (m). Default 12.
    pub run_out_m: f64,
    /// Rear-wheel position at which a run without a localised trough ends (m). Default 85.
    pub end_rear_wheel_without_trough_m: f64,
    /// The leading wheel must stay at least this far from the rail end (m). Default 3.
    pub rail_end_clearance_m: f64,
    /// Fasteners, CA and subgrade springs closer than this to a rail end are left out of the
    /// track maxima (m). The simply supported rail is pinned at zero there while the track
    /// settles ~60 µm under its weight, which loads the end fasteners artificially (~1.7 kN
    /// tension on the first one); the effect decays as e^{-βx} (β = 1.38 /m). Default 5.
    pub end_zone_m: f64,
    /// Base sections (with their slabs) wholly more than this far ahead of the leading wheel are
    /// not yet reached by the train and stay frozen in their static equilibrium, so the
    /// time-step work follows the moving part of the track (m). `inf` computes every body at
    /// every step. Default 15 (changes the reference case's maxima by < 1e-4, CA pressure most:
    /// 1.9e-5; see tests/convergence.rs). At least [`MIN_FREEZE_AHEAD_M`].
    pub freeze_ahead_m: f64,
    /// Maxima are taken after this time (s), skipping the start-up transient. Default 0.05.
    pub settle_time_s: f64,
    /// Static equilibrium: convergence tolerance on the residual force (N). Default 1e-3.
    pub static_tolerance_n: f64,
    /// Static equilibrium: maximum Newton iterations. Default 100.
    pub static_max_iterations: usize,
}

impl Default for SolverParams {
    fn default() -> Self {
        Self {
            discretisation: Discretisation::FiniteElement,
            fe_subdivisions: 1,
            fe_mass: FeMass::Consistent,
            ca_substeps: 1,
            rail_modes_per_bay: 4,
            slab_modes: 8,
            base_modes: 14,
            gravity_m_s2: 9.81,
            dt_safety_factor: 0.8,
            max_dt_s: 5e-5,
            car_start_m: 25.0,
            run_out_m: 12.0,
            end_rear_wheel_without_trough_m: 85.0,
            rail_end_clearance_m: 3.0,
            end_zone_m: 5.0,
            freeze_ahead_m: 15.0,
            settle_time_s: 0.05,
            static_tolerance_n: 1e-3,
            static_max_iterations: 100,
        }
    }
}

impl SolverParams {
    /// The discretisation in words: the bodies' resolution and the time-step bound, as the
    /// reports state it.
    pub fn describe(&self) -> String {
        let body = match self.discretisation {
            Discretisation::Modal => {
                format!("modal slabs and bases ({} and {} modes)", self.slab_modes, self.base_modes)
            }
            Discretisation::FiniteElement => format!(
                "finite-element slabs and bases ({} element(s) per spring interval, {} mass)",
                self.fe_subdivisions,
                match self.fe_mass {
                    FeMass::Lumped => "lumped",
                    FeMass::Consistent => "consistent",
                }
            ),
        };
        format!(
            "{body}, {} rail modes per fastener bay, time step at most {:.2e} s",
            self.rail_modes_per_bay, self.max_dt_s
        )
    }

    /// The refined discretisation of a convergence check: twice the resolution of every body
    /// (rail modes per fastener bay ×2; finite-element subdivisions ×2, or slab and base modes
    /// ×2 up to 30) and half the time-step bound, within the validated ranges.
    pub fn refined(&self) -> SolverParams {
        let mut r = self.clone();
        r.rail_modes_per_bay = (2 * r.rail_modes_per_bay).min(16);
        match r.discretisation {
            Discretisation::FiniteElement => r.fe_subdivisions = (2 * r.fe_subdivisions).min(4),
            Discretisation::Modal => {
                r.slab_modes = (2 * r.slab_modes).min(30);
                r.base_modes = (2 * r.base_modes).min(30);
            }
        }
        r.max_dt_s /= 2.0;
        r
    }

    /// Reject impossible values, naming the field.
    pub fn validate(&self) -> Result<(), ParamError> {
        count_in("solver.rail_modes_per_bay", self.rail_modes_per_bay, 1, 16)?;
        at_least("solver.slab_modes", self.slab_modes, 2)?;
        count_in("solver.fe_subdivisions", self.fe_subdivisions, 1, 4)?;
        count_in("solver.ca_substeps", self.ca_substeps, 1, 16)?;
        at_least("solver.base_modes", self.base_modes, 2)?;
        if self.slab_modes > 30 || self.base_modes > 30 {
            return Err(ParamError::new(
                "solver.slab_modes/base_modes",
                "at most 30 modes per slab or base section are supported",
            ));
        }
        // Gravity on the Earth's surface lies within 9.76..9.84 m/s².
        within("solver.gravity_m_s2", self.gravity_m_s2, 9.7, 9.9, "m/s²")?;
        positive("solver.dt_safety_factor", self.dt_safety_factor)?;
        if self.dt_safety_factor >= 1.0 {
            return Err(ParamError::new(
                "solver.dt_safety_factor",
                format!("must be below 1, got {}", self.dt_safety_factor),
            ));
        }
        within("solver.max_dt_s", self.max_dt_s, 1e-7, 1e-2, "s")?;
        within("solver.run_out_m", self.run_out_m, 0.1, 100.0, "m")?;
        within("solver.rail_end_clearance_m", self.rail_end_clearance_m, 0.1, 100.0, "m")?;
        within("solver.settle_time_s", self.settle_time_s, 0.0, 1.0, "s")?;
        within("solver.end_zone_m", self.end_zone_m, 0.0, 100.0, "m")?;
        if !(self.freeze_ahead_m >= MIN_FREEZE_AHEAD_M) {
            return Err(ParamError::new(
                "solver.freeze_ahead_m",
                format!(
                    "must be at least {MIN_FREEZE_AHEAD_M} m (inf: never freeze), got {}: sections frozen closer ahead of \
                     the leading wheel miss the rail's deflection ahead of it",
                    self.freeze_ahead_m
                ),
            ));
        }
        within("solver.static_tolerance_n", self.static_tolerance_n, 1e-9, 100.0, "N")?;
        count_in("solver.static_max_iterations", self.static_max_iterations, 1, 10_000)?;
        if !self.car_start_m.is_finite() || !self.end_rear_wheel_without_trough_m.is_finite() {
            return Err(ParamError::new("solver.car_start_m", "must be finite"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Inputs that scale the work are bounded: 10 000 rail modes per bay asked for a 29 TB
    /// allocation before; now they are refused, naming the field.
    #[test]
    fn work_scaling_fields_are_bounded() {
        for (s, field) in [
            (SolverParams { rail_modes_per_bay: 10_000, ..SolverParams::default() }, "solver.rail_modes_per_bay"),
            (SolverParams { fe_subdivisions: 100, ..SolverParams::default() }, "solver.fe_subdivisions"),
            (SolverParams { ca_substeps: 0, ..SolverParams::default() }, "solver.ca_substeps"),
            (SolverParams { slab_modes: 31, ..SolverParams::default() }, "solver.slab_modes/base_modes"),
        ] {
            assert_eq!(s.validate().unwrap_err().field, field);
        }
        assert!(SolverParams::default().validate().is_ok());
    }
}
