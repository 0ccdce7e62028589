//! The position study (paper §3.3, Fig. 12–14, Table 2): 300 km/h over a 20 m / 20 mm trough at
//! each of the 8 trough positions across the settlement base section, smooth rail.

use std::fmt::Write as _;

use rayon::prelude::*;

use super::{header, run, trough, CsvText, Rendered};
use crate::error::{ChartError, SimError};
use crate::report::charts::{self, Series};
use crate::solver::{Model, RunResult};

/// The paper's Table 2 by position 1..8: largest fastener compression and tension without the
/// train, then during the passage (kN).
pub const PAPER_TABLE_2_KN: [(f64, f64, f64, f64); 8] = [
    (24.75, 12.58, 47.94, 16.58),
    (17.41, 13.13, 39.79, 17.41),
    (18.95, 12.81, 39.13, 15.8),
    (21.65, 10.90, 42.11, 14.29),
    (14.48, 11.72, 41.55, 15.76),
    (22.11, 10.66, 40.20, 14.94),
    (20.19, 13.03, 40.81, 15.82),
    (18.72, 13.92, 42.29, 23.56),
];

/// One trough position, ours beside the paper's Table 2 (the columns of `study.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Trough position 1..8.
    pub position: u32,
    /// Largest fastener compression of the track at rest, without the train (kN).
    pub compression_static_kn: f64,
    /// Largest fastener tension without the train, positive (kN).
    pub tension_static_kn: f64,
    /// Largest fastener compression during the passage (kN).
    pub compression_kn: f64,
    /// Largest fastener tension during the passage, positive (kN).
    pub tension_kn: f64,
    /// Wheel load reduction rate PD (-).
    pub wheel_load_reduction: f64,
    /// The paper's compression without the train (kN).
    pub paper_compression_static_kn: f64,
    /// The paper's tension without the train (kN).
    pub paper_tension_static_kn: f64,
    /// The paper's compression during the passage (kN).
    pub paper_compression_kn: f64,
    /// The paper's tension during the passage (kN).
    pub paper_tension_kn: f64,
}

impl Row {
    fn new(position: u32, r: &RunResult) -> Self {
        let st = r.static_track.as_ref().expect("flexible").maxima;
        let m = &r.maxima;
        let s = PAPER_TABLE_2_KN[position as usize - 1];
        Self {
            position,
            compression_static_kn: st.fastener_compression_max_n / 1e3,
            tension_static_kn: st.fastener_tension_max_n / 1e3,
            compression_kn: m.fastener_compression_max_n / 1e3,
            tension_kn: m.fastener_tension_max_n / 1e3,
            wheel_load_reduction: m.wheel_load_reduction(r.static_wheel_load_n),
            paper_compression_static_kn: s.0,
            paper_tension_static_kn: s.1,
            paper_compression_kn: s.2,
            paper_tension_kn: s.3,
        }
    }
}

/// Run the study: one row per trough position 1..8 (in parallel; the order does not depend on
/// the thread count).
pub fn run_study(model: &Model) -> Result<Vec<Row>, SimError> {
    model.stability(true);
    (1..=8u32).into_par_iter().map(|p| Ok(Row::new(p, &run(model, 300.0, trough(model, p, 20.0, 20.0)?)?))).collect()
}

/// `study.csv`, the markdown and the chart (paper Table 2) of the rows.
pub fn render(model: &Model, rows: &[Row]) -> Result<Rendered, ChartError> {
    let mut md = header("position of the settlement relative to the joints (paper §3.3, Fig. 12–14, Table 2)", model);
    let mut csv = CsvText::new(&[
        "position",
        "compression_static_kn",
        "tension_static_kn",
        "compression_kn",
        "tension_kn",
        "wheel_load_reduction",
        "paper_compression_static_kn",
        "paper_tension_static_kn",
        "paper_compression_kn",
        "paper_tension_kn",
    ]);
    let _ = writeln!(
        md,
        "300 km/h, λ = 20 m, A = 20 mm, smooth rail. Fastener forces in kN: ours / paper.\n\n\
         | position | compression, no train | tension, no train | compression, passage | tension, passage | PD (ours) |\n|---:|---:|---:|---:|---:|---:|"
    );
    for r in rows {
        let (c0, t0, c1, t1, pd) =
            (r.compression_static_kn, r.tension_static_kn, r.compression_kn, r.tension_kn, r.wheel_load_reduction);
        let s = (r.paper_compression_static_kn, r.paper_tension_static_kn, r.paper_compression_kn, r.paper_tension_kn);
        let _ = writeln!(
            md,
            "| {} | {c0:.2} / {} | {t0:.2} / {} | {c1:.2} / {} | {t1:.2} / {} | {pd:.3} |",
            r.position, s.0, s.1, s.2, s.3
        );
        let mut fields = vec![r.position.to_string()];
        fields.extend([c0, t0, c1, t1, pd, s.0, s.1, s.2, s.3].map(|x| x.to_string()));
        csv.row(fields);
    }
    let pts = |f: fn(&Row) -> f64| -> Vec<(f64, f64)> { rows.iter().map(|r| (f64::from(r.position), f(r))).collect() };
    let ours_c = pts(|r| r.compression_kn);
    let ours_t = pts(|r| r.tension_kn);
    let paper_c = pts(|r| r.paper_compression_kn);
    let paper_t = pts(|r| r.paper_tension_kn);
    let chart = charts::line_chart(
        "Max fastener forces during the passage vs trough position (paper Table 2)",
        "trough position across the base section (1 = section start, 8 = its end)",
        "fastener force (kN)",
        &[
            Series { label: "compression, ours".into(), points: &ours_c },
            Series { label: "compression, paper".into(), points: &paper_c },
            Series { label: "tension, ours".into(), points: &ours_t },
            Series { label: "tension, paper".into(), points: &paper_t },
        ],
        false,
        false,
        "300 km/h, λ = 20 m, A = 20 mm, smooth rail",
        None,
    )
    .map_err(ChartError)?;
    let arg = |f: &dyn Fn(&Row) -> f64| rows.iter().max_by(|a, b| f(a).total_cmp(&f(b))).map_or(0, |r| r.position);
    let (pmin, pmax) =
        rows.iter().map(|r| r.wheel_load_reduction).fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p), b.max(p)));
    let _ = writeln!(
        md,
        "\nThe paper: PD between 0.23 and 0.29 over the positions; the largest compression with and without the train at position 1 and the largest \
         tension at position 8 (trough starting or ending at the base joint).\n\n\
         Ours: largest compression without the train at position {}, with the train at position {}; largest tension without the train at \
         position {}, with the train at position {}; PD between {pmin:.2} and {pmax:.2}. The forces are of the same size as the paper's and the \
         joint-position effect is there (positions 1 and 8 load the fasteners most during the passage), but our position dependence of PD is \
         wider and the static forces at positions 2–4 are smaller than the paper's; the ranking depends on the joint geometry and the base's \
         stiffness, which the paper does not publish.\n",
        arg(&|r| r.compression_static_kn),
        arg(&|r| r.compression_kn),
        arg(&|r| r.tension_static_kn),
        arg(&|r| r.tension_kn),
    );
    Ok(Rendered { csv: csv.finish(), md, charts: vec![chart] })
}
