//! Check a measured settlement profile against design standards: validation of the profile,
//! its placement on the model track (every alignment with the slab and base joints over one
//! base section, or a given offset), simulation at each speed, and the verdict per speed and
//! criterion with its margin.
//!
//! Pure computation and the profile's CSV reader ([`read_profile_csv`]); the binary reads the
//! file and writes the results.

use serde::{Deserialize, Serialize};

mod read;
pub use read::{read_profile_csv, MAX_PROFILE_ROWS};

pub mod line;

use crate::criteria::{evaluate_chords, CriterionResult, Standard};
use crate::error::{ParamError, SimError};
use crate::model::Settlement;
use crate::solver::run::extend_model_to_fit;
use crate::solver::{Model, Scenario};
pub use line::{Exceedance, LineSettings, ScreenTable, Window};

/// A validation failure of a profile, with the line of the input file it concerns.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileError {
    /// 1-based line in the input file (0 when it concerns the file as a whole).
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl std::fmt::Display for ProfileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            0 => write!(f, "{}", self.message),
            l => write!(f, "line {l}: {}", self.message),
        }
    }
}

impl std::error::Error for ProfileError {}

/// Limits of profile validation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfileRules {
    /// Largest allowed spacing between points (m). Default 1.
    pub max_spacing_m: f64,
    /// Largest allowed |settlement| (m). Default 0.5.
    pub max_abs_settlement_m: f64,
    /// Shortest allowed profile (m): at least the longest chord of the standards. Default 20.
    pub min_length_m: f64,
}

impl Default for ProfileRules {
    fn default() -> Self {
        Self { max_spacing_m: 1.0, max_abs_settlement_m: 0.5, min_length_m: 20.0 }
    }
}

/// A validated settlement profile (SI units, chainage strictly increasing).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    /// Chainage of the points (m).
    pub chainage_m: Vec<f64>,
    /// Settlement at the points (m), positive downward. In JSON `settlement_mm`, in mm like
    /// the input profile.
    #[serde(rename = "settlement_mm", with = "as_mm")]
    pub settlement_m: Vec<f64>,
}

/// A list of lengths kept in m and written (and read) in mm.
mod as_mm {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|x| crate::output::mm(*x)))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<f64>::deserialize(d)?.into_iter().map(|x| x / 1e3).collect())
    }
}

/// A geometric (chord) criterion of one standard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeometricVerdict {
    /// Standard name.
    pub standard: String,
    /// The criterion on the profile.
    pub result: CriterionResult,
}

/// One placement of the profile on the model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AlignmentStart {
    /// Position 1..8 across the settlement base section (0 for a user `--offset`).
    pub position: u32,
    /// Profile start on the model (m).
    pub profile_start_m: f64,
}

impl Profile {
    /// Validate points given as (input line, chainage m, settlement m).
    pub fn new(points: &[(usize, f64, f64)], rules: &ProfileRules) -> Result<Self, ProfileError> {
        if points.len() < 2 {
            return Err(ProfileError {
                line: 0,
                message: format!("a profile needs at least 2 points, found {}", points.len()),
            });
        }
        for (i, &(line, x, z)) in points.iter().enumerate() {
            if !x.is_finite() {
                return Err(ProfileError { line, message: format!("chainage {x} is not a finite number") });
            }
            if !z.is_finite() {
                return Err(ProfileError { line, message: format!("settlement {z} is not a finite number") });
            }
            if z.abs() > rules.max_abs_settlement_m {
                return Err(ProfileError {
                    line,
                    message: format!(
                        "settlement {:.1} mm is beyond ±{:.0} mm: not a plausible subgrade settlement (check the units: mm expected)",
                        z * 1e3,
                        rules.max_abs_settlement_m * 1e3
                    ),
                });
            }
            if i > 0 {
                let (pl, px, _) = points[i - 1];
                if x == px {
                    return Err(ProfileError {
                        line,
                        message: format!("duplicate chainage {x} m (also on line {pl})"),
                    });
                }
                if x < px {
                    return Err(ProfileError {
                        line,
                        message: format!("chainage {x} m is not increasing (line {pl} has {px} m)"),
                    });
                }
                if x - px > rules.max_spacing_m {
                    return Err(ProfileError {
                        line,
                        message: format!(
                            "spacing {:.3} m from line {pl} is coarser than the allowed {} m (--max-spacing)",
                            x - px,
                            rules.max_spacing_m
                        ),
                    });
                }
            }
        }
        let length = points[points.len() - 1].1 - points[0].1;
        if length < rules.min_length_m {
            return Err(ProfileError {
                line: 0,
                message: format!(
                    "the profile covers {length:.3} m, shorter than the {} m needed (the longest chord of the standards, and at least 20 m)",
                    rules.min_length_m
                ),
            });
        }
        Ok(Self {
            chainage_m: points.iter().map(|p| p.1).collect(),
            settlement_m: points.iter().map(|p| p.2).collect(),
        })
    }

    /// First and last chainage (m): the measured range.
    pub fn range_m(&self) -> (f64, f64) {
        (self.chainage_m[0], self.chainage_m[self.chainage_m.len() - 1])
    }

    /// Length covered (m).
    pub fn length_m(&self) -> f64 {
        let (c0, c1) = self.range_m();
        c1 - c0
    }

    /// The profile placed with its first point at model position `start_m`.
    pub fn placed(&self, start_m: f64) -> Settlement {
        let c0 = self.chainage_m[0];
        Settlement::Sampled {
            x_m: self.chainage_m.iter().map(|c| start_m + c - c0).collect(),
            z_m: self.settlement_m.clone(),
        }
    }
}

/// Where the profile goes on the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Alignment {
    /// The profile start at each of the envelope's 8 positions across the settlement base
    /// section (worst case governs).
    AllPositions,
    /// The profile start at this distance (m) after the start of the settlement base section.
    Offset(f64),
}

/// One criterion at one speed: the worst over the alignments.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpeedVerdict {
    /// Speed (km/h).
    pub speed_km_h: f64,
    /// Standard name.
    pub standard: String,
    /// Result of the governing alignment (smallest margin).
    pub result: CriterionResult,
    /// The governing alignment: profile start (m on the model) and position 1..8 if any.
    pub profile_start_m: f64,
    /// Position 1..8 of the governing alignment (0 for a user offset).
    pub position: u32,
    /// With several rail irregularity samples: the median over the samples of the value at
    /// the worst alignment (the `result` is the worst sample).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub median_value: Option<f64>,
    /// The window of the governing run (`None` when every window was screened).
    #[serde(default)]
    pub window: Option<usize>,
    /// Chainage of the largest per-step value in the governing run (m).
    #[serde(default)]
    pub chainage_m: Option<f64>,
    /// Every window was screened at this speed (nothing simulated; passes by the screen's bound).
    #[serde(default)]
    pub screened: bool,
    /// With several rail irregularity samples (`--seeds K`): how many pass, and the median and
    /// worst margins over the samples (each sample at its own worst window and alignment).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<SampleStats>,
}

/// A criterion over K rail irregularity samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SampleStats {
    /// Samples K.
    pub count: usize,
    /// Fraction of the samples that pass (0–1).
    pub pass_fraction: f64,
    /// Median of the samples' margins (limit − value)/limit: the order statistic, the mean of
    /// the two middle ones for an even K.
    pub median_margin: f64,
    /// Worst (smallest) margin over the samples.
    pub worst_margin: f64,
}

impl SampleStats {
    /// The statistics of each sample's worst verdict; `None` for fewer than two samples.
    fn of(per_sample: &[Option<SpeedVerdict>]) -> Option<Self> {
        let v: Vec<&SpeedVerdict> = per_sample.iter().flatten().collect();
        if v.len() < 2 {
            return None;
        }
        let mut m: Vec<f64> = v.iter().map(|s| s.result.margin.unwrap_or(f64::NEG_INFINITY)).collect();
        m.sort_by(f64::total_cmp);
        Some(Self {
            count: v.len(),
            pass_fraction: v.iter().filter(|s| s.result.pass).count() as f64 / v.len() as f64,
            median_margin: median_of_sorted(&m),
            worst_margin: m[0],
        })
    }
}

/// The whole check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckResult {
    /// The profile checked.
    pub profile: Profile,
    /// Dynamic criteria, per speed and criterion.
    pub dynamic: Vec<SpeedVerdict>,
    /// Geometric criteria (speed-independent).
    pub geometric: Vec<GeometricVerdict>,
    /// Speeds checked (km/h).
    pub speeds_km_h: Vec<f64>,
    /// Highest speed up to which every criterion passes, the first exceedance in speed: the
    /// largest checked speed such that every checked speed up to it passes (`None`: the lowest
    /// fails). The response is not monotone in the speed either; a faster speed that passes
    /// again above a failing one does not count.
    pub highest_passing_speed_km_h: Option<f64>,
    /// The same for the dynamic criteria only, whatever the geometric ones say.
    pub highest_dynamic_passing_speed_km_h: Option<f64>,
    /// All criteria pass at every speed.
    pub all_pass: bool,
    /// Profile starts tried, with their position numbers.
    pub alignments: Vec<AlignmentStart>,
    /// Base sections of the model used (extended when the profile is long).
    pub base_sections: usize,
    /// Solver runs.
    pub runs: usize,
    /// Window length (m).
    #[serde(default)]
    pub window_m: f64,
    /// Chainage of a base-section joint, if given (m).
    #[serde(default)]
    pub joint_chainage_m: Option<f64>,
    /// Window × speed combinations simulated.
    #[serde(default)]
    pub windows_simulated: usize,
    /// Window × speed combinations screened (not simulated).
    #[serde(default)]
    pub windows_screened: usize,
    /// The screen's design values and factor, if screening was on.
    #[serde(default)]
    pub screening: Option<line::ScreenTable>,
    /// The windows along the line, with what was done at each speed.
    #[serde(default)]
    pub windows: Vec<line::Window>,
    /// The zones where a criterion fails, merged across windows, alignments and samples.
    #[serde(default)]
    pub exceedances: Vec<line::Exceedance>,
}

/// The median of ascending values: the middle one, or the mean of the two middle ones for an
/// even count (with two samples, their mean, not the larger of them).
pub fn median_of_sorted(v: &[f64]) -> f64 {
    let n = v.len();
    assert!(n > 0, "the median of nothing");
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Smallest model (by whole base sections added at its end) on which every alignment of the
/// profile fits with the run-out behind it.
pub fn model_for_profile(
    model: &Model,
    profile: &Profile,
    alignment: &Alignment,
) -> Result<(Model, Vec<(u32, f64)>), ParamError> {
    let base0 = model.layout.base_start_m[model.layout.settlement_section];
    let starts: Vec<(u32, f64)> = match alignment {
        Alignment::AllPositions => {
            (1..=8).map(|p| model.layout.trough_start_for_position(p).map(|x| (p, x))).collect::<Result<_, _>>()?
        }
        Alignment::Offset(o) => vec![(0, base0 + o)],
    };
    let scenarios: Vec<Scenario> = starts.iter().map(|&(_, x)| Scenario::new(1.0, profile.placed(x))).collect();
    // The culprit of a placement that does not fit: the user's offset, or the profile's length.
    let (m, _) = extend_model_to_fit(model, &scenarios).map_err(|e| match (alignment, e.field.as_str()) {
        (Alignment::Offset(o), "settlement") => ParamError::new("--offset", format!("{o} m: {}", e.message)),
        (Alignment::AllPositions, "settlement") => ParamError::new("profile", e.message),
        _ => e,
    })?;
    Ok((m, starts))
}

/// Check a profile at several speeds against several standards, window by window along the
/// line ([`line`]): per speed and criterion the worst over the windows, alignments and rail
/// samples, and the zones of the line where a criterion fails. `progress(done, total)` is
/// called (from worker threads) after each run.
#[allow(clippy::too_many_arguments)]
pub fn run_check(
    model: &Model,
    standards: &[Standard],
    profile: &Profile,
    speeds_km_h: &[f64],
    alignment: &Alignment,
    settings: &LineSettings,
    rail_profiles: &[std::sync::Arc<crate::model::RailProfile>],
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<CheckResult, SimError> {
    let plan = line::plan(model, profile, alignment, settings)?;
    run_check_planned(plan, standards, profile, speeds_km_h, settings, rail_profiles, progress)
}

/// [`run_check`] on a plan already made by [`line::plan`] (with the same profile and settings),
/// whose model the rail irregularity samples were made for: the model is set up once.
pub fn run_check_planned(
    mut plan: line::LinePlan,
    standards: &[Standard],
    profile: &Profile,
    speeds_km_h: &[f64],
    settings: &LineSettings,
    rail_profiles: &[std::sync::Arc<crate::model::RailProfile>],
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<CheckResult, SimError> {
    if speeds_km_h.is_empty() || speeds_km_h.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(ParamError::new("--speeds", format!("need finite speeds > 0 km/h, got {speeds_km_h:?}")).into());
    }
    for (i, &v) in speeds_km_h.iter().enumerate() {
        crate::solver::config::check_speed_km_h("--speeds", v)?;
        if speeds_km_h[..i].contains(&v) {
            return Err(ParamError::new("--speeds", format!("values must be distinct, {v} is given twice")).into());
        }
    }
    for (i, st) in standards.iter().enumerate() {
        if standards[..i].iter().any(|o| o.name == st.name) {
            return Err(ParamError::new(
                "--standard",
                format!("two standard packs are named `{}`: their verdicts could not be told apart", st.name),
            )
            .into());
        }
    }
    let model = plan.model.clone();
    for st in standards {
        model.check_processing(st, None)?;
    }
    let dynamic_needed = standards.iter().any(|s| !s.criteria.is_empty());
    // The measured range (zones beyond it are marked).
    let (c0, c1) = profile.range_m();
    model.stability(true);
    let samples: Vec<Option<&std::sync::Arc<crate::model::RailProfile>>> =
        if rail_profiles.is_empty() { vec![None] } else { rail_profiles.iter().map(Some).collect() };
    // Screening: per window and speed. A profile that fits one window is always simulated
    // (as a short profile always was): screening is for lines.
    let single = plan.single;
    for w in plan.windows.iter_mut() {
        w.speeds = speeds_km_h
            .iter()
            .map(|&v| {
                let ratio = settings
                    .screen
                    .as_ref()
                    .filter(|_| dynamic_needed && !single)
                    .and_then(|t| line::screen_ratio(t, profile, w, v));
                line::WindowSpeed {
                    speed_km_h: v,
                    simulated: dynamic_needed && ratio.is_none_or(|r| r >= 1.0),
                    screen_ratio: ratio,
                }
            })
            .collect();
    }
    let mut keys = Vec::new();
    for &v in speeds_km_h {
        for (wi, w) in plan.windows.iter().enumerate() {
            if !w.speeds.iter().any(|s| s.speed_km_h == v && s.simulated) {
                continue;
            }
            for &(position, x0_m) in &plan.placements[wi] {
                for sample in 0..samples.len() {
                    keys.push(line::RunKey { window: wi, position, x0_m, speed_km_h: v, sample });
                }
            }
        }
    }
    let total = keys.len() as u64;
    let done = std::sync::atomic::AtomicU64::new(0);
    let tick = || progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, total);
    let results = line::run_all(&plan, standards, profile, &keys, &samples, &tick)?;
    let p0 = model.static_wheel_load_n();
    let mut dynamic = Vec::new();
    let mut exceedances = Vec::new();
    for &v in speeds_km_h {
        for (si, st) in standards.iter().enumerate() {
            for (ci, c) in st.criteria.iter().enumerate() {
                // Worst run per sample (over windows and alignments), then the worst sample
                // (and the median).
                let mut per_sample: Vec<Option<SpeedVerdict>> = vec![None; samples.len()];
                let mut zones = Vec::new();
                for (k, (owned, _)) in keys.iter().zip(&results) {
                    if k.speed_km_h != v {
                        continue;
                    }
                    let o = &owned[si][ci];
                    zones.extend(o.zones.iter().copied());
                    let res = CriterionResult::judge(c, o.value, o.raw, v, p0);
                    let m = res.margin.unwrap_or(f64::NEG_INFINITY);
                    let w = &mut per_sample[k.sample];
                    if w.as_ref().is_none_or(|w| m < w.result.margin.unwrap_or(f64::NEG_INFINITY)) {
                        *w = Some(SpeedVerdict {
                            speed_km_h: v,
                            standard: st.name.clone(),
                            result: res,
                            profile_start_m: k.x0_m,
                            position: k.position,
                            median_value: None,
                            window: Some(k.window),
                            chainage_m: o.at_m,
                            screened: false,
                            samples: None,
                        });
                    }
                }
                let mut vals: Vec<f64> = per_sample.iter().flatten().filter_map(|w| w.result.value).collect();
                vals.sort_by(f64::total_cmp);
                let median = (vals.len() > 1).then(|| median_of_sorted(&vals));
                let stats = SampleStats::of(&per_sample);
                let worst = per_sample.into_iter().flatten().min_by(|a, b| {
                    a.result
                        .margin
                        .unwrap_or(f64::NEG_INFINITY)
                        .total_cmp(&b.result.margin.unwrap_or(f64::NEG_INFINITY))
                });
                match worst {
                    Some(w) => {
                        if !w.result.pass {
                            let (_, f) = c.unit.si();
                            let lim = c.limit_si(v, p0);
                            exceedances.extend(line::merge_zones(zones, ZONE_MERGE_GAP_M).into_iter().map(
                                |(a, b, val)| line::Exceedance {
                                    chainage_from_m: a,
                                    chainage_to_m: b,
                                    speed_km_h: v,
                                    standard: st.name.clone(),
                                    criterion: c.id.clone(),
                                    value: val / f,
                                    limit: lim / f,
                                    unit: c.unit.symbol().to_string(),
                                    margin: (lim - val) / lim,
                                    beyond_profile: a < c0 || b > c1,
                                },
                            ));
                        }
                        dynamic.push(SpeedVerdict { median_value: median, samples: stats, ..w });
                    }
                    // Every window screened at this speed: nothing can exceed a limit.
                    None => dynamic.push(SpeedVerdict {
                        speed_km_h: v,
                        standard: st.name.clone(),
                        result: CriterionResult { pass: true, ..CriterionResult::judge(c, None, None, v, p0) },
                        profile_start_m: plan.placements[0][0].1,
                        position: plan.placements[0][0].0,
                        median_value: None,
                        window: None,
                        chainage_m: None,
                        screened: true,
                        samples: None,
                    }),
                }
            }
        }
    }
    // The chord offset does not depend on where the profile lies.
    let placed = profile.placed(plan.placements[0][0].1);
    let geometric: Vec<GeometricVerdict> = standards
        .iter()
        .flat_map(|st| {
            evaluate_chords(st, &placed)
                .into_iter()
                .map(move |result| GeometricVerdict { standard: st.name.clone(), result })
        })
        .collect();
    let geo_ok = geometric.iter().all(|g| g.result.pass);
    let dyn_ok = |v: f64| dynamic.iter().filter(|d| d.speed_km_h == v).all(|d| d.result.pass);
    let speed_ok = |v: f64| geo_ok && dyn_ok(v);
    let highest = highest_safe_speed(speeds_km_h, &speed_ok);
    let highest_dynamic = if dynamic_needed { highest_safe_speed(speeds_km_h, &dyn_ok) } else { None };
    let all_pass = speeds_km_h.iter().all(|&v| speed_ok(v));
    let simulated = plan.windows.iter().flat_map(|w| &w.speeds).filter(|s| s.simulated).count();
    // Screened: not simulated because of the screen (with no dynamic criterion nothing is).
    let screened =
        plan.windows.iter().flat_map(|w| &w.speeds).filter(|s| !s.simulated && s.screen_ratio.is_some()).count();
    Ok(CheckResult {
        profile: profile.clone(),
        dynamic,
        geometric,
        speeds_km_h: speeds_km_h.to_vec(),
        highest_passing_speed_km_h: highest,
        highest_dynamic_passing_speed_km_h: highest_dynamic,
        all_pass,
        alignments: plan.placements[0]
            .iter()
            .map(|&(position, profile_start_m)| AlignmentStart { position, profile_start_m })
            .collect(),
        base_sections: model.layout.n_bases,
        runs: keys.len(),
        window_m: settings.window_m,
        joint_chainage_m: settings.joint_chainage_m,
        windows_simulated: simulated,
        windows_screened: screened,
        screening: if single { None } else { settings.screen.clone() },
        windows: plan.windows,
        exceedances,
    })
}

/// Zones closer than this (m) are merged into one.
pub const ZONE_MERGE_GAP_M: f64 = 1.0;

/// The largest of `speeds` such that `ok` holds for every one of `speeds` up to it (the first
/// exceedance in speed); `None` when the lowest speed fails.
pub fn highest_safe_speed(speeds: &[f64], ok: &dyn Fn(f64) -> bool) -> Option<f64> {
    let mut sorted = speeds.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.into_iter().take_while(|&v| ok(v)).last()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts(v: &[(f64, f64)]) -> Vec<(usize, f64, f64)> {
        v.iter().enumerate().map(|(i, &(x, z))| (i + 2, x, z)).collect()
    }

    /// The median of K samples is an order statistic, not the worst one: with two samples it is
    /// their mean (it was the larger, i.e. the worst of an upper-limit criterion).
    #[test]
    fn median_of_samples() {
        assert_eq!(median_of_sorted(&[0.4, 0.6]), 0.5);
        assert_eq!(median_of_sorted(&[0.1, 0.4, 0.6]), 0.4);
        assert!((median_of_sorted(&[0.1, 0.2, 0.4, 0.6]) - 0.3).abs() < 1e-15);
        assert_eq!(median_of_sorted(&[7.0]), 7.0);
    }

    /// A failing speed between passing ones caps the highest passing speed below it, whatever
    /// the order the speeds were given in.
    #[test]
    fn highest_passing_speed_is_the_first_exceedance_in_speed() {
        let ok = |v: f64| v != 300.0;
        assert_eq!(highest_safe_speed(&[350.0, 200.0, 300.0, 250.0], &ok), Some(250.0));
        assert_eq!(highest_safe_speed(&[200.0, 250.0], &ok), Some(250.0));
        assert_eq!(highest_safe_speed(&[300.0, 350.0], &ok), None);
        assert_eq!(highest_safe_speed(&[], &ok), None);
    }

    #[test]
    fn validation_rules_name_the_line() {
        let r = ProfileRules { min_length_m: 2.0, ..ProfileRules::default() };
        let e = Profile::new(&pts(&[(0.0, 0.0), (0.5, 0.0), (0.5, 0.0)]), &r).unwrap_err();
        assert_eq!(e.line, 4);
        assert!(e.message.contains("duplicate"));
        let e = Profile::new(&pts(&[(0.0, 0.0), (0.5, 0.0), (0.4, 0.0)]), &r).unwrap_err();
        assert!(e.message.contains("not increasing") && e.line == 4);
        let e = Profile::new(&pts(&[(0.0, 0.0), (1.5, 0.0), (3.0, 0.0)]), &r).unwrap_err();
        assert!(e.message.contains("coarser") && e.line == 3);
        let e = Profile::new(&pts(&[(0.0, 0.0), (1.0, 0.7), (3.0, 0.0)]), &r).unwrap_err();
        assert!(e.message.contains("plausible") && e.line == 3);
        let e = Profile::new(&pts(&[(0.0, 0.0), (1.0, f64::NAN)]), &r).unwrap_err();
        assert!(e.message.contains("finite"));
        let e = Profile::new(&pts(&[(0.0, 0.0), (1.0, 0.0)]), &r).unwrap_err();
        assert!(e.message.contains("shorter") && e.line == 0);
    }
}
