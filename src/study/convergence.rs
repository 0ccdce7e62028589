//! Convergence where the envelope's answers are decided: every reported metric of the default
//! discretisation against a refined one — every body at twice the resolution (rail modes per
//! bay, finite elements per spring interval; twice the free–free modes on the modal
//! discretisation) and half the time step — at the short wavelengths and joint positions that
//! govern the design values.

use std::fmt::Write as _;

use rayon::prelude::*;
use serde::Serialize;

use super::{CsvText, Rendered};
use crate::error::SimError;
use crate::search::{trough_at_position, Metrics};
use crate::solver::{simulate, Model, Scenario};

/// Acceptance: car body accelerations, PD and wheel forces within 1 %.
pub const TOL_VEHICLE: f64 = 0.01;
/// Acceptance: fastener forces and CA pressure within 2 %.
pub const TOL_TRACK: f64 = 0.02;
/// Acceptance: base–subgrade gap within 0.05 mm.
pub const TOL_GAP_MM: f64 = 0.05;

/// Amplitude change (mm) of the conditioning check: each case is also run with the default
/// discretisation at A ± this. It is 0.1 % of a 20 mm trough and far below what a levelling
/// survey resolves (tenths of a millimetre), so a metric that moves by more than its
/// tolerance under it is not determined to that tolerance by the input at that row.
pub const CONDITIONING_DELTA_MM: f64 = 0.02;

/// One case of the study.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Case {
    /// Train speed (km/h).
    pub speed_km_h: f64,
    /// Trough wavelength (m).
    pub wavelength_m: f64,
    /// Trough position 1..8.
    pub position: u32,
    /// Trough depth (mm).
    pub amplitude_mm: f64,
}

/// The study's grid: 200 and 350 km/h × λ 5, 6, 8, 10, 20, 30 m × positions 1, 6, 8 ×
/// A = 5 and 20 mm (72 cases).
pub fn default_cases() -> Vec<Case> {
    let mut v = Vec::new();
    for speed_km_h in [200.0, 350.0] {
        for wavelength_m in [5.0, 6.0, 8.0, 10.0, 20.0, 30.0] {
            for position in [1, 6, 8] {
                for amplitude_mm in [5.0, 20.0] {
                    v.push(Case { speed_km_h, wavelength_m, position, amplitude_mm });
                }
            }
        }
    }
    v
}

/// Metric names, units and acceptance tolerances in the order of [`Row::relative`].
pub const METRICS: [(&str, &str, Tolerance); 9] = [
    ("car_body_accel_centre", "m/s2", Tolerance::Relative(TOL_VEHICLE)),
    ("car_body_accel_bogie", "m/s2", Tolerance::Relative(TOL_VEHICLE)),
    ("wheel_load_reduction", "-", Tolerance::Relative(TOL_VEHICLE)),
    ("wheel_force_max", "kN", Tolerance::Relative(TOL_VEHICLE)),
    ("wheel_force_min", "kN", Tolerance::Relative(TOL_VEHICLE)),
    ("fastener_compression_max", "kN", Tolerance::Relative(TOL_TRACK)),
    ("fastener_tension_max", "kN", Tolerance::Relative(TOL_TRACK)),
    ("ca_pressure_max", "MPa", Tolerance::Relative(TOL_TRACK)),
    ("base_gap_max", "mm", Tolerance::Absolute(TOL_GAP_MM)),
];

/// How a metric is compared.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Tolerance {
    /// |default − refined| / |refined| ≤ this.
    Relative(f64),
    /// |default − refined| ≤ this (in the metric's unit).
    Absolute(f64),
}

/// One row: a case with the metrics of both discretisations.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// The case.
    pub case: Case,
    /// Metrics with the default discretisation (output units).
    pub default: Metrics,
    /// Metrics with the refined discretisation.
    pub refined: Metrics,
    /// Metrics with the default discretisation at A − δ and A + δ
    /// ([`CONDITIONING_DELTA_MM`]).
    pub perturbed: [Metrics; 2],
}

fn tolerance(i: usize) -> f64 {
    match METRICS[i].2 {
        Tolerance::Relative(t) | Tolerance::Absolute(t) => t,
    }
}

impl Row {
    /// The metric values in the order of [`METRICS`]: (default, refined).
    pub fn values(&self) -> [(f64, f64); 9] {
        let (a, b) = (self.default.passage_values(), self.refined.passage_values());
        std::array::from_fn(|i| (a[i], b[i]))
    }

    /// How far each metric of the default discretisation moves when the amplitude changes by
    /// ±δ, in the measure of its tolerance (relative to the refined value, or absolute), as a
    /// fraction of the tolerance: above 1, the metric is not determined to its tolerance by the
    /// input at this row.
    pub fn conditioning(&self) -> [f64; 9] {
        let (a, r) = (self.default.passage_values(), self.refined.passage_values());
        let (lo, hi) = (self.perturbed[0].passage_values(), self.perturbed[1].passage_values());
        std::array::from_fn(|i| {
            let d = (lo[i] - a[i]).abs().max((hi[i] - a[i]).abs());
            let d = match METRICS[i].2 {
                Tolerance::Relative(_) => d / r[i].abs().max(1e-12),
                Tolerance::Absolute(_) => d,
            };
            d / tolerance(i)
        })
    }

    /// A failing row every failing metric of which moves by more than its tolerance under
    /// the ±δ amplitude change: the input does not determine those metrics to their
    /// tolerance there. (It says how steep or rough the response is at this depth, not how
    /// large the failure is: compare `conditioning` with `relative`.)
    pub fn ill_conditioned(&self) -> bool {
        let d = self.relative();
        let c = self.conditioning();
        let failing: Vec<usize> = (0..9).filter(|&i| d[i] > tolerance(i)).collect();
        !failing.is_empty() && failing.iter().all(|&i| c[i] > 1.0)
    }

    /// Differences in the measure of each metric's tolerance (relative, or absolute in mm).
    pub fn relative(&self) -> [f64; 9] {
        differences(&self.default, &self.refined)
    }

    /// Worst difference as a fraction of its tolerance (≤ 1: the row passes).
    pub fn worst_ratio(&self) -> (f64, usize) {
        worst_difference(&self.default, &self.refined)
    }
}

/// Differences of `default` from `refined` in the measure of each metric's tolerance
/// (relative, or absolute in mm), in the order of [`METRICS`].
pub fn differences(default: &Metrics, refined: &Metrics) -> [f64; 9] {
    let (a, b) = (default.passage_values(), refined.passage_values());
    std::array::from_fn(|i| match METRICS[i].2 {
        Tolerance::Relative(_) => (a[i] - b[i]).abs() / b[i].abs().max(1e-12),
        Tolerance::Absolute(_) => (a[i] - b[i]).abs(),
    })
}

/// The worst difference of `default` from `refined` as a fraction of its tolerance, and the
/// metric's index in [`METRICS`] (≤ 1: the acceptance holds).
pub fn worst_difference(default: &Metrics, refined: &Metrics) -> (f64, usize) {
    let d = differences(default, refined);
    (0..9).map(|i| (d[i] / tolerance(i), i)).fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a })
}

/// The model lengthened (by whole base sections at its end) so that every case's trough and
/// run-out fit.
pub fn fit(model: &Model, cases: &[Case]) -> Result<Model, SimError> {
    let mut sc = Vec::new();
    for c in cases {
        let s = trough_at_position(model, c.wavelength_m, c.position, c.amplitude_mm.max(1.0))?;
        sc.push(Scenario::new(c.speed_km_h / 3.6, s));
    }
    Ok(crate::solver::run::extend_model_to_fit(model, &sc)?.0)
}

/// Run one case on a model.
pub fn metrics(model: &Model, c: &Case) -> Result<Metrics, SimError> {
    metrics_at(model, c, c.amplitude_mm)
}

/// Run one case on a model with another amplitude (mm).
fn metrics_at(model: &Model, c: &Case, amplitude_mm: f64) -> Result<Metrics, SimError> {
    let s = trough_at_position(model, c.wavelength_m, c.position, amplitude_mm)?;
    let r = simulate(model, &Scenario::new(c.speed_km_h / 3.6, s), &mut ())?;
    Ok(Metrics::of(&r))
}

/// The study: every case on `model` and on its refined version, and on `model` at A ± δ
/// (in parallel; results in the order of `cases`, independent of the thread count).
pub fn run(model: &Model, cases: &[Case]) -> Result<Vec<Row>, SimError> {
    let model = &fit(model, cases)?;
    let fine = crate::search::verify::refined_model(model)?;
    model.stability(true);
    fine.stability(true);
    let d = CONDITIONING_DELTA_MM;
    cases
        .par_iter()
        .map(|c| {
            Ok(Row {
                case: *c,
                default: metrics(model, c)?,
                refined: metrics(&fine, c)?,
                perturbed: [metrics_at(model, c, c.amplitude_mm - d)?, metrics_at(model, c, c.amplitude_mm + d)?],
            })
        })
        .collect()
}

/// `study.csv` and the markdown of the rows (`model`: the default discretisation they were run
/// with; no charts).
pub fn render(model: &Model, rows: &[Row]) -> Rendered {
    let fine = model.solver.refined();
    let mut header: Vec<String> = ["speed_km_h", "wavelength_m", "position", "amplitude_mm"].map(String::from).to_vec();
    for (name, unit, _) in METRICS {
        header.extend([format!("{name}_default_{unit}"), format!("{name}_refined_{unit}")]);
    }
    for (name, _, _) in METRICS {
        header.push(format!("{name}_amplitude_sensitivity"));
    }
    header.extend(
        [
            "worst_metric",
            "worst_fraction_of_tolerance",
            "pass",
            "worst_metric_amplitude_sensitivity",
            "ill_conditioned",
        ]
        .map(String::from),
    );
    let mut csv = CsvText::new(&header.iter().map(String::as_str).collect::<Vec<_>>());
    let mut md = String::from("# Study: convergence where the envelope is decided\n\n");
    let _ = writeln!(
        md,
        "Every reported metric of {} against a refined one, at 2 speeds × 6 wavelengths × \
         3 trough positions × 2 amplitudes (72 cases). Tested: {}. Refined: {} (every body at twice the resolution, \
         half the step). Acceptance: car body accelerations, PD and wheel forces within 1 %; fastener forces and CA \
         pressure within 2 %; base gap within 0.05 mm. Values are the maxima of the passage (wheel force min: the \
         smallest).\n",
        if model.solver == crate::solver::SolverParams::default() {
            "the default discretisation"
        } else {
            "the discretisation of the solver file (not the default)"
        },
        model.solver.describe(),
        fine.describe(),
    );
    md.push_str("| v (km/h) | λ (m) | pos | A (mm) |");
    for (name, unit, tol) in METRICS {
        let t = match tol {
            Tolerance::Relative(t) => format!("{:.0} %", t * 100.0),
            Tolerance::Absolute(t) => format!("{t} {unit}"),
        };
        let _ = write!(md, " {name} ({unit}; ≤ {t}) |");
    }
    md.push_str(" worst | its sensitivity to ±δ |\n|---:|---:|---:|---:|");
    for _ in METRICS {
        md.push_str("---:|");
    }
    md.push_str("---|---:|\n");
    let mut fails = 0;
    let mut ill = 0;
    let mut worst_rows: Vec<(f64, usize)> = Vec::new();
    for (ri, r) in rows.iter().enumerate() {
        let c = r.case;
        let v = r.values();
        let (ratio, wi) = r.worst_ratio();
        worst_rows.push((ratio, ri));
        let pass = ratio <= 1.0;
        fails += usize::from(!pass);
        let mut fields = vec![
            c.speed_km_h.to_string(),
            c.wavelength_m.to_string(),
            c.position.to_string(),
            c.amplitude_mm.to_string(),
        ];
        let _ = write!(md, "| {} | {} | {} | {} |", c.speed_km_h, c.wavelength_m, c.position, c.amplitude_mm);
        let cond = r.conditioning();
        for i in 0..METRICS.len() {
            fields.extend([v[i].0.to_string(), v[i].1.to_string()]);
            let diff = match METRICS[i].2 {
                Tolerance::Relative(_) => format!("{:+.2} %", 100.0 * (v[i].0 - v[i].1) / v[i].1.abs().max(1e-12)),
                Tolerance::Absolute(_) => format!("{:+.3}", v[i].0 - v[i].1),
            };
            let _ = write!(md, " {:.4} ({diff}) |", v[i].0);
        }
        fields.extend(cond.iter().map(|c| c.to_string()));
        let sens = cond[wi];
        let ill_row = r.ill_conditioned();
        ill += usize::from(ill_row);
        fields.extend([
            METRICS[wi].0.to_string(),
            ratio.to_string(),
            pass.to_string(),
            sens.to_string(),
            ill_row.to_string(),
        ]);
        csv.row(fields);
        let _ = writeln!(
            md,
            " {} {:.2}{} | {:.2}{} |",
            METRICS[wi].0,
            ratio,
            if pass { "" } else { " **FAIL**" },
            sens,
            if ill_row { " (ill-conditioned)" } else { "" }
        );
    }
    worst_rows.sort_by(|a, b| b.0.total_cmp(&a.0));
    let _ = writeln!(
        md,
        "\nEach cell: the default value and (in brackets) its difference from the refined value. Worst: the metric \
         closest to its tolerance, as a fraction of it (≤ 1 passes). Its sensitivity: how far that metric of the \
         default discretisation moves when the trough depth changes by ±δ = {} mm, as a fraction of the same \
         tolerance. A failing row is *ill-conditioned* when every metric that fails there moves by more than its \
         tolerance under that change: the input does not determine those metrics to the tolerance there. Compare \
         the two numbers to see how much of a difference such a small change of depth makes by itself \
         (`study.csv` has the sensitivity of every metric, `*_amplitude_sensitivity`).\n\n**{} of {} rows within the acceptance**; {} of the {} \
         failing rows are ill-conditioned. The three worst rows: {}.\n",
        CONDITIONING_DELTA_MM,
        rows.len() - fails,
        rows.len(),
        ill,
        fails,
        worst_rows
            .iter()
            .take(3)
            .map(|&(ratio, i)| {
                let c = rows[i].case;
                format!(
                    "{} km/h λ {} m pos {} A {} mm ({:.2})",
                    c.speed_km_h, c.wavelength_m, c.position, c.amplitude_mm, ratio
                )
            })
            .collect::<Vec<_>>()
            .join("; ")
    );
    Rendered { csv: csv.finish(), md, charts: Vec::new() }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn metrics(pd: f64, pmin_kn: f64) -> Metrics {
        Metrics {
            car_body_accel_centre_m_s2: 0.5,
            car_body_accel_bogie_m_s2: 1.5,
            wheel_load_reduction: pd,
            wheel_force_max_kn: 120.0,
            wheel_force_min_kn: pmin_kn,
            fastener_compression_max_kn: 50.0,
            fastener_tension_max_kn: 20.0,
            ca_pressure_max_mpa: 0.5,
            base_gap_max_mm: 10.0,
            fastener_compression_max_static_kn: 20.0,
            fastener_tension_max_static_kn: 10.0,
        }
    }

    fn row(default: Metrics, refined: Metrics, lo: Metrics, hi: Metrics) -> Row {
        let case = Case { speed_km_h: 350.0, wavelength_m: 8.0, position: 6, amplitude_mm: 20.0 };
        Row { case, default, refined, perturbed: [lo, hi] }
    }

    /// PD 2 % off the refined value fails; whether the row is ill-conditioned depends on how
    /// far PD moves under the ±δ amplitude change, measured against the refined value.
    #[test]
    fn conditioning_is_measured_against_the_tolerance() {
        let (d, r) = (metrics(0.510, 40.0), metrics(0.500, 40.0));
        // PD moves by 0.004 (0.8 % of 0.5) at A − δ and 0.008 (1.6 %) at A + δ: 1.6 tolerances.
        let noisy = row(d, r, metrics(0.506, 40.0), metrics(0.518, 40.0));
        let (ratio, wi) = noisy.worst_ratio();
        assert_eq!(METRICS[wi].0, "wheel_load_reduction");
        assert!((ratio - 2.0).abs() < 1e-9, "{ratio}");
        assert!((noisy.conditioning()[2] - 1.6).abs() < 1e-9, "{}", noisy.conditioning()[2]);
        assert!(noisy.ill_conditioned());
        // The same failure with PD moving by 0.1 % only: a real discretisation error.
        let smooth = row(d, r, metrics(0.5095, 40.0), metrics(0.5105, 40.0));
        assert!(smooth.conditioning()[2] < 1.0);
        assert!(!smooth.ill_conditioned());
        // A passing row is never called ill-conditioned, however noisy.
        let pass = row(r, r, metrics(0.49, 40.0), metrics(0.52, 40.0));
        assert!(pass.worst_ratio().0 <= 1.0);
        assert!(!pass.ill_conditioned());
        // Two failing metrics, only one of them noisy: not ill-conditioned.
        let mixed = row(metrics(0.510, 41.0), r, metrics(0.506, 41.0), metrics(0.518, 41.0));
        assert!(mixed.relative()[4] > TOL_VEHICLE);
        assert!(!mixed.ill_conditioned());
    }
}
