//! The amplitude study (paper §3.1, Fig. 4–7): 100, 200 and 300 km/h over 20 m troughs of
//! 10, 20, 30 and 40 mm at trough position 1, smooth rail.

use std::fmt::Write as _;

use rayon::prelude::*;

use super::{header, run, trough, CsvText, Rendered, G};
use crate::error::{ChartError, SimError};
use crate::report::charts::{self, Series};
use crate::solver::{Model, RunResult};

/// The speeds of the study (km/h).
pub const SPEEDS_KM_H: [f64; 3] = [100.0, 200.0, 300.0];
/// The amplitudes of the study (mm).
pub const AMPLITUDES_MM: [f64; 4] = [10.0, 20.0, 30.0, 40.0];
/// The trough wavelength (m).
pub const WAVELENGTH_M: f64 = 20.0;

/// One case: a speed and an amplitude (the columns of `study.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Train speed (km/h).
    pub speed_km_h: f64,
    /// Trough depth A (mm).
    pub amplitude_mm: f64,
    /// max |car body acceleration| above the bogie centres (m/s²).
    pub car_body_accel_bogie_m_s2: f64,
    /// max |car body acceleration| at the car body centre (m/s²).
    pub car_body_accel_centre_m_s2: f64,
    /// Wheel load reduction rate PD (-).
    pub wheel_load_reduction: f64,
    /// Largest wheel–rail force (kN).
    pub wheel_force_max_kn: f64,
}

impl Row {
    fn new(speed_km_h: f64, amplitude_mm: f64, r: &RunResult) -> Self {
        let m = &r.maxima;
        Self {
            speed_km_h,
            amplitude_mm,
            car_body_accel_bogie_m_s2: m.car_accel_bogie_m_s2,
            car_body_accel_centre_m_s2: m.car_accel_centre_m_s2,
            wheel_load_reduction: m.wheel_load_reduction(r.static_wheel_load_n),
            wheel_force_max_kn: m.wheel_force_max_n / 1e3,
        }
    }
}

/// Run the study: one row per speed × amplitude, speed-major (in parallel; the order does not
/// depend on the thread count).
pub fn run_study(model: &Model) -> Result<Vec<Row>, SimError> {
    model.stability(true);
    let cases: Vec<(f64, f64)> = SPEEDS_KM_H.iter().flat_map(|&v| AMPLITUDES_MM.map(|a| (v, a))).collect();
    cases.par_iter().map(|&(v, a)| Ok(Row::new(v, a, &run(model, v, trough(model, 1, WAVELENGTH_M, a)?)?))).collect()
}

/// `study.csv`, the markdown and the chart (paper Fig. 5) of the rows.
pub fn render(model: &Model, rows: &[Row]) -> Result<Rendered, ChartError> {
    let mut md = header("amplitude of the settlement (paper §3.1, Fig. 4–7)", model);
    let mut csv = CsvText::new(&[
        "speed_km_h",
        "amplitude_mm",
        "car_body_accel_bogie_m_s2",
        "car_body_accel_centre_m_s2",
        "wheel_load_reduction",
        "wheel_force_max_kn",
    ]);
    let _ = writeln!(
        md,
        "λ = 20 m, trough at position 1, smooth rail.\n\n| km/h | A (mm) | accel above bogies (m/s²) | accel centre (m/s²) | > 0.13 g? | PD | max wheel force (kN) |\n|---:|---:|---:|---:|---|---:|---:|"
    );
    for r in rows {
        let (v, a, pd) = (r.speed_km_h, r.amplitude_mm, r.wheel_load_reduction);
        let _ = writeln!(
            md,
            "| {v} | {a} | {:.3} | {:.3} | {} | {pd:.3} | {:.1} |",
            r.car_body_accel_bogie_m_s2,
            r.car_body_accel_centre_m_s2,
            if r.car_body_accel_bogie_m_s2 > 0.13 * G { "yes" } else { "no" },
            r.wheel_force_max_kn
        );
        csv.row(
            [v, a, r.car_body_accel_bogie_m_s2, r.car_body_accel_centre_m_s2, pd, r.wheel_force_max_kn]
                .map(|x| x.to_string()),
        );
    }
    let list = |f: &dyn Fn(&Row) -> bool| {
        let v: Vec<String> =
            rows.iter().filter(|r| f(r)).map(|r| format!("{} km/h {} mm", r.speed_km_h, r.amplitude_mm)).collect();
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    let lines: Vec<(String, Vec<(f64, f64)>)> = SPEEDS_KM_H
        .iter()
        .map(|&v| {
            let pts = rows
                .iter()
                .filter(|r| r.speed_km_h == v)
                .map(|r| (r.amplitude_mm, r.car_body_accel_bogie_m_s2))
                .collect();
            (format!("{v} km/h"), pts)
        })
        .collect();
    let mut series: Vec<Series> = lines.iter().map(|(n, p)| Series { label: n.clone(), points: p }).collect();
    let limit_line = [(10.0, 0.13 * G), (40.0, 0.13 * G)];
    series.push(Series { label: "0.13 g".into(), points: &limit_line });
    let chart = charts::line_chart(
        "Max car body acceleration above the bogies vs settlement amplitude (paper Fig. 5)",
        "settlement amplitude A (mm)",
        "max |acceleration| (m/s²)",
        &series,
        false,
        false,
        "λ = 20 m, trough at position 1, smooth rail",
        None,
    )
    .map_err(ChartError)?;
    let acc_over = list(&|r| r.car_body_accel_bogie_m_s2 > 0.13 * G);
    let pd_over = list(&|r| r.wheel_load_reduction > 0.6);
    let p_over = list(&|r| r.wheel_force_max_kn > 250.0);
    let _ = writeln!(
        md,
        "\nThe paper (Fig. 5–7): the acceleration grows with amplitude and speed; below 0.13 g for 10 and 20 mm at all three speeds, above it for 30 and 40 mm \
         at 200 and 300 km/h; PD below 0.6 everywhere; wheel–rail force far below 250 kN.\n\n\
         Ours: the same trends. Above 0.13 g (above the bogie centres, the `china-hsr` measuring point): {acc_over} — the paper's statement \
         holds except that 300 km/h already exceeds at 20 mm; at the car body centre no case exceeds, so the paper's (unstated) measuring point \
         behaves like a point between the two. PD above 0.6: {pd_over} — unlike the paper, our 40 mm troughs unload a wheel beyond the limit. \
         Wheel force above 250 kN: {p_over}.\n"
    );
    Ok(Rendered { csv: csv.finish(), md, charts: vec![chart] })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(speed_km_h: f64, amplitude_mm: f64, accel: f64, pd: f64, p_kn: f64) -> Row {
        Row {
            speed_km_h,
            amplitude_mm,
            car_body_accel_bogie_m_s2: accel,
            car_body_accel_centre_m_s2: 0.5 * accel,
            wheel_load_reduction: pd,
            wheel_force_max_kn: p_kn,
        }
    }

    /// The rendering reads only the rows: one CSV line per row, and the cases over each limit
    /// named in the text (0.13 g = 1.2749 m/s², PD 0.6, 250 kN), without running a simulation.
    #[test]
    fn render_lists_the_cases_over_each_limit() {
        let model = Model::default_model();
        let rows =
            [row(100.0, 10.0, 0.2, 0.1, 90.0), row(300.0, 20.0, 1.3, 0.7, 120.0), row(300.0, 40.0, 1.27, 0.2, 260.0)];
        let r = render(&model, &rows).expect("chart");
        assert_eq!(r.csv.lines().count(), 1 + rows.len());
        assert!(r.csv.contains("\n300,20,1.3,0.65,0.7,120\n"), "{}", r.csv);
        assert!(r.md.contains("): 300 km/h 20 mm — "), "{}", r.md);
        assert!(r.md.contains("PD above 0.6: 300 km/h 20 mm — "), "{}", r.md);
        assert!(r.md.contains("Wheel force above 250 kN: 300 km/h 40 mm."), "{}", r.md);
        assert_eq!(r.charts.len(), 1);
    }
}
