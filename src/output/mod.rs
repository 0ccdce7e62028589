//! The run summary in the units of the public interface (`summary.json`): kN, mm, MPa, m/s².
//! Unit conversion from the solver's SI values happens here, at the edge. The rows of the
//! other `simulate` result files are in [`rows`].

use serde::Serialize;

pub mod rows;

pub use rows::{FastenerRow, SeriesRow, SupportRow};

use crate::model::Settlement;
use crate::provenance::Provenance;
use crate::solver::{Model, RunResult, Scenario};

/// N → kN.
pub fn kn(n: f64) -> f64 {
    n / 1e3
}
/// m → mm.
pub fn mm(m: f64) -> f64 {
    m * 1e3
}
/// Pa → MPa.
pub fn mpa(pa: f64) -> f64 {
    pa / 1e6
}
/// km/h → m/s.
pub fn kmh_to_m_s(v: f64) -> f64 {
    v / 3.6
}
/// m/s → km/h.
pub fn m_s_to_kmh(v: f64) -> f64 {
    v * 3.6
}

/// `summary.json`. Tension values are positive magnitudes; CA pressure is a CA spring's force
/// over its area (half-width × tributary length). Track values are `null` on rigid track.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Train speed (km/h).
    pub speed_km_h: f64,
    /// Settlement wavelength (m), if a cosine trough.
    pub wavelength_m: Option<f64>,
    /// Settlement amplitude (mm), if a cosine trough.
    pub amplitude_mm: Option<f64>,
    /// Trough start x0 (m), if a cosine trough.
    pub trough_start_m: Option<f64>,
    /// Self-weight of the track layers included.
    pub self_weight: bool,
    /// Rigid-track mode.
    pub rigid_track: bool,
    /// max |car body acceleration| at the centre (m/s²).
    pub car_body_accel_centre_max_m_s2: f64,
    /// max |car body acceleration| above the bogie centres (m/s²).
    pub car_body_accel_bogie_max_m_s2: f64,
    /// Wheel load reduction rate PD = (P0 − Pmin)/P0 over all wheels.
    pub wheel_load_reduction_max: f64,
    /// Largest wheel–rail force (kN).
    pub wheel_force_max_kn: f64,
    /// Smallest wheel–rail force (kN).
    pub wheel_force_min_kn: f64,
    /// Nominal static wheel load P0 (kN).
    pub static_wheel_load_kn: f64,
    /// Track alone, without the train: largest fastener compression (kN).
    pub fastener_compression_max_static_kn: Option<f64>,
    /// Track alone: largest fastener tension (kN).
    pub fastener_tension_max_static_kn: Option<f64>,
    /// Track alone: largest CA mortar pressure (MPa).
    pub ca_pressure_max_static_mpa: Option<f64>,
    /// Track alone: largest base–subgrade gap (mm).
    pub base_gap_max_static_mm: Option<f64>,
    /// During the passage: largest fastener compression (kN).
    pub fastener_compression_max_kn: Option<f64>,
    /// During the passage: largest fastener tension (kN).
    pub fastener_tension_max_kn: Option<f64>,
    /// During the passage: largest CA mortar pressure (MPa).
    pub ca_pressure_max_mpa: Option<f64>,
    /// During the passage: largest base–subgrade gap (mm).
    pub base_gap_max_mm: Option<f64>,
    /// Residual of the static state with the train (N).
    pub static_residual_n: f64,
    /// Residual of the static state of the track alone (N).
    pub static_residual_no_train_n: Option<f64>,
    /// Time step (s).
    pub dt_s: f64,
    /// Stability limit 2/ω_max (s).
    pub dt_limit_s: f64,
    /// The discretisation in words (`SolverParams::describe`: slabs and bases, rail modes per
    /// fastener bay, time-step bound; "rigid track" without a flexible track).
    pub discretisation: String,
    /// Rail modes NM (0 on a rigid track).
    pub rail_modes: usize,
    /// Modes per slab NS (modal discretisation; null with finite elements or a rigid track).
    pub slab_modes: Option<usize>,
    /// Modes per base section NB (modal discretisation; null with finite elements or a rigid
    /// track).
    pub base_modes: Option<usize>,
    /// Time steps computed.
    pub steps: u64,
    /// Simulated time (s).
    pub duration_s: f64,
    /// Car-body centre at the start of the run (m).
    pub car_start_m: f64,
    /// Car-body centre at the end of the run (m).
    pub car_end_m: f64,
    /// The run was stopped early by an observer.
    pub stopped_early: bool,
    /// Wall-clock time of the run (s): shown in the terminal, not written to summary.json (a
    /// result file is the same bytes for the same inputs, and this is not).
    #[serde(skip)]
    pub run_time_s: f64,
}

/// `summary.json` as written: the [`Summary`] fields, then the `provenance` block (program,
/// version, commit, command line and the complete effective inputs of the run).
#[derive(Debug, Clone, Serialize)]
pub struct SummaryJson<'a> {
    /// The run summary (its fields at the top level, in their order).
    #[serde(flatten)]
    pub summary: &'a Summary,
    /// Name of the standard the run is judged against (`--standard`).
    pub standard: &'a str,
    /// The run judged against every dynamic criterion of that standard: value (processed as
    /// the criterion prescribes), for a processed criterion its raw peak and processing, limit,
    /// unit, margin, pass.
    pub criteria: &'a [crate::criteria::CriterionResult],
    /// Where the result comes from.
    pub provenance: &'a Provenance,
}

impl Summary {
    /// Build the summary of a run.
    pub fn new(model: &Model, sc: &Scenario, r: &RunResult) -> Self {
        let m = &r.maxima;
        let flex = !sc.rigid_track;
        let tr = |v: f64| if flex { Some(v) } else { None };
        let st = r.static_track.as_ref();
        let (wl, amp, x0) = match &sc.settlement {
            Settlement::Cosine(c) => (Some(c.wavelength_m), Some(mm(c.amplitude_m)), Some(c.start_m)),
            _ => (None, None, None),
        };
        Self {
            speed_km_h: m_s_to_kmh(sc.speed_m_s),
            wavelength_m: wl,
            amplitude_mm: amp,
            trough_start_m: x0,
            self_weight: sc.self_weight,
            rigid_track: sc.rigid_track,
            car_body_accel_centre_max_m_s2: m.car_accel_centre_m_s2,
            car_body_accel_bogie_max_m_s2: m.car_accel_bogie_m_s2,
            wheel_load_reduction_max: m.wheel_load_reduction(r.static_wheel_load_n),
            wheel_force_max_kn: kn(m.wheel_force_max_n),
            wheel_force_min_kn: kn(m.wheel_force_min_n),
            static_wheel_load_kn: kn(r.static_wheel_load_n),
            fastener_compression_max_static_kn: st.map(|s| kn(s.maxima.fastener_compression_max_n)),
            fastener_tension_max_static_kn: st.map(|s| kn(s.maxima.fastener_tension_max_n)),
            ca_pressure_max_static_mpa: st.map(|s| mpa(s.maxima.ca_pressure_max_pa)),
            base_gap_max_static_mm: st.map(|s| mm(s.maxima.base_gap_max_m)),
            fastener_compression_max_kn: tr(kn(m.fastener_compression_max_n)),
            fastener_tension_max_kn: tr(kn(m.fastener_tension_max_n)),
            ca_pressure_max_mpa: tr(mpa(m.ca_pressure_max_pa)),
            base_gap_max_mm: tr(mm(m.base_gap_max_m)),
            static_residual_n: r.static_residual_n,
            static_residual_no_train_n: st.map(|s| s.residual_n),
            dt_s: r.dt_s,
            dt_limit_s: r.dt_limit_s,
            discretisation: if flex { model.solver.describe() } else { "rigid track".to_string() },
            rail_modes: if flex { model.nm } else { 0 },
            slab_modes: model.body_modes().filter(|_| flex).map(|m| m.0),
            base_modes: model.body_modes().filter(|_| flex).map(|m| m.1),
            steps: r.steps,
            duration_s: r.duration_s,
            car_start_m: r.car_path_m.0,
            car_end_m: r.car_path_m.1,
            stopped_early: r.stopped_early,
            run_time_s: r.run_time_s,
        }
    }
}
