//! The envelope's result files: the rows of `envelope.csv`, the `envelope.json` record, the
//! text of `envelope.md` and the design table printed on the terminal.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::criteria::Standard;
use crate::provenance::Provenance;
use crate::search::march::SearchStatus;
use crate::search::samples::{design_view, statistic_views, DesignStatistic};
use crate::search::verify::{design_certificates, design_point, Certificate, Verified, VerifyScope};
use crate::search::{cell_text, EnvelopeConfig, PointResult};
use crate::solver::Model;

/// A row of `envelope.csv`: one grid point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnvelopeRow<'a> {
    /// Train speed (km/h).
    pub speed_km_h: f64,
    /// Trough wavelength λ (m).
    pub wavelength_m: f64,
    /// Trough position 1..8.
    pub position: u32,
    /// Allowable amplitude A*, the first exceedance (mm). Empty when the search did not
    /// converge: see `allowable_at_least_mm` and `fails_at_min_mm`.
    pub allowable_amplitude_mm: Option<f64>,
    /// `passes_at_max`: every amplitude of the bracket passes, A* ≥ this (the bracket maximum, mm).
    pub allowable_at_least_mm: Option<f64>,
    /// `fails_at_min`: the bracket minimum already fails (mm); no allowable amplitude in the bracket.
    pub fails_at_min_mm: Option<f64>,
    /// Id of the criterion that fails just above A* (empty if none).
    pub governing: &'a str,
    /// Solver runs of the search.
    pub runs: u32,
    /// How the search ended: converged, fails_at_min or passes_at_max.
    pub status: &'a str,
    /// Largest amplitude known to pass (mm).
    pub bracket_lo_mm: f64,
    /// Smallest amplitude known to fail (mm).
    pub bracket_hi_mm: f64,
    /// Longest march step allowed (mm).
    pub max_step_mm: f64,
    /// Smallest march step taken (mm).
    pub min_step_mm: f64,
    /// Trough start x0 (m).
    pub trough_start_m: f64,
    /// false when the point is known not to be monotone in the amplitude (a `--check-monotone`
    /// sample passes above a failing one, or the near-limit scan found a failure below a pass);
    /// true when `--check-monotone` samples pass up to a failure and fail from there on; empty
    /// otherwise.
    pub monotone: Option<bool>,
    /// The failing amplitude (mm) that the near-limit scan found below the march's A* (which it
    /// lowered); empty when it found none.
    pub scan_window_mm: Option<f64>,
    /// `--verify` on a design row: "agrees" / "DISAGREES" (the refined discretisation at A*
    /// and A* + tol); empty on the other rows and without `--verify`.
    pub verified: &'a str,
    /// At A*: max |car body acceleration| at the centre (m/s²).
    pub car_body_accel_centre_m_s2: Option<f64>,
    /// At A*: max |car body acceleration| above the bogies (m/s²).
    pub car_body_accel_bogie_m_s2: Option<f64>,
    /// At A*: wheel load reduction rate PD (-).
    pub wheel_load_reduction: Option<f64>,
    /// At A*: largest wheel–rail force (kN).
    pub wheel_force_max_kn: Option<f64>,
    /// At A*: smallest wheel–rail force (kN).
    pub wheel_force_min_kn: Option<f64>,
    /// At A*: largest fastener compression during the passage (kN).
    pub fastener_compression_max_kn: Option<f64>,
    /// At A*: largest fastener tension during the passage (kN).
    pub fastener_tension_max_kn: Option<f64>,
    /// At A*: largest CA mortar pressure (MPa).
    pub ca_pressure_max_mpa: Option<f64>,
    /// At A*: largest base–subgrade gap (mm).
    pub base_gap_max_mm: Option<f64>,
    /// At A*: largest fastener compression without the train (kN).
    pub fastener_compression_max_static_kn: Option<f64>,
    /// At A*: largest fastener tension without the train (kN).
    pub fastener_tension_max_static_kn: Option<f64>,
    /// At A*: every processed criterion as `id: processed P (raw R) unit`, joined by `; `
    /// (the column exists only when the standard processes a criterion).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub processed: Option<String>,
    /// With K ≥ 2 rail irregularity samples (these columns exist only then): K.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub samples: Option<usize>,
    /// The median of the per-sample A* (mm; a lower bound when `median_status` is passes_at_max).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub a_star_median_mm: Option<f64>,
    /// converged, passes_at_max (a lower bound) or fails_at_min.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub median_status: Option<&'a str>,
    /// Governing criterion of the median.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub median_governing: Option<&'a str>,
    /// The quantile q (0–1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub quantile: Option<f64>,
    /// The q-quantile of the per-sample A* (mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub a_star_quantile_mm: Option<f64>,
    /// converged, passes_at_max (a lower bound) or fails_at_min.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub quantile_status: Option<&'a str>,
    /// Governing criterion of the quantile.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub quantile_governing: Option<&'a str>,
    /// A* of every sample, in sample order, joined by `;` (mm; `>=60` for a sample that passes
    /// up to the bracket maximum, `fails_at_min:0` for one that fails at its minimum).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub a_star_per_sample_mm: Option<String>,
}

/// The processed criteria of a point in one cell: `id: processed P (raw R) unit; …`.
pub fn processed_text(p: &PointResult) -> String {
    let num = |v: Option<f64>| v.map_or("n/a".to_string(), |x| format!("{x:.4}"));
    p.processed_at_allowable
        .iter()
        .map(|c| format!("{}: processed {} (raw {}) {}", c.id, num(c.value), num(c.raw_value), c.unit))
        .collect::<Vec<_>>()
        .join("; ")
}

/// The name of a search status in `envelope.csv`.
pub fn status_name(s: SearchStatus) -> &'static str {
    match s {
        SearchStatus::Converged => "converged",
        SearchStatus::FailsAtMin => "fails_at_min",
        SearchStatus::PassesAtMax => "passes_at_max",
    }
}

/// The model an envelope was computed on (`envelope.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelInfo {
    /// Base sections of the model.
    pub base_sections: usize,
    /// Base sections added so that every trough fits.
    pub base_sections_added: usize,
    /// Rail length (m).
    pub rail_length_m: f64,
    /// The discretisation in words (`SolverParams::describe`: slabs and bases, rail modes per
    /// fastener bay, time-step bound).
    pub discretisation: String,
    /// Rail modes NM.
    pub rail_modes: usize,
    /// Modes per slab NS (modal discretisation; null with finite elements).
    pub slab_modes: Option<usize>,
    /// Modes per base section NB (modal discretisation; null with finite elements).
    pub base_modes: Option<usize>,
}

/// What `allowable_amplitude_mm` means, stated in every envelope.json.
pub const DEFINITION: &str =
    "allowable_amplitude_mm is the first exceedance: the largest amplitude A* such that every \
amplitude from grid.amp_min_mm up to A* keeps every criterion within its limit (the response is not monotone in the \
amplitude; a larger amplitude that passes again does not count). Found by a march upward from amp_min_mm in steps of \
at most grid.max_step_mm (shorter where a criterion's margin is small and falling), then steps of grid.tol_mm from the last \
pass through the first failing interval; then every interval between passes below A* at either end of which a criterion \
is within grid.scan_margin of its limit is sampled every grid.scan_step_mm, a failing sample lowering A* below it \
(scan_window_mm). A failure window narrower than the step taken there can be missed (docs/envelope.md). \
In points[], allowable_amplitude_mm is null unless status is converged: passes_at_max gives allowable_at_least_mm (every \
amplitude of the bracket passes), fails_at_min gives fails_at_min_mm (the bracket minimum fails).";

/// The near-limit scan of `cfg` in words, for envelope.md and the report.
pub fn scan_sentence(cfg: &EnvelopeConfig) -> String {
    if cfg.scan_step_mm > 0.0 {
        // The percentage rounded to 1e-6 so that 0.07 prints as 7, not 7.000000000000001.
        let pct = (cfg.scan_margin * 100.0 * 1e6).round() / 1e6;
        format!(
            "every interval between passes below A* where a criterion is within {pct} % of its limit is then sampled \
             every {} mm (near-limit scan; a failure found lowers A* and marks the point non-monotone)",
            cfg.scan_step_mm
        )
    } else {
        "no near-limit scan (--scan-step 0)".to_string()
    }
}

/// `envelope.json`.
#[derive(Debug, Clone, Serialize)]
pub struct EnvelopeJson<'a> {
    /// Program, version, commit, command line and the complete effective inputs.
    pub provenance: &'a Provenance,
    /// What `allowable_amplitude_mm` means ([`DEFINITION`]).
    pub definition: &'a str,
    /// The standard searched against.
    pub standard: &'a Standard,
    /// The grid and search settings.
    pub grid: &'a EnvelopeConfig,
    /// The model.
    pub model: ModelInfo,
    /// Solver runs in all.
    pub solver_runs: u64,
    /// One result per grid point ([`point_json`]).
    pub points: Vec<serde_json::Value>,
    /// The `--verify` certificate, when requested.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub verification: Option<Verification<'a>>,
}

/// The `--verify` certificate in `envelope.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Verification<'a> {
    /// What the certificate checks ([`VERIFY_DEFINITION`]).
    pub definition: &'static str,
    /// Which points were re-simulated: `design` (the design values) or `all` (every grid point).
    pub scope: VerifyScope,
    /// One certificate per design value (with scope `all`, those among `points`).
    pub design_values: Vec<&'a Certificate>,
    /// With scope `all`: one certificate per grid point, in the order of `points`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub points: Option<&'a [Certificate]>,
}

/// What the `--verify` certificate checks, stated in envelope.json.
pub const VERIFY_DEFINITION: &str =
    "each design value (per speed and wavelength, the minimum of A* over the positions; \
with scope all, every grid point) re-simulated with the refined discretisation (rail modes per bay x2, slab/base modes \
or finite-element subdivisions x2, half the time step): it agrees when the refined model passes at pass_amplitude_mm \
(A*, or amp_max_mm for passes_at_max) and fails at fail_amplitude_mm (the first failure above A*, A* + tol; amp_min_mm \
for fails_at_min). Only these two amplitudes are re-simulated.";

/// The `verification` section of an `envelope.json` read back (the report states it).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct VerificationFile {
    /// Which points were re-simulated (absent in files written before `--verify all`: design).
    #[serde(default)]
    pub scope: VerifyScope,
    /// One certificate per design value.
    pub design_values: Vec<Certificate>,
    /// With scope `all`: one certificate per grid point.
    #[serde(default)]
    pub points: Option<Vec<Certificate>>,
}

impl VerificationFile {
    /// Check the certificates against the envelope's own points (already checked with
    /// [`check_points`]): one per design point (scope `all`: per grid point too) in their
    /// order, each for that point's A* and status, its verdict the one its runs give. The
    /// message names the certificate.
    pub fn check(&self, cfg: &EnvelopeConfig, points: &[PointResult]) -> Result<(), String> {
        let design = crate::search::verify::design_points(cfg, points);
        let all: Vec<&PointResult> = points.iter().collect();
        let lists: Vec<(&str, &[Certificate], &[&PointResult])> = match (self.scope, &self.points) {
            (VerifyScope::Design, None) => vec![("design_values", &self.design_values, &design)],
            (VerifyScope::All, Some(p)) => vec![("design_values", &self.design_values, &design), ("points", p, &all)],
            (VerifyScope::Design, Some(_)) => return Err("verification: scope design with a points list".into()),
            (VerifyScope::All, None) => return Err("verification: scope all without its points list".into()),
        };
        for (name, certs, of) in lists {
            if certs.len() != of.len() {
                return Err(format!("verification.{name} holds {} certificates for {} points", certs.len(), of.len()));
            }
            for (i, (c, p)) in certs.iter().zip(of).enumerate() {
                let verdict = c.refined_passes.unwrap_or(true) && c.refined_fails.unwrap_or(true);
                if !c.certifies(p) || c.allowable_amplitude_mm != p.allowable_amplitude_mm || c.status != p.status {
                    return Err(format!(
                        "verification.{name}[{i}] ({} km/h, λ {} m, position {}, A* {}) is not the certificate of \
                         point {} km/h, λ {} m, position {}, A* {}",
                        c.speed_km_h,
                        c.wavelength_m,
                        c.position,
                        crate::error::show(c.allowable_amplitude_mm),
                        p.speed_km_h,
                        p.wavelength_m,
                        p.position,
                        crate::error::show(p.allowable_amplitude_mm)
                    ));
                }
                if c.agrees != verdict {
                    return Err(format!("verification.{name}[{i}]: agrees {} contradicts its refined runs", c.agrees));
                }
            }
        }
        Ok(())
    }

    /// The certificate in a sentence (the report's envelope page).
    pub fn sentence(&self) -> String {
        let bad: Vec<String> = self
            .design_values
            .iter()
            .filter(|c| !c.agrees)
            .map(|c| {
                let why = match (c.refined_passes, c.refined_fails) {
                    (Some(false), _) => format!("fails at A* = {:.2} mm", c.allowable_amplitude_mm),
                    (_, Some(false)) => format!(
                        "passes at A* + tol = {:.2} mm as well",
                        c.fail_amplitude_mm.unwrap_or(c.allowable_amplitude_mm)
                    ),
                    _ => "disagrees".into(),
                };
                format!("{} km/h, λ {} m, position {} ({why})", c.speed_km_h, c.wavelength_m, c.position)
            })
            .collect();
        let n = self.design_values.len();
        let mut s = format!(
            "Certificate (--verify): re-simulated with a refined discretisation (every body at twice the resolution, \
             half the time step), {} of {n} design values agree: A* passes and A* + tol fails",
            n - bad.len()
        );
        if !bad.is_empty() {
            let _ = write!(s, "; the refined model disagrees at {}", bad.join("; "));
        }
        s.push('.');
        if let Some(p) = &self.points {
            let k = p.iter().filter(|c| !c.agrees).count();
            let _ = write!(s, " At every grid point (--verify all): {} of {} agree", p.len() - k, p.len());
            s.push_str(if k > 0 { "; those that disagree are listed in envelope.md." } else { "." });
        }
        s
    }
}

impl<'a> Verification<'a> {
    /// The record of certificate `v` of an envelope of `points` made with `cfg`.
    pub fn new(cfg: &EnvelopeConfig, points: &[PointResult], v: &'a Verified) -> Self {
        Self {
            definition: VERIFY_DEFINITION,
            scope: v.scope,
            design_values: design_certificates(cfg, points, &v.certificates),
            points: (v.scope == VerifyScope::All).then_some(v.certificates.as_slice()),
        }
    }
}

impl<'a> EnvelopeRow<'a> {
    /// The row of a grid point, with its `--verify` verdict if `certificates` has one for it;
    /// `processed`: the standard processes a criterion (the `processed` column is written).
    pub fn new(p: &'a PointResult, certificates: Option<&[Certificate]>, processed: bool) -> Self {
        let m = p.at_allowable;
        let verified = certificates.unwrap_or_default().iter().find(|c| c.certifies(p)).map_or("", |c| {
            if c.agrees {
                "agrees"
            } else {
                "DISAGREES"
            }
        });
        let (a_star, at_least, fails_at) = result_columns(p);
        Self {
            speed_km_h: p.speed_km_h,
            wavelength_m: p.wavelength_m,
            position: p.position,
            allowable_amplitude_mm: a_star,
            allowable_at_least_mm: at_least,
            fails_at_min_mm: fails_at,
            governing: &p.governing,
            runs: p.runs,
            status: status_name(p.status),
            bracket_lo_mm: p.bracket_lo_mm,
            bracket_hi_mm: p.bracket_hi_mm,
            max_step_mm: p.max_step_mm,
            min_step_mm: p.min_step_mm,
            trough_start_m: p.trough_start_m,
            monotone: p.monotone,
            scan_window_mm: p.scan_window_mm,
            verified,
            car_body_accel_centre_m_s2: m.map(|m| m.car_body_accel_centre_m_s2),
            car_body_accel_bogie_m_s2: m.map(|m| m.car_body_accel_bogie_m_s2),
            wheel_load_reduction: m.map(|m| m.wheel_load_reduction),
            wheel_force_max_kn: m.map(|m| m.wheel_force_max_kn),
            wheel_force_min_kn: m.map(|m| m.wheel_force_min_kn),
            fastener_compression_max_kn: m.map(|m| m.fastener_compression_max_kn),
            fastener_tension_max_kn: m.map(|m| m.fastener_tension_max_kn),
            ca_pressure_max_mpa: m.map(|m| m.ca_pressure_max_mpa),
            base_gap_max_mm: m.map(|m| m.base_gap_max_mm),
            fastener_compression_max_static_kn: m.map(|m| m.fastener_compression_max_static_kn),
            fastener_tension_max_static_kn: m.map(|m| m.fastener_tension_max_static_kn),
            processed: processed.then(|| processed_text(p)),
            samples: p.samples.as_ref().map(|x| x.count),
            a_star_median_mm: p.samples.as_ref().map(|x| x.median.allowable_amplitude_mm),
            median_status: p.samples.as_ref().map(|x| status_name(x.median.status)),
            median_governing: p.samples.as_ref().map(|x| x.median.governing.as_str()),
            quantile: p.samples.as_ref().map(|x| x.quantile),
            a_star_quantile_mm: p.samples.as_ref().map(|x| x.quantile_value.allowable_amplitude_mm),
            quantile_status: p.samples.as_ref().map(|x| status_name(x.quantile_value.status)),
            quantile_governing: p.samples.as_ref().map(|x| x.quantile_value.governing.as_str()),
            a_star_per_sample_mm: p.samples.as_ref().map(|x| {
                x.per_sample
                    .iter()
                    .map(|c| match c.status {
                        SearchStatus::Converged => format!("{}", c.allowable_amplitude_mm),
                        SearchStatus::PassesAtMax => format!(">={}", c.allowable_amplitude_mm),
                        SearchStatus::FailsAtMin => format!("fails_at_min:{}", c.allowable_amplitude_mm),
                    })
                    .collect::<Vec<_>>()
                    .join(";")
            }),
        }
    }
}

impl<'a> EnvelopeJson<'a> {
    /// The record of an envelope on `model` (`added`: base sections added to fit the grid).
    pub fn new(
        provenance: &'a Provenance,
        standard: &'a Standard,
        cfg: &'a EnvelopeConfig,
        (model, added): (&Model, usize),
        points: &'a [PointResult],
        verified: Option<&'a Verified>,
    ) -> Self {
        let info = ModelInfo {
            base_sections: model.layout.n_bases,
            base_sections_added: added,
            rail_length_m: model.layout.rail_length_m,
            discretisation: model.solver.describe(),
            rail_modes: model.nm,
            slab_modes: model.body_modes().map(|m| m.0),
            base_modes: model.body_modes().map(|m| m.1),
        };
        let runs = points.iter().map(|p| u64::from(p.runs)).sum();
        Self {
            provenance,
            definition: DEFINITION,
            standard,
            grid: cfg,
            model: info,
            solver_runs: runs,
            points: points.iter().map(point_json).collect(),
            verification: verified.map(|v| Verification::new(cfg, points, v)),
        }
    }
}

/// A point as recorded in `envelope.json`: the journal record, with `allowable_amplitude_mm`
/// null unless the search converged and the bound in its own field otherwise
/// (`allowable_at_least_mm` for passes_at_max, `fails_at_min_mm` for fails_at_min), as in
/// envelope.csv.
pub fn point_json(p: &PointResult) -> serde_json::Value {
    let mut v = serde_json::to_value(p).expect("a point serialises");
    let (a_star, at_least, fails_at) = result_columns(p);
    if let Some(m) = v.as_object_mut() {
        m.insert("allowable_amplitude_mm".into(), serde_json::json!(a_star));
        m.insert("allowable_at_least_mm".into(), serde_json::json!(at_least));
        m.insert("fails_at_min_mm".into(), serde_json::json!(fails_at));
    }
    v
}

/// A point of `envelope.json` read back as its journal record: `allowable_amplitude_mm`,
/// null there unless the search converged, is the bracket end as in the journal (the inverse
/// of [`point_json`]). The result columns must be those [`point_json`] writes for the
/// point's status and bracket (a file that lacks them is read without).
pub fn point_from_json(mut v: serde_json::Value) -> Result<PointResult, String> {
    let mut given: [Option<Option<f64>>; 3] = [None; 3];
    let keys = ["allowable_amplitude_mm", "allowable_at_least_mm", "fails_at_min_mm"];
    if let Some(m) = v.as_object_mut() {
        for (g, k) in given.iter_mut().zip(keys) {
            *g = m.get(k).map(serde_json::Value::as_f64);
        }
        if m.get("allowable_amplitude_mm").is_some_and(serde_json::Value::is_null) {
            let lo = m.get("bracket_lo_mm").cloned().unwrap_or(serde_json::Value::Null);
            m.insert("allowable_amplitude_mm".into(), lo);
        }
        m.remove("allowable_at_least_mm");
        m.remove("fails_at_min_mm");
    }
    let p: PointResult = serde_json::from_value(v).map_err(|e| e.to_string())?;
    let (a_star, at_least, fails_at) = result_columns(&p);
    // allowable_amplitude_mm may be given beside the bound (older files): it is checked
    // against the bracket with the record.
    let a_star_ok = match given[0] {
        Some(None) => a_star.is_none(),
        _ => true,
    };
    if !a_star_ok || given[1].is_some_and(|g| g != at_least) || given[2].is_some_and(|g| g != fails_at) {
        let show = |v: Option<f64>| v.map_or("null".to_string(), crate::error::show);
        return Err(format!(
            "point {}: allowable_amplitude_mm {}, allowable_at_least_mm {}, fails_at_min_mm {} contradict status {} \
             with bracket [{}, {}] mm",
            p.index,
            given[0].map_or("absent".into(), show),
            given[1].map_or("absent".into(), show),
            given[2].map_or("absent".into(), show),
            status_name(p.status),
            crate::error::show(p.bracket_lo_mm),
            crate::error::show(p.bracket_hi_mm)
        ));
    }
    Ok(p)
}

/// Check the points of a finished envelope read back from `envelope.json` against its own
/// grid `cfg`, its `standard` and the model's `layout`: every grid point once, in grid order,
/// each consistent ([`PointResult::validate_record`]). The message names the point.
pub fn check_points(
    points: &[PointResult],
    cfg: &EnvelopeConfig,
    standard: &Standard,
    layout: &crate::model::TrackLayout,
) -> Result<(), String> {
    let n = cfg.points().len();
    if points.len() != n {
        return Err(format!("it holds {} points, its grid has {n}", points.len()));
    }
    for (i, p) in points.iter().enumerate() {
        if p.index != i {
            return Err(format!("points[{i}] is point {} of the grid, not point {i}", p.index));
        }
        p.validate_record(cfg, standard, layout).map_err(|e| format!("points[{i}]: {e}"))?;
    }
    Ok(())
}

/// A point's result as written: (A* if the search converged, the bracket maximum if every
/// amplitude passes, the bracket minimum if it already fails), exactly one of them given.
fn result_columns(p: &PointResult) -> (Option<f64>, Option<f64>, Option<f64>) {
    (
        (p.status == SearchStatus::Converged).then_some(p.allowable_amplitude_mm),
        (p.status == SearchStatus::PassesAtMax).then_some(p.bracket_lo_mm),
        (p.status == SearchStatus::FailsAtMin).then_some(p.bracket_hi_mm),
    )
}

/// The criteria of a pack with their letters: `[a] id (metric ≤ limit unit); …`.
pub fn legend(standard: &Standard) -> String {
    let dynamic =
        standard.criteria.iter().map(|c| format!("{} ({} ≤ {} {})", c.id, c.metric.name(), c.limit, c.unit.symbol()));
    let chords = standard
        .chords
        .iter()
        .map(|c| format!("{} (mid-chord offset over {} m ≤ {} {})", c.id, c.chord_m, c.limit, c.unit.symbol()));
    dynamic
        .chain(chords)
        .enumerate()
        .map(|(i, s)| format!("[{}] {s}", (b'a' + i as u8) as char))
        .collect::<Vec<_>>()
        .join("; ")
}

/// `design_table.csv`: one row per wavelength, per speed three columns — the design value (the
/// minimum of A* over the positions, mm; empty when that point passes up to the bracket
/// maximum or fails at its minimum), the position it occurs at, and its governing criterion
/// (or the bound: `passes_at_max: A* >= 60 mm`). For spreadsheets.
pub fn design_table_csv(cfg: &EnvelopeConfig, points: &[PointResult]) -> Vec<u8> {
    let view = design_view(cfg, points);
    let points = &view[..];
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["wavelength_m".to_string()];
    for v in &cfg.speeds_km_h {
        header.extend([format!("a_star_mm_{v}_km_h"), format!("position_{v}_km_h"), format!("governing_{v}_km_h")]);
    }
    w.write_record(&header).expect("in-memory CSV");
    for &l in &cfg.wavelengths_m {
        let mut row = vec![format!("{l}")];
        for &v in &cfg.speeds_km_h {
            match design_point(points, v, l) {
                Some(p) => {
                    let r = EnvelopeRow::new(p, None, false);
                    let governing = match (r.allowable_at_least_mm, r.fails_at_min_mm) {
                        (Some(b), _) => format!("passes_at_max: A* >= {b} mm"),
                        (_, Some(b)) => format!("fails_at_min: fails at {b} mm ({})", p.governing),
                        _ => p.governing.clone(),
                    };
                    row.extend([
                        r.allowable_amplitude_mm.map_or(String::new(), |a| format!("{a}")),
                        p.position.to_string(),
                        governing,
                    ]);
                }
                None => row.extend([String::new(), String::new(), String::new()]),
            }
        }
        w.write_record(&row).expect("in-memory CSV");
    }
    w.into_inner().expect("in-memory CSV")
}

/// Per speed and wavelength, the minimum of A* over the positions (the design value).
pub fn design_table(standard: &Standard, cfg: &EnvelopeConfig, points: &[PointResult]) -> String {
    let label = statistic_label(cfg, points);
    let view = design_view(cfg, points);
    let points = &view[..];
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Design value: allowable amplitude A* (mm), minimum over positions {:?}{label} — standard {}",
        cfg.positions, standard.name
    );
    let _ = write!(s, "{:>12}", "λ (m)");
    for v in &cfg.speeds_km_h {
        let _ = write!(s, " {:>16}", format!("{v} km/h"));
    }
    let _ = writeln!(s);
    for &l in &cfg.wavelengths_m {
        let _ = write!(s, "{l:>12}");
        for &v in &cfg.speeds_km_h {
            let _ = write!(s, " {:>16}", minimum_cell(standard, points, v, l).0);
        }
        let _ = writeln!(s);
    }
    let _ = write!(s, "criteria: {}", legend(standard));
    s
}

/// What the design values are over rail irregularity samples, for a title: empty on smooth
/// rail or one sample, else e.g. `, median of A* over 5 rail irregularity samples`.
pub fn statistic_label(cfg: &EnvelopeConfig, points: &[PointResult]) -> String {
    let Some(k) = points.iter().find_map(|p| p.samples.as_ref().map(|s| s.count)) else { return String::new() };
    let what = match cfg.design {
        DesignStatistic::Worst => "every amplitude up to A* passes on every one".to_string(),
        DesignStatistic::Median => "median of the per-sample A*".to_string(),
        DesignStatistic::Quantile => format!("{}-quantile of the per-sample A*", cfg.quantile),
    };
    format!(", over {k} rail irregularity samples ({what})")
}

/// The design-value cell of a speed and wavelength (minimum over the positions) and its position.
pub fn minimum_cell(standard: &Standard, points: &[PointResult], speed: f64, wavelength: f64) -> (String, u32) {
    match design_point(points, speed, wavelength) {
        Some(p) => (cell_text(standard, p), p.position),
        None => ("-".into(), 0),
    }
}

/// `envelope.md`: the standard, the definition of A*, the model and one table per speed.
pub fn markdown(
    standard: &Standard,
    cfg: &EnvelopeConfig,
    model: &Model,
    added: usize,
    points: &[PointResult],
) -> String {
    let view = design_view(cfg, points);
    let mut s = String::new();
    let _ = writeln!(s, "# Allowable subgrade settlement envelope — {}\n", standard.name);
    let _ = writeln!(
        s,
        "Standard: **{}** — {}; edition: {}; source: {}.\n",
        standard.name, standard.title, standard.edition, standard.source
    );
    let _ = writeln!(s, "Criteria (all must hold):\n");
    for (i, c) in standard.criteria.iter().enumerate() {
        let _ = writeln!(s, "- [{}] {}", (b'a' + i as u8) as char, c.describe());
    }
    let _ = writeln!(
        s,
        "\nA* is the **first exceedance**: the largest amplitude A of a cosine trough such that every amplitude in [{}, A*] \
         keeps every criterion within its limit (the response is not monotone in A, so a larger amplitude may pass again; \
         it does not count). Search: march upward from {} mm in steps of at most {} mm, shortened as the margin of \
         any criterion shrinks, then steps of {} mm from the last pass through the first failing interval; {}. A failure \
         window narrower than the step taken can be missed. The letter marks the criterion that fails just above A*. \
         Model: {} base sections ({:.3} m of rail{}), {}; trough positions 1–8 across base section {} \
         (position 1 = trough starts at its start x = {:.3} m, 8 = at its end).\n",
        cfg.amp_min_mm,
        cfg.amp_min_mm,
        cfg.max_step_mm,
        cfg.tol_mm,
        scan_sentence(cfg),
        model.layout.n_bases,
        model.layout.rail_length_m,
        if added > 0 { format!(", {added} added so that every trough fits") } else { String::new() },
        model.solver.describe(),
        model.layout.settlement_section + 1,
        model.layout.base_start_m[model.layout.settlement_section],
    );
    let label = statistic_label(cfg, points);
    if !label.is_empty() {
        let _ = writeln!(s, "The tables per speed give A*{label}.\n");
    }
    for &v in &cfg.speeds_km_h {
        let _ = writeln!(s, "## {v} km/h\n");
        let _ = write!(s, "| λ (m) |");
        for p in &cfg.positions {
            let _ = write!(s, " pos {p} |");
        }
        let _ = writeln!(s, " **design value** (min) |");
        let _ = write!(s, "|---:|");
        for _ in &cfg.positions {
            let _ = write!(s, "---:|");
        }
        let _ = writeln!(s, "---:|");
        for &l in &cfg.wavelengths_m {
            let _ = write!(s, "| {l} |");
            for &p in &cfg.positions {
                let c = view
                    .iter()
                    .find(|q| q.speed_km_h == v && q.wavelength_m == l && q.position == p)
                    .map_or("-".to_string(), |q| cell_text(standard, q));
                let _ = write!(s, " {c} |");
            }
            let (c, pos) = minimum_cell(standard, &view, v, l);
            let _ = writeln!(s, " **{c}** (pos {pos}) |");
        }
        let _ = writeln!(s);
    }
    if standard.needs_history() {
        s.push_str(&processed_markdown(standard, cfg, points));
    }
    s.push_str(&samples_markdown(standard, cfg, points));
    let runs: u64 = points.iter().map(|p| u64::from(p.runs)).sum();
    let _ = writeln!(s, "Criteria: {}.\n\n{} grid point(s), {} solver runs.", legend(standard), points.len(), runs);
    s
}

/// The design values over the rail irregularity samples: worst, quantile and median side by
/// side, and the per-sample A* at the worst's design point (`envelope.md`; empty without
/// samples).
fn samples_markdown(standard: &Standard, cfg: &EnvelopeConfig, points: &[PointResult]) -> String {
    let Some(k) = points.iter().find_map(|p| p.samples.as_ref().map(|s| s.count)) else { return String::new() };
    let q = cfg.quantile;
    let mut s = format!(
        "## The design values over {k} rail irregularity samples\n\n\
         Every point is searched on every sample on its own (A*_k, the first exceedance of sample k) besides the joint \
         search in which an amplitude passes only if it passes on every sample (the **worst**). The **median** and the \
         **{q}-quantile** (the A* that {:.0} % of the samples tolerate) interpolate linearly between the order statistics \
         of the A*_k at rank (K − 1) q (Hyndman & Fan 7). Each column is the minimum over the positions of its own \
         statistic; ≥ marks a value that draws on a sample passing up to the bracket maximum (a lower bound), \
         \"fails at\" one that draws on a sample failing at the bracket minimum. The design \
         table uses the **{}** (`--design`).\n\n\
         | speed (km/h) | λ (m) | worst | {q}-quantile | median | A*_k at the worst's position (mm) |\n\
         |---:|---:|---|---|---|---|\n",
        100.0 * (1.0 - q),
        cfg.design.name()
    );
    let views = statistic_views(points);
    for &v in &cfg.speeds_km_h {
        for &l in &cfg.wavelengths_m {
            let cells: Vec<String> = views
                .iter()
                .map(|view| match design_point(view, v, l) {
                    Some(p) => format!("{} (pos {})", cell_text(standard, p), p.position),
                    None => "-".into(),
                })
                .collect();
            let per = design_point(points, v, l)
                .and_then(|p| p.samples.as_ref())
                .map(|x| {
                    x.per_sample
                        .iter()
                        .map(|c| sample_value_text(c.status, c.allowable_amplitude_mm))
                        .collect::<Vec<_>>()
                        .join(", ")
                })
                .unwrap_or_default();
            let _ = writeln!(s, "| {v} | {l} | {} | {} | {} | {per} |", cells[0], cells[1], cells[2]);
        }
    }
    s.push('\n');
    s
}

/// A sample's A* (mm) as text: the value, `≥ value` for a lower bound, `fails at value`.
pub fn sample_value_text(status: SearchStatus, a_mm: f64) -> String {
    match status {
        SearchStatus::Converged => format!("{a_mm:.2}"),
        SearchStatus::PassesAtMax => format!("≥ {a_mm:.2}"),
        SearchStatus::FailsAtMin => format!("fails at {a_mm:.2}"),
    }
}

/// The processed criteria at the design values, processed beside raw (`envelope.md`).
fn processed_markdown(standard: &Standard, cfg: &EnvelopeConfig, points: &[PointResult]) -> String {
    let mut s = String::from(
        "## Processed criteria at the design values\n\n\
         A processed criterion is judged on its processed value (see the criteria above); the raw peak of the simulated \
         history is shown beside it, so that the effect of the processing can be seen.\n\n\
         | speed (km/h) | λ (m) | pos | A* (mm) | criterion | processed | raw peak | unit |\n\
         |---:|---:|---:|---:|---|---:|---:|---|\n",
    );
    let num = |v: Option<f64>| v.map_or("n/a".to_string(), |x| format!("{x:.4}"));
    for &v in &cfg.speeds_km_h {
        for &l in &cfg.wavelengths_m {
            let Some(p) = design_point(points, v, l) else { continue };
            for c in &p.processed_at_allowable {
                let _ = writeln!(
                    s,
                    "| {v} | {l} | {} | {} | {} {} | {} | {} | {} |",
                    p.position,
                    cell_text(standard, p),
                    standard.letter(&c.id),
                    c.id,
                    num(c.value),
                    num(c.raw_value),
                    c.unit
                );
            }
        }
    }
    s.push('\n');
    s
}

fn yes_no(b: Option<bool>, yes: &str, no: &str) -> String {
    match b {
        Some(true) => yes.into(),
        Some(false) => no.into(),
        None => "–".into(),
    }
}

/// The `--verify` certificate as markdown sections of `envelope.md`: the design values' table,
/// and with scope `all` the agreement of every grid point per speed and wavelength and a table of
/// the points that disagree.
pub fn certificate_markdown(cfg: &EnvelopeConfig, points: &[PointResult], v: &Verified) -> String {
    const HEAD: &str =
        "| speed (km/h) | λ (m) | pos | A* (mm) | refined at A* | refined margin | refined at A* + tol | \
                        refined agrees |\n|---:|---:|---:|---:|---|---:|---|---|\n";
    let design = design_certificates(cfg, points, &v.certificates);
    let mut s = format!(
        "\n## Certificate: the design values with a refined discretisation (`--verify`)\n\n\
         Each design value re-simulated with every body at twice the resolution and half the time step, at A* (must \
         pass) and at the first failure above it, A* + tol (must fail). A disagreement means that the discretisation \
         moves the design value by more than the search tolerance.\n\n{HEAD}"
    );
    for x in &design {
        s.push_str(&certificate_row(x));
    }
    let bad = design.iter().filter(|x| !x.agrees).count();
    let _ = writeln!(
        s,
        "\n{} of {} design values agree with the refined discretisation.",
        design.len() - bad,
        design.len()
    );
    if v.scope == VerifyScope::All {
        let c = &v.certificates;
        let bad: Vec<&Certificate> = c.iter().filter(|x| !x.agrees).collect();
        let _ = write!(
            s,
            "\n## Certificate: every grid point (`--verify all`)\n\n\
             Every point of the grid re-simulated the same way. {} of {} grid points agree with the refined \
             discretisation. Points that agree, per speed (rows) and wavelength (columns), out of the positions:\n\n\
             | speed (km/h) |",
            c.len() - bad.len(),
            c.len()
        );
        for l in &cfg.wavelengths_m {
            let _ = write!(s, " λ {l} m |");
        }
        s.push_str("\n|---:|");
        s.push_str(&"---:|".repeat(cfg.wavelengths_m.len()));
        s.push('\n');
        for &speed in &cfg.speeds_km_h {
            let _ = write!(s, "| {speed} |");
            for &l in &cfg.wavelengths_m {
                let here: Vec<&Certificate> =
                    c.iter().filter(|x| x.speed_km_h == speed && x.wavelength_m == l).collect();
                let agree = here.iter().filter(|x| x.agrees).count();
                let _ = write!(s, " {agree}/{} |", here.len());
            }
            s.push('\n');
        }
        if bad.is_empty() {
            s.push_str("\nNo grid point disagrees.\n");
        } else {
            // Which way: failing at A* puts the refined model's first failure below the
            // reported A*; passing at A* + tol says only that it does not fail there.
            let at_a = bad.iter().filter(|x| x.refined_passes == Some(false)).count();
            let above = bad.iter().filter(|x| x.refined_fails == Some(false)).count();
            let _ = write!(
                s,
                "\nThe {} grid points that disagree ({at_a} fail at A* with the refined model, {above} pass at A* + tol \
                 with it):\n\n{HEAD}",
                bad.len()
            );
            for x in bad {
                s.push_str(&certificate_row(x));
            }
        }
    }
    s
}

/// One certificate as a row of the certificate tables.
fn certificate_row(x: &Certificate) -> String {
    let pass = x
        .pass_amplitude_mm
        .map_or("–".into(), |a| format!("{a:.2} mm: {}", yes_no(x.refined_passes, "pass", "**FAIL**")));
    let fail = x.fail_amplitude_mm.map_or("–".into(), |a| {
        let crit = match (&x.refined_failed_criterion, x.refined_margin_above) {
            (Some(c), _) => format!(" ({c})"),
            (None, Some(m)) => format!(" (margin {:.1} %)", 100.0 * m),
            _ => String::new(),
        };
        format!("{a:.2} mm: {}{crit}", yes_no(x.refined_fails, "fail", "**PASS**"))
    });
    let margin = x.refined_margin.map_or("–".into(), |m| format!("{:.1} %", 100.0 * m));
    format!(
        "| {} | {} | {} | {:.2} | {pass} | {margin} | {fail} | {} |\n",
        x.speed_km_h,
        x.wavelength_m,
        x.position,
        x.allowable_amplitude_mm,
        if x.agrees { "yes" } else { "**NO**" }
    )
}

/// The certificate in one line for the terminal (at most ten disagreeing points named; the
/// rest are counted, and every one is listed in envelope.md).
pub fn certificate_summary(cfg: &EnvelopeConfig, points: &[PointResult], v: &Verified) -> String {
    const NAMED: usize = 10;
    let name = |x: &Certificate| {
        format!(
            "{} km/h λ {} m pos {} (A* {:.2} mm)",
            x.speed_km_h, x.wavelength_m, x.position, x.allowable_amplitude_mm
        )
    };
    let line = |c: &[&Certificate], what: &str| {
        let bad: Vec<&&Certificate> = c.iter().filter(|x| !x.agrees).collect();
        if bad.is_empty() {
            format!("all {} {what} agree with the refined discretisation", c.len())
        } else {
            let mut named: Vec<String> = bad.iter().take(NAMED).map(|x| name(x)).collect();
            if bad.len() > NAMED {
                named.push(format!("and {} more, listed in envelope.md", bad.len() - NAMED));
            }
            format!(
                "{} of {} {what} DISAGREE with the refined discretisation: {}",
                bad.len(),
                c.len(),
                named.join("; ")
            )
        }
    };
    let design = design_certificates(cfg, points, &v.certificates);
    match v.scope {
        VerifyScope::Design => format!("verify: {}", line(&design, "design values")),
        VerifyScope::All => {
            let all: Vec<&Certificate> = v.certificates.iter().collect();
            format!("verify: {}; {}", line(&design, "design values"), line(&all, "grid points"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(position: u32, status: SearchStatus, lo: f64, hi: f64) -> PointResult {
        PointResult {
            index: 0,
            speed_km_h: 300.0,
            wavelength_m: 6.0,
            position,
            trough_start_m: 45.288,
            status,
            allowable_amplitude_mm: lo,
            bracket_lo_mm: lo,
            bracket_hi_mm: hi,
            max_step_mm: 1.25,
            min_step_mm: 1.25,
            probes: vec![(0.0, true)],
            governing: if status == SearchStatus::PassesAtMax { "none".into() } else { "wheel-load-reduction".into() },
            runs: 3,
            at_allowable: None,
            processed_at_allowable: vec![],
            monotone_samples: vec![],
            monotone: Some(false),
            scan_runs: 0,
            scan_window_mm: None,
            samples: None,
        }
    }

    /// With scope `all`, a certificate of 12 grid points of which 11 disagree: the summary names
    /// ten and counts the rest, the markdown lists all eleven and counts per wavelength; the
    /// design value's verdict is reported on its own too.
    #[test]
    fn every_disagreeing_point_is_listed_in_the_markdown() {
        let cfg = EnvelopeConfig {
            speeds_km_h: vec![300.0],
            wavelengths_m: vec![6.0],
            positions: (1..=12).collect(),
            ..EnvelopeConfig::default()
        };
        let pts: Vec<PointResult> =
            (1..=12).map(|k| point(k, SearchStatus::Converged, 10.0 + k as f64, 10.25 + k as f64)).collect();
        let certificates = pts
            .iter()
            .map(|p| Certificate {
                refined_margin: Some(0.01),
                refined_failed_criterion: (p.position == 1).then(|| "wheel-load-reduction".into()),
                refined_margin_above: (p.position != 1).then_some(0.002),
                ..Certificate::of(p, true, p.position == 1)
            })
            .collect();
        let v = Verified { scope: VerifyScope::All, certificates };
        let line = certificate_summary(&cfg, &pts, &v);
        assert!(line.starts_with("verify: all 1 design values agree"), "{line}");
        assert!(line.contains("11 of 12 grid points DISAGREE"), "{line}");
        assert!(line.contains("pos 11 (A* 21.00 mm)") && !line.contains("pos 12 "), "{line}");
        assert!(line.ends_with("and 1 more, listed in envelope.md"), "{line}");
        let md = certificate_markdown(&cfg, &pts, &v);
        assert!(md.contains("1 of 1 design values agree"), "{md}");
        assert!(md.contains("1 of 12 grid points agree") && md.contains("| 300 | 1/12 |"), "{md}");
        assert_eq!(md.matches("| **NO** |").count(), 11, "{md}");
        assert!(
            md.contains("The 11 grid points that disagree (0 fail at A* with the refined model, 11 pass at A* + tol")
        );
        assert!(md.contains(
            "| 300 | 6 | 12 | 22.00 | 22.00 mm: pass | 1.0 % | 22.25 mm: **PASS** (margin 0.2 %) | **NO** |"
        ));
        let json = serde_json::to_value(Verification::new(&cfg, &pts, &v)).unwrap();
        assert_eq!(json["scope"], "all");
        assert_eq!(json["points"].as_array().unwrap().len(), 12);
        assert_eq!(json["design_values"][0]["position"], 1);
        let design = Verified { scope: VerifyScope::Design, certificates: v.certificates[..1].to_vec() };
        let json = serde_json::to_value(Verification::new(&cfg, &pts, &design)).unwrap();
        assert!(json.get("points").is_none() && json["scope"] == "design", "{json}");
        assert!(!certificate_markdown(&cfg, &pts, &design).contains("every grid point"));
    }

    /// A cut-off is not a result: passes_at_max and fails_at_min rows leave A* empty and give
    /// the bound in its own column, in the CSV, the JSON and the design table; `monotone` is a
    /// boolean.
    #[test]
    fn bounds_are_not_reported_as_results() {
        let pts = [point(1, SearchStatus::PassesAtMax, 60.0, 60.0), point(2, SearchStatus::FailsAtMin, 0.0, 0.0)];
        let mut w = csv::Writer::from_writer(Vec::new());
        for p in &pts {
            w.serialize(EnvelopeRow::new(p, None, false)).unwrap();
        }
        let csv = String::from_utf8(w.into_inner().unwrap()).unwrap();
        let mut lines = csv.lines();
        assert!(lines.next().unwrap().starts_with(
            "speed_km_h,wavelength_m,position,allowable_amplitude_mm,allowable_at_least_mm,fails_at_min_mm,governing"
        ));
        assert!(lines.next().unwrap().starts_with("300.0,6.0,1,,60.0,,none,3,passes_at_max,"), "{csv}");
        let row2 = lines.next().unwrap();
        assert!(row2.starts_with("300.0,6.0,2,,,0.0,wheel-load-reduction,3,fails_at_min,"), "{csv}");
        assert!(row2.contains(",false,"), "monotone as a boolean: {row2}");
        let j = point_json(&pts[0]);
        assert!(j["allowable_amplitude_mm"].is_null() && j["allowable_at_least_mm"] == 60.0, "{j}");
        let cfg = EnvelopeConfig { speeds_km_h: vec![300.0], wavelengths_m: vec![6.0], ..EnvelopeConfig::default() };
        let table = String::from_utf8(design_table_csv(&cfg, &pts)).unwrap();
        assert_eq!(
            table,
            "wavelength_m,a_star_mm_300_km_h,position_300_km_h,governing_300_km_h\n6,,2,fails_at_min: fails at 0 mm (wheel-load-reduction)\n"
        );
    }

    /// A sample statistic that draws on a sample passing up to the bracket maximum is a lower
    /// bound of its own value, shown as such (`≥ 24.00`), never as the bracket maximum and
    /// never as an exact design value; with `--design median` it is the design value.
    #[test]
    fn a_censored_statistic_is_a_bound_of_its_own_value() {
        use crate::search::samples::{order_statistic, PointSamples, SampleSearch};
        let c = |k: usize, a: f64, st: SearchStatus| SampleSearch {
            sample: k,
            status: st,
            allowable_amplitude_mm: a,
            bracket_hi_mm: a,
            governing: if st == SearchStatus::PassesAtMax { "none".into() } else { "wheel-load-reduction".into() },
            probes: 1,
        };
        // K = 2: 20 mm (converged) and ≥ 60 mm: the median 40 mm draws on the bound.
        let per = vec![c(0, 20.0, SearchStatus::Converged), c(1, 60.0, SearchStatus::PassesAtMax)];
        assert_eq!(order_statistic(&per, 0.5).status, SearchStatus::PassesAtMax);
        let mut p = point(1, SearchStatus::Converged, 20.0, 20.25);
        p.samples = Some(PointSamples::new(per, 0.05, 4));
        let standard = Standard::builtin("china-hsr").unwrap().unwrap();
        let cfg = EnvelopeConfig {
            speeds_km_h: vec![300.0],
            wavelengths_m: vec![6.0],
            positions: vec![1],
            design: DesignStatistic::Median,
            ..EnvelopeConfig::default()
        };
        let pts = [p];
        let table = design_table(&standard, &cfg, &pts);
        assert!(table.contains("≥ 40.00") && !table.contains("≥ 60.00"), "{table}");
        assert!(table.contains("median of the per-sample A*"), "{table}");
        let csv = String::from_utf8(design_table_csv(&cfg, &pts)).unwrap();
        assert!(csv.contains("passes_at_max: A* >= 40 mm"), "{csv}");
        let md = markdown(&standard, &cfg, &Model::default_model(), 0, &pts);
        assert!(md.contains("| **≥ 40.00 (non-monotone)** (pos 1) |"), "{md}");
        assert!(md.contains("The tables per speed give A*, over 2 rail irregularity samples (median"), "{md}");
        // The worst stays the joint search's exact value.
        let cfg = EnvelopeConfig { design: DesignStatistic::Worst, ..cfg };
        assert!(design_table(&standard, &cfg, &pts).contains("20.00 [b]"));
    }
}
