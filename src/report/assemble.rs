//! Page assembly of the report from the results of `envelope`, `simulate` and `check`: the
//! title page with the inputs and the standard, the envelope table and charts, the simulation
//! charts and table, the check table and chart, then the charts two per page. Reading the result
//! files and writing the report are the caller's.

use serde::Deserialize;

use super::charts::{self, Series};
use super::Page;
use crate::check::CheckResult;
use crate::criteria::Standard;
use crate::error::ChartError;
use crate::model::CosineTrough;
use crate::output::{FastenerRow, SeriesRow, SupportRow};
use crate::search::march::SearchStatus;
use crate::search::verify::design_point;
use crate::search::{cell_text, EnvelopeConfig, PointResult};
use crate::solver::Model;

/// The part of `envelope.json` the report reads.
#[derive(Debug, Clone, Deserialize)]
pub struct EnvelopeFile {
    /// The standard the envelope was searched against.
    pub standard: Standard,
    /// The grid and search settings.
    pub grid: EnvelopeConfig,
    /// Solver runs of the search.
    pub solver_runs: u64,
    /// One result per grid point (A*, null in the file where the search did not converge, is
    /// the bracket end as in the journal: `files::envelope::point_json`).
    #[serde(deserialize_with = "points_from_json")]
    pub points: Vec<PointResult>,
    /// The `--verify` certificate, if the envelope was made with it.
    #[serde(default)]
    pub verification: Option<crate::files::envelope::VerificationFile>,
}

fn points_from_json<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<PointResult>, D::Error> {
    let raw: Vec<serde_json::Value> = Vec::deserialize(d)?;
    raw.into_iter().map(|v| crate::files::envelope::point_from_json(v).map_err(serde::de::Error::custom)).collect()
}

/// The results of `simulate`.
#[derive(Debug, Clone)]
pub struct SimulationFiles {
    /// `summary.json`, as read (fields by name; absent ones show as n/a).
    pub summary: serde_json::Value,
    /// `timeseries.csv`.
    pub timeseries: Vec<SeriesRow>,
    /// `static_fasteners.csv` and `static_supports.csv` (flexible track only).
    pub statics: Option<(Vec<FastenerRow>, Vec<SupportRow>)>,
}

/// The results a report is made of; each part is optional (at least one should be present).
#[derive(Debug, Clone, Default)]
pub struct Inputs {
    /// `envelope.json`.
    pub envelope: Option<EnvelopeFile>,
    /// The `simulate` outputs.
    pub simulation: Option<SimulationFiles>,
    /// `check.json`.
    pub check: Option<CheckResult>,
    /// The provenance of each result file (shown on the Inputs page).
    pub sources: Vec<super::sources::Source>,
    /// Rail irregularity and defect settings of the results (`null`: not recorded).
    pub rail: serde_json::Value,
}

/// The rail irregularity and defect settings in words.
fn rail_text(rail: &serde_json::Value) -> Option<String> {
    if rail.is_null() {
        return None;
    }
    let f = |k: &str| rail[k].as_f64();
    let mut parts = Vec::new();
    if let Some(name) = rail["irregularity"].as_str() {
        let band = match rail["band_m"].as_array() {
            Some(b) if b.len() == 2 => format!("{}–{} m", b[0], b[1]),
            _ => "the spectrum's default band".into(),
        };
        let seeds = rail["seeds"].as_u64().unwrap_or(1);
        let seed = rail["seed"].as_u64().unwrap_or(1);
        parts.push(if seeds > 1 {
            format!("random irregularity {name} over {band}, {seeds} samples from seed {seed} (the worst governs)")
        } else {
            format!("random irregularity {name} over {band}, seed {seed}")
        });
    }
    if let Some(x) = f("dipped_joint_m") {
        parts.push(format!(
            "dipped joint at {x} m (2α = {} rad, {} m each side)",
            f("joint_angle_rad").unwrap_or(f64::NAN),
            f("joint_half_length_m").unwrap_or(f64::NAN)
        ));
    }
    if let Some(x) = f("weld_m") {
        parts.push(format!("weld irregularity at {x} m"));
    }
    Some(if parts.is_empty() {
        "Rail: smooth (no irregularity, no local defects).".into()
    } else {
        format!("Rail: {}.", parts.join("; "))
    })
}

/// The assembled report: one SVG per A4 page, and every chart on its own.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// The pages (SVG), in order.
    pub pages: Vec<String>,
    /// The charts (SVG), in the order they appear (`chart-01.svg`, …).
    pub charts: Vec<String>,
}

/// Lay out the report: `model` gives the inputs shown on the title page, `std_pack` the
/// criteria and limits drawn, `date` the date printed on the title page.
pub fn assemble(inputs: &Inputs, model: &Model, std_pack: &Standard, date: &str) -> Result<Report, ChartError> {
    let title = "slabsettle — allowable subgrade differential settlement, CRTS I slab track";
    let mut pages: Vec<Page> = Vec::new();
    let mut page = Page::new(title, 1);
    page.y += 20.0;
    page.text(34.0, true, "Allowable subgrade settlement report");
    page.text(
        20.0,
        false,
        &format!("CRTS I slab track, Zhai vehicle–track coupled dynamics with track self-weight — {}", date),
    );
    page.y += 20.0;
    page.text(22.0, true, "Inputs");
    let v = &model.vehicle;
    let t = &model.track;
    page.para(
        17.0,
        &format!(
            "Vehicle (half car, one rail): car body {} kg, {} kg·m²; bogie {} kg, {} kg·m²; wheelset {} kg; primary {:.3e} N/m, {:.3e} N·s/m per wheel; \
             secondary {:.3e} N/m, {:.3e} N·s/m per bogie; half bogie spacing {} m, half wheelbase {} m, wheel radius {} m; static wheel load {:.2} kN.",
            v.car_body_mass_kg,
            v.car_body_pitch_inertia_kg_m2,
            v.bogie_mass_kg,
            v.bogie_pitch_inertia_kg_m2,
            v.wheelset_mass_kg,
            v.primary_stiffness_n_per_m,
            v.primary_damping_n_s_per_m,
            v.secondary_stiffness_n_per_m,
            v.secondary_damping_n_s_per_m,
            v.half_bogie_spacing_m,
            v.half_wheelbase_m,
            v.wheel_radius_m,
            model.static_wheel_load_n() / 1e3
        ),
    );
    page.para(
        17.0,
        &format!(
            "Track (one rail): rail EI {:.4e} N·m², {} kg/m; fasteners {:.0} MN/m, {:.0} kN·s/m every {} m; slabs {} m + {} m gap, {} × {} m, E {:.3e} Pa; \
             CA mortar {:.2e} N/m³, {:.1e} N·s/m³ (no tension); base sections of {} slabs, {} × {} m, E {:.3e} Pa; subgrade {:.2e} N/m³, {:.1e} N·s/m³ (no tension). \
             Discretisation: {}. Sources: docs/sources.md (README, \"The model and its data\").",
            t.rail.youngs_modulus_pa * t.rail.second_moment_m4,
            t.rail.mass_per_length_kg_per_m,
            t.fastener.stiffness_n_per_m / 1e6,
            t.fastener.damping_n_s_per_m / 1e3,
            t.fastener.spacing_m,
            t.slab.length_m,
            t.slab.gap_m,
            t.slab.half_width_m,
            t.slab.thickness_m,
            t.slab.youngs_modulus_pa,
            t.ca_mortar.stiffness_n_per_m3,
            t.ca_mortar.damping_n_s_per_m3,
            t.base.slabs_per_section,
            t.base.half_width_m,
            t.base.thickness_m,
            t.base.youngs_modulus_pa,
            t.subgrade.stiffness_n_per_m3,
            t.subgrade.damping_n_s_per_m3,
            model.solver.describe()
        ),
    );
    if let Some(r) = rail_text(&inputs.rail) {
        page.para(17.0, &r);
    }
    for src in &inputs.sources {
        let mut cmd: Vec<String> = src.command_line.clone();
        if let Some(first) = cmd.first_mut() {
            // The program by name, not by the path it was run from.
            *first = std::path::Path::new(first.as_str())
                .file_name()
                .map_or(first.clone(), |n| n.to_string_lossy().into_owned());
        }
        page.para(
            14.0,
            &format!(
                "{}: slabsettle {}, commit {}, inputs hash {}; command: {}",
                src.file,
                src.version,
                src.git_commit,
                src.inputs_hash,
                cmd.join(" ")
            ),
        );
    }
    page.text(22.0, true, &format!("Standard: {}", std_pack.name));
    page.para(17.0, &format!("{} — edition: {}; source: {}.", std_pack.title, std_pack.edition, std_pack.source));
    for (i, c) in std_pack.criteria.iter().enumerate() {
        page.para(15.0, &format!("[{}] {}", (b'a' + i as u8) as char, c.describe()));
    }
    for c in &std_pack.chords {
        page.para(
            15.0,
            &format!(
                "{}: mid-chord offset over {} m ≤ {} {}; {} — {}",
                c.id,
                c.chord_m,
                c.limit,
                c.unit.symbol(),
                c.status,
                c.source
            ),
        );
    }
    let mut charts_queue: Vec<String> = Vec::new();
    if let Some(e) = &inputs.envelope {
        // The design table and curve under the envelope's design statistic (`--design`).
        let design = crate::search::samples::design_view(&e.grid, &e.points);
        // The table and its note on one page.
        page = flush_if_needed(page, &mut pages, title, 230.0 + 22.4 * e.grid.wavelengths_m.len() as f64);
        page.y += 10.0;
        page.text(
            22.0,
            true,
            &format!(
                "Envelope: design value A* (mm), minimum over trough positions{}",
                crate::files::envelope::statistic_label(&e.grid, &e.points)
            ),
        );
        let mut header = vec!["λ (m)".to_string()];
        header.extend(e.grid.speeds_km_h.iter().map(|v| format!("{v} km/h")));
        let mut rows = Vec::new();
        for &l in &e.grid.wavelengths_m {
            let mut r = vec![format!("{l}")];
            for &v in &e.grid.speeds_km_h {
                let p = design_point(&design, v, l);
                r.push(p.map_or("-".into(), |p| cell_text(std_pack, p)));
            }
            rows.push(r);
        }
        let cols: Vec<f64> = (0..header.len()).map(|i| 150.0 * i as f64).collect();
        page.table(16.0, &cols, &header, &rows);
        page.para(
            14.0,
            &format!(
                "A* is the first exceedance: every amplitude from {} mm to A* passes. Search: march upward in steps of at most {} mm (shorter where the margin is small), then steps of {} mm from the last pass through the first failing interval, bracket up to {} mm; {}; {} grid points, {} solver runs. Letters: governing criterion just above A*; ≥ max: every step up to the bracket maximum passes.",
                e.grid.amp_min_mm,
                e.grid.max_step_mm,
                e.grid.tol_mm,
                e.grid.amp_max_mm,
                crate::files::envelope::scan_sentence(&e.grid),
                e.points.len(),
                e.solver_runs
            ),
        );
        page.para(
            14.0,
            &e.verification.as_ref().map_or_else(
                || "No certificate: the envelope was made without --verify (its design values were not re-simulated with a refined discretisation).".to_string(),
                |v| v.sentence(),
            ),
        );
        let crit_names: Vec<String> = std_pack.criteria.iter().map(|c| c.id.clone()).collect();
        let curves: Vec<(String, Vec<(f64, f64, usize)>)> = per_speed(&e.grid, |v, l| {
            design_point(&design, v, l).map(|p| {
                let g = if p.status == SearchStatus::PassesAtMax {
                    charts::CUT_OFF
                } else {
                    std_pack.criterion_index(&p.governing).unwrap_or(crit_names.len())
                };
                (l, p.allowable_amplitude_mm, g)
            })
        });
        charts_queue.push(
            charts::envelope_chart(
                &format!("Allowable settlement amplitude — {}", std_pack.name),
                &curves,
                &crit_names,
                &format!(
                    "Design curve: minimum of A* over positions {:?}; cosine trough, bracket {}–{} mm, tolerance {} mm; half CRH380A on CRTS I track.",
                    e.grid.positions, e.grid.amp_min_mm, e.grid.amp_max_mm, e.grid.tol_mm
                ),
            )
            .map_err(ChartError)?,
        );
        // Over rail irregularity samples: the band between the worst and the median.
        if let Some(k) = e.points.iter().find_map(|p| p.samples.as_ref().map(|s| s.count)) {
            let views = crate::search::samples::statistic_views(&e.points);
            let bands: Vec<charts::Band> = per_speed(&e.grid, |v, l| {
                let a: Vec<f64> = views
                    .iter()
                    .map(|w| design_point(w, v, l).map(|p| p.allowable_amplitude_mm))
                    .collect::<Option<_>>()?;
                Some((l, a[0], a[1], a[2]))
            });
            charts_queue.push(
                charts::band_chart(
                    &format!("A* over {k} rail samples: worst to median — {}", std_pack.name),
                    &bands,
                    e.grid.quantile,
                    &format!(
                        "Minimum over positions {:?} of each statistic of the per-sample A*; design table: the {}.",
                        e.grid.positions,
                        e.grid.design.name(),
                    ),
                )
                .map_err(ChartError)?,
            );
        }
        // Utilisation (value / limit) of every criterion at the design point (the position with
        // the smallest A*) against λ, one chart per speed.
        let p0 = model.static_wheel_load_n();
        for &v in &e.grid.speeds_km_h {
            let lines: Vec<(String, Vec<(f64, f64)>)> = std_pack
                .criteria
                .iter()
                .map(|c| {
                    let pts = e
                        .grid
                        .wavelengths_m
                        .iter()
                        .filter_map(|&l| {
                            let p = design_point(&e.points, v, l)?;
                            // A processed criterion is judged (and drawn) on its processed value.
                            if c.active_processing().is_some() {
                                let r = p.processed_at_allowable.iter().find(|r| r.id == c.id)?;
                                return Some((l, r.value? / r.limit));
                            }
                            let val = p.at_allowable.as_ref()?.si(c.metric)?;
                            Some((l, val / c.limit_si(v, p0)))
                        })
                        .collect();
                    (c.id.clone(), pts)
                })
                .collect();
            let series: Vec<Series> = lines.iter().map(|(n, p)| Series { label: n.clone(), points: p }).collect();
            charts_queue.push(
                charts::line_chart(
                    &format!("Metric values at A*, as a fraction of their limits — {v} km/h"),
                    "settlement wavelength λ (m)",
                    "value at A* / limit (-)",
                    &series,
                    false,
                    false,
                    &format!(
                        "{} at {v} km/h; each λ at its design position (smallest A*); 1 = at the limit.",
                        std_pack.name
                    ),
                    None,
                )
                .map_err(ChartError)?,
            );
        }
        for &v in &e.grid.speeds_km_h {
            let f = |l: f64, p: u32| {
                e.points
                    .iter()
                    .find(|q| q.speed_km_h == v && q.wavelength_m == l && q.position == p)
                    .map(|q| (q.allowable_amplitude_mm, cell_text(std_pack, q)))
            };
            charts_queue.push(
                charts::heat_map(
                    &format!("A* (mm) by wavelength and trough position — {v} km/h"),
                    &e.grid.wavelengths_m,
                    &e.grid.positions,
                    &f,
                    e.grid.amp_max_mm,
                    &format!(
                        "{} at {v} km/h; darker = smaller allowable amplitude; letter = governing criterion.",
                        std_pack.name
                    ),
                )
                .map_err(ChartError)?,
            );
        }
    }
    if let Some(sim) = &inputs.simulation {
        let summary = &sim.summary;
        let ts = &sim.timeseries;
        let speed = summary["speed_km_h"].as_f64().unwrap_or(f64::NAN);
        let desc = match (
            summary["wavelength_m"].as_f64(),
            summary["amplitude_mm"].as_f64(),
            summary["trough_start_m"].as_f64(),
        ) {
            (Some(l), Some(a), Some(x0)) => {
                format!("{speed} km/h, cosine trough λ = {l} m, A = {a} mm from x0 = {x0:.3} m")
            }
            _ => format!("{speed} km/h, no settlement"),
        };
        let (x0t, lt, at) = (
            summary["trough_start_m"].as_f64().unwrap_or(0.0),
            summary["wavelength_m"].as_f64().unwrap_or(1.0),
            summary["amplitude_mm"].as_f64().unwrap_or(0.0),
        );
        // Depth in mm: the shape is linear in the amplitude, so pass it in mm.
        let trough = CosineTrough { start_m: x0t, wavelength_m: lt, amplitude_m: at };
        let sett: Vec<(f64, f64)> = (0..=2000)
            .map(|i| {
                let x = i as f64 * model.layout.rail_length_m / 2000.0;
                (x, trough.depth_m(x))
            })
            .collect();
        let centre: Vec<(f64, f64)> = ts.iter().map(|r| (r.car_x_m, r.car_accel_centre_m_s2)).collect();
        let front: Vec<(f64, f64)> =
            ts.iter().map(|r| (r.car_x_m + v.half_bogie_spacing_m, r.car_accel_front_bogie_m_s2)).collect();
        let rear: Vec<(f64, f64)> =
            ts.iter().map(|r| (r.car_x_m - v.half_bogie_spacing_m, r.car_accel_rear_bogie_m_s2)).collect();
        let acc_lim = std_pack
            .criteria
            .iter()
            .find(|c| c.metric.name() == "car_body_accel_bogie")
            .map(|c| c.limit_si(speed, model.static_wheel_load_n()));
        let mut limits = Vec::new();
        if let Some(l) = acc_lim {
            limits.push((format!("limit +{l:.3} m/s² ({})", std_pack.name), l));
            limits.push((format!("limit −{l:.3} m/s²"), -l));
        }
        let sim_note = format!("{desc}; {}", std_pack.name);
        charts_queue.push(
            charts::track_chart(
                "Car body vertical acceleration",
                "position of the measuring point along the track (m)",
                "acceleration (m/s², + down)",
                &[
                    Series { label: "above front bogie".into(), points: &front },
                    Series { label: "above rear bogie".into(), points: &rear },
                    Series { label: "car body centre".into(), points: &centre },
                ],
                &limits,
                &model.layout,
                &sett,
                &sim_note,
            )
            .map_err(ChartError)?,
        );
        let offs = v.wheel_offsets_m();
        let wheels: Vec<Vec<(f64, f64)>> = (0..4)
            .map(|j| {
                ts.iter()
                    .map(|r| {
                        (
                            r.car_x_m + offs[j],
                            [r.wheel1_force_kn, r.wheel2_force_kn, r.wheel3_force_kn, r.wheel4_force_kn][j],
                        )
                    })
                    .collect()
            })
            .collect();
        let p0 = model.static_wheel_load_n();
        let mut wl = Vec::new();
        for c in &std_pack.criteria {
            match c.metric.name() {
                "wheel_force_max" => wl.push((
                    format!("max wheel force {:.1} kN ({})", c.limit_si(speed, p0) / 1e3, c.id),
                    c.limit_si(speed, p0) / 1e3,
                )),
                "wheel_load_reduction" => wl.push((
                    format!("P at PD = {} ({:.1} kN)", c.limit, (1.0 - c.limit_si(speed, p0)) * p0 / 1e3),
                    (1.0 - c.limit_si(speed, p0)) * p0 / 1e3,
                )),
                _ => {}
            }
        }
        let series: Vec<Series> =
            (0..4).map(|j| Series { label: format!("wheel {}", j + 1), points: &wheels[j] }).collect();
        charts_queue.push(
            charts::track_chart(
                "Wheel–rail forces",
                "wheel position along the track (m)",
                "wheel–rail force (kN)",
                &series,
                &wl,
                &model.layout,
                &sett,
                &sim_note,
            )
            .map_err(ChartError)?,
        );
        if let Some((fr, sr)) = &sim.statics {
            let sg: Vec<&SupportRow> = sr.iter().filter(|r| r.kind == "subgrade").collect();
            let zset: Vec<(f64, f64)> = sg.iter().map(|r| (r.x_m, r.settlement_mm.unwrap_or(0.0))).collect();
            let base: Vec<(f64, f64)> = sg.iter().map(|r| (r.x_m, r.base_disp_mm)).collect();
            let slab: Vec<(f64, f64)> = fr.iter().map(|r| (r.x_m, r.slab_disp_mm)).collect();
            let rail: Vec<(f64, f64)> = fr.iter().map(|r| (r.x_m, r.rail_disp_mm)).collect();
            let force: Vec<(f64, f64)> = fr.iter().map(|r| (r.x_m, r.fastener_force_kn)).collect();
            let gap: Vec<(f64, f64)> = sg.iter().map(|r| (r.x_m, r.gap_mm)).collect();
            let win = if at > 0.0 {
                Some(((x0t - 10.0).max(0.0), (x0t + lt + 10.0).min(model.layout.rail_length_m)))
            } else {
                None
            };
            let note = format!("track at rest on the settled subgrade, without the train; {desc}");
            charts_queue.push(
                charts::line_chart(
                    "Static displacements before the train arrives",
                    "position along the track (m)",
                    "displacement (mm, positive downward, drawn down)",
                    &[
                        Series { label: "subgrade settlement".into(), points: &zset },
                        Series { label: "concrete base".into(), points: &base },
                        Series { label: "track slab".into(), points: &slab },
                        Series { label: "rail".into(), points: &rail },
                    ],
                    true,
                    false,
                    &note,
                    win,
                )
                .map_err(ChartError)?,
            );
            charts_queue.push(
                charts::line_chart(
                    "Static fastener forces before the train arrives",
                    "fastener position along the track (m)",
                    "fastener force (kN, + compression, − tension)",
                    &[Series { label: "fastener force".into(), points: &force }],
                    false,
                    true,
                    &note,
                    win,
                )
                .map_err(ChartError)?,
            );
            charts_queue.push(
                charts::line_chart(
                    "Gap between concrete base and settled subgrade",
                    "position along the track (m)",
                    "gap (mm)",
                    &[Series { label: "base–subgrade gap".into(), points: &gap }],
                    false,
                    false,
                    &note,
                    win,
                )
                .map_err(ChartError)?,
            );
        }
        page = flush_if_needed(page, &mut pages, title, 400.0);
        page.text(22.0, true, &format!("Simulation: {desc}"));
        let keys = [
            ("car_body_accel_bogie_max_m_s2", "car body acceleration above bogies, max (m/s²)"),
            ("car_body_accel_centre_max_m_s2", "car body acceleration at centre, max (m/s²)"),
            ("wheel_load_reduction_max", "wheel load reduction rate PD (-)"),
            ("wheel_force_max_kn", "wheel–rail force, max (kN)"),
            ("fastener_compression_max_kn", "fastener compression during passage, max (kN)"),
            ("fastener_tension_max_kn", "fastener tension during passage, max (kN)"),
            ("fastener_compression_max_static_kn", "fastener compression without train, max (kN)"),
            ("fastener_tension_max_static_kn", "fastener tension without train, max (kN)"),
            ("ca_pressure_max_mpa", "CA mortar pressure during passage, max (MPa)"),
            ("base_gap_max_static_mm", "base–subgrade gap without train, max (mm)"),
        ];
        let rows: Vec<Vec<String>> = keys
            .iter()
            .map(|(k, n)| vec![n.to_string(), summary[*k].as_f64().map_or("n/a".into(), |x| format!("{x:.4}"))])
            .collect();
        page.table(16.0, &[0.0, 700.0], &["quantity".into(), "value".into()], &rows);
    }
    if let Some(c) = &inputs.check {
        page = flush_if_needed(page, &mut pages, title, 500.0);
        page.text(22.0, true, "Check of a measured settlement profile");
        let mut rows = Vec::new();
        for g in &c.geometric {
            let (st, r) = (&g.standard, &g.result);
            rows.push(vec![
                st.clone(),
                "any".into(),
                r.id.clone(),
                format!("{:.3} {}", r.value.unwrap_or(f64::NAN), r.unit),
                format!("{} {}", r.limit, r.unit),
                verdict(r.pass),
            ]);
        }
        for d in &c.dynamic {
            let r = &d.result;
            rows.push(vec![
                d.standard.clone(),
                format!("{}", d.speed_km_h),
                r.id.clone(),
                r.value.map_or("n/a".into(), |x| format!("{x:.4} {}", r.unit)),
                format!("{:.4} {}", r.limit, r.unit),
                verdict(r.pass),
            ]);
        }
        page.table(
            14.0,
            &[0.0, 190.0, 300.0, 640.0, 820.0, 960.0],
            &["standard".into(), "km/h".into(), "criterion".into(), "value".into(), "limit".into(), "verdict".into()],
            &rows,
        );
        page.para(
            16.0,
            &format!(
                "Highest speed at which every criterion passes: {}.",
                c.highest_passing_speed_km_h.map_or("none of the speeds checked".into(), |v| format!("{v} km/h"))
            ),
        );
        let pts: Vec<(f64, f64)> =
            c.profile.chainage_m.iter().zip(&c.profile.settlement_m).map(|(x, z)| (*x, z * 1e3)).collect();
        let zones: Vec<(String, Vec<(f64, f64)>)> = c
            .speeds_km_h
            .iter()
            .map(|&v| {
                let z: Vec<(f64, f64)> = c
                    .exceedances
                    .iter()
                    .filter(|e| e.speed_km_h == v)
                    .map(|e| (e.chainage_from_m, e.chainage_to_m))
                    .collect();
                (format!("{v} km/h"), z)
            })
            .filter(|(_, z)| !z.is_empty())
            .collect();
        charts_queue.push(
            charts::profile_chart(
                &pts,
                &zones,
                &format!(
                    "verdicts: {}",
                    c.speeds_km_h
                        .iter()
                        .map(|&v| {
                            let ok = c.geometric.iter().all(|g| g.result.pass)
                                && c.dynamic.iter().filter(|d| d.speed_km_h == v).all(|d| d.result.pass);
                            format!("{v} km/h {}", verdict(ok))
                        })
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
            .map_err(ChartError)?,
        );
    }
    // Charts, three per page (no half-empty sheets: nine charts fill three pages).
    for ch in charts_queue.iter() {
        page = flush_if_needed(page, &mut pages, title, Page::CHART_SLOT);
        page.chart(ch);
    }
    pages.push(page);
    let svgs: Vec<String> = pages.iter().map(|p| p.svg()).collect();
    Ok(Report { pages: svgs, charts: charts_queue })
}

fn flush_if_needed(page: Page, pages: &mut Vec<Page>, title: &str, need: f64) -> Page {
    if page.remaining() < need {
        let n = pages.len() + 2;
        pages.push(page);
        Page::new(title, n)
    } else {
        page
    }
}

fn verdict(pass: bool) -> String {
    if pass { "PASS" } else { "FAIL" }.to_string()
}

/// Per speed of the grid (labelled `V km/h`), the values `f(speed, λ)` over its wavelengths,
/// in the grid's order (λ where `f` gives none are left out).
fn per_speed<T>(grid: &EnvelopeConfig, f: impl Fn(f64, f64) -> Option<T>) -> Vec<(String, Vec<T>)> {
    grid.speeds_km_h
        .iter()
        .map(|&v| (format!("{v} km/h"), grid.wavelengths_m.iter().filter_map(|&l| f(v, l)).collect()))
        .collect()
}
