//! The allowable-settlement envelope: for every speed × wavelength × trough position, the
//! allowable amplitude A* of a cosine trough: the **first exceedance**, the largest amplitude
//! such that every amplitude in [amp-min, A*] keeps every criterion of a standard within its
//! limit. The response is not monotone in the amplitude, so A* is found by a margin-guided
//! march upward from the bracket minimum, refined by steps of the tolerance through the first
//! failing interval ([`march`]), never by a bisection of the bracket; then the intervals below
//! A* where a criterion came close to its limit are sampled finely
//! ([`march::near_limit_scan`]).
//!
//! Pure computation: progress and the journal are the caller's (through `on_point`).

pub mod budget;
pub mod expect;
pub mod march;
pub mod samples;
pub mod verify;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::criteria::{evaluate, evaluate_chords, CriterionResult, LimitWatch, Standard, VehicleHistory};
use crate::error::{ParamError, SimError};
use crate::model::{CosineTrough, Settlement};
use crate::output::{kmh_to_m_s, kn, mm, mpa};
use crate::solver::run::extend_model_to_fit;
use crate::solver::{simulate, Model, RunResult, Scenario};
use march::{first_exceedance, MarchResult, MarchSettings, Probe, SearchStatus};
use samples::{DesignStatistic, PointSamples, SampleSearch};

/// The grid and the search bracket.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvelopeConfig {
    /// Train speeds (km/h). Default 200, 250, 300, 350.
    pub speeds_km_h: Vec<f64>,
    /// Settlement wavelengths (m). Default 5, 6, 7, 8, 10, 15, 20, 30.
    pub wavelengths_m: Vec<f64>,
    /// Trough positions 1..8 across the settlement base section. Default all 8.
    pub positions: Vec<u32>,
    /// Smallest amplitude of the bracket (mm). Default 0.
    pub amp_min_mm: f64,
    /// Largest amplitude of the bracket (mm). Default 60.
    pub amp_max_mm: f64,
    /// Width of the final bracket around A* (mm). Default 0.25.
    pub tol_mm: f64,
    /// Longest step of the upward march (mm). Default 1.25: a 2.5 mm step missed failure
    /// windows at λ 5–10 m, with the step bounded on the worst margin (2 of 160 points) and
    /// still with the per-criterion bound (350 km/h λ 10 m position 1: a window at
    /// 6.5–7.8 mm; docs/envelope.md).
    #[serde(default = "default_max_step")]
    pub max_step_mm: f64,
    /// Fraction of the margin-predicted distance to failure taken as a march step. Default 0.5.
    #[serde(default = "default_margin_safety")]
    pub margin_safety: f64,
    /// Also sample this many equally spaced amplitudes per point (0 = off): a sample below A*
    /// that fails lowers A* to the first failure and is flagged.
    pub check_monotone: usize,
    /// Near-limit scan ([`march::near_limit_scan`]): every interval between two consecutive passing
    /// probes below A* at either end of which some criterion's relative margin is below
    /// `scan_margin` is sampled every `scan_step_mm`; a failing sample lowers A* to the
    /// first exceedance below it and flags the point non-monotone. Default 0.05 mm (a fifth of
    /// the default tolerance); 0 = off. At most `tol_mm`. Read as 0 from a file that does not
    /// give it (written before the scan existed: it was not made).
    #[serde(default)]
    pub scan_step_mm: f64,
    /// Relative margin (0–1) below which a passing probe is near its limit (see
    /// `scan_step_mm`). Default 0.03: three times the 1 % to which the default discretisation
    /// reproduces the refined one's car body accelerations, PD and wheel forces.
    #[serde(default = "default_scan_margin")]
    pub scan_margin: f64,
    /// With K ≥ 2 rail irregularity samples: the quantile q (0–1) of the per-sample A*
    /// reported beside the worst and the median ([`samples`]). Default 0.05: the amplitude
    /// that 95 % of rail realisations tolerate.
    #[serde(default = "default_quantile", skip_serializing_if = "is_default_quantile")]
    pub quantile: f64,
    /// The statistic of the per-sample A* in the design table. Default `worst` (the joint
    /// search); `median` and `quantile` need K ≥ 2 samples.
    #[serde(default, skip_serializing_if = "is_worst")]
    pub design: DesignStatistic,
    /// Rail irregularity samples: an amplitude passes only if it passes on every sample (the
    /// worst sample governs); with K ≥ 2, every sample is also searched on its own
    /// ([`samples`]). Empty: smooth rail. Not serialised (the caller records how the samples
    /// were made).
    #[serde(skip)]
    pub rail_profiles: Vec<std::sync::Arc<crate::model::RailProfile>>,
}

fn default_quantile() -> f64 {
    0.05
}

fn is_default_quantile(q: &f64) -> bool {
    q.to_bits() == default_quantile().to_bits()
}

fn is_worst(d: &DesignStatistic) -> bool {
    *d == DesignStatistic::Worst
}

impl Default for EnvelopeConfig {
    fn default() -> Self {
        Self {
            speeds_km_h: vec![200.0, 250.0, 300.0, 350.0],
            wavelengths_m: vec![5.0, 6.0, 7.0, 8.0, 10.0, 15.0, 20.0, 30.0],
            positions: (1..=8).collect(),
            amp_min_mm: 0.0,
            amp_max_mm: 60.0,
            tol_mm: 0.25,
            max_step_mm: default_max_step(),
            margin_safety: default_margin_safety(),
            check_monotone: 0,
            scan_step_mm: default_scan_step(),
            scan_margin: default_scan_margin(),
            quantile: default_quantile(),
            design: DesignStatistic::Worst,
            rail_profiles: Vec::new(),
        }
    }
}

/// Most grid points of one envelope (speeds × wavelengths × positions; the default grid has 256).
pub const MAX_GRID_POINTS: usize = 10_000;
/// Largest amplitude of the search bracket (mm): 0.5 m, the largest settlement a profile may hold.
pub const MAX_AMPLITUDE_MM: f64 = 500.0;
/// Smallest bracket width `--tol` (mm): 1 µm, far below any survey's resolution.
pub const MIN_TOL_MM: f64 = 0.001;
/// Most march steps across the bracket ((amp-max − amp-min) / max-step).
pub const MAX_MARCH_STEPS: f64 = 10_000.0;
/// Most monotonicity samples per point (`--check-monotone`).
pub const MAX_MONOTONE_SAMPLES: usize = 1000;
/// Most near-limit scan samples per point that `--scan-step` may imply ((amp-max − amp-min) /
/// scan-step).
pub const MAX_SCAN_SAMPLES: f64 = 20_000.0;

fn default_max_step() -> f64 {
    1.25
}

fn default_margin_safety() -> f64 {
    0.5
}

fn default_scan_step() -> f64 {
    0.05
}

fn default_scan_margin() -> f64 {
    0.03
}

impl EnvelopeConfig {
    /// The march settings of this configuration.
    pub fn march(&self) -> MarchSettings {
        MarchSettings {
            min: self.amp_min_mm,
            max: self.amp_max_mm,
            tol: self.tol_mm,
            max_step: self.max_step_mm,
            margin_safety: self.margin_safety,
        }
    }

    /// Reject an impossible grid or bracket, naming the flag.
    pub fn validate(&self) -> Result<(), ParamError> {
        let list = |name: &str, v: &[f64]| -> Result<(), ParamError> {
            if v.is_empty() {
                return Err(ParamError::new(name, "needs at least one value"));
            }
            if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
                return Err(ParamError::new(
                    name,
                    format!("values must be finite and > 0, got {}", crate::error::show(*x)),
                ));
            }
            Ok(())
        };
        list("--speeds", &self.speeds_km_h)?;
        for &v in &self.speeds_km_h {
            crate::solver::config::check_speed_km_h("--speeds", v)?;
        }
        list("--wavelengths", &self.wavelengths_m)?;
        if self.positions.is_empty() || self.positions.iter().any(|p| !(1..=8).contains(p)) {
            return Err(ParamError::new(
                "--positions",
                format!("values must be integers 1..8, got {:?}", self.positions),
            ));
        }
        let distinct = |name: &str, v: &[f64]| -> Result<(), ParamError> {
            for (i, x) in v.iter().enumerate() {
                if v[..i].contains(x) {
                    return Err(ParamError::new(name, format!("values must be distinct, {x} is given twice")));
                }
            }
            Ok(())
        };
        distinct("--speeds", &self.speeds_km_h)?;
        distinct("--wavelengths", &self.wavelengths_m)?;
        distinct("--positions", &self.positions.iter().map(|&p| f64::from(p)).collect::<Vec<_>>())?;
        let n = self.speeds_km_h.len() * self.wavelengths_m.len() * self.positions.len();
        if n > MAX_GRID_POINTS {
            return Err(ParamError::new(
                "--speeds/--wavelengths/--positions",
                format!("the grid has {n} points, more than the limit of {MAX_GRID_POINTS}"),
            ));
        }
        if !(self.amp_min_mm.is_finite() && self.amp_min_mm >= 0.0) {
            return Err(ParamError::new("--amp-min", format!("must be >= 0 mm, got {}", self.amp_min_mm)));
        }
        if !(self.amp_max_mm.is_finite() && self.amp_max_mm > self.amp_min_mm && self.amp_max_mm <= MAX_AMPLITUDE_MM) {
            return Err(ParamError::new(
                "--amp-max",
                format!(
                    "must be above the minimum {} mm and at most {MAX_AMPLITUDE_MM} mm, got {} mm",
                    self.amp_min_mm,
                    crate::error::show(self.amp_max_mm)
                ),
            ));
        }
        if !(self.tol_mm.is_finite() && self.tol_mm >= MIN_TOL_MM && self.tol_mm < self.amp_max_mm - self.amp_min_mm) {
            return Err(ParamError::new(
                "--tol",
                format!(
                    "must be at least {MIN_TOL_MM} mm and smaller than the bracket ({} mm), got {} mm",
                    self.amp_max_mm - self.amp_min_mm,
                    crate::error::show(self.tol_mm)
                ),
            ));
        }
        if !(self.max_step_mm.is_finite() && self.max_step_mm >= self.tol_mm) {
            return Err(ParamError::new(
                "--max-step",
                format!("must be at least the tolerance --tol = {} mm, got {} mm", self.tol_mm, self.max_step_mm),
            ));
        }
        let march = (self.amp_max_mm - self.amp_min_mm) / self.max_step_mm;
        if march > MAX_MARCH_STEPS {
            return Err(ParamError::new(
                "--max-step",
                format!(
                    "a {} mm step needs {march:.0} steps to cross the bracket, more than the limit of {MAX_MARCH_STEPS}: \
                     use a step of at least {} mm",
                    self.max_step_mm,
                    (self.amp_max_mm - self.amp_min_mm) / MAX_MARCH_STEPS
                ),
            ));
        }
        if !(self.scan_step_mm == 0.0
            || (self.scan_step_mm.is_finite() && self.scan_step_mm >= MIN_TOL_MM && self.scan_step_mm <= self.tol_mm))
        {
            return Err(ParamError::new(
                "--scan-step",
                format!(
                    "must be 0 (off) or between {MIN_TOL_MM} mm and the tolerance --tol = {} mm, got {} mm",
                    self.tol_mm,
                    crate::error::show(self.scan_step_mm)
                ),
            ));
        }
        let scan = (self.amp_max_mm - self.amp_min_mm) / self.scan_step_mm;
        if self.scan_step_mm > 0.0 && scan > MAX_SCAN_SAMPLES {
            return Err(ParamError::new(
                "--scan-step",
                format!(
                    "a {} mm scan step could need {scan:.0} runs per point, more than the limit of {MAX_SCAN_SAMPLES}: \
                     use a step of at least {} mm",
                    self.scan_step_mm,
                    (self.amp_max_mm - self.amp_min_mm) / MAX_SCAN_SAMPLES
                ),
            ));
        }
        if !(self.scan_margin.is_finite() && (0.0..=1.0).contains(&self.scan_margin)) {
            return Err(ParamError::new(
                "--scan-margin",
                format!(
                    "must be a fraction in [0, 1] (0.03: within 3 % of a limit), got {}",
                    crate::error::show(self.scan_margin)
                ),
            ));
        }
        if self.check_monotone > MAX_MONOTONE_SAMPLES {
            return Err(ParamError::new(
                "--check-monotone",
                format!("must be 0..{MAX_MONOTONE_SAMPLES} samples per point, got {}", self.check_monotone),
            ));
        }
        if !(self.quantile.is_finite() && (0.0..=1.0).contains(&self.quantile)) {
            return Err(ParamError::new(
                "--quantile",
                format!(
                    "must be a fraction in [0, 1] (0.05: the A* that 95 % of samples tolerate), got {}",
                    self.quantile
                ),
            ));
        }
        if !(self.margin_safety > 0.0 && self.margin_safety <= 1.0) {
            return Err(ParamError::new("margin_safety", format!("must be in (0, 1], got {}", self.margin_safety)));
        }
        Ok(())
    }

    /// Reject a sample statistic without samples (`--design median|quantile` needs K ≥ 2 rail
    /// irregularity samples) and a bracket minimum above 0 with samples (checked once
    /// `rail_profiles` is set).
    pub fn validate_samples(&self) -> Result<(), ParamError> {
        if self.rail_profiles.len() >= 2 && self.amp_min_mm > 0.0 {
            return Err(ParamError::new(
                "--amp-min",
                format!(
                    "must be 0 with --seeds K >= 2: a sample that fails at a minimum of {} mm has an unknown A* below \
                     it, so no statistic over the samples could be stated",
                    self.amp_min_mm
                ),
            ));
        }
        if self.design != DesignStatistic::Worst && self.rail_profiles.len() < 2 {
            return Err(ParamError::new(
                "--design",
                format!(
                    "`{}` is a statistic over rail irregularity samples and needs --irregularity with --seeds K >= 2 \
                     ({} sample(s) given)",
                    self.design.name(),
                    self.rail_profiles.len()
                ),
            ));
        }
        Ok(())
    }

    /// The grid points in output order: speed, then wavelength, then position.
    pub fn points(&self) -> Vec<(f64, f64, u32)> {
        let mut v = Vec::new();
        for &s in &self.speeds_km_h {
            for &l in &self.wavelengths_m {
                for &p in &self.positions {
                    v.push((s, l, p));
                }
            }
        }
        v
    }
}

/// Metric values of one run, in the units of the outputs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// max |car body acceleration| at the centre (m/s²).
    pub car_body_accel_centre_m_s2: f64,
    /// max |car body acceleration| above the bogie centres (m/s²).
    pub car_body_accel_bogie_m_s2: f64,
    /// PD (-).
    pub wheel_load_reduction: f64,
    /// Largest wheel–rail force (kN).
    pub wheel_force_max_kn: f64,
    /// Smallest wheel–rail force (kN).
    pub wheel_force_min_kn: f64,
    /// Largest fastener compression during the passage (kN).
    pub fastener_compression_max_kn: f64,
    /// Largest fastener tension during the passage (kN).
    pub fastener_tension_max_kn: f64,
    /// Largest CA mortar pressure during the passage (MPa).
    pub ca_pressure_max_mpa: f64,
    /// Largest base–subgrade gap during the passage (mm).
    pub base_gap_max_mm: f64,
    /// Largest fastener compression without the train (kN).
    pub fastener_compression_max_static_kn: f64,
    /// Largest fastener tension without the train (kN).
    pub fastener_tension_max_static_kn: f64,
}

impl Metrics {
    /// The maxima of the passage, in the units of the outputs: car body accelerations (centre,
    /// above the bogies), PD, wheel force max and min, fastener compression and tension, CA
    /// pressure, base gap (the static maxima without the train are not among them).
    pub fn passage_values(&self) -> [f64; 9] {
        [
            self.car_body_accel_centre_m_s2,
            self.car_body_accel_bogie_m_s2,
            self.wheel_load_reduction,
            self.wheel_force_max_kn,
            self.wheel_force_min_kn,
            self.fastener_compression_max_kn,
            self.fastener_tension_max_kn,
            self.ca_pressure_max_mpa,
            self.base_gap_max_mm,
        ]
    }

    /// The value of a criterion's metric in SI units, if recorded here.
    pub fn si(&self, metric: crate::criteria::Metric) -> Option<f64> {
        use crate::criteria::Metric::*;
        Some(match metric {
            CarBodyAccelBogie => self.car_body_accel_bogie_m_s2,
            CarBodyAccelCentre => self.car_body_accel_centre_m_s2,
            WheelLoadReduction => self.wheel_load_reduction,
            WheelForceMax => self.wheel_force_max_kn * 1e3,
            FastenerCompression => self.fastener_compression_max_kn * 1e3,
            FastenerTension => self.fastener_tension_max_kn * 1e3,
            CaPressure => self.ca_pressure_max_mpa * 1e6,
            BaseGap => self.base_gap_max_mm * 1e-3,
            FastenerCompressionStatic => self.fastener_compression_max_static_kn * 1e3,
            FastenerTensionStatic => self.fastener_tension_max_static_kn * 1e3,
            CaPressureStatic | BaseGapStatic => return None,
        })
    }

    /// From a complete run.
    pub fn of(r: &RunResult) -> Self {
        let m = &r.maxima;
        let st = r.static_track.as_ref().map(|s| s.maxima);
        Self {
            car_body_accel_centre_m_s2: m.car_accel_centre_m_s2,
            car_body_accel_bogie_m_s2: m.car_accel_bogie_m_s2,
            wheel_load_reduction: m.wheel_load_reduction(r.static_wheel_load_n),
            wheel_force_max_kn: kn(m.wheel_force_max_n),
            wheel_force_min_kn: kn(m.wheel_force_min_n),
            fastener_compression_max_kn: kn(m.fastener_compression_max_n),
            fastener_tension_max_kn: kn(m.fastener_tension_max_n),
            ca_pressure_max_mpa: mpa(m.ca_pressure_max_pa),
            base_gap_max_mm: mm(m.base_gap_max_m),
            fastener_compression_max_static_kn: st.map_or(f64::NAN, |s| kn(s.fastener_compression_max_n)),
            fastener_tension_max_static_kn: st.map_or(f64::NAN, |s| kn(s.fastener_tension_max_n)),
        }
    }
}

/// What one simulation at one amplitude says.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// Amplitude (mm).
    pub amplitude_mm: f64,
    /// Every criterion holds.
    pub pass: bool,
    /// Worst relative margin (limit − value)/limit over every criterion, chords included
    /// (`None` when the run stopped early at a failure or nothing was evaluated).
    #[serde(default)]
    pub margin: Option<f64>,
    /// Relative margin of every criterion: the pack's chords, then its dynamic criteria, in the
    /// pack's order (the worst over the rail irregularity samples; NaN where a criterion had no
    /// value; empty when the run stopped early). The march bounds its step per criterion.
    #[serde(default)]
    pub margins: Vec<f64>,
    /// The criterion that failed (the first exceeded during the run, or the most exceeded at
    /// its end); `None` on a pass.
    pub failed: Option<String>,
    /// Metrics of a complete run (`None` when the run stopped early at a failure).
    pub metrics: Option<Metrics>,
    /// The processed criteria of a complete run: processed and raw value side by side (of the
    /// worst sample; empty when the pack processes nothing or the run stopped early).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub processed: Vec<CriterionResult>,
}

/// The result at one grid point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointResult {
    /// Position in the grid (output order).
    pub index: usize,
    /// Speed (km/h).
    pub speed_km_h: f64,
    /// Wavelength (m).
    pub wavelength_m: f64,
    /// Trough position 1..8.
    pub position: u32,
    /// Trough start x0 (m).
    pub trough_start_m: f64,
    /// How the search ended.
    pub status: SearchStatus,
    /// Allowable amplitude A* (mm), the first exceedance: every probe in [amp-min, A*] passed
    /// (the bracket minimum if it fails, the maximum if every probe passed).
    pub allowable_amplitude_mm: f64,
    /// Bracket: A* passes, `bracket_hi_mm` fails (equal to A* when the search did not
    /// converge).
    pub bracket_lo_mm: f64,
    /// The first amplitude found to fail (mm).
    pub bracket_hi_mm: f64,
    /// Longest march step allowed (mm).
    #[serde(default)]
    pub max_step_mm: f64,
    /// Shortest march step taken (mm): below `max_step_mm` where the margin bound shortened it.
    #[serde(default)]
    pub min_step_mm: f64,
    /// Every probe of the search in the order made: (amplitude mm, pass).
    #[serde(default)]
    pub probes: Vec<(f64, bool)>,
    /// Criterion that fails just above A* ("none" if everything passes up to the maximum).
    pub governing: String,
    /// Solver runs for this point (the shared zero-amplitude run counts for every point).
    pub runs: u32,
    /// Metric values at A* (for `fails_at_min`, of the complete run at the bracket minimum:
    /// [`confirm_failure`]).
    pub at_allowable: Option<Metrics>,
    /// The processed criteria at A*: processed and raw value side by side (empty when the
    /// pack processes nothing).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub processed_at_allowable: Vec<CriterionResult>,
    /// Monotonicity samples (amplitude mm, pass), if requested.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub monotone_samples: Vec<(f64, bool)>,
    /// `Some(false)` when the samples show pass after fail (the response is not monotone in
    /// the amplitude here; A* is still the first exceedance).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub monotone: Option<bool>,
    /// Runs of the near-limit scan ([`march::near_limit_scan`]; included in `runs`).
    #[serde(default)]
    pub scan_runs: u32,
    /// The failing amplitude (mm) that the near-limit scan found below the march's A*, which
    /// it lowered (the point is then flagged non-monotone); `None` when it found none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scan_window_mm: Option<f64>,
    /// With K ≥ 2 rail irregularity samples: A* of every sample searched on its own, and the
    /// worst, median and quantile ([`samples`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<PointSamples>,
}

impl PointResult {
    /// Check a recorded point (read back from a journal, a shard or an envelope.json) against
    /// the grid of `cfg`, the `standard` searched against and the model's `layout`: it must be
    /// one of the grid's points at its index, with the trough start of its position; its A*
    /// and bracket consistent with its status and the bracket of the search; its governing
    /// criterion `none` exactly when every amplitude passes and a criterion of the standard
    /// otherwise; its probes consistent with A* as the search makes them (every probe below
    /// the first failure passes, the first failure is a failing probe, the probe at the
    /// bracket minimum fails when the search fails there); its metrics finite. The message
    /// says what is wrong, starting with the point.
    pub fn validate_record(
        &self,
        cfg: &EnvelopeConfig,
        standard: &Standard,
        layout: &crate::model::TrackLayout,
    ) -> Result<(), String> {
        let points = cfg.points();
        let here = (self.speed_km_h, self.wavelength_m, self.position);
        let what = format!("point {} ({} km/h, λ {} m, position {})", self.index, here.0, here.1, here.2);
        match points.get(self.index) {
            Some(&p) if p == here => {}
            _ => return Err(format!("{what} is not a point of this grid ({} points)", points.len())),
        }
        let bad = |m: String| Err(format!("{what}: {m}"));
        let x0 = layout.trough_start_for_position(self.position).map_err(|e| format!("{what}: {e}"))?;
        let off = (self.trough_start_m - x0).abs();
        if off.is_nan() || off > 1e-9 * x0.abs().max(1.0) {
            return bad(format!(
                "trough_start_m = {} m is not the start of trough position {} on this track ({x0} m)",
                crate::error::show(self.trough_start_m),
                self.position
            ));
        }
        let (a, lo, hi) = (self.allowable_amplitude_mm, self.bracket_lo_mm, self.bracket_hi_mm);
        let (min, max) = (cfg.amp_min_mm, cfg.amp_max_mm);
        let slack = 1e-9 * max.max(1.0);
        let consistent = a.is_finite()
            && hi.is_finite()
            && a == lo
            && min <= lo
            && lo <= hi
            && hi <= max
            && match self.status {
                SearchStatus::FailsAtMin => lo == min && hi == min,
                SearchStatus::PassesAtMax => lo == max && hi == max,
                SearchStatus::Converged => hi > lo && hi - lo <= cfg.tol_mm + slack,
            };
        if !consistent {
            return bad(format!(
                "A* = {} mm with bracket [{}, {}] mm ({}) is inconsistent with the search bracket [{min}, {max}] mm and \
                 --tol {} mm",
                crate::error::show(a),
                crate::error::show(lo),
                crate::error::show(hi),
                crate::files::envelope::status_name(self.status),
                cfg.tol_mm
            ));
        }
        let passes = self.status == SearchStatus::PassesAtMax;
        let known = |g: &str| g == crate::criteria::NO_CRITERION || standard.criterion_index(g).is_some();
        if !known(&self.governing) || (self.governing == crate::criteria::NO_CRITERION) != passes {
            return bad(format!(
                "governing = {:?} must be {} (status {})",
                self.governing,
                if passes {
                    "`none`: every amplitude passes".to_string()
                } else {
                    format!("the id of a criterion of standard `{}` that fails above A*", standard.name)
                },
                crate::files::envelope::status_name(self.status)
            ));
        }
        self.validate_probes(min, max)?;
        let metrics = self.at_allowable.iter().flat_map(Metrics::passage_values);
        let processed = self.processed_at_allowable.iter().flat_map(|c| [c.value, c.raw_value]).flatten();
        if let Some(v) = metrics.chain(processed).find(|v| !v.is_finite()) {
            return bad(format!("a metric at A* is not finite ({v})"));
        }
        if let Some(s) = &self.samples {
            let stats = [&s.median, &s.quantile_value];
            let values = s
                .per_sample
                .iter()
                .map(|x| (x.allowable_amplitude_mm, x.governing.as_str()))
                .chain(stats.iter().map(|x| (x.allowable_amplitude_mm, x.governing.as_str())));
            for (v, g) in values {
                // Every sample's search continues from the joint A* (every sample passes up to it).
                if v.is_nan() || v < a || v > max || !known(g) {
                    return bad(format!(
                        "a per-sample A* of {} mm (governing {g:?}) is outside [A*, amp_max] = [{a}, {max}] mm or \
                         names no criterion of the standard",
                        crate::error::show(v)
                    ));
                }
            }
            if s.count != s.per_sample.len() {
                return bad(format!("{} samples are recorded, {} searches", s.count, s.per_sample.len()));
            }
        }
        Ok(())
    }

    /// The probes and monotonicity samples of a record against its status and bracket (as
    /// [`march::first_exceedance`], the monotonicity re-march and [`march::near_limit_scan`]
    /// make them). A record without probes (written before they were recorded) is not checked.
    fn validate_probes(&self, min: f64, max: f64) -> Result<(), String> {
        let (lo, hi) = (self.bracket_lo_mm, self.bracket_hi_mm);
        let what = || format!("point {}", self.index);
        let all = self.probes.iter().chain(&self.monotone_samples);
        // The last monotonicity sample, min + n·(max − min)/n, may round a step above max.
        let slack = 1e-9 * max.abs().max(1.0);
        if let Some(&(x, _)) = all.clone().find(|(x, _)| !(x.is_finite() && (min - slack..=max + slack).contains(x))) {
            return Err(format!(
                "{}: a probe at {} mm lies outside the search bracket [{min}, {max}] mm",
                what(),
                crate::error::show(x)
            ));
        }
        // Runs are deterministic: one amplitude, one verdict.
        for (i, &(x, p)) in self.probes.iter().enumerate() {
            if self.probes[..i].iter().chain(&self.monotone_samples).any(|&(y, q)| y == x && q != p) {
                return Err(format!("{}: the probe at {x} mm both passes and fails", what()));
            }
        }
        if self.probes.is_empty() {
            return Ok(());
        }
        let at = |x: f64| self.probes.iter().find(|q| q.0 == x).map(|q| q.1);
        let first_fail = self.probes.iter().filter(|q| !q.1).map(|q| q.0).fold(f64::INFINITY, f64::min);
        let wrong = match self.status {
            SearchStatus::FailsAtMin => (at(min) != Some(false)).then(|| format!("no failing probe at A* = {min} mm")),
            SearchStatus::PassesAtMax => {
                if first_fail.is_finite() {
                    Some(format!("the probe at {first_fail} mm fails, below A* = {max} mm"))
                } else {
                    (at(max) != Some(true)).then(|| format!("no passing probe at A* = {max} mm"))
                }
            }
            SearchStatus::Converged => {
                let lo_passes = at(lo) == Some(true) || self.monotone_samples.contains(&(lo, true));
                if first_fail < hi {
                    Some(format!("the probe at {first_fail} mm fails, below A* = {lo} mm or inside its bracket"))
                } else if first_fail != hi {
                    Some(format!("no failing probe at the bracket's upper end {hi} mm"))
                } else if !lo_passes {
                    Some(format!("no passing probe at A* = {lo} mm"))
                } else {
                    None
                }
            }
        };
        if let Some(w) = wrong {
            return Err(format!("{}: the probes contradict the result: {w}", what()));
        }
        let top = if self.status == SearchStatus::FailsAtMin { min } else { lo };
        if let Some(&(x, _)) = self.monotone_samples.iter().find(|&&(x, p)| x <= top && !p && x > min) {
            return Err(format!("{}: the monotonicity sample at {x} mm fails, below A* = {lo} mm", what()));
        }
        if let Some(w) = self.scan_window_mm.filter(|&w| !(self.status == SearchStatus::Converged && w == hi)) {
            return Err(format!(
                "{}: scan_window_mm = {} mm is not the bracket's upper end {hi} mm",
                what(),
                crate::error::show(w)
            ));
        }
        Ok(())
    }
}

/// Table cell of a grid point: A* with the governing criterion's letter, or the
/// out-of-bracket statement.
pub fn cell_text(standard: &Standard, p: &PointResult) -> String {
    let mark = standard.letter(&p.governing);
    let flag = if p.monotone == Some(false) { " (non-monotone)" } else { "" };
    match p.status {
        SearchStatus::Converged => format!("{:.2} {mark}{flag}", p.allowable_amplitude_mm),
        // The point's own value: the bracket's end for a search, the bound for a sample
        // statistic that draws on a sample passing up to the maximum (see `samples`).
        SearchStatus::FailsAtMin => format!("fails at {:.2} {mark}{flag}", p.allowable_amplitude_mm),
        SearchStatus::PassesAtMax => format!("≥ {:.2}{flag}", p.allowable_amplitude_mm),
    }
}

/// The model extended, if needed, so that every trough of the grid fits with the run-out
/// behind it; returns the model and how many base sections were added.
pub fn model_for_grid(model: &Model, cfg: &EnvelopeConfig) -> Result<(Model, usize), ParamError> {
    let mut scenarios = Vec::new();
    for &l in &cfg.wavelengths_m {
        for &p in &cfg.positions {
            let x0 = model.layout.trough_start_for_position(p)?;
            let trough = CosineTrough { start_m: x0, wavelength_m: l, amplitude_m: 0.01 };
            scenarios.push(Scenario::new(1.0, Settlement::Cosine(trough)));
        }
    }
    let to_flag = |e: ParamError| match e.field.as_str() {
        "settlement" | "wavelength" | "x0/wavelength" => ParamError::new("--wavelengths", e.message),
        "x0" => ParamError::new("--positions", e.message),
        _ => e,
    };
    extend_model_to_fit(model, &scenarios).map_err(to_flag)
}

fn scenario(speed_km_h: f64, settlement: Settlement) -> Scenario {
    Scenario::new(kmh_to_m_s(speed_km_h), settlement)
}

/// The run of one sample (`None`: smooth rail) over `settlement` at `speed_km_h`.
fn sample_scenario(
    speed_km_h: f64,
    settlement: &Settlement,
    profile: Option<&std::sync::Arc<crate::model::RailProfile>>,
) -> Scenario {
    let mut sc = scenario(speed_km_h, settlement.clone());
    sc.rail_profile = profile.cloned();
    sc
}

/// One rail irregularity sample simulated at one amplitude (see [`trial`]).
#[derive(Debug, Clone)]
pub enum SampleRun {
    /// The run stopped at the first exceeded limit: the index of that criterion in the pack.
    Stopped(usize),
    /// A complete run: the verdict of every dynamic criterion and the metrics.
    Complete {
        /// Verdicts in the pack's order.
        verdicts: Vec<CriterionResult>,
        /// Metrics of the run.
        metrics: Metrics,
    },
}

/// Simulate one sample (`None`: smooth rail) and judge it, stopping at the first exceeded limit.
pub fn run_sample(
    model: &Model,
    standard: &Standard,
    speed_km_h: f64,
    settlement: &Settlement,
    profile: Option<&std::sync::Arc<crate::model::RailProfile>>,
) -> Result<SampleRun, SimError> {
    let watch = LimitWatch::new(standard, speed_km_h, model.static_wheel_load_n());
    judged_run(model, standard, speed_km_h, (settlement, profile), watch)
}

/// A run that stopped at its first exceeded limit at the bracket minimum decides a point
/// `fails_at_min` (or every point of a speed, at zero amplitude) from a few steps. Such a run is
/// made once more to its end without stopping, so that a diverging model is an error
/// ([`SimError::Unstable`]) and not a failing point: fasteners 1 mm apart (before the accepted
/// ranges) blew up that way, and the envelope reported "fails at 0.00 mm" with exit 0. The
/// complete run is judged too: its metrics are the row's values at the bracket minimum
/// ([`with_confirmed_metrics`]).
pub fn confirm_failure(
    model: &Model,
    standard: &Standard,
    speed_km_h: f64,
    settlement: &Settlement,
    profile: Option<&std::sync::Arc<crate::model::RailProfile>>,
) -> Result<SampleRun, SimError> {
    judged_run(model, standard, speed_km_h, (settlement, profile), LimitWatch::never())
}

/// The run of one sample under `watch` (which may stop it at an exceeded limit), judged.
fn judged_run(
    model: &Model,
    standard: &Standard,
    speed_km_h: f64,
    (settlement, profile): (&Settlement, Option<&std::sync::Arc<crate::model::RailProfile>>),
    mut watch: LimitWatch,
) -> Result<SampleRun, SimError> {
    let sc = sample_scenario(speed_km_h, settlement, profile);
    // A processed criterion is judged on the whole history (the watch does not stop on it).
    let (r, history) = if standard.needs_history() {
        let mut obs = (watch, VehicleHistory::new());
        let r = simulate(model, &sc, &mut obs)?;
        watch = obs.0;
        (r, Some(obs.1))
    } else {
        (simulate(model, &sc, &mut watch)?, None)
    };
    if let Some(i) = watch.exceeded {
        return Ok(SampleRun::Stopped(i));
    }
    Ok(SampleRun::Complete { verdicts: evaluate(standard, &r, speed_km_h, history.as_ref()), metrics: Metrics::of(&r) })
}

/// The failing trial `stopped` at the bracket minimum, with the metrics (and processed values)
/// of the complete runs `complete` of every sample there (the worst sample's, as in
/// [`trial_with`]). The verdict and the failing criterion stay those of the stopped trial (the
/// first limit exceeded). The complete runs fail too (a limit exceeded during a run stays
/// exceeded at its end); if they did not, that is an error ([`SimError::Inconsistent`]), so
/// that a row never shows passing values beside a failing verdict.
fn with_confirmed_metrics(
    standard: &Standard,
    settlement: &Settlement,
    stopped: &Trial,
    complete: &[SampleRun],
) -> Result<Trial, SimError> {
    let full = trial_with(standard, settlement, stopped.amplitude_mm, complete.len(), |k| Ok(complete[k].clone()))?;
    if full.pass {
        // A limit exceeded during a run stays exceeded at its end: the complete runs must fail.
        return Err(SimError::Inconsistent(format!(
            "at {} mm the run stopped at an exceeded limit, but the complete runs pass",
            stopped.amplitude_mm
        )));
    }
    let mut t = stopped.clone();
    t.metrics = full.metrics;
    t.processed = full.processed;
    Ok(t)
}

/// Simulate one amplitude (on every rail irregularity sample) and judge it, stopping a run at
/// the first exceeded limit; the metrics are those of the worst sample.
pub fn trial(
    model: &Model,
    standard: &Standard,
    speed_km_h: f64,
    settlement: Settlement,
    amplitude_mm: f64,
    profiles: &[std::sync::Arc<crate::model::RailProfile>],
) -> Result<Trial, SimError> {
    let n = profiles.len().max(1);
    trial_with(standard, &settlement, amplitude_mm, n, |k| {
        run_sample(model, standard, speed_km_h, &settlement, profiles.get(k))
    })
}

/// [`trial`] with the sample runs supplied by `run(k)` for samples k = 0..n in order (the
/// caller may take them from a cache); a run that stops at an exceeded limit ends the trial
/// (the later samples are not asked for). Geometric (chord) criteria need no run.
pub fn trial_with(
    standard: &Standard,
    settlement: &Settlement,
    amplitude_mm: f64,
    n_samples: usize,
    mut run: impl FnMut(usize) -> Result<SampleRun, SimError>,
) -> Result<Trial, SimError> {
    let chords = evaluate_chords(standard, settlement);
    let fail_early = |id: &str| Trial {
        amplitude_mm,
        pass: false,
        margin: None,
        margins: vec![],
        failed: Some(id.to_string()),
        metrics: None,
        processed: Vec::new(),
    };
    if let Some(f) = chords.iter().find(|c| !c.pass) {
        return Ok(fail_early(&f.id));
    }
    let chord_margin = chords.iter().filter_map(|c| c.margin).fold(f64::INFINITY, f64::min);
    let mut margins: Vec<f64> = chords.iter().map(|c| c.margin.unwrap_or(f64::NAN)).collect();
    if standard.criteria.is_empty() {
        let margin = chord_margin.is_finite().then_some(chord_margin);
        return Ok(Trial {
            amplitude_mm,
            pass: true,
            margin,
            margins,
            failed: None,
            metrics: None,
            processed: Vec::new(),
        });
    }
    let n_chords = margins.len();
    margins.resize(n_chords + standard.criteria.len(), f64::INFINITY);
    let mut worst_sample: Option<(f64, Metrics, Vec<CriterionResult>)> = None;
    let mut worst_margin = chord_margin;
    let mut failed: Option<(f64, String)> = None;
    for k in 0..n_samples.max(1) {
        let (verdicts, metrics) = match run(k)? {
            SampleRun::Stopped(i) => return Ok(fail_early(&standard.criteria[i].id)),
            SampleRun::Complete { verdicts, metrics } => (verdicts, metrics),
        };
        for (m, v) in margins[n_chords..].iter_mut().zip(&verdicts) {
            // NaN (no value) stays NaN: `f64::min` would drop it.
            *m = match v.margin {
                Some(x) if !m.is_nan() => m.min(x),
                _ => f64::NAN,
            };
        }
        let min_margin = verdicts.iter().map(|v| v.margin.unwrap_or(f64::NEG_INFINITY)).fold(f64::INFINITY, f64::min);
        worst_margin = worst_margin.min(min_margin);
        if let Some(v) = verdicts
            .iter()
            .filter(|v| !v.pass)
            .min_by(|a, b| a.margin.unwrap_or(f64::NEG_INFINITY).total_cmp(&b.margin.unwrap_or(f64::NEG_INFINITY)))
        {
            if failed.as_ref().is_none_or(|f| min_margin < f.0) {
                failed = Some((min_margin, v.id.clone()));
            }
        }
        if worst_sample.as_ref().is_none_or(|w| min_margin < w.0) {
            let processed = verdicts.into_iter().filter(|v| v.processing.is_some()).collect();
            worst_sample = Some((min_margin, metrics, processed));
        }
    }
    Ok(Trial {
        amplitude_mm,
        pass: failed.is_none(),
        margin: (failed.is_none() && worst_margin.is_finite()).then_some(worst_margin),
        margins,
        failed: failed.map(|f| f.1),
        metrics: worst_sample.as_ref().map(|w| w.1),
        processed: worst_sample.map(|w| w.2).unwrap_or_default(),
    })
}

/// A cosine trough of `amplitude_mm` and `wavelength_m` starting at trough position 1..8
/// (no settlement at zero amplitude).
pub fn trough_at_position(
    model: &Model,
    wavelength_m: f64,
    position: u32,
    amplitude_mm: f64,
) -> Result<Settlement, SimError> {
    if amplitude_mm == 0.0 {
        return Ok(Settlement::None);
    }
    let x0 = model.layout.trough_start_for_position(position)?;
    Ok(Settlement::Cosine(CosineTrough { start_m: x0, wavelength_m, amplitude_m: amplitude_mm / 1e3 }))
}

/// The zero-amplitude runs of one speed (the bracket minimum when it is 0): the same for every
/// wavelength and position, so made once per speed and shared.
#[derive(Debug, Clone)]
pub struct Baseline {
    /// The trial over every sample.
    pub trial: Trial,
    /// The run of every sample (all of them, so that each sample's own search can share it).
    pub runs: Vec<SampleRun>,
}

impl Baseline {
    /// The zero-amplitude runs at `speed_km_h` on every sample of `profiles` (smooth rail if
    /// empty).
    pub fn new(
        model: &Model,
        standard: &Standard,
        speed_km_h: f64,
        profiles: &[std::sync::Arc<crate::model::RailProfile>],
    ) -> Result<Self, SimError> {
        let runs: Vec<SampleRun> = (0..profiles.len().max(1))
            .map(|k| run_sample(model, standard, speed_km_h, &Settlement::None, profiles.get(k)))
            .collect::<Result<_, _>>()?;
        let mut trial = trial_with(standard, &Settlement::None, 0.0, runs.len(), |k| Ok(runs[k].clone()))?;
        if runs.iter().any(|r| matches!(r, SampleRun::Stopped(_))) {
            let complete = runs
                .iter()
                .enumerate()
                .map(|(k, r)| match r {
                    SampleRun::Stopped(_) => {
                        confirm_failure(model, standard, speed_km_h, &Settlement::None, profiles.get(k))
                    }
                    SampleRun::Complete { .. } => Ok(r.clone()),
                })
                .collect::<Result<Vec<_>, _>>()?;
            trial = with_confirmed_metrics(standard, &Settlement::None, &trial, &complete)?;
        }
        Ok(Self { trial, runs })
    }
}

/// The passing trials of a search (amplitude, worst margin, trial), for the near-limit scan
/// ([`march::near_limit_scan`]).
type Passes = std::cell::RefCell<Vec<(f64, f64, Trial)>>;

/// Record the probe at `a` in `passes` if it passed.
fn record(passes: &Passes, a: f64, p: &Probe<Trial>) {
    if p.pass {
        passes.borrow_mut().push((a, march::worst_margin(&p.margins), p.payload.clone()));
    }
}

/// The criterion that fails just above A* and the trial at A* (at the bracket minimum when
/// even that fails) of a finished search.
fn governing_of(b: &MarchResult<Trial>) -> (String, Option<&Trial>) {
    match b.status {
        SearchStatus::FailsAtMin => {
            let t = b.at_hi.as_ref().expect("failed trial");
            (t.failed.clone().unwrap_or_default(), Some(t))
        }
        SearchStatus::PassesAtMax => (crate::criteria::NO_CRITERION.to_string(), b.at_lo.as_ref()),
        SearchStatus::Converged => {
            (b.at_hi.as_ref().and_then(|t| t.failed.clone()).unwrap_or_default(), b.at_lo.as_ref())
        }
    }
}

/// Search one grid point for its first exceedance. `baseline` holds the runs at the bracket
/// minimum when they are shared (zero amplitude: the same for every wavelength and position
/// at a speed). With K ≥ 2 rail irregularity samples the point's A* is the joint search's
/// (every sample must pass) and each sample is then searched on its own ([`samples`]), the
/// runs of one search reused by the others.
pub fn search_point(
    model: &Model,
    standard: &Standard,
    cfg: &EnvelopeConfig,
    index: usize,
    (speed, wavelength, position): (f64, f64, u32),
    baseline: Option<&Baseline>,
) -> Result<PointResult, SimError> {
    use std::cell::{Cell, RefCell};
    use std::collections::HashMap;
    let k = cfg.rail_profiles.len();
    let statistics = k >= 2;
    // Runs by (sample, amplitude bits); only kept when several searches share them.
    let cache: RefCell<HashMap<(usize, u64), SampleRun>> = RefCell::new(HashMap::new());
    let made = Cell::new(0u32);
    if let (true, Some(b)) = (statistics, baseline) {
        let mut c = cache.borrow_mut();
        for (i, r) in b.runs.iter().enumerate() {
            c.insert((i, cfg.amp_min_mm.to_bits()), r.clone());
        }
    }
    let sample = |i: usize, a: f64, s: &Settlement| -> Result<SampleRun, SimError> {
        if !statistics {
            return run_sample(model, standard, speed, s, cfg.rail_profiles.get(i));
        }
        if let Some(r) = cache.borrow().get(&(i, a.to_bits())) {
            return Ok(r.clone());
        }
        let r = run_sample(model, standard, speed, s, cfg.rail_profiles.get(i))?;
        made.set(made.get() + 1);
        cache.borrow_mut().insert((i, a.to_bits()), r.clone());
        Ok(r)
    };
    // The trial at `a` on the samples `which` (all of them: None).
    let judge = |a: f64, which: Option<usize>| -> Result<Probe<Trial>, SimError> {
        let s = trough_at_position(model, wavelength, position, a)?;
        let t = match which {
            None => trial_with(standard, &s, a, k.max(1), |i| sample(i, a, &s))?,
            Some(j) => trial_with(standard, &s, a, 1, |_| sample(j, a, &s))?,
        };
        Ok(Probe { pass: t.pass, margins: t.margins.clone(), payload: t })
    };
    // Every passing trial of the joint search (amplitude, worst margin, trial), for the
    // near-limit scan.
    let passes = Passes::default();
    let eval = |a: f64| {
        let p = judge(a, None)?;
        record(&passes, a, &p);
        Ok::<_, SimError>(p)
    };
    let known =
        baseline.map(|b| Probe { pass: b.trial.pass, margins: b.trial.margins.clone(), payload: b.trial.clone() });
    if let Some(k) = &known {
        record(&passes, cfg.amp_min_mm, k);
    }
    let mut b = first_exceedance(&cfg.march(), known, eval)?;
    let mut runs = b.evaluations + u32::from(baseline.is_some());
    let stopped = b.at_hi.as_ref().is_some_and(|t| t.metrics.is_none());
    if b.status == SearchStatus::FailsAtMin && stopped && baseline.is_none() {
        // (A shared baseline was confirmed when it was made.) Counted as runs of the point.
        let s = trough_at_position(model, wavelength, position, cfg.amp_min_mm)?;
        let mut complete = Vec::with_capacity(k.max(1));
        for i in 0..k.max(1) {
            complete.push(confirm_failure(model, standard, speed, &s, cfg.rail_profiles.get(i))?);
            runs += 1;
        }
        if let Some(t) = b.at_hi.as_mut() {
            *t = with_confirmed_metrics(standard, &s, t, &complete)?;
        }
    }
    let mut monotone_samples = Vec::new();
    let mut monotone = None;
    if cfg.check_monotone > 0 {
        let n = cfg.check_monotone;
        let mut first_fail: Option<f64> = None;
        for i in 0..n {
            let a = cfg.amp_min_mm + (i + 1) as f64 * (cfg.amp_max_mm - cfg.amp_min_mm) / n as f64;
            // A sample at an amplitude the march already probed reuses its verdict (runs are
            // deterministic: the same amplitude gives the same bits).
            let pass = match b.probes.iter().find(|q| q.0.to_bits() == a.to_bits()) {
                Some(q) => q.1,
                None => {
                    runs += 1;
                    eval(a)?.pass
                }
            };
            monotone_samples.push((a, pass));
            if !pass && first_fail.is_none() {
                first_fail = Some(a);
            }
        }
        monotone = Some(monotone_samples.windows(2).all(|w| w[0].1 || !w[1].1));
        // A sample below A* that fails: the march stepped over a failure window. A* becomes the
        // first exceedance below that sample (march again on the shortened bracket).
        if let Some(a_fail) = first_fail.filter(|a| *a < b.lo) {
            let mut s = cfg.march();
            s.max = a_fail;
            let known = baseline.map(|t| Probe {
                pass: t.trial.pass,
                margins: t.trial.margins.clone(),
                payload: t.trial.clone(),
            });
            // The march reaches the failing sample at the latest (runs are deterministic).
            let b2 = first_exceedance(&s, known, eval)?;
            runs += b2.evaluations;
            let mut probes = b.probes.clone();
            probes.extend(b2.probes.iter().cloned());
            b = b2;
            b.probes = probes;
        }
    }
    let seen = passes.borrow().clone();
    let (scan_runs, scan_window_mm) =
        march::near_limit_scan(cfg.scan_step_mm, cfg.scan_margin, &seen, &mut b, |a| judge(a, None))?;
    runs += scan_runs;
    if scan_window_mm.is_some() {
        monotone = Some(false);
    }
    let (governing, at) = governing_of(&b);
    let at_allowable = at.and_then(|t| t.metrics);
    let processed_at_allowable = at.map(|t| t.processed.clone()).unwrap_or_default();
    let samples = if statistics {
        let joint_made = made.get();
        let per_sample = (0..k)
            .map(|j| {
                // Sample j's trial at `a` when known without a new run (a cached run, or a
                // geometric criterion that fails whatever the rail).
                let cached = |a: f64| -> Result<Option<Trial>, SimError> {
                    let s = trough_at_position(model, wavelength, position, a)?;
                    let mut missing = false;
                    let t = trial_with(standard, &s, a, 1, |_| match cache.borrow().get(&(j, a.to_bits())) {
                        Some(r) => Ok(r.clone()),
                        None => {
                            missing = true;
                            Ok(SampleRun::Stopped(0))
                        }
                    })?;
                    Ok((!missing).then_some(t))
                };
                let monotone: Vec<f64> = monotone_samples.iter().map(|m: &(f64, bool)| m.0).collect();
                sample_search(cfg, &b, &governing, &monotone, j, cached, |a| judge(a, Some(j)))
            })
            .collect::<Result<Vec<_>, SimError>>()?;
        Some(PointSamples::new(per_sample, cfg.quantile, made.get() - joint_made))
    } else {
        None
    };
    Ok(PointResult {
        index,
        speed_km_h: speed,
        wavelength_m: wavelength,
        position,
        trough_start_m: model.layout.trough_start_for_position(position)?,
        status: b.status,
        allowable_amplitude_mm: b.lo,
        bracket_lo_mm: b.lo,
        bracket_hi_mm: b.hi,
        max_step_mm: cfg.max_step_mm,
        min_step_mm: b.min_step,
        probes: b.probes,
        governing,
        runs,
        at_allowable,
        processed_at_allowable,
        monotone_samples,
        monotone,
        scan_runs,
        scan_window_mm,
        samples,
    })
}

/// The search of sample `j` on its own, continued from the joint search `joint` over every
/// sample: every joint probe up to its A* passed on every sample, so sample j's first
/// exceedance is at least the joint A*, and its march continues from there ([`samples`]):
///
/// * the joint search passed up to the bracket maximum: so did sample j;
/// * sample j failed at the joint search's first failure: its A* is the joint A*;
/// * otherwise the march continues upward from the joint A* (from the bracket minimum when
///   even that failed on another sample), its first step bounded by sample j's margins at the
///   joint's last two passes; with `--check-monotone`, a monotonicity sample below the result
///   that failed on sample j lowers it to the first exceedance below that sample.
///
/// `cached(a)`: sample j's trial at `a` if it is known without a new run; `eval` judges
/// sample j alone (through the cache).
#[allow(clippy::too_many_arguments)]
fn sample_search(
    cfg: &EnvelopeConfig,
    joint: &MarchResult<Trial>,
    joint_governing: &str,
    joint_monotone: &[f64],
    j: usize,
    cached: impl Fn(f64) -> Result<Option<Trial>, SimError>,
    eval: impl FnMut(f64) -> Result<Probe<Trial>, SimError>,
) -> Result<SampleSearch, SimError> {
    let done = |status: SearchStatus, a: f64, hi: f64, governing: String| SampleSearch {
        sample: j,
        status,
        allowable_amplitude_mm: a,
        bracket_hi_mm: hi,
        governing,
        probes: 0,
    };
    if joint.status == SearchStatus::PassesAtMax {
        return Ok(done(SearchStatus::PassesAtMax, joint.lo, joint.hi, joint_governing.to_string()));
    }
    if let Some(t) = cached(joint.hi)?.filter(|t| !t.pass) {
        return Ok(done(joint.status, joint.lo, joint.hi, t.failed.unwrap_or_default()));
    }
    let mut s = cfg.march();
    let (known, before) = if joint.status == SearchStatus::Converged {
        s.min = joint.lo;
        let before = joint
            .probes
            .iter()
            .filter(|&&(a, pass)| pass && a < joint.lo)
            .map(|&(a, _)| a)
            .fold(None, |m: Option<f64>, a| Some(m.map_or(a, |m| m.max(a))))
            .map(&cached)
            .transpose()?
            .flatten()
            .map(|t| (t.amplitude_mm, t.margins));
        (cached(joint.lo)?, before)
    } else {
        (cached(s.min)?, None)
    };
    let known = known.map(|t| Probe { pass: t.pass, margins: t.margins.clone(), payload: t });
    // Sample j's passing trials (amplitude, worst margin, trial), for its near-limit scan.
    let passes = Passes::default();
    if let Some(k) = &known {
        record(&passes, s.min, k);
    }
    let mut inner = eval;
    let mut eval = |a: f64| {
        let p = inner(a)?;
        record(&passes, a, &p);
        Ok::<_, SimError>(p)
    };
    let mut r = march::first_exceedance_after(&s, known.clone(), before.clone(), &mut eval)?;
    let mut probes = r.evaluations;
    // `--check-monotone`: the joint search's monotonicity samples judged on sample j (from
    // the cache where the joint search ran them); one below A*_j that fails means the march
    // stepped over a failure window: march again below it.
    let mut first_fail = None;
    for &a in joint_monotone.iter().filter(|&&a| a < r.lo && a > s.min) {
        if !eval(a)?.pass {
            first_fail = Some(a);
            break;
        }
    }
    if let Some(a_fail) = first_fail {
        s.max = a_fail;
        r = march::first_exceedance_after(&s, known, before, &mut eval)?;
        probes += r.evaluations;
    }
    // The near-limit scan of sample j's own march (below the joint A*, the joint search's scan
    // covered every sample: its margins are the worst over them).
    let seen = passes.borrow().clone();
    probes += march::near_limit_scan(cfg.scan_step_mm, cfg.scan_margin, &seen, &mut r, &mut eval)?.0;
    let mut out = done(r.status, r.lo, r.hi, governing_of(&r).0);
    out.probes = probes;
    Ok(out)
}

/// Compute every grid point not in `done`, in parallel; `on_point` is called (from worker
/// threads) as each point finishes. Returns all points in grid order.
pub fn run_envelope(
    model: &Model,
    standard: &Standard,
    cfg: &EnvelopeConfig,
    done: Vec<PointResult>,
    on_point: &(dyn Fn(&PointResult) + Sync),
) -> Result<Vec<PointResult>, SimError> {
    let all: Vec<usize> = (0..cfg.points().len()).collect();
    run_envelope_points(model, standard, cfg, &all, done, on_point)
}

/// The grid points of shard `index` of `count` (1-based): every `count`-th point from
/// `index − 1`, interleaved so that each shard gets its share of every speed and wavelength
/// (the expected cost of a point follows them) — the same subset whatever the thread count.
pub fn shard_indices(n_points: usize, index: usize, count: usize) -> Vec<usize> {
    (0..n_points).filter(|&i| shard_of(i, count) == index).collect()
}

/// The shard (1-based) of `count` that grid point `i` belongs to.
pub fn shard_of(i: usize, count: usize) -> usize {
    i % count + 1
}

/// As [`run_envelope`] for the grid points `indices` only (a shard); returns those points
/// (with the ones in `done`) in grid order.
pub fn run_envelope_points(
    model: &Model,
    standard: &Standard,
    cfg: &EnvelopeConfig,
    indices: &[usize],
    done: Vec<PointResult>,
    on_point: &(dyn Fn(&PointResult) + Sync),
) -> Result<Vec<PointResult>, SimError> {
    cfg.validate()?;
    cfg.validate_samples()?;
    model.check_processing(standard, None)?;
    // Build the shared caches (stability limit, static factorisations) once, before the threads.
    model.stability(true);
    let points = cfg.points();
    let mut have = vec![false; points.len()];
    for p in &done {
        if p.index < have.len() {
            have[p.index] = true;
        }
    }
    let pending: Vec<usize> = indices.iter().copied().filter(|&i| i < points.len() && !have[i]).collect();
    // The zero-amplitude run is the same for every wavelength and position at a speed.
    let baselines: Vec<Option<Baseline>> = if cfg.amp_min_mm == 0.0 && !pending.is_empty() {
        cfg.speeds_km_h
            .par_iter()
            .map(|&s| Baseline::new(model, standard, s, &cfg.rail_profiles).map(Some))
            .collect::<Result<_, _>>()?
    } else {
        vec![None; cfg.speeds_km_h.len()]
    };
    let per_speed = cfg.wavelengths_m.len() * cfg.positions.len();
    let mut fresh: Vec<PointResult> = pending
        .par_iter()
        .map(|&i| {
            let r = search_point(model, standard, cfg, i, points[i], baselines[i / per_speed].as_ref())?;
            on_point(&r);
            Ok(r)
        })
        .collect::<Result<_, SimError>>()?;
    let mut wanted = vec![false; points.len()];
    for &i in indices.iter().filter(|&&i| i < points.len()) {
        wanted[i] = true;
    }
    fresh.extend(done.into_iter().filter(|p| p.index < points.len() && wanted[p.index]));
    fresh.sort_by_key(|p| p.index);
    Ok(fresh)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The committed envelopes: grid, standard, track layout and points as recorded.
    fn committed(name: &str) -> (EnvelopeConfig, Standard, crate::model::TrackLayout, Vec<PointResult>) {
        let path = format!("{}/reports/{name}/envelope.json", env!("CARGO_MANIFEST_DIR"));
        let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let cfg: EnvelopeConfig = serde_json::from_value(j["grid"].clone()).unwrap();
        let standard: Standard = serde_json::from_value(j["standard"].clone()).unwrap();
        let track: crate::model::TrackParams =
            serde_json::from_value(j["provenance"]["inputs"]["track"].clone()).unwrap();
        let layout = crate::model::TrackLayout::new(&track).unwrap();
        let points = j["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| crate::files::envelope::point_from_json(p.clone()).unwrap())
            .collect();
        (cfg, standard, layout, points)
    }

    /// Every point the envelope wrote satisfies the record's invariants.
    #[test]
    fn the_committed_envelopes_are_valid_records() {
        for name in ["china-hsr", "example"] {
            let (cfg, standard, layout, points) = committed(name);
            crate::files::envelope::check_points(&points, &cfg, &standard, &layout).unwrap();
        }
    }

    /// A record that contradicts the standard, the grid or itself is refused, naming the point.
    #[test]
    fn a_record_contradicting_the_standard_the_grid_or_itself_is_refused() {
        let (cfg, standard, layout, points) = committed("china-hsr");
        let converged = points.iter().find(|p| p.status == SearchStatus::Converged && p.position == 1).unwrap();
        let passes = points.iter().find(|p| p.status == SearchStatus::PassesAtMax).unwrap();
        let check = |p: &PointResult| p.validate_record(&cfg, &standard, &layout);
        check(converged).unwrap();
        let with = |p: &PointResult, f: &dyn Fn(&mut PointResult)| {
            let mut q = p.clone();
            f(&mut q);
            check(&q).unwrap_err()
        };
        let e = with(converged, &|q| q.governing = "colour".into());
        assert!(e.starts_with(&format!("point {}", converged.index)) && e.contains("\"colour\""), "{e}");
        assert!(with(converged, &|q| q.governing = "none".into()).contains("governing"));
        assert!(with(passes, &|q| q.governing = "wheel-load-reduction".into()).contains("`none`"));
        assert!(with(converged, &|q| q.governing = String::new()).contains("governing"));
        let e = with(converged, &|q| q.trough_start_m = 99.0);
        assert!(e.contains("trough_start_m = 99 m") && e.contains("45.288"), "{e}");
        // A* moved down, the bracket with it: no probe fails at its new upper end (passing
        // probes above A* are not refused as such: a monotonicity re-march leaves them).
        let e = with(converged, &|q| {
            q.allowable_amplitude_mm = 3.0;
            q.bracket_lo_mm = 3.0;
            q.bracket_hi_mm = 3.25;
        });
        assert!(
            e.contains("the probes contradict the result: no failing probe at the bracket's upper end 3.25 mm"),
            "{e}"
        );
        // The failing probe at the bracket's upper end flipped to a pass.
        let e = with(converged, &|q| {
            let hi = q.bracket_hi_mm;
            q.probes.iter_mut().filter(|p| p.0 == hi).for_each(|p| p.1 = true);
        });
        assert!(e.contains("no failing probe at the bracket's upper end"), "{e}");
        // A passing probe below A* flipped to a failure.
        let e = with(converged, &|q| q.probes[1].1 = false);
        assert!(e.contains("fails, below A*"), "{e}");
        let e = with(passes, &|q| q.probes[3].1 = false);
        assert!(e.contains("fails, below A*"), "{e}");
        let e = with(converged, &|q| q.probes.push((1e6, false)));
        assert!(e.contains("outside the search bracket"), "{e}");
        let e = with(converged, &|q| q.probes.push((q.probes[1].0, false)));
        assert!(e.contains("both passes and fails"), "{e}");
        let e = with(converged, &|q| q.at_allowable.as_mut().unwrap().wheel_load_reduction = f64::NAN);
        assert!(e.contains("not finite"), "{e}");
        let e = with(converged, &|q| q.scan_window_mm = Some(1.0));
        assert!(e.contains("scan_window_mm"), "{e}");
        for (a, lo) in [(-50.0, -50.0), (1e308, 1e308)] {
            let e = with(converged, &|q| {
                q.allowable_amplitude_mm = a;
                q.bracket_lo_mm = lo;
            });
            assert!(e.contains("inconsistent"), "{e}");
        }
        assert!(with(converged, &|q| q.speed_km_h = -1.0).contains("not a point of this grid"));
        assert!(with(converged, &|q| q.position = 99).contains("not a point of this grid"));
    }
}
