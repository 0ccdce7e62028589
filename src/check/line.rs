//! Checking a line, not a window: a measured profile kilometres long, cut into overlapping
//! windows that each fit the standard model, simulated window by window (flat windows screened
//! out), and stitched by chainage.
//!
//! **Windows.** A profile longer than `window_m` is cut into windows of at most that length.
//! Windows overlap by at least the vehicle length (leading to trailing wheel) plus the run-out
//! (`solver.run_out_m`). Each cut is moved to where the profile is flat: the end of a window
//! within the last [`CUT_SEARCH_M`] of its length, the next start anywhere that keeps the
//! overlap, to the latest point whose cut-off side departs from the held value by no more than
//! [`CUT_TOLERANCE_M`] beyond the least. Each window is placed on the model with the settlement held at its end
//! values beyond the window: a uniform settlement is a rigid shift, so the cut adds no
//! excitation. Each window *owns* a range of chainage:
//! - it starts `run_out_m` after the window start, where the vehicle's response to the
//!   profile cut off before the window has died out;
//! - it ends one vehicle length before the window end, where no wheel yet feels the profile
//!   cut off after it;
//! - the owned ranges of consecutive windows meet halfway through their common valid part;
//! - the first window owns everything before it, the last everything after.
//!
//! A response is attributed to the chainage of the point it belongs to:
//! - a wheel force to the wheel;
//! - a car body acceleration to the bogie centre above which it is taken, or the car-body
//!   centre;
//! - a track maximum to the car-body centre.
//!
//! Only the steps whose chainage a window owns count for that window. The model is the default
//! one, extended by whole base sections so that one window fits: memory does not grow with the
//! line. A profile that fits one window is checked in one window that owns everything, on the
//! model extended to fit it, exactly as a short profile always was.
//!
//! **Alignment with the joints.** `joint_chainage_m` gives the chainage of one base-section
//! joint. Each window is then placed so that the line's joints fall on the model's (they
//! repeat every base section, gap included). Without it, each window is tried at the 8
//! positions across a base section and the worst governs; with `Alignment::Offset` the first
//! window starts at that offset and the others follow by whole base sections.
//!
//! **Screening.** A window is not simulated at a speed if, at every wavelength λ of an
//! envelope's design table for the same standard and speed, its largest mid-chord offset (sag
//! or hog) over a chord of length λ is below `factor` × the design value A*(λ) (default
//! factor ½). A cosine trough of amplitude A and wavelength λ has a mid-chord offset A over
//! that chord, so a screened window holds no single-trough settlement deeper than half of one
//! that the envelope allows. The bound is stated in the result. The screen measures the whole
//! window, overlaps included, so a trough in an overlap is seen by both of its windows.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{Alignment, Profile};
use crate::criteria::{chord_offset_max, Metric, Standard, VehicleHistory};
use crate::error::{ParamError, SimError};
use crate::model::Settlement;
use crate::search::budget::WorkBound;
use crate::solver::run::extend_model_to_fit;
use crate::solver::{simulate, Model, Observer, RunResult, Scenario, StepView};

/// How a line is cut and screened.
#[derive(Debug, Clone, PartialEq)]
pub struct LineSettings {
    /// Window length (m). Default 80.
    pub window_m: f64,
    /// Chainage of one base-section joint (m); `None`: the 8 positions (or `Alignment`).
    pub joint_chainage_m: Option<f64>,
    /// Screening of flat windows; `None`: every window is simulated.
    pub screen: Option<ScreenTable>,
}

impl Default for LineSettings {
    fn default() -> Self {
        Self { window_m: DEFAULT_WINDOW_M, joint_chainage_m: None, screen: None }
    }
}

/// Default window length (m).
pub const DEFAULT_WINDOW_M: f64 = 80.0;
/// Longest window (m).
pub const MAX_WINDOW_M: f64 = 1000.0;
/// Most windows of one check.
pub const MAX_WINDOWS: usize = 20_000;
/// Length (m) over which each cut between windows is moved to where the profile is flattest.
pub const CUT_SEARCH_M: f64 = 20.0;
/// Departure (m) of the cut-off profile from the held end value that counts as flat when
/// choosing a cut: 0.5 mm, above survey noise.
pub const CUT_TOLERANCE_M: f64 = 0.5e-3;
/// Shortest advance (m) from one window's start to the next.
pub const MIN_STRIDE_M: f64 = 20.0;
/// Default screening factor: a window is screened below this fraction of the design value.
pub const DEFAULT_SCREEN_FACTOR: f64 = 0.5;

/// The design values a screen compares windows with: per speed, (λ m, design A* m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScreenTable {
    /// Where the design values come from.
    pub source: String,
    /// Fraction of the design value below which a window is screened.
    pub factor: f64,
    /// Per speed: the design value at each wavelength.
    pub speeds: Vec<ScreenSpeed>,
}

/// The design values of one speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScreenSpeed {
    /// Speed (km/h).
    pub speed_km_h: f64,
    /// (wavelength m, design A* mm): the minimum over the positions; a point that passes up
    /// to the bracket maximum gives that maximum, one that fails at the minimum gives 0.
    pub design_mm: Vec<(f64, f64)>,
}

/// The design table of the committed default envelope (built-in vehicle, track, solver and
/// `china-hsr`, smooth rail).
pub const DEFAULT_DESIGN_TABLE: &str = include_str!("../../reports/china-hsr/design_table.csv");

impl ScreenTable {
    /// Read a `design_table.csv` written by `slabsettle envelope` (`origin` names it).
    pub fn from_design_table_csv(text: &str, origin: &str, factor: f64) -> Result<Self, ParamError> {
        let bad = |m: String| ParamError::new(format!("screen table {origin}"), m);
        let mut rd = csv::ReaderBuilder::new().from_reader(text.as_bytes());
        let header: Vec<String> = rd.headers().map_err(|e| bad(e.to_string()))?.iter().map(String::from).collect();
        if header.first().map(String::as_str) != Some("wavelength_m") || header.len() < 4 || (header.len() - 1) % 3 != 0
        {
            return Err(bad("not a design_table.csv: expected wavelength_m, then a_star_mm_V_km_h, position_V_km_h, governing_V_km_h per speed".into()));
        }
        let mut speeds = Vec::new();
        for k in 0..(header.len() - 1) / 3 {
            let h = &header[1 + 3 * k];
            let v: f64 = h
                .strip_prefix("a_star_mm_")
                .and_then(|r| r.strip_suffix("_km_h"))
                .and_then(|r| r.parse().ok())
                .ok_or_else(|| bad(format!("column `{h}` is not a_star_mm_V_km_h")))?;
            speeds.push(ScreenSpeed { speed_km_h: v, design_mm: Vec::new() });
        }
        for (i, rec) in rd.records().enumerate() {
            let rec = rec.map_err(|e| bad(e.to_string()))?;
            let line = i + 2;
            let l: f64 =
                rec.get(0).and_then(|s| s.parse().ok()).ok_or_else(|| bad(format!("line {line}: wavelength")))?;
            for (k, sp) in speeds.iter_mut().enumerate() {
                let a = rec.get(1 + 3 * k).unwrap_or("");
                let gov = rec.get(3 + 3 * k).unwrap_or("");
                let a_mm = if let Ok(a) = a.parse::<f64>() {
                    a
                } else if let Some(rest) = gov.strip_prefix("passes_at_max: A* >= ") {
                    rest.trim_end_matches(" mm").parse().map_err(|_| bad(format!("line {line}: `{gov}`")))?
                } else if gov.starts_with("fails_at_min") {
                    0.0
                } else {
                    return Err(bad(format!("line {line}: no design value at {} km/h", sp.speed_km_h)));
                };
                if !(a_mm.is_finite() && a_mm >= 0.0) {
                    return Err(bad(format!("line {line}: design value {a_mm} mm")));
                }
                sp.design_mm.push((l, a_mm));
            }
        }
        if speeds.iter().any(|sp| sp.design_mm.is_empty()) {
            return Err(bad("no rows: a screen table needs a design value for at least one wavelength".into()));
        }
        Ok(Self { source: origin.to_string(), factor, speeds })
    }

    /// The committed default envelope's table, if it applies: one standard with dynamic
    /// criteria and it is the built-in `china-hsr`, the built-in vehicle, track and solver,
    /// smooth rail.
    pub fn default_for(model: &Model, standards: &[Standard], smooth_rail: bool) -> Option<Self> {
        let china = Standard::builtin("china-hsr")?.ok()?;
        let dynamic: Vec<&Standard> = standards.iter().filter(|s| !s.criteria.is_empty()).collect();
        let default_track = crate::model::TrackParams::default();
        let same_track = {
            let mut t = model.track.clone();
            t.layout.base_sections = default_track.layout.base_sections;
            t == default_track
        };
        let applies = dynamic.len() == 1
            && dynamic[0].criteria == china.criteria
            && model.vehicle == crate::model::VehicleParams::default()
            && model.solver == crate::solver::SolverParams::default()
            && same_track
            && smooth_rail;
        applies.then(|| {
            Self::from_design_table_csv(
                DEFAULT_DESIGN_TABLE,
                "the committed default envelope (reports/china-hsr/design_table.csv, built in)",
                DEFAULT_SCREEN_FACTOR,
            )
            .expect("the committed design table parses")
        })
    }

    /// Read an `envelope.json` written by `slabsettle envelope`: its design values (per speed
    /// and wavelength, the minimum over its positions), after checking from its provenance that
    /// it was computed for the check's inputs — the one standard with dynamic criteria, the
    /// vehicle, the track (its number of base sections aside) and the solver — on smooth rail,
    /// as is the check. A mismatch names the input that differs.
    pub fn from_envelope_json(
        text: &str,
        origin: &str,
        model: &Model,
        standards: &[Standard],
        smooth_rail: bool,
        factor: f64,
    ) -> Result<Self, ParamError> {
        let bad = |m: String| ParamError::new(format!("--screen {origin}"), m);
        let j: serde_json::Value = serde_json::from_str(text).map_err(|e| bad(format!("not JSON: {e}")))?;
        let inputs = &j["provenance"]["inputs"];
        if !inputs.is_object() || !j["points"].is_array() {
            return Err(bad("not an envelope.json (no provenance.inputs or points)".into()));
        }
        fn read<T: serde::de::DeserializeOwned>(v: &serde_json::Value, what: &str) -> Result<T, String> {
            serde_json::from_value(v.clone()).map_err(|e| format!("its {what} cannot be read: {e}"))
        }
        let st: Standard = read(&inputs["standard"], "standard").map_err(bad)?;
        let dynamic: Vec<&Standard> = standards.iter().filter(|s| !s.criteria.is_empty()).collect();
        if dynamic.len() != 1 {
            return Err(bad(format!(
                "an envelope screens one standard; the check judges {} standards with dynamic criteria",
                dynamic.len()
            )));
        }
        if st.criteria != dynamic[0].criteria {
            return Err(bad(format!(
                "it was computed for the criteria of `{}`, the check judges those of `{}`",
                st.name, dynamic[0].name
            )));
        }
        let vehicle: crate::model::VehicleParams = read(&inputs["vehicle"], "vehicle").map_err(bad)?;
        let mut track: crate::model::TrackParams = read(&inputs["track"], "track").map_err(bad)?;
        let solver: crate::solver::SolverParams = read(&inputs["solver"], "solver").map_err(bad)?;
        track.layout.base_sections = model.track.layout.base_sections;
        for (what, same) in
            [("vehicle", vehicle == model.vehicle), ("track", track == model.track), ("solver", solver == model.solver)]
        {
            if !same {
                return Err(bad(format!("it was computed for another {what} than the check's")));
            }
        }
        let rail = &inputs["rail"];
        let envelope_smooth = ["irregularity", "dipped_joint_m", "weld_m"].iter().all(|k| rail[*k].is_null());
        if !(envelope_smooth && smooth_rail) {
            return Err(bad("screening needs smooth rail in both the envelope and the check".into()));
        }
        // The design values screen windows as they are: every point must be one of the file's
        // own grid, consistent with its bracket, its standard and the track.
        let grid: crate::search::EnvelopeConfig = read(&j["grid"], "grid").map_err(bad)?;
        grid.validate().map_err(|e| bad(format!("its grid: {e}")))?;
        st.validate(origin).map_err(|e| bad(format!("its standard: {e}")))?;
        let points = j["points"]
            .as_array()
            .into_iter()
            .flatten()
            .enumerate()
            .map(|(i, p)| {
                crate::files::envelope::point_from_json(p.clone()).map_err(|e| bad(format!("points[{i}]: {e}")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        crate::files::envelope::check_points(&points, &grid, &st, &model.layout).map_err(bad)?;
        let mut speeds: Vec<ScreenSpeed> = Vec::new();
        for p in j["points"].as_array().into_iter().flatten() {
            let num = |k: &str| p[k].as_f64();
            let (Some(v), Some(l)) = (num("speed_km_h"), num("wavelength_m")) else {
                return Err(bad("a point without speed_km_h or wavelength_m".into()));
            };
            let a = match p["status"].as_str() {
                Some("converged") => num("allowable_amplitude_mm"),
                Some("passes_at_max") => num("allowable_at_least_mm"),
                Some("fails_at_min") => Some(0.0),
                _ => None,
            }
            .filter(|a| a.is_finite() && *a >= 0.0)
            .ok_or_else(|| bad(format!("the point at {v} km/h, λ {l} m has no design value")))?;
            let sp = match speeds.iter_mut().position(|s| s.speed_km_h == v) {
                Some(i) => &mut speeds[i],
                None => {
                    speeds.push(ScreenSpeed { speed_km_h: v, design_mm: Vec::new() });
                    speeds.last_mut().expect("just pushed")
                }
            };
            match sp.design_mm.iter_mut().find(|d| d.0 == l) {
                Some(d) => d.1 = d.1.min(a),
                None => sp.design_mm.push((l, a)),
            }
        }
        if speeds.is_empty() {
            return Err(bad("it has no points".into()));
        }
        Ok(Self { source: format!("{origin} (inputs checked against the check's)"), factor, speeds })
    }

    fn for_speed(&self, v: f64) -> Option<&ScreenSpeed> {
        self.speeds.iter().find(|s| s.speed_km_h == v)
    }
}

/// One window of the line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// Index along the line.
    pub index: usize,
    /// Chainage of the window's start and end (m).
    pub from_m: f64,
    /// End (m).
    pub to_m: f64,
    /// Chainage range the window owns (m); `None`: unbounded (the first window from the
    /// start, the last to the end).
    pub owned_from_m: Option<f64>,
    /// End of the owned range (m); `None`: unbounded.
    pub owned_to_m: Option<f64>,
    /// Per speed: simulated or screened, with the screen's ratio (largest over the wavelengths
    /// of chord offset / (factor × A*)); `None` without a screen for that speed.
    pub speeds: Vec<WindowSpeed>,
    /// How far the profile cut off before the window's start departs from the value held
    /// there, over a base section's length (mm; 0 at the profile's own start).
    #[serde(default)]
    pub start_departure_mm: f64,
    /// The same after the window's end (mm; 0 at the profile's own end).
    #[serde(default)]
    pub end_departure_mm: f64,
}

/// A window at one speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowSpeed {
    /// Speed (km/h).
    pub speed_km_h: f64,
    /// Simulated (false: screened).
    pub simulated: bool,
    /// Screen ratio (screened when below 1); `None` without a screen for this speed.
    pub screen_ratio: Option<f64>,
}

/// A zone of the line where a criterion fails.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Exceedance {
    /// Start of the zone (m of chainage).
    pub chainage_from_m: f64,
    /// End of the zone (m).
    pub chainage_to_m: f64,
    /// Speed (km/h).
    pub speed_km_h: f64,
    /// Standard name.
    pub standard: String,
    /// Criterion id.
    pub criterion: String,
    /// Largest per-step value in the zone, in the criterion's unit.
    pub value: f64,
    /// Limit, in the criterion's unit.
    pub limit: f64,
    /// Unit.
    pub unit: String,
    /// (limit − value)/limit (negative).
    pub margin: f64,
    /// The zone reaches beyond the measured profile (before its first or after its last
    /// chainage), where the track is held at the profile's end value: the vehicle still
    /// responds there to what it has just passed (a trough near the profile's end can unload a
    /// wheel a few metres after it), or to the rail irregularity alone.
    #[serde(default)]
    pub beyond_profile: bool,
}

/// The windows of a line check, their placements on the model, and the model.
#[derive(Debug, Clone)]
pub struct LinePlan {
    /// The windows (without their per-speed verdicts).
    pub windows: Vec<Window>,
    /// Model start of each window at each alignment: (position 1..8, or 0, and x m).
    pub placements: Vec<Vec<(u32, f64)>>,
    /// The model every window runs on.
    pub model: Model,
    /// Whether the profile is one window (owned everywhere).
    pub single: bool,
}

impl LinePlan {
    /// The most work the check can take (the budget of [`crate::search::budget`]): every
    /// placement of every window (screening not counted) at every speed on every one of
    /// `samples` rail samples, each run no longer than the model's rail.
    pub fn work_bound(&self, speeds_km_h: &[f64], samples: usize) -> WorkBound {
        let dt = self.model.default_dt(true);
        let runs_per_speed = (self.placements.iter().map(Vec::len).sum::<usize>() * samples.max(1)) as f64;
        let per_run = |v: f64| (self.model.layout.rail_length_m / crate::output::kmh_to_m_s(v) / dt).ceil();
        let runs = runs_per_speed * speeds_km_h.len() as f64;
        WorkBound {
            points: self.windows.len(),
            runs_per_point: runs / self.windows.len().max(1) as f64,
            steps_per_run: speeds_km_h.iter().map(|&v| per_run(v)).fold(0.0, f64::max),
            runs,
            steps: speeds_km_h.iter().map(|&v| runs_per_speed * per_run(v)).sum(),
        }
    }
}

/// Vehicle length, leading to trailing wheel (m).
fn vehicle_length_m(model: &Model) -> f64 {
    let o = model.vehicle.wheel_offsets_m();
    o[0] - o[3]
}

/// The overlap windows need (m): vehicle length plus run-out.
pub fn overlap_m(model: &Model) -> f64 {
    vehicle_length_m(model) + model.solver.run_out_m
}

/// Cut the profile into windows and place them on the model.
pub fn plan(model: &Model, profile: &Profile, alignment: &Alignment, s: &LineSettings) -> Result<LinePlan, ParamError> {
    let (c0, c1) = profile.range_m();
    let lead = model.solver.run_out_m;
    let tail = vehicle_length_m(model);
    let min_window = lead + tail + CUT_SEARCH_M + MIN_STRIDE_M;
    let single = s.window_m.is_finite() && c1 - c0 <= s.window_m;
    // A profile that fits one window needs no cut: the lower bound does not apply to it.
    if !(s.window_m.is_finite() && (single || s.window_m >= min_window) && s.window_m <= MAX_WINDOW_M) {
        return Err(ParamError::new(
            "--window",
            format!(
                "must be {min_window:.1}..{MAX_WINDOW_M} m (at least the overlap of {:.1} m — vehicle length {tail:.2} m plus run-out {lead} m — and {} m more for the cuts), got {}",
                lead + tail,
                CUT_SEARCH_M + MIN_STRIDE_M,
                crate::error::show(s.window_m)
            ),
        ));
    }
    if let Some(x) = s.joint_chainage_m {
        if !(x.is_finite() && (c0..=c1).contains(&x)) {
            return Err(ParamError::new(
                "--joint-chainage",
                format!("must lie within the profile [{c0}, {c1}] m, got {}", crate::error::show(x)),
            ));
        }
        if matches!(alignment, Alignment::Offset(_)) {
            return Err(ParamError::new("--joint-chainage", "give either --joint-chainage or --offset, not both"));
        }
    }
    let layout = &model.layout;
    let sec = layout.settlement_section;
    let base0 = layout.base_start_m[sec];
    let period = if layout.n_bases > sec + 1 { layout.base_start_m[sec + 1] - base0 } else { layout.base_length_m };
    let length = c1 - c0;
    // Window starts and ends.
    let mut bounds: Vec<(f64, f64)> = Vec::new();
    if single {
        bounds.push((c0, c1));
    } else {
        // Cut where the profile is flattest: the settlement is held at its end values beyond
        // a window, so a cut through a trough would add a step (and a support that lifts off
        // in the static state). A window's end is searched over the last CUT_SEARCH_M of its
        // length, the next start over every start that keeps the overlap.
        let activity = |c: f64, side: f64| departure(profile, model, c, side);
        // The best cut in [lo, hi]: the latest whose activity is within CUT_TOLERANCE_M of the
        // least (measurement noise does not pull the cuts back).
        let flattest = |lo: f64, hi: f64, side: f64| {
            let n = ((hi - lo) / 0.5).floor().max(0.0) as usize;
            let cand: Vec<(f64, f64)> = (0..=n).map(|i| hi - 0.5 * i as f64).map(|c| (c, activity(c, side))).collect();
            let least = cand.iter().map(|c| c.1).fold(f64::INFINITY, f64::min);
            cand.iter().find(|c| c.1 <= least + CUT_TOLERANCE_M).map_or(hi, |c| c.0)
        };
        let mut a = c0;
        loop {
            if c1 - a <= s.window_m {
                bounds.push((a, c1));
                break;
            }
            let b = flattest(a + s.window_m - CUT_SEARCH_M, a + s.window_m, 1.0);
            let next = flattest(a + MIN_STRIDE_M, b - lead - tail, -1.0);
            bounds.push((a, b));
            if bounds.len() >= MAX_WINDOWS {
                return Err(ParamError::new(
                    "--window",
                    format!("the profile ({length:.0} m) needs more than {MAX_WINDOWS} windows of {} m: use a longer window", s.window_m),
                ));
            }
            a = next;
        }
    }
    let mut windows = Vec::new();
    for (k, &(a, b)) in bounds.iter().enumerate() {
        let owned_from = (k > 0).then(|| 0.5 * ((a + lead) + (bounds[k - 1].1 - tail)));
        let owned_to = (k + 1 < bounds.len()).then(|| {
            let (na, _) = bounds[k + 1];
            0.5 * ((na + lead) + (b - tail))
        });
        windows.push(Window {
            index: k,
            from_m: a,
            to_m: b,
            owned_from_m: owned_from,
            owned_to_m: owned_to,
            speeds: Vec::new(),
            start_departure_mm: if k > 0 { 1e3 * departure(profile, model, a, -1.0) } else { 0.0 },
            end_departure_mm: if k + 1 < bounds.len() { 1e3 * departure(profile, model, b, 1.0) } else { 0.0 },
        });
    }
    let placements: Vec<Vec<(u32, f64)>> = windows
        .iter()
        .map(|w| -> Result<Vec<(u32, f64)>, ParamError> {
            Ok(match (s.joint_chainage_m, alignment) {
                (Some(x), _) => vec![(0, base0 + (w.from_m - x).rem_euclid(period))],
                (None, Alignment::Offset(o)) => {
                    let d = w.from_m - c0;
                    vec![(0, base0 + o + d - period * (d / period).floor())]
                }
                (None, Alignment::AllPositions) => {
                    (1..=8).map(|p| layout.trough_start_for_position(p).map(|x| (p, x))).collect::<Result<_, _>>()?
                }
            })
        })
        .collect::<Result<_, _>>()?;
    // One model for every window: extended so that each placement fits.
    let scenarios: Vec<Scenario> = windows
        .iter()
        .zip(&placements)
        .flat_map(|(w, ps)| ps.iter().map(move |&(_, x)| Scenario::new(1.0, window_settlement(profile, w, x))))
        .collect();
    let to_flag = |e: ParamError| match (alignment, e.field.as_str()) {
        (Alignment::Offset(o), "settlement") => ParamError::new("--offset", format!("{o} m: {}", e.message)),
        (_, "settlement") => ParamError::new("profile", e.message),
        _ => e,
    };
    let (model, _) = extend_model_to_fit(model, &scenarios).map_err(to_flag)?;
    Ok(LinePlan { windows, placements, model, single })
}

/// What a held end value misrepresents: how far the profile cut off at chainage `c` departs
/// from its value there, over a base section's length beyond it (m; `side` −1 before a
/// window's start, +1 after its end).
fn departure(profile: &Profile, model: &Model, c: f64, side: f64) -> f64 {
    let at = |x: f64| depth_at(profile, x);
    let z = at(c);
    let n = (model.layout.base_length_m / 0.25).ceil() as i32;
    (0..=n).map(|i| (at(c + side * 0.25 * f64::from(i)) - z).abs()).fold(0.0, f64::max)
}

/// The window's part of the profile placed with its start at model position `x0`: the
/// profile's samples inside the window, with the window's end values interpolated.
pub fn window_settlement(profile: &Profile, w: &Window, x0: f64) -> Settlement {
    let (a, b) = (w.from_m, w.to_m);
    // The samples strictly inside (a, b) (the chainage increases strictly).
    let (first, end) =
        (profile.chainage_m.partition_point(|&c| c <= a), profile.chainage_m.partition_point(|&c| c < b));
    let inside = first..end.max(first);
    let mut x = Vec::with_capacity(inside.len() + 2);
    let mut z = Vec::with_capacity(inside.len() + 2);
    x.push(x0);
    z.push(depth_at(profile, a));
    for (c, zz) in profile.chainage_m[inside.clone()].iter().zip(&profile.settlement_m[inside]) {
        x.push(x0 + c - a);
        z.push(*zz);
    }
    x.push(x0 + b - a);
    z.push(depth_at(profile, b));
    Settlement::Sampled { x_m: x, z_m: z }
}

/// The profile's settlement at chainage `c`: the bits of `profile.placed(0.0).depth_m(c − c0)`
/// (linear between samples, the end values held beyond), without copying the profile — a
/// check of a long line asks for it at every cut and window (a copy each time made the
/// planning of a 200 km profile quadratic: minutes of memory traffic before any run).
fn depth_at(profile: &Profile, c: f64) -> f64 {
    let (xs, zs) = (&profile.chainage_m, &profile.settlement_m);
    let c0 = xs[0];
    let x = c - c0;
    // The sample offsets as `placed(0.0)` computes them: 0.0 + c_i − c0.
    let off = |i: usize| 0.0 + xs[i] - c0;
    let n = xs.len();
    if x <= off(0) {
        return zs[0];
    }
    if x >= off(n - 1) {
        return zs[n - 1];
    }
    let i = xs.partition_point(|&ci| 0.0 + ci - c0 <= x).clamp(1, n - 1);
    let (x0, x1, z0, z1) = (off(i - 1), off(i), zs[i - 1], zs[i]);
    z0 + (z1 - z0) * (x - x0) / (x1 - x0)
}

/// Largest |mid-chord offset| (sag or hog) of a settlement over a chord (m).
fn chord_abs_max(s: &Settlement, chord_m: f64) -> f64 {
    let neg = match s {
        Settlement::Sampled { x_m, z_m } => {
            Settlement::Sampled { x_m: x_m.clone(), z_m: z_m.iter().map(|v| -v).collect() }
        }
        other => other.clone(),
    };
    chord_offset_max(s, chord_m).0.max(chord_offset_max(&neg, chord_m).0)
}

/// The screen ratio of a window at a speed: the largest over the table's wavelengths of the
/// window's chord offset over factor × A*(λ); `None` without a table for the speed.
///
/// Beyond the table's longest wavelength the envelope says nothing (at 350 km/h the car body's
/// bounce is excited near λ 100 m), so longer waves are held to the smallest design value of
/// the speed: the chord offsets over twice the longest wavelength and over the whole window
/// must also stay below factor × the smallest A*.
pub fn screen_ratio(table: &ScreenTable, profile: &Profile, w: &Window, speed_km_h: f64) -> Option<f64> {
    let sp = table.for_speed(speed_km_h).filter(|sp| !sp.design_mm.is_empty())?;
    let s = window_settlement(profile, w, 0.0);
    let ratio = |chord: f64, a_mm: f64| {
        let bound = table.factor * a_mm / 1e3;
        let m = chord_abs_max(&s, chord);
        if bound > 0.0 {
            m / bound
        } else {
            f64::INFINITY
        }
    };
    let longest = sp.design_mm.iter().map(|d| d.0).fold(0.0, f64::max);
    let smallest = sp.design_mm.iter().map(|d| d.1).fold(f64::INFINITY, f64::min);
    let listed = sp.design_mm.iter().map(|&(l, a)| ratio(l, a)).fold(0.0, f64::max);
    let long = [2.0 * longest, w.to_m - w.from_m]
        .into_iter()
        .filter(|&c| c > longest)
        .map(|c| ratio(c, smallest))
        .fold(0.0, f64::max);
    Some(listed.max(long))
}

/// What a line check records at every step.
#[derive(Debug, Default)]
pub(crate) struct StepRecorder {
    pub h: VehicleHistory,
    pub car_x_m: Vec<f64>,
    /// Track maxima of each step: fastener compression, tension, CA pressure, base gap (SI).
    pub track: [Vec<f64>; 4],
}

impl Observer for StepRecorder {
    fn on_start(&mut self, dt_s: f64, steps: u64) {
        self.h.on_start(dt_s, steps);
        let n = usize::try_from(steps).unwrap_or(0);
        self.car_x_m.reserve(n);
        for v in &mut self.track {
            v.reserve(n);
        }
    }

    #[inline]
    fn on_step(&mut self, s: &StepView<'_>) -> std::ops::ControlFlow<()> {
        let _ = self.h.on_step(s);
        self.car_x_m.push(s.car_x_m);
        let t = &s.step_track;
        for (v, x) in self.track.iter_mut().zip([
            t.fastener_compression_max_n,
            t.fastener_tension_max_n,
            t.ca_pressure_max_pa,
            t.base_gap_max_m,
        ]) {
            v.push(x);
        }
        std::ops::ControlFlow::Continue(())
    }
}

/// One criterion in one run, over the steps its window owns (SI).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Owned {
    /// The judged value (`None`: no value, e.g. no owned step).
    pub value: Option<f64>,
    /// For a processed criterion: the raw peak over the owned steps.
    pub raw: Option<f64>,
    /// Chainage where the largest per-step value occurs (m).
    pub at_m: Option<f64>,
    /// Zones where the per-step value exceeds the limit: (from m, to m, largest value).
    pub zones: Vec<(f64, f64, f64)>,
}

/// Per-step series of a criterion: one per signal, with the signal point's offset from the
/// car-body centre (m). `None` for a static metric.
fn series(
    c: &crate::criteria::Criterion,
    rec: &StepRecorder,
    model: &Model,
    p0_n: f64,
    processed: bool,
) -> Option<(Vec<Vec<f64>>, Vec<f64>)> {
    let lc = model.vehicle.half_bogie_spacing_m;
    let m = c.metric;
    let offsets: Vec<f64> = match m {
        Metric::CarBodyAccelBogie => vec![lc, -lc],
        Metric::CarBodyAccelCentre => vec![0.0],
        Metric::WheelForceMax | Metric::WheelLoadReduction => model.vehicle.wheel_offsets_m().to_vec(),
        Metric::FastenerCompression | Metric::FastenerTension | Metric::CaPressure | Metric::BaseGap => vec![0.0],
        _ => return None,
    };
    let s = match (m, c.active_processing()) {
        (_, Some(p)) if processed => p.series(m, &rec.h, p0_n),
        (Metric::FastenerCompression, _) => vec![rec.track[0].clone()],
        (Metric::FastenerTension, _) => vec![rec.track[1].clone()],
        (Metric::CaPressure, _) => vec![rec.track[2].clone()],
        (Metric::BaseGap, _) => vec![rec.track[3].clone()],
        _ => rec
            .h
            .signals(m)
            .iter()
            .map(|x| x.iter().map(|&v| m.per_step(v, p0_n).expect("vehicle")).collect())
            .collect(),
    };
    Some((s, offsets))
}

/// Judge one run of a window over the steps the window owns: per standard, per criterion.
pub(crate) fn judge_owned(
    standards: &[Standard],
    model: &Model,
    r: &RunResult,
    rec: &StepRecorder,
    w: &Window,
    x0: f64,
    speed_km_h: f64,
) -> Vec<Vec<Owned>> {
    let p0 = r.static_wheel_load_n;
    let first = rec.h.first_counted;
    let chain = |i: usize, off: f64| w.from_m + (rec.car_x_m[i] + off - x0);
    let owns = |c: f64| w.owned_from_m.is_none_or(|a| c >= a) && w.owned_to_m.is_none_or(|b| c < b);
    standards
        .iter()
        .map(|st| {
            st.criteria
                .iter()
                .map(|c| {
                    let lim = c.limit_si(speed_km_h, p0);
                    let Some((ser, offs)) = series(c, rec, model, p0, true) else {
                        // A static metric: the track at rest, over the whole window.
                        let v = c.metric.value(r);
                        let zones = match v {
                            Some(v) if v > lim => {
                                vec![(
                                    w.owned_from_m.unwrap_or(w.from_m).max(w.from_m),
                                    w.owned_to_m.unwrap_or(w.to_m).min(w.to_m),
                                    v,
                                )]
                            }
                            _ => vec![],
                        };
                        return Owned { value: v, raw: None, at_m: None, zones };
                    };
                    let stat = |vals: &mut dyn Iterator<Item = f64>| match c.active_processing() {
                        Some(p) => p.statistic_of(vals),
                        None => vals.reduce(f64::max),
                    };
                    let mut value: Option<f64> = None;
                    let mut peak: Option<(f64, f64)> = None;
                    let mut zones: Vec<(f64, f64, f64)> = Vec::new();
                    for (x, &off) in ser.iter().zip(&offs) {
                        let idx: Vec<usize> = (first..x.len()).filter(|&i| owns(chain(i, off))).collect();
                        if let Some(v) = stat(&mut idx.iter().map(|&i| x[i])) {
                            value = Some(value.map_or(v, |b: f64| b.max(v)));
                        }
                        let mut zone: Option<(f64, f64, f64)> = None;
                        for &i in &idx {
                            let ci = chain(i, off);
                            if peak.is_none_or(|p| x[i] > p.0) {
                                peak = Some((x[i], ci));
                            }
                            if x[i] > lim {
                                zone = Some(match zone {
                                    Some((a, b, m)) => (a.min(ci), b.max(ci), m.max(x[i])),
                                    None => (ci, ci, x[i]),
                                });
                            } else if let Some(z) = zone.take() {
                                zones.push(z);
                            }
                        }
                        zones.extend(zone);
                    }
                    // A window whose own value passes reports no zone (a percentile can pass
                    // with single steps above the limit).
                    if !value.is_some_and(|v| v > lim) {
                        zones.clear();
                    }
                    // Track maxima are taken over the whole modelled track, not at a point: a
                    // failing one marks the range the window owns.
                    if !c.metric.is_vehicle() && !zones.is_empty() {
                        let m = zones.iter().map(|z| z.2).fold(f64::NEG_INFINITY, f64::max);
                        let (a, b) = (
                            w.owned_from_m.unwrap_or(w.from_m).max(w.from_m),
                            w.owned_to_m.unwrap_or(w.to_m).min(w.to_m),
                        );
                        zones = vec![(a, b, m)];
                    }
                    let raw = c.active_processing().and_then(|_| {
                        let (ser, offs) = series(c, rec, model, p0, false)?;
                        ser.iter()
                            .zip(&offs)
                            .flat_map(|(x, &off)| {
                                (first..x.len()).filter(move |&i| owns(chain(i, off))).map(move |i| x[i])
                            })
                            .reduce(f64::max)
                    });
                    Owned { value, raw, at_m: peak.map(|p| p.1), zones }
                })
                .collect()
        })
        .collect()
}

/// Merge zones (from m, to m, value) that overlap or lie within `gap_m` of each other.
pub fn merge_zones(mut z: Vec<(f64, f64, f64)>, gap_m: f64) -> Vec<(f64, f64, f64)> {
    z.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut out: Vec<(f64, f64, f64)> = Vec::new();
    for (a, b, v) in z {
        match out.last_mut() {
            Some(last) if a <= last.1 + gap_m => {
                last.1 = last.1.max(b);
                last.2 = last.2.max(v);
            }
            _ => out.push((a, b, v)),
        }
    }
    out
}

/// One run of the line check: a window at an alignment, speed and rail sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RunKey {
    pub window: usize,
    pub position: u32,
    pub x0_m: f64,
    pub speed_km_h: f64,
    pub sample: usize,
}

/// Simulate the runs of a line check in parallel (in the order given; results in that order).
pub(crate) fn run_all(
    plan: &LinePlan,
    standards: &[Standard],
    profile: &Profile,
    keys: &[RunKey],
    samples: &[Option<&std::sync::Arc<crate::model::RailProfile>>],
    on_run: &(dyn Fn() + Sync),
) -> Result<Vec<(Vec<Vec<Owned>>, f64)>, SimError> {
    keys.par_iter()
        .map(|k| {
            let w = &plan.windows[k.window];
            let mut sc = Scenario::new(crate::output::kmh_to_m_s(k.speed_km_h), window_settlement(profile, w, k.x0_m));
            sc.rail_profile = samples[k.sample].cloned();
            let mut rec = StepRecorder::default();
            let r = simulate(&plan.model, &sc, &mut rec).map_err(|e| match e {
                // Name the window: a cut through a trough is the likely cause.
                SimError::StaticNotConverged { iterations, residual_n, reason } => SimError::StaticNotConverged {
                    iterations,
                    residual_n,
                    reason: format!(
                        "{reason} (window {} of the line, chainage {:.2}–{:.2} m, start at model x = {:.3} m)",
                        k.window, w.from_m, w.to_m, k.x0_m
                    ),
                },
                e => e,
            })?;
            let owned = judge_owned(standards, &plan.model, &r, &rec, w, k.x0_m, k.speed_km_h);
            on_run();
            Ok((owned, r.static_wheel_load_n))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `depth_at` and `window_settlement` give the bits of the copying code they replaced
    /// (`profile.placed(0.0).depth_m(c − c0)` and the loop over every sample), on an unevenly
    /// spaced profile that starts at a chainage with a fraction, at samples, between them, at
    /// the ends and beyond.
    #[test]
    fn depth_without_copying_is_the_same_bits() {
        let chainage: Vec<f64> = (0..400).map(|i| 1234.567 + 0.37 * f64::from(i) + 0.011 * f64::from(i % 7)).collect();
        let settlement: Vec<f64> = chainage.iter().map(|c| 1e-3 * (0.1 * c).sin() + 7e-4).collect();
        let p = Profile { chainage_m: chainage.clone(), settlement_m: settlement };
        let (c0, full) = (chainage[0], p.placed(0.0));
        let mut probes: Vec<f64> = chainage.clone();
        probes.extend((0..2000).map(|i| 1200.0 + 0.1 * f64::from(i)));
        for &c in &probes {
            assert_eq!(depth_at(&p, c).to_bits(), full.depth_m(c - c0).to_bits(), "c = {c}");
        }
        let old = |w: &Window, x0: f64| -> Settlement {
            let (a, b) = (w.from_m, w.to_m);
            let (mut x, mut z) = (vec![x0], vec![full.depth_m(a - c0)]);
            for (c, zz) in p.chainage_m.iter().zip(&p.settlement_m) {
                if *c > a && *c < b {
                    x.push(x0 + c - a);
                    z.push(*zz);
                }
            }
            x.push(x0 + b - a);
            z.push(full.depth_m(b - c0));
            Settlement::Sampled { x_m: x, z_m: z }
        };
        for (a, b) in
            [(1234.567, 1300.0), (1250.0, 1260.0), (chainage[10], chainage[20]), (1300.0, 1382.0), (1251.0, 1251.2)]
        {
            let w = Window {
                index: 0,
                from_m: a,
                to_m: b,
                owned_from_m: None,
                owned_to_m: None,
                speeds: Vec::new(),
                start_departure_mm: 0.0,
                end_departure_mm: 0.0,
            };
            assert_eq!(window_settlement(&p, &w, 41.3), old(&w, 41.3), "window {a}..{b}");
        }
    }

    fn profile(len: f64) -> Profile {
        let n = (len / 0.5) as usize;
        Profile { chainage_m: (0..=n).map(|i| 100.0 + 0.5 * i as f64).collect(), settlement_m: vec![0.0; n + 1] }
    }

    /// The owned ranges partition the line: consecutive windows meet, each owned range lies
    /// inside its window's valid part (run-out after its start, a vehicle length before its
    /// end), and neighbours overlap by at least the vehicle length plus the run-out.
    #[test]
    fn owned_ranges_partition_the_line() {
        let model = Model::default_model();
        let p = profile(1000.0);
        let s = LineSettings::default();
        let plan = plan(&model, &p, &Alignment::AllPositions, &s).unwrap();
        let w = &plan.windows;
        assert!(w.len() > 10);
        assert_eq!(w[0].from_m, 100.0);
        assert_eq!(w.last().unwrap().to_m, 1100.0);
        assert!(w[0].owned_from_m.is_none() && w.last().unwrap().owned_to_m.is_none());
        let (lead, tail) = (model.solver.run_out_m, vehicle_length_m(&model));
        for k in 1..w.len() {
            assert_eq!(w[k - 1].owned_to_m, w[k].owned_from_m);
            assert!(w[k - 1].to_m - w[k].from_m >= lead + tail - 1e-9);
            let b = w[k].owned_from_m.unwrap();
            assert!(b >= w[k].from_m + lead - 1e-9 && b <= w[k - 1].to_m - tail + 1e-9);
        }
        // A short profile is one window that owns everything.
        let one = super::plan(&model, &profile(40.0), &Alignment::AllPositions, &s).unwrap();
        assert!(one.single && one.windows.len() == 1 && one.windows[0].owned_from_m.is_none());
    }

    #[test]
    fn joint_chainage_places_the_joints_on_the_model_joints() {
        let model = Model::default_model();
        let p = profile(500.0);
        let s = LineSettings { joint_chainage_m: Some(123.4), ..LineSettings::default() };
        let plan = plan(&model, &p, &Alignment::AllPositions, &s).unwrap();
        let l = &model.layout;
        let sec = l.settlement_section;
        let period = l.base_start_m[sec + 1] - l.base_start_m[sec];
        for (w, ps) in plan.windows.iter().zip(&plan.placements) {
            assert_eq!(ps.len(), 1);
            // The joint at chainage 123.4 + k·period lands on a model joint.
            let x_joint = ps[0].1 + (123.4 - w.from_m);
            let r = ((x_joint - l.base_start_m[sec]) / period).rem_euclid(1.0);
            assert!(r < 1e-9 || 1.0 - r < 1e-9, "joint at model x {x_joint}");
        }
        let bad = LineSettings { joint_chainage_m: Some(50.0), ..LineSettings::default() };
        assert_eq!(super::plan(&model, &p, &Alignment::AllPositions, &bad).unwrap_err().field, "--joint-chainage");
    }

    #[test]
    fn zones_merge() {
        let z = merge_zones(vec![(5.0, 6.0, 1.0), (0.0, 1.0, 2.0), (1.2, 2.0, 3.0), (9.0, 9.0, 0.5)], 0.5);
        assert_eq!(z, vec![(0.0, 2.0, 3.0), (5.0, 6.0, 1.0), (9.0, 9.0, 0.5)]);
    }

    /// The committed default envelope read as envelope.json gives the design values of its
    /// design_table.csv; another standard is refused.
    #[test]
    fn an_envelope_json_gives_its_design_values_after_checking_its_inputs() {
        let text =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/reports/china-hsr/envelope.json")).unwrap();
        let model = Model::default_model();
        let china = vec![Standard::builtin("china-hsr").unwrap().unwrap()];
        let t = ScreenTable::from_envelope_json(&text, "e.json", &model, &china, true, 0.5).unwrap();
        let csv = ScreenTable::from_design_table_csv(DEFAULT_DESIGN_TABLE, "built in", 0.5).unwrap();
        assert_eq!(t.speeds, csv.speeds);
        let en = vec![Standard::builtin("en14363").unwrap().unwrap()];
        let e = ScreenTable::from_envelope_json(&text, "e.json", &model, &en, true, 0.5).unwrap_err();
        assert!(e.message.contains("criteria of `china-hsr`"), "{e:?}");
        let e = ScreenTable::from_envelope_json(&text, "e.json", &model, &china, false, 0.5).unwrap_err();
        assert!(e.message.contains("smooth rail"), "{e:?}");
    }

    /// A tampered envelope.json (an A* above the bracket maximum, which would screen every
    /// window, an empty point list, a point of another grid) is refused, naming the point.
    #[test]
    fn a_tampered_envelope_json_does_not_screen() {
        let text =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/reports/china-hsr/envelope.json")).unwrap();
        let model = Model::default_model();
        let china = vec![Standard::builtin("china-hsr").unwrap().unwrap()];
        let tamper = |f: &dyn Fn(&mut serde_json::Value)| {
            let mut j: serde_json::Value = serde_json::from_str(&text).unwrap();
            f(&mut j);
            ScreenTable::from_envelope_json(&j.to_string(), "e.json", &model, &china, true, 0.5).unwrap_err()
        };
        let j: serde_json::Value = serde_json::from_str(&text).unwrap();
        let c = j["points"].as_array().unwrap().iter().position(|p| p["status"] == "converged").unwrap();
        let e = tamper(&|j| {
            let p = &mut j["points"][c];
            p["allowable_amplitude_mm"] = 1e6.into();
            p["bracket_lo_mm"] = 1e6.into();
        });
        assert_eq!(e.field, "--screen e.json");
        assert!(e.message.contains(&format!("points[{c}]: point {c} ")) && e.message.contains("inconsistent"), "{e}");
        // points[0] passes at the maximum: its bound screens as the design value.
        let e = tamper(&|j| j["points"][0]["allowable_at_least_mm"] = 1e6.into());
        assert!(
            e.message.contains("points[0]: point 0: allowable_amplitude_mm null, allowable_at_least_mm 1000000"),
            "{e}"
        );
        let e = tamper(&|j| j["points"] = serde_json::json!([]));
        assert!(e.message.contains("0 points, its grid has 256"), "{e}");
        let e = tamper(&|j| j["points"][0]["position"] = 99.into());
        assert!(e.message.contains("points[0]: point 0") && e.message.contains("not a point of this grid"), "{e}");
    }

    #[test]
    fn the_committed_design_table_reads() {
        let t = ScreenTable::from_design_table_csv(DEFAULT_DESIGN_TABLE, "built in", 0.5).unwrap();
        assert_eq!(t.speeds.len(), 4);
        assert!(t.speeds.iter().all(|s| s.design_mm.len() == 8 && s.design_mm.iter().all(|d| d.1 >= 0.0)));
    }
}
