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
}

impl Row {
    /// The metric values in the order of [`METRICS`]: (default, refined).
    pub fn values(&self) -> [(f64, f64); 9] {
        let f = |m: &Metrics| {
            [
                m.car_body_accel_centre_m_s2,
                m.car_body_accel_bogie_m_s2,
                m.wheel_load_reduction,
                m.wheel_force_max_kn,
                m.wheel_force_min_kn,
                m.fastener_compression_max_kn,
                m.fastener_tension_max_kn,
                m.ca_pressure_max_mpa,
                m.base_gap_max_mm,
            ]
        };
        let (a, b) = (f(&self.default), f(&self.refined));
        std::array::from_fn(|i| (a[i], b[i]))
    }

    /// Differences in the measure of each metric's tolerance (relative, or absolute in mm).
    pub fn relative(&self) -> [f64; 9] {
        let v = self.values();
        std::array::from_fn(|i| match METRICS[i].2 {
            Tolerance::Relative(_) => (v[i].0 - v[i].1).abs() / v[i].1.abs().max(1e-12),
            Tolerance::Absolute(_) => (v[i].0 - v[i].1).abs(),
        })
    }

    /// Worst difference as a fraction of its tolerance (≤ 1: the row passes).
    pub fn worst_ratio(&self) -> (f64, usize) {
        let d = self.relative();
        (0..9)
            .map(|i| {
                let t = match METRICS[i].2 {
                    Tolerance::Relative(t) | Tolerance::Absolute(t) => t,
                };
                (d[i] / t, i)
            })
            .fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a })
    }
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
    let s = trough_at_position(model, c.wavelength_m, c.position, c.amplitude_mm)?;
    let r = simulate(model, &Scenario::new(c.speed_km_h / 3.6, s), &mut ())?;
    Ok(Metrics::of(&r))
}

/// The study: every case on `model` and on its refined version (in parallel; results in the
/// order of `cases`, independent of the thread count).
pub fn run(model: &Model, cases: &[Case]) -> Result<Vec<Row>, SimError> {
    let model = &fit(model, cases)?;
    let fine = crate::search::verify::refined_model(model)?;
    model.stability(true);
    fine.stability(true);
    cases.par_iter().map(|c| Ok(Row { case: *c, default: metrics(model, c)?, refined: metrics(&fine, c)? })).collect()
}

/// `study.csv` and the markdown of the rows (`model`: the default discretisation they were run
/// with; no charts).
pub fn render(model: &Model, rows: &[Row]) -> Rendered {
    let fine = model.solver.refined();
    let mut header: Vec<String> = ["speed_km_h", "wavelength_m", "position", "amplitude_mm"].map(String::from).to_vec();
    for (name, unit, _) in METRICS {
        header.extend([format!("{name}_default_{unit}"), format!("{name}_refined_{unit}")]);
    }
    header.extend(["worst_metric", "worst_fraction_of_tolerance", "pass"].map(String::from));
    let mut csv = CsvText::new(&header.iter().map(String::as_str).collect::<Vec<_>>());
    let mut md = String::from("# Study: convergence where the envelope is decided\n\n");
    let _ = writeln!(
        md,
        "Every reported metric of the default discretisation against a refined one, at 2 speeds × 6 wavelengths × \
         3 trough positions × 2 amplitudes (72 cases). Default: {:?}, rail modes per bay {}, finite elements per spring \
         interval {}, time step {:.1e} s. Refined: rail modes per bay {}, elements per interval {}, time step {:.1e} s \
         (every body at twice the resolution, half the step). Acceptance: car body accelerations, PD and wheel forces \
         within 1 %; fastener forces and CA pressure within 2 %; base gap within 0.05 mm. Values are the maxima of the \
         passage (wheel force min: the smallest).\n",
        model.solver.discretisation,
        model.solver.rail_modes_per_bay,
        model.solver.fe_subdivisions,
        model.solver.max_dt_s,
        fine.rail_modes_per_bay,
        fine.fe_subdivisions,
        fine.max_dt_s
    );
    md.push_str("| v (km/h) | λ (m) | pos | A (mm) |");
    for (name, unit, tol) in METRICS {
        let t = match tol {
            Tolerance::Relative(t) => format!("{:.0} %", t * 100.0),
            Tolerance::Absolute(t) => format!("{t} {unit}"),
        };
        let _ = write!(md, " {name} ({unit}; ≤ {t}) |");
    }
    md.push_str(" worst |\n|---:|---:|---:|---:|");
    for _ in METRICS {
        md.push_str("---:|");
    }
    md.push_str("---|\n");
    let mut fails = 0;
    let mut worst_rows: Vec<(f64, usize)> = Vec::new();
    for (ri, r) in rows.iter().enumerate() {
        let c = r.case;
        let v = r.values();
        let d = r.relative();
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
        for i in 0..METRICS.len() {
            fields.extend([v[i].0.to_string(), v[i].1.to_string()]);
            let diff = match METRICS[i].2 {
                Tolerance::Relative(_) => format!("{:+.2} %", 100.0 * (v[i].0 - v[i].1) / v[i].1.abs().max(1e-12)),
                Tolerance::Absolute(_) => format!("{:+.3}", v[i].0 - v[i].1),
            };
            let _ = write!(md, " {:.4} ({diff}) |", v[i].0);
            let _ = d;
        }
        fields.extend([METRICS[wi].0.to_string(), ratio.to_string(), pass.to_string()]);
        csv.row(fields);
        let _ = writeln!(md, " {} {:.2}{} |", METRICS[wi].0, ratio, if pass { "" } else { " **FAIL**" });
    }
    worst_rows.sort_by(|a, b| b.0.total_cmp(&a.0));
    let _ = writeln!(
        md,
        "\nEach cell: the default value and (in brackets) its difference from the refined value. Worst: the metric \
         closest to its tolerance, as a fraction of it (≤ 1 passes).\n\n**{} of {} rows within the acceptance.** \
         The three worst rows: {}.\n",
        rows.len() - fails,
        rows.len(),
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
