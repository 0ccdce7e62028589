//! The wavelength study (paper §3.2, Fig. 8–10): 200 and 300 km/h over 20 mm troughs of 5 to
//! 30 m at trough position 1, smooth rail.

use std::fmt::Write as _;

use rayon::prelude::*;

use super::{header, run, trough, CsvText, Rendered};
use crate::error::{ChartError, SimError};
use crate::report::charts::{self, Series};
use crate::solver::{Model, RunResult};

/// The speeds of the study (km/h).
pub const SPEEDS_KM_H: [f64; 2] = [200.0, 300.0];
/// The wavelengths of the study (m).
pub const WAVELENGTHS_M: [f64; 8] = [5.0, 6.0, 7.0, 8.0, 10.0, 15.0, 20.0, 30.0];
/// The trough depth (mm).
pub const AMPLITUDE_MM: f64 = 20.0;

/// One case: a speed and a wavelength (the columns of `study.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Train speed (km/h).
    pub speed_km_h: f64,
    /// Trough wavelength λ (m).
    pub wavelength_m: f64,
    /// max |car body acceleration| above the bogie centres (m/s²).
    pub car_body_accel_bogie_m_s2: f64,
    /// Wheel load reduction rate PD (-).
    pub wheel_load_reduction: f64,
    /// Largest wheel–rail force (kN).
    pub wheel_force_max_kn: f64,
    /// Largest base–subgrade gap of the track at rest before the train (mm); `None` on rigid
    /// track.
    pub static_gap_max_mm: Option<f64>,
}

impl Row {
    fn new(speed_km_h: f64, wavelength_m: f64, r: &RunResult) -> Self {
        let m = &r.maxima;
        Self {
            speed_km_h,
            wavelength_m,
            car_body_accel_bogie_m_s2: m.car_accel_bogie_m_s2,
            wheel_load_reduction: m.wheel_load_reduction(r.static_wheel_load_n),
            wheel_force_max_kn: m.wheel_force_max_n / 1e3,
            static_gap_max_mm: r.static_track.as_ref().map(|s| s.maxima.base_gap_max_m * 1e3),
        }
    }
}

/// Run the study: one row per speed × wavelength, speed-major (in parallel; the order does not
/// depend on the thread count).
pub fn run_study(model: &Model) -> Result<Vec<Row>, SimError> {
    model.stability(true);
    let cases: Vec<(f64, f64)> = SPEEDS_KM_H.iter().flat_map(|&v| WAVELENGTHS_M.map(|l| (v, l))).collect();
    cases.par_iter().map(|&(v, l)| Ok(Row::new(v, l, &run(model, v, trough(model, 1, l, AMPLITUDE_MM)?)?))).collect()
}

/// `study.csv`, the markdown and the charts (paper Fig. 8 and 9) of the rows.
pub fn render(model: &Model, rows: &[Row]) -> Result<Rendered, ChartError> {
    let mut md = header("wavelength of the settlement (paper §3.2, Fig. 8–10)", model);
    let mut csv = CsvText::new(&[
        "speed_km_h",
        "wavelength_m",
        "car_body_accel_bogie_m_s2",
        "wheel_load_reduction",
        "wheel_force_max_kn",
        "static_gap_max_mm",
    ]);
    let _ = writeln!(
        md,
        "A = 20 mm, trough at position 1, smooth rail.\n\n| km/h | λ (m) | accel above bogies (m/s²) | PD | max wheel force (kN) | static base–subgrade gap (mm) |\n|---:|---:|---:|---:|---:|---:|"
    );
    for r in rows {
        let (v, l, pd) = (r.speed_km_h, r.wavelength_m, r.wheel_load_reduction);
        let gap = r.static_gap_max_mm.unwrap_or(f64::NAN);
        let _ = writeln!(
            md,
            "| {v} | {l} | {:.3} | {pd:.3} | {:.1} | {gap:.2} |",
            r.car_body_accel_bogie_m_s2, r.wheel_force_max_kn
        );
        let mut fields = [v, l, r.car_body_accel_bogie_m_s2, pd, r.wheel_force_max_kn].map(|x| x.to_string()).to_vec();
        fields.push(r.static_gap_max_mm.map_or(String::new(), |g| g.to_string()));
        csv.row(fields);
    }
    let mut charts_out = Vec::new();
    type Getter = fn(&Row) -> f64;
    let figs: [(&str, &str, Getter); 2] = [
        (
            "Max car body acceleration above the bogies vs wavelength (paper Fig. 8)",
            "max |acceleration| (m/s²)",
            |r| r.car_body_accel_bogie_m_s2,
        ),
        ("Wheel load reduction rate vs wavelength (paper Fig. 9)", "PD (-)", |r| r.wheel_load_reduction),
    ];
    for (title, ylab, f) in figs {
        let lines: Vec<(String, Vec<(f64, f64)>)> = SPEEDS_KM_H
            .iter()
            .map(|&v| {
                (
                    format!("{v} km/h"),
                    rows.iter().filter(|r| r.speed_km_h == v).map(|r| (r.wavelength_m, f(r))).collect(),
                )
            })
            .collect();
        let series: Vec<Series> = lines.iter().map(|(n, p)| Series { label: n.clone(), points: p }).collect();
        charts_out.push(
            charts::line_chart(
                title,
                "settlement wavelength λ (m)",
                ylab,
                &series,
                false,
                false,
                "A = 20 mm, trough at position 1, smooth rail",
                None,
            )
            .map_err(ChartError)?,
        );
    }
    let peak = |v: f64, f: &dyn Fn(&Row) -> f64| {
        rows.iter().filter(|r| r.speed_km_h == v).max_by(|a, b| f(a).total_cmp(&f(b))).map_or(0.0, |r| r.wavelength_m)
    };
    let touch = rows
        .iter()
        .filter(|r| r.speed_km_h == 300.0 && r.static_gap_max_mm.is_some_and(|g| g < 0.1))
        .map(|r| r.wavelength_m)
        .fold(f64::INFINITY, f64::min);
    let touch = if touch.is_finite() {
        format!("{touch} m")
    } else {
        let last = rows.last().and_then(|r| r.static_gap_max_mm).unwrap_or(f64::NAN);
        format!("none of the wavelengths studied (a {last:.2} mm gap remains at 30 m: with the trough starting at a base joint the base end stays bridged)")
    };
    let _ = writeln!(
        md,
        "\nPeaks over λ: acceleration at {} m (200 km/h) and {} m (300 km/h); PD at {} m and {} m; wheel force at {} m and {} m. \
         Smallest λ at which the base rests on the settled subgrade without a gap (< 0.1 mm) before the train: {touch}.\n\n\
         Paper (Fig. 8–10): every measure peaks at λ = 8 m, the wavelength at which the base first touches the settled subgrade; at 300 km/h the \
         largest wheel force is 221 kN at 8 m; PD exceeds 0.6 for 8–10 m (200 km/h) and 7–15 m (300 km/h). Ours: the same rise-then-fall \
         shape, but the peak sits at a longer wavelength (see above) and PD reaches 0.6 only near 8 m at 300 km/h. The paper explains the peak \
         by the wavelength at which the base first touches the settled subgrade, which depends on the base's bending stiffness and section \
         length (ours: 3.0 m × 0.30 m, 15.026 m; the paper's values are not published): our stiffer or longer base bridges longer troughs, which \
         moves the peak; this is the main, unresolved, difference from the paper.\n",
        peak(200.0, &|r| r.car_body_accel_bogie_m_s2),
        peak(300.0, &|r| r.car_body_accel_bogie_m_s2),
        peak(200.0, &|r| r.wheel_load_reduction),
        peak(300.0, &|r| r.wheel_load_reduction),
        peak(200.0, &|r| r.wheel_force_max_kn),
        peak(300.0, &|r| r.wheel_force_max_kn),
    );
    Ok(Rendered { csv: csv.finish(), md, charts: charts_out })
}
