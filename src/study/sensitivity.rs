//! The sensitivity study: which of the track parameters the paper does not publish move our
//! critical wavelength (the λ at which the car body acceleration peaks over a 20 mm trough at
//! 300 km/h; ours ≈ 15 m, the paper's 8 m) and our PD, wheel force and Table 1 values towards
//! the paper's.
//!
//! One parameter at a time is varied over a plausible range around the default (the ranges and
//! their sources are in [`PARAMETERS`]), addressed by the parameter paths of a design sweep
//! ([`crate::sweep::apply`]). Per variant: 300 km/h over 20 mm troughs of λ 5–30 m at position
//! 1 (the paper's Fig. 8–10 case), and its Table 1 case (350 km/h, λ 20 m, A 20 mm, German low
//! interference, the median of seeds 1–5, as in the verify study). The defaults are not
//! changed to fit the paper.

use std::fmt::Write as _;

use rayon::prelude::*;

use super::{header, median_odd, table1_run, trough, CsvText, Rendered, TABLE1_SEEDS};
use crate::error::{ChartError, ParamError, SimError};
use crate::model::TrackParams;
use crate::output::kmh_to_m_s;
use crate::report::charts::{self, Series};
use crate::solver::{simulate, Model, Scenario};

/// The speed of the wavelength response (km/h).
pub const SPEED_KM_H: f64 = 300.0;
/// The wavelengths of the response (m).
pub const WAVELENGTHS_M: [f64; 10] = [5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 12.0, 15.0, 20.0, 30.0];
/// The trough depth (mm).
pub const AMPLITUDE_MM: f64 = 20.0;

/// A varied parameter: its path, the values, the unit and scale for display, and the source of
/// the range.
#[derive(Debug, Clone, Copy)]
pub struct Parameter {
    /// Parameter path (as `slabsettle params` prints it).
    pub path: &'static str,
    /// Values in SI units (the default among them).
    pub values: &'static [f64],
    /// Display unit and the factor from SI to it.
    pub unit: (&'static str, f64),
    /// Where the range comes from.
    pub source: &'static str,
}

/// The parameters the paper does not publish, with plausible ranges.
pub const PARAMETERS: [Parameter; 5] = [
    Parameter {
        path: "track.base.thickness_m",
        values: &[0.20, 0.25, 0.30, 0.40],
        unit: ("m", 1.0),
        source: "0.30 m is the value commonly used for CRTS I on subgrade (unconfirmed); CRTS III bases on subgrade \
                 are 0.2–0.3 m thick (confirmed, docs/sources.md §2); 0.40 m as a stiff bound. The base's bending \
                 stiffness goes with the cube of its thickness (×8 over the range).",
    },
    Parameter {
        path: "track.base.slabs_per_section",
        values: &[1.0, 2.0, 3.0, 4.0],
        unit: ("slab(s)", 1.0),
        source: "one base expansion joint every 3 slabs (≈ 15 m) is commonly used (unconfirmed); 2 and 4 slabs \
                 (≈ 10 and 20 m) as plausible alternatives, 1 slab (≈ 5 m) as a lower bound. The settled \
                 section is kept at or beyond its default start (45.3 m; 50.3 m for 2 slabs, 60.4 m for 4), so the \
                 rail irregularity under the trough differs too and the Table 1 values mix both effects.",
    },
    Parameter {
        path: "track.subgrade.stiffness_n_per_m3",
        values: &[1.0e8, 1.9e8, 3.0e8, 5.0e8],
        unit: ("MPa/m", 1e-6),
        source: "K30 ≥ 190 MPa/m for the bed surface of ballastless-track subgrade (TB 10621, unconfirmed); lower \
                 values stand for a weakened subgrade, higher for a stiffer one (an assumption).",
    },
    Parameter {
        path: "track.ca_mortar.stiffness_n_per_m3",
        values: &[1.0e9, 2.0e9, 6.0e9, 1.2e10],
        unit: ("GN/m³", 1e-9),
        source: "E/h over the 50 mm layer (computed) for E = 50–600 MPa, the range reported for CRTS I CA mortar \
                 (100–300 MPa typical; unconfirmed).",
    },
    Parameter {
        path: "track.fastener.stiffness_n_per_m",
        values: &[2.9e7, 4.0e7, 6.0e7],
        unit: ("MN/m", 1e-6),
        source: "29 MN/m (Huo & Dai 2019, Shock Vib. 2019/2015465) and 40 MN/m (Shock Vib. 2020/6878252), both \
                 confirmed; 60 MN/m the usual value of Zhai's slab-track model (the default, unconfirmed).",
    },
];

/// The paper's values: the critical wavelength (m), the PD > 0.6 range at 300 km/h (m), the
/// largest wheel force at 300 km/h (kN, at 8 m), and Table 1 of its own model (car body
/// acceleration m/s², wheel force kN, fastener compression and tension kN, CA pressure MPa).
pub const PAPER_CRITICAL_WAVELENGTH_M: f64 = 8.0;
/// The paper's PD > 0.6 range at 300 km/h (m).
pub const PAPER_PD_RANGE_M: (f64, f64) = (7.0, 15.0);
/// The paper's largest wheel force at 300 km/h (kN).
pub const PAPER_WHEEL_FORCE_KN: f64 = 221.0;
/// The paper's Table 1 (its model): accel, wheel force, fastener compression, tension, CA pressure.
pub const PAPER_TABLE1: [f64; 5] = [1.323, 90.213, 47.934, 15.271, 0.138];

/// The response to one trough.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Response {
    /// max |car body acceleration| above the bogies (m/s²).
    pub car_body_accel_bogie_m_s2: f64,
    /// Wheel load reduction rate PD (-).
    pub wheel_load_reduction: f64,
    /// Largest wheel–rail force (kN).
    pub wheel_force_max_kn: f64,
}

/// The Table 1 case, median over its five irregularity samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table1 {
    /// max |car body acceleration| above the bogies (m/s²).
    pub car_body_accel_bogie_m_s2: f64,
    /// Largest wheel–rail force (kN).
    pub wheel_force_max_kn: f64,
    /// Largest fastener compression (kN).
    pub fastener_compression_max_kn: f64,
    /// Largest fastener tension (kN).
    pub fastener_tension_max_kn: f64,
    /// Largest CA mortar pressure (MPa).
    pub ca_pressure_max_mpa: f64,
}

/// One variant: a parameter at one value (the default variant has `parameter` = "default").
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The parameter path, or `default`.
    pub parameter: String,
    /// Its value in the SI unit of its name (NaN for the default variant).
    pub value_si: f64,
    /// Per wavelength of [`WAVELENGTHS_M`].
    pub response: Vec<Response>,
    /// The Table 1 case, median over its irregularity samples (random-number seeds 1–5).
    pub table1: Table1,
}

impl Row {
    /// The wavelength of the largest car body acceleration (the critical wavelength, m).
    pub fn critical_wavelength_m(&self) -> f64 {
        self.peak(|r| r.car_body_accel_bogie_m_s2).0
    }

    /// (λ, value) of the largest of a response quantity.
    fn peak(&self, f: impl Fn(&Response) -> f64) -> (f64, f64) {
        WAVELENGTHS_M.iter().zip(&self.response).map(|(&l, r)| (l, f(r))).fold((f64::NAN, f64::NEG_INFINITY), |a, b| {
            if b.1 > a.1 {
                b
            } else {
                a
            }
        })
    }

    /// The wavelengths at which PD exceeds 0.6.
    pub fn pd_over_limit(&self) -> Vec<f64> {
        WAVELENGTHS_M
            .iter()
            .zip(&self.response)
            .filter(|(_, r)| r.wheel_load_reduction > 0.6)
            .map(|(&l, _)| l)
            .collect()
    }
}

/// The track of a variant: the default with `path` set to `value`. A base section of another
/// length keeps the settled section's start at least where it is by default (the train's
/// approach to the trough unchanged or longer), with as many sections after it: its index and
/// the section count are set along with it.
fn variant_track(base: &TrackParams, path: &str, value: f64) -> Result<TrackParams, ParamError> {
    if !path.ends_with("slabs_per_section") {
        return crate::sweep::apply(base, "track", path, &toml::Value::Float(value));
    }
    let mut t = crate::sweep::apply(base, "track", path, &toml::Value::Integer(value as i64))?;
    let len = |p: &TrackParams| f64::from(p.base.slabs_per_section as u32) * (p.slab.length_m + p.slab.gap_m);
    let start = (base.layout.settlement_section - 1) as f64 * len(base);
    let before = (start / len(&t) - 1e-9).ceil() as i64;
    let after = (base.layout.base_sections - base.layout.settlement_section) as i64;
    t = crate::sweep::apply(&t, "track", "track.layout.settlement_section", &toml::Value::Integer(before + 1))?;
    crate::sweep::apply(&t, "track", "track.layout.base_sections", &toml::Value::Integer(before + 1 + after))
}

/// The variants: the default, then every parameter at its non-default values.
pub fn variants(model: &Model) -> Result<Vec<(String, f64, TrackParams)>, ParamError> {
    let mut v = vec![("default".to_string(), f64::NAN, model.track.clone())];
    for p in &PARAMETERS {
        let default = default_value(p, &model.track);
        for &x in p.values.iter().filter(|&&x| x != default) {
            v.push((p.path.to_string(), x, variant_track(&model.track, p.path, x)?));
        }
    }
    Ok(v)
}

/// Run the study (in parallel; the rows come in the order of [`variants`] whatever the thread
/// count).
pub fn run_study(model: &Model) -> Result<Vec<Row>, SimError> {
    let vs = variants(model)?;
    // Each variant's model, lengthened so that every trough with its run-out fits.
    let models: Vec<Model> = vs
        .par_iter()
        .map(|(_, _, t)| -> Result<Model, SimError> {
            let m = Model::new(model.vehicle.clone(), t.clone(), model.solver.clone())?;
            let grid = crate::search::EnvelopeConfig {
                speeds_km_h: vec![SPEED_KM_H, 350.0],
                wavelengths_m: WAVELENGTHS_M.to_vec(),
                positions: vec![1],
                ..Default::default()
            };
            let (m, _) = crate::search::model_for_grid(&m, &grid)?;
            m.stability(true);
            Ok(m)
        })
        .collect::<Result<_, _>>()?;
    // Every run of every variant: the wavelengths, then the Table 1 seeds.
    let seeds: Vec<u64> = TABLE1_SEEDS.collect();
    let per = WAVELENGTHS_M.len() + seeds.len();
    let runs: Vec<crate::solver::RunResult> = (0..vs.len() * per)
        .into_par_iter()
        .map(|i| {
            let (m, k) = (&models[i / per], i % per);
            if k < WAVELENGTHS_M.len() {
                let sc = Scenario::new(kmh_to_m_s(SPEED_KM_H), trough(m, 1, WAVELENGTHS_M[k], AMPLITUDE_MM)?);
                simulate(m, &sc, &mut ())
            } else {
                table1_run(m, seeds[k - WAVELENGTHS_M.len()], (1.0, 120.0))
            }
        })
        .collect::<Result<_, _>>()?;
    Ok(vs
        .into_iter()
        .enumerate()
        .map(|(j, (parameter, value_si, _))| {
            let r = &runs[j * per..(j + 1) * per];
            let response = r[..WAVELENGTHS_M.len()]
                .iter()
                .map(|x| Response {
                    car_body_accel_bogie_m_s2: x.maxima.car_accel_bogie_m_s2,
                    wheel_load_reduction: x.maxima.wheel_load_reduction(x.static_wheel_load_n),
                    wheel_force_max_kn: x.maxima.wheel_force_max_n / 1e3,
                })
                .collect();
            let t = &r[WAVELENGTHS_M.len()..];
            let med = |f: fn(&crate::solver::RunResult) -> f64| median_odd(t.iter().map(f).collect());
            let table1 = Table1 {
                car_body_accel_bogie_m_s2: med(|x| x.maxima.car_accel_bogie_m_s2),
                wheel_force_max_kn: med(|x| x.maxima.wheel_force_max_n / 1e3),
                fastener_compression_max_kn: med(|x| x.maxima.fastener_compression_max_n / 1e3),
                fastener_tension_max_kn: med(|x| x.maxima.fastener_tension_max_n / 1e3),
                ca_pressure_max_mpa: med(|x| x.maxima.ca_pressure_max_pa / 1e6),
            };
            Row { parameter, value_si, response, table1 }
        })
        .collect())
}

fn display(p: &str, value: f64) -> String {
    match PARAMETERS.iter().find(|q| q.path == p) {
        Some(q) => format!("{} {}", value * q.unit.1, q.unit.0),
        None => "default".into(),
    }
}

/// `study.csv`, the markdown and the charts (car body acceleration and PD against λ per
/// parameter).
pub fn render(model: &Model, rows: &[Row]) -> Result<Rendered, ChartError> {
    let mut md = header("sensitivity to the parameters the paper does not publish", model);
    let mut csv = CsvText::new(&[
        "parameter",
        "value_si",
        "critical_wavelength_m",
        "car_body_accel_peak_m_s2",
        "pd_peak_wavelength_m",
        "pd_max",
        "pd_at_8m",
        "wheel_force_max_at_8m_kn",
        "pd_over_0_6_at_wavelengths_m",
        "table1_car_body_accel_bogie_m_s2",
        "table1_wheel_force_kn",
        "table1_fastener_compression_kn",
        "table1_fastener_tension_kn",
        "table1_ca_pressure_mpa",
    ]);
    let i8 = WAVELENGTHS_M.iter().position(|&l| l == 8.0).expect("8 m is studied");
    let _ = writeln!(
        md,
        "One parameter at a time over a plausible range, the others at their defaults (the defaults are not changed to \
         fit the paper). Response: {SPEED_KM_H} km/h over {AMPLITUDE_MM} mm cosine troughs at position 1, λ = {:?} m, \
         smooth rail. The **critical wavelength** is the λ of the largest car body acceleration above the bogies. Table 1 \
         case: 350 km/h, λ 20 m, A 20 mm, German low-interference irregularity 1–120 m, the median of seeds {:?} (as in the verify study).\n\n\
         Paper: critical wavelength {PAPER_CRITICAL_WAVELENGTH_M} m (every measure peaks there), PD > 0.6 for λ = {}–{} m \
         at 300 km/h, largest wheel force {PAPER_WHEEL_FORCE_KN} kN at 8 m; Table 1 (its model): {} m/s², {} kN, {} kN, {} \
         kN, {} MPa.\n\n\
         | parameter | value | critical λ (m) | peak accel (m/s²) | PD peak λ (m) | PD max | PD at 8 m | wheel force at 8 m (kN) \
         | PD > 0.6 at λ (m) | T1 accel (m/s²) | T1 wheel force (kN) | T1 fastener comp. (kN) | T1 fastener tension (kN) | T1 CA (MPa) |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|",
        WAVELENGTHS_M,
        TABLE1_SEEDS.collect::<Vec<_>>(),
        PAPER_PD_RANGE_M.0,
        PAPER_PD_RANGE_M.1,
        PAPER_TABLE1[0],
        PAPER_TABLE1[1],
        PAPER_TABLE1[2],
        PAPER_TABLE1[3],
        PAPER_TABLE1[4],
    );
    for r in rows {
        let (la, a) = r.peak(|x| x.car_body_accel_bogie_m_s2);
        let (lp, p) = r.peak(|x| x.wheel_load_reduction);
        let over = r.pd_over_limit();
        let over_text = if over.is_empty() {
            "none".to_string()
        } else {
            over.iter().map(|l| l.to_string()).collect::<Vec<_>>().join(", ")
        };
        let t = r.table1;
        let t = [
            t.car_body_accel_bogie_m_s2,
            t.wheel_force_max_kn,
            t.fastener_compression_max_kn,
            t.fastener_tension_max_kn,
            t.ca_pressure_max_mpa,
        ];
        let _ = writeln!(
            md,
            "| {} | {} | **{la}** | {a:.3} | {lp} | {p:.3} | {:.3} | {:.1} | {over_text} | {:.3} | {:.1} | {:.1} | {:.1} | {:.3} |",
            r.parameter,
            display(&r.parameter, r.value_si),
            r.response[i8].wheel_load_reduction,
            r.response[i8].wheel_force_max_kn,
            t[0],
            t[1],
            t[2],
            t[3],
            t[4]
        );
        let mut f = vec![r.parameter.clone(), if r.value_si.is_nan() { String::new() } else { r.value_si.to_string() }];
        f.extend(
            [la, a, lp, p, r.response[i8].wheel_load_reduction, r.response[i8].wheel_force_max_kn]
                .map(|x| x.to_string()),
        );
        f.push(over.iter().map(|l| l.to_string()).collect::<Vec<_>>().join(";"));
        f.extend(t.map(|x| x.to_string()));
        csv.row(f);
    }
    // What moves what: per parameter, the range over its values (the default included).
    let base = rows.iter().find(|r| r.parameter == "default");
    let _ = writeln!(md, "\n## What moves what\n");
    let span = |v: &[f64], digits: usize| -> String {
        let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        if lo == hi {
            format!("{lo:.digits$} (unchanged)")
        } else {
            format!("{lo:.digits$}–{hi:.digits$}")
        }
    };
    let mut reaches = Vec::new();
    for p in &PARAMETERS {
        let here: Vec<&Row> = rows.iter().filter(|r| r.parameter == p.path).chain(base).collect();
        let mut lams: Vec<(f64, f64)> = here
            .iter()
            .map(|r| (if r.parameter == "default" { f64::NAN } else { r.value_si }, r.critical_wavelength_m()))
            .collect();
        lams.sort_by(|a, b| a.0.total_cmp(&b.0));
        let crit: Vec<String> = lams
            .iter()
            .map(|&(v, l)| {
                let shown = if v.is_nan() {
                    format!("{} (default)", display_default(p, &model.track))
                } else {
                    display(p.path, v)
                };
                format!("{shown}: {l} m")
            })
            .collect();
        let col = |f: &dyn Fn(&Row) -> f64| here.iter().map(|r| f(r)).collect::<Vec<f64>>();
        if here.iter().any(|r| r.critical_wavelength_m() <= PAPER_CRITICAL_WAVELENGTH_M) {
            reaches.push(p.path);
        }
        let _ = writeln!(
            md,
            "- **`{}`** — critical λ: {}. PD at 8 m {}, wheel force at 8 m {} kN (paper {PAPER_WHEEL_FORCE_KN}); Table 1: \
             car body acceleration {} m/s² (paper {}), wheel force {} kN (paper {}), CA pressure {} MPa (paper {}). \
             Range: {}",
            p.path,
            crit.join(", "),
            span(&col(&|r| r.response[i8].wheel_load_reduction), 3),
            span(&col(&|r| r.response[i8].wheel_force_max_kn), 1),
            span(&col(&|r| r.table1.car_body_accel_bogie_m_s2), 3),
            PAPER_TABLE1[0],
            span(&col(&|r| r.table1.wheel_force_max_kn), 1),
            PAPER_TABLE1[1],
            span(&col(&|r| r.table1.ca_pressure_max_mpa), 3),
            PAPER_TABLE1[4],
            p.source
        );
    }
    let t1_min = rows.iter().map(|r| r.table1.car_body_accel_bogie_m_s2).fold(f64::INFINITY, f64::min);
    let _ = writeln!(
        md,
        "\n{} {}\n",
        if reaches.is_empty() {
            "No parameter moves the critical wavelength to the paper's 8 m within its range.".to_string()
        } else {
            format!(
                "Within its range, only {} moves the critical wavelength to the paper's 8 m.",
                reaches.iter().map(|p| format!("`{p}`")).collect::<Vec<_>>().join(" and ")
            )
        },
        if t1_min > 1.2 * PAPER_TABLE1[0] {
            format!(
                "None of these parameters brings Table 1's car body acceleration near the paper's {} m/s² (the smallest here \
                 is {t1_min:.3} m/s²): that difference is not explained by them (see the verify study for the measuring \
                 point and the irregularity).",
                PAPER_TABLE1[0]
            )
        } else {
            String::new()
        }
    );
    // Charts: acceleration and PD against λ, one line per value, per parameter.
    let mut out = Vec::new();
    for (what, idx, unit) in [("car body acceleration above the bogies", 0usize, "m/s²"), ("PD", 1, "-")] {
        for p in &PARAMETERS {
            let mut lines: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
            for r in rows.iter().filter(|r| r.parameter == p.path || r.parameter == "default") {
                let label = if r.parameter == "default" {
                    format!("{} (default)", display_default(p, &model.track))
                } else {
                    display(p.path, r.value_si)
                };
                let pts = WAVELENGTHS_M
                    .iter()
                    .zip(&r.response)
                    .map(|(&l, x)| (l, if idx == 0 { x.car_body_accel_bogie_m_s2 } else { x.wheel_load_reduction }))
                    .collect();
                lines.push((label, pts));
            }
            let series: Vec<Series> = lines.iter().map(|(l, p)| Series { label: l.clone(), points: p }).collect();
            out.push(
                charts::line_chart(
                    &format!("{what} vs λ — {}", p.path),
                    "settlement wavelength λ (m)",
                    &format!("max {what} ({unit})"),
                    &series,
                    false,
                    false,
                    &format!("{SPEED_KM_H} km/h, {AMPLITUDE_MM} mm trough at position 1, smooth rail; one line per value of {}.", p.path),
                    None,
                )
                .map_err(ChartError)?,
            );
        }
    }
    Ok(Rendered { csv: csv.finish(), md, charts: out })
}

/// The default value of a parameter, as displayed.
fn display_default(p: &Parameter, track: &TrackParams) -> String {
    display(p.path, default_value(p, track))
}

/// The value of a parameter in `track` (SI; NaN if its path does not lead to a number).
fn default_value(p: &Parameter, track: &TrackParams) -> f64 {
    let v = toml::Value::try_from(track).ok();
    let mut here = v.as_ref();
    for k in p.path.split('.').skip(1) {
        here = here.and_then(|h| h.get(k));
    }
    here.and_then(|h| h.as_float().or(h.as_integer().map(|i| i as f64))).unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every variant changes exactly its parameter (through the sweep's parameter paths), and
    /// every range holds the default.
    #[test]
    fn variants_change_one_parameter_each() {
        let model = Model::default_model();
        let vs = variants(&model).unwrap();
        let n: usize = PARAMETERS.iter().map(|p| p.values.len() - 1).sum();
        assert_eq!(vs.len(), 1 + n, "every range holds the default once");
        let t = vs.iter().find(|v| v.0 == "track.base.thickness_m" && v.1 == 0.4).unwrap();
        assert_eq!(t.2.base.thickness_m, 0.4);
        let mut back = t.2.clone();
        back.base.thickness_m = model.track.base.thickness_m;
        assert_eq!(back, model.track);
        // A shorter base section: the settled section starts no earlier than by default.
        let s = vs.iter().find(|v| v.0 == "track.base.slabs_per_section" && v.1 == 1.0).unwrap();
        assert_eq!(s.2.base.slabs_per_section, 1);
        let start = |t: &TrackParams| {
            let m = Model::new(model.vehicle.clone(), t.clone(), model.solver.clone()).unwrap();
            m.layout.base_start_m[m.layout.settlement_section]
        };
        let (d, v) = (start(&model.track), start(&s.2));
        // ... and less than one (one-slab) base section later.
        let pitch = model.track.slab.length_m + model.track.slab.gap_m;
        assert!(v >= d - 1e-9 && v < d + pitch, "settled section at {v} m, default {d} m");
    }
}
