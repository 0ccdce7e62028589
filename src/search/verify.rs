//! A certificate for the design values: each design value (per speed and wavelength, the
//! minimum of A* over the trough positions) re-simulated with a refined discretisation
//! ([`SolverParams::refined`](crate::solver::config::SolverParams::refined): every body at
//! twice the resolution, half the time step) at A* and at the first failure above it (A* + tol).
//! With [`VerifyScope::All`] every grid point is certified the same way, not only the design
//! values: a verdict of convergence at each point of the envelope, where the answer is decided.
//!
//! The refined model *agrees* when it passes at A* and fails at A* + tol (for a point that
//! passes up to the bracket maximum: passes at the maximum; for one that fails at the minimum:
//! fails there). A disagreement says that the discretisation moves the design value by more
//! than the search tolerance; it is reported, never hidden. The certificate checks these two
//! amplitudes only, not the whole interval [amp-min, A*] with the refined model.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::march::SearchStatus;
use super::{trial, trough_at_position, EnvelopeConfig, PointResult};
use crate::criteria::Standard;
use crate::error::{ParamError, SimError};
use crate::solver::Model;

/// Which points the certificate re-simulates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VerifyScope {
    /// The design values: per speed and wavelength, the point with the smallest A* ([`design_point`]).
    #[default]
    Design,
    /// Every grid point.
    All,
}

impl VerifyScope {
    /// The name used in flags and files (`design`, `all`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Design => "design",
            Self::All => "all",
        }
    }
}

/// A certificate as a whole: its scope and the verdict on each point it re-simulated, in the
/// order of [`points_to_verify`].
#[derive(Debug, Clone, PartialEq)]
pub struct Verified {
    /// Which points were re-simulated.
    pub scope: VerifyScope,
    /// One verdict per point.
    pub certificates: Vec<Certificate>,
}

/// The refined model's verdict on one grid point (a design value, or any point with
/// [`VerifyScope::All`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Certificate {
    /// Speed (km/h).
    pub speed_km_h: f64,
    /// Wavelength (m).
    pub wavelength_m: f64,
    /// Trough position (for a design value: the position with the smallest A*).
    pub position: u32,
    /// How the envelope's search ended at this point.
    pub status: SearchStatus,
    /// The point's A* (mm): the design value, for a design point.
    pub allowable_amplitude_mm: f64,
    /// Amplitude at which the refined model must pass (mm): A*, or the bracket maximum for
    /// `passes_at_max`; `None` for `fails_at_min`.
    pub pass_amplitude_mm: Option<f64>,
    /// The refined model passes there.
    pub refined_passes: Option<bool>,
    /// Worst relative margin of the refined model there (when it ran to the end).
    pub refined_margin: Option<f64>,
    /// Amplitude at which the refined model must fail (mm): the first failure above A*
    /// (A* + tol), or the bracket minimum for `fails_at_min`; `None` for `passes_at_max`.
    pub fail_amplitude_mm: Option<f64>,
    /// The refined model fails there.
    pub refined_fails: Option<bool>,
    /// The criterion the refined model fails there.
    pub refined_failed_criterion: Option<String>,
    /// Worst relative margin of the refined model there, when it passes (how far from failing).
    pub refined_margin_above: Option<f64>,
    /// The refined model passes where it must pass and fails where it must fail.
    pub agrees: bool,
}

/// The design point of one speed and wavelength: the point with the smallest A* over the
/// positions (the lower position on a tie); `None` when the grid has no such point.
pub fn design_point(points: &[PointResult], speed_km_h: f64, wavelength_m: f64) -> Option<&PointResult> {
    points
        .iter()
        .filter(|p| p.speed_km_h == speed_km_h && p.wavelength_m == wavelength_m)
        .min_by(|a, b| a.allowable_amplitude_mm.total_cmp(&b.allowable_amplitude_mm).then(a.position.cmp(&b.position)))
}

/// The design points of the grid, per speed and wavelength in the grid's order ([`design_point`]).
pub fn design_points<'a>(cfg: &EnvelopeConfig, points: &'a [PointResult]) -> Vec<&'a PointResult> {
    cfg.speeds_km_h
        .iter()
        .flat_map(|&v| cfg.wavelengths_m.iter().filter_map(move |&l| design_point(points, v, l)))
        .collect()
}

/// The model with the refined discretisation (same vehicle and track).
pub fn refined_model(model: &Model) -> Result<Model, ParamError> {
    Model::new(model.vehicle.clone(), model.track.clone(), model.solver.refined()).map_err(|e| {
        // The refined model halves the time-step bound: a bound at the foot of its range
        // cannot be halved (the user gave the bound, not its half).
        let message = if e.field == "solver.max_dt_s" {
            format!(
                "the refined discretisation halves it, from {} s to {} s, below its accepted range ({}): give at \
                     least twice the range's foot",
                crate::error::show(model.solver.max_dt_s),
                crate::error::show(model.solver.max_dt_s / 2.0),
                e.message
            )
        } else {
            format!("refined discretisation: {}", e.message)
        };
        ParamError::new(e.field, message)
    })
}

/// The points a certificate of `scope` re-simulates: the design points ([`design_points`]), or
/// every point of `points` in its order.
pub fn points_to_verify<'a>(
    cfg: &EnvelopeConfig,
    points: &'a [PointResult],
    scope: VerifyScope,
) -> Vec<&'a PointResult> {
    match scope {
        VerifyScope::Design => design_points(cfg, points),
        VerifyScope::All => points.iter().collect(),
    }
}

/// Re-simulate the points of `scope` ([`points_to_verify`]) of `points` (made on `model` with
/// `cfg`) on `fine`, the refined model ([`refined_model`]), in parallel; the certificates come
/// in the order of [`points_to_verify`], whatever the thread count. `on_done` observes each
/// certificate as it is made (in the order they finish; for progress).
pub fn verify_points(
    fine: &Model,
    standard: &Standard,
    cfg: &EnvelopeConfig,
    points: &[PointResult],
    scope: VerifyScope,
    on_done: &(dyn Fn(&Certificate) + Sync),
) -> Result<Vec<Certificate>, SimError> {
    points_to_verify(cfg, points, scope)
        .par_iter()
        .map(|p| {
            let c = certify(fine, standard, cfg, p)?;
            on_done(&c);
            Ok(c)
        })
        .collect()
}

/// The certificates of the design values among `certificates` (made with any scope), in the
/// order of [`design_points`].
pub fn design_certificates<'a>(
    cfg: &EnvelopeConfig,
    points: &[PointResult],
    certificates: &'a [Certificate],
) -> Vec<&'a Certificate> {
    design_points(cfg, points).into_iter().filter_map(|p| certificates.iter().find(|c| c.certifies(p))).collect()
}

impl Certificate {
    /// This certificate is the verdict on grid point `p`.
    pub fn certifies(&self, p: &PointResult) -> bool {
        self.speed_km_h == p.speed_km_h && self.wavelength_m == p.wavelength_m && self.position == p.position
    }
}

#[cfg(test)]
impl Certificate {
    /// The certificate of converged point `p` whose refined runs pass at A* as `passes` says and
    /// fail at A* + tol as `fails` says, no margins or criterion recorded (tests).
    pub(crate) fn of(p: &PointResult, passes: bool, fails: bool) -> Self {
        Self {
            speed_km_h: p.speed_km_h,
            wavelength_m: p.wavelength_m,
            position: p.position,
            status: p.status,
            allowable_amplitude_mm: p.allowable_amplitude_mm,
            pass_amplitude_mm: Some(p.bracket_lo_mm),
            refined_passes: Some(passes),
            refined_margin: None,
            fail_amplitude_mm: Some(p.bracket_hi_mm),
            refined_fails: Some(fails),
            refined_failed_criterion: None,
            refined_margin_above: None,
            agrees: passes && fails,
        }
    }
}

fn certify(fine: &Model, standard: &Standard, cfg: &EnvelopeConfig, p: &PointResult) -> Result<Certificate, SimError> {
    let (pass_at, fail_at) = match p.status {
        SearchStatus::Converged => (Some(p.bracket_lo_mm), Some(p.bracket_hi_mm)),
        SearchStatus::PassesAtMax => (Some(cfg.amp_max_mm), None),
        SearchStatus::FailsAtMin => (None, Some(cfg.amp_min_mm)),
    };
    let run = |a: f64| {
        let s = trough_at_position(fine, p.wavelength_m, p.position, a)?;
        trial(fine, standard, p.speed_km_h, s, a, &cfg.rail_profiles)
    };
    let at_pass = pass_at.map(run).transpose()?;
    let at_fail = fail_at.map(run).transpose()?;
    let refined_passes = at_pass.as_ref().map(|t| t.pass);
    let refined_fails = at_fail.as_ref().map(|t| !t.pass);
    Ok(Certificate {
        speed_km_h: p.speed_km_h,
        wavelength_m: p.wavelength_m,
        position: p.position,
        status: p.status,
        allowable_amplitude_mm: p.allowable_amplitude_mm,
        pass_amplitude_mm: pass_at,
        refined_passes,
        refined_margin: at_pass.as_ref().and_then(|t| t.margin),
        fail_amplitude_mm: fail_at,
        refined_fails,
        refined_margin_above: at_fail.as_ref().and_then(|t| t.margin),
        refined_failed_criterion: at_fail.and_then(|t| t.failed),
        agrees: refined_passes.unwrap_or(true) && refined_fails.unwrap_or(true),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(speed: f64, wavelength: f64, position: u32, a: f64) -> PointResult {
        PointResult {
            index: 0,
            speed_km_h: speed,
            wavelength_m: wavelength,
            position,
            trough_start_m: 0.0,
            status: SearchStatus::Converged,
            allowable_amplitude_mm: a,
            bracket_lo_mm: a,
            bracket_hi_mm: a + 0.25,
            max_step_mm: 1.25,
            min_step_mm: 1.25,
            probes: vec![],
            governing: "x".into(),
            runs: 1,
            at_allowable: None,
            processed_at_allowable: vec![],
            monotone_samples: vec![],
            monotone: None,
            scan_runs: 0,
            scan_window_mm: None,
            samples: None,
        }
    }

    #[test]
    fn design_points_are_the_minimum_over_positions_in_grid_order() {
        let cfg = EnvelopeConfig {
            speeds_km_h: vec![300.0, 200.0],
            wavelengths_m: vec![8.0, 20.0],
            positions: vec![1, 2, 3],
            ..EnvelopeConfig::default()
        };
        let pts = vec![
            point(200.0, 8.0, 1, 30.0),
            point(200.0, 8.0, 2, 12.0),
            point(200.0, 8.0, 3, 12.0),
            point(300.0, 20.0, 3, 5.0),
            point(300.0, 20.0, 1, 9.0),
            point(300.0, 8.0, 2, 7.0),
        ];
        let d: Vec<(f64, f64, u32)> =
            design_points(&cfg, &pts).iter().map(|p| (p.speed_km_h, p.wavelength_m, p.position)).collect();
        // 200 km/h λ 20 m has no points: no design value.
        assert_eq!(d, vec![(300.0, 8.0, 2), (300.0, 20.0, 3), (200.0, 8.0, 2)]);
        // Scope all: every point, in the order of the points.
        let all: Vec<u32> = points_to_verify(&cfg, &pts, VerifyScope::All).iter().map(|p| p.position).collect();
        assert_eq!(all, vec![1, 2, 3, 3, 1, 2]);
        let design: Vec<u32> = points_to_verify(&cfg, &pts, VerifyScope::Design).iter().map(|p| p.position).collect();
        assert_eq!(design, vec![2, 3, 2]);
    }

    /// The design values' certificates are found among the certificates of every point, in the
    /// order of the design points, whatever the order of the certificates.
    #[test]
    fn design_certificates_are_picked_from_all() {
        let cfg = EnvelopeConfig {
            speeds_km_h: vec![200.0],
            wavelengths_m: vec![8.0, 20.0],
            positions: vec![1, 2],
            ..EnvelopeConfig::default()
        };
        let pts = vec![
            point(200.0, 8.0, 1, 30.0),
            point(200.0, 8.0, 2, 12.0),
            point(200.0, 20.0, 1, 5.0),
            point(200.0, 20.0, 2, 9.0),
        ];
        // Reversed, so that the order must come from the design points.
        let all: Vec<Certificate> = pts.iter().rev().map(|p| Certificate::of(p, p.position == 2, true)).collect();
        let d: Vec<(f64, u32, bool)> =
            design_certificates(&cfg, &pts, &all).iter().map(|c| (c.wavelength_m, c.position, c.agrees)).collect();
        assert_eq!(d, vec![(8.0, 2, true), (20.0, 1, false)]);
        assert!(all[0].certifies(&pts[3]) && !all[0].certifies(&pts[2]));
    }
}
