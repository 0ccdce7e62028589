//! Design standards as data: a pack is a TOML file with a name, edition, source and a list of
//! criteria (metric, limit with unit, where it is measured, filtering). Packs shipped in
//! `standards/` are built into the binary; users can pass their own file.
//!
//! Evaluation turns a run's maxima into a verdict per criterion, with the limit converted to
//! SI once, here.

use std::ops::ControlFlow;

use serde::{Deserialize, Serialize};

use crate::error::ParamError;
use crate::model::Settlement;
use crate::solver::{Maxima, Observer, RunResult, StepView};

/// The packs shipped with the program: (file name, TOML text).
pub const BUILTIN: &[(&str, &str)] = &[
    ("china-hsr", include_str!("../../standards/china-hsr.toml")),
    ("en14363", include_str!("../../standards/en14363.toml")),
    ("japan-slab", include_str!("../../standards/japan-slab.toml")),
    ("suining-chongqing", include_str!("../../standards/suining-chongqing.toml")),
];

/// What a criterion measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// max |car body vertical acceleration| above either bogie centre.
    CarBodyAccelBogie,
    /// max |car body vertical acceleration| at the car body centre.
    CarBodyAccelCentre,
    /// Wheel load reduction rate PD = (P0 − Pmin)/P0 over all wheels.
    WheelLoadReduction,
    /// Largest wheel–rail force.
    WheelForceMax,
    /// Largest fastener compression during the passage.
    FastenerCompression,
    /// Largest fastener tension during the passage.
    FastenerTension,
    /// Largest CA mortar pressure during the passage.
    CaPressure,
    /// Largest base–subgrade gap during the passage.
    BaseGap,
    /// Largest fastener compression of the track at rest, without the train.
    FastenerCompressionStatic,
    /// Largest fastener tension of the track at rest, without the train.
    FastenerTensionStatic,
    /// Largest CA mortar pressure of the track at rest.
    CaPressureStatic,
    /// Largest base–subgrade gap of the track at rest.
    BaseGapStatic,
}

/// Every metric, for listings.
pub const METRICS: &[Metric] = &[
    Metric::CarBodyAccelBogie,
    Metric::CarBodyAccelCentre,
    Metric::WheelLoadReduction,
    Metric::WheelForceMax,
    Metric::FastenerCompression,
    Metric::FastenerTension,
    Metric::CaPressure,
    Metric::BaseGap,
    Metric::FastenerCompressionStatic,
    Metric::FastenerTensionStatic,
    Metric::CaPressureStatic,
    Metric::BaseGapStatic,
];

/// Kind of physical quantity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// m/s².
    Acceleration,
    /// Dimensionless.
    Ratio,
    /// N.
    Force,
    /// Pa.
    Pressure,
    /// m.
    Length,
}

/// Units a limit may be given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Unit {
    /// metres per second squared
    #[serde(rename = "m/s2")]
    MetrePerSecond2,
    /// standard gravity, 9.80665 m/s²
    #[serde(rename = "g")]
    G,
    /// dimensionless
    #[serde(rename = "-")]
    One,
    /// newton
    #[serde(rename = "N")]
    Newton,
    /// kilonewton
    #[serde(rename = "kN")]
    KiloNewton,
    /// pascal
    #[serde(rename = "Pa")]
    Pascal,
    /// kilopascal
    #[serde(rename = "kPa")]
    KiloPascal,
    /// megapascal
    #[serde(rename = "MPa")]
    MegaPascal,
    /// metre
    #[serde(rename = "m")]
    Metre,
    /// millimetre
    #[serde(rename = "mm")]
    Millimetre,
}

impl Unit {
    /// Quantity kind and factor to SI.
    pub fn si(self) -> (Quantity, f64) {
        match self {
            Unit::MetrePerSecond2 => (Quantity::Acceleration, 1.0),
            Unit::G => (Quantity::Acceleration, 9.80665),
            Unit::One => (Quantity::Ratio, 1.0),
            Unit::Newton => (Quantity::Force, 1.0),
            Unit::KiloNewton => (Quantity::Force, 1e3),
            Unit::Pascal => (Quantity::Pressure, 1.0),
            Unit::KiloPascal => (Quantity::Pressure, 1e3),
            Unit::MegaPascal => (Quantity::Pressure, 1e6),
            Unit::Metre => (Quantity::Length, 1.0),
            Unit::Millimetre => (Quantity::Length, 1e-3),
        }
    }

    /// The spelling used in files.
    pub fn symbol(self) -> &'static str {
        match self {
            Unit::MetrePerSecond2 => "m/s2",
            Unit::G => "g",
            Unit::One => "-",
            Unit::Newton => "N",
            Unit::KiloNewton => "kN",
            Unit::Pascal => "Pa",
            Unit::KiloPascal => "kPa",
            Unit::MegaPascal => "MPa",
            Unit::Metre => "m",
            Unit::Millimetre => "mm",
        }
    }
}

const UNITS: &[Unit] = &[
    Unit::MetrePerSecond2,
    Unit::G,
    Unit::One,
    Unit::Newton,
    Unit::KiloNewton,
    Unit::Pascal,
    Unit::KiloPascal,
    Unit::MegaPascal,
    Unit::Metre,
    Unit::Millimetre,
];

impl Metric {
    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Metric::CarBodyAccelBogie => "car_body_accel_bogie",
            Metric::CarBodyAccelCentre => "car_body_accel_centre",
            Metric::WheelLoadReduction => "wheel_load_reduction",
            Metric::WheelForceMax => "wheel_force_max",
            Metric::FastenerCompression => "fastener_compression",
            Metric::FastenerTension => "fastener_tension",
            Metric::CaPressure => "ca_pressure",
            Metric::BaseGap => "base_gap",
            Metric::FastenerCompressionStatic => "fastener_compression_static",
            Metric::FastenerTensionStatic => "fastener_tension_static",
            Metric::CaPressureStatic => "ca_pressure_static",
            Metric::BaseGapStatic => "base_gap_static",
        }
    }

    /// Quantity kind.
    pub fn quantity(self) -> Quantity {
        use Metric::*;
        match self {
            CarBodyAccelBogie | CarBodyAccelCentre => Quantity::Acceleration,
            WheelLoadReduction => Quantity::Ratio,
            WheelForceMax
            | FastenerCompression
            | FastenerTension
            | FastenerCompressionStatic
            | FastenerTensionStatic => Quantity::Force,
            CaPressure | CaPressureStatic => Quantity::Pressure,
            BaseGap | BaseGapStatic => Quantity::Length,
        }
    }

    /// Units valid for this metric.
    pub fn valid_units(self) -> Vec<&'static str> {
        UNITS.iter().filter(|u| u.si().0 == self.quantity()).map(|u| u.symbol()).collect()
    }

    /// Whether the metric is known during the passage (then a run can stop as soon as it is
    /// exceeded).
    pub fn is_dynamic(self) -> bool {
        !matches!(
            self,
            Metric::FastenerCompressionStatic
                | Metric::FastenerTensionStatic
                | Metric::CaPressureStatic
                | Metric::BaseGapStatic
        )
    }

    /// Value of this metric (SI) from running maxima; `None` for static metrics.
    pub fn from_maxima(self, m: &Maxima, p0_n: f64) -> Option<f64> {
        use Metric::*;
        Some(match self {
            CarBodyAccelBogie => m.car_accel_bogie_m_s2,
            CarBodyAccelCentre => m.car_accel_centre_m_s2,
            WheelLoadReduction => m.wheel_load_reduction(p0_n),
            WheelForceMax => m.wheel_force_max_n,
            FastenerCompression => m.fastener_compression_max_n,
            FastenerTension => m.fastener_tension_max_n,
            CaPressure => m.ca_pressure_max_pa,
            BaseGap => m.base_gap_max_m,
            _ => return None,
        })
    }

    /// Value of this metric (SI) for a finished run; `None` if the run has no such value
    /// (track metrics on rigid track).
    pub fn value(self, r: &RunResult) -> Option<f64> {
        use Metric::*;
        let st = r.static_track.as_ref().map(|s| s.maxima);
        match self {
            FastenerCompressionStatic => st.map(|s| s.fastener_compression_max_n),
            FastenerTensionStatic => st.map(|s| s.fastener_tension_max_n),
            CaPressureStatic => st.map(|s| s.ca_pressure_max_pa),
            BaseGapStatic => st.map(|s| s.base_gap_max_m),
            FastenerCompression | FastenerTension | CaPressure | BaseGap if r.static_track.is_none() => None,
            _ => self.from_maxima(&r.maxima, r.static_wheel_load_n),
        }
    }
}

/// A speed band's cap on a limit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedCap {
    /// Upper end of the band (km/h, inclusive); absent = no upper end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub up_to_km_h: Option<f64>,
    /// Cap on the limit in this band, in the criterion's unit.
    pub limit: f64,
}

/// Filtering applied to the signal before its maximum is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Filter {
    /// The raw peak value.
    #[default]
    None,
}

/// One criterion of a pack.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Criterion {
    /// Short identifier (used to name the governing criterion).
    pub id: String,
    /// What it is about.
    #[serde(default)]
    pub description: String,
    /// The metric.
    pub metric: Metric,
    /// The limit, in `unit` (before the speed caps and the optional Q0 term).
    pub limit: f64,
    /// Unit of `limit` and of the caps.
    pub unit: Unit,
    /// Add the static wheel load Q0 to `limit` (EN 14363's 90 kN + Q0).
    #[serde(default)]
    pub plus_static_wheel_load: bool,
    /// Speed-band caps: the effective limit is the smaller of the limit and the cap of the
    /// band containing the speed. Bands in increasing order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub speed_caps: Vec<SpeedCap>,
    /// Where it is measured.
    #[serde(default)]
    pub measured_at: String,
    /// Signal filtering.
    #[serde(default)]
    pub filter: Filter,
    /// Further metrics reported alongside (not judged).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub also_report: Vec<Metric>,
    /// confirmed / unconfirmed (as the sources are tagged).
    #[serde(default)]
    pub status: String,
    /// Where the limit comes from.
    #[serde(default)]
    pub source: String,
}

impl Criterion {
    /// One-line statement of the criterion for tables and reports: metric, limit (with Q0 and
    /// speed caps), where it is measured, status and source.
    pub fn describe(&self) -> String {
        let u = self.unit.symbol();
        let caps = if self.speed_caps.is_empty() {
            String::new()
        } else {
            let bands: Vec<String> = self
                .speed_caps
                .iter()
                .map(|k| match k.up_to_km_h {
                    Some(v) => format!("{} {u} up to {v} km/h", k.limit),
                    None => format!("{} {u} above", k.limit),
                })
                .collect();
            format!(", capped at {}", bands.join(", "))
        };
        let q0 = if self.plus_static_wheel_load { " + Q0" } else { "" };
        format!(
            "{}: {} ≤ {} {u}{q0}{caps}; measured at {}; {} — {}",
            self.id,
            self.metric.name(),
            self.limit,
            self.measured_at,
            self.status,
            self.source
        )
    }

    /// Effective limit in SI at a speed (km/h), given the static wheel load Q0 (N).
    pub fn limit_si(&self, speed_km_h: f64, q0_n: f64) -> f64 {
        let (_, f) = self.unit.si();
        let mut lim = self.limit * f;
        if self.plus_static_wheel_load {
            lim += q0_n;
        }
        if let Some(cap) = self.speed_caps.iter().find(|c| c.up_to_km_h.is_none_or(|v| speed_km_h <= v)) {
            lim = lim.min(cap.limit * f);
        }
        lim
    }
}

/// A geometric criterion on the settlement profile itself: the largest mid-chord offset
/// z(m) − (z(m − c/2) + z(m + c/2))/2 over every chord of length c (sag positive).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChordCriterion {
    /// Short identifier.
    pub id: String,
    /// What it is about.
    #[serde(default)]
    pub description: String,
    /// Chord length c (m).
    pub chord_m: f64,
    /// Largest allowed mid-chord offset, in `unit`.
    pub limit: f64,
    /// Unit of `limit` (a length).
    pub unit: Unit,
    /// confirmed / unconfirmed.
    #[serde(default)]
    pub status: String,
    /// Where the limit comes from.
    #[serde(default)]
    pub source: String,
}

/// Largest mid-chord offset (m) of a settlement over chords of length `chord_m`, and the
/// chord midpoint where it occurs. For a sampled (piecewise-linear) profile the offset is
/// piecewise linear in the midpoint, so it is evaluated exactly at every breakpoint; a
/// cosine trough is sampled at λ/4000.
pub fn chord_offset_max(s: &Settlement, chord_m: f64) -> (f64, f64) {
    let h = 0.5 * chord_m;
    let g = |m: f64| s.depth_m(m) - 0.5 * (s.depth_m(m - h) + s.depth_m(m + h));
    let mut best = (f64::NEG_INFINITY, 0.0);
    let mut consider = |m: f64| {
        let v = g(m);
        if v > best.0 {
            best = (v, m);
        }
    };
    match s {
        Settlement::Sampled { x_m, .. } => {
            for &x in x_m {
                consider(x);
                consider(x - h);
                consider(x + h);
            }
        }
        Settlement::Cosine(c) => {
            let n = 4000;
            let (lo, hi) = (c.start_m - h, c.start_m + c.wavelength_m + h);
            let steps = (((hi - lo) / (c.wavelength_m / n as f64)).ceil() as usize).max(1);
            for i in 0..=steps {
                consider(lo + (hi - lo) * i as f64 / steps as f64);
            }
        }
        Settlement::None | Settlement::Uniform { .. } => consider(0.0),
    }
    (best.0.max(0.0), best.1)
}

/// A standard pack.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Standard {
    /// Short name (default report folder).
    pub name: String,
    /// Full title.
    #[serde(default)]
    pub title: String,
    /// Edition.
    #[serde(default)]
    pub edition: String,
    /// Source citation.
    #[serde(default)]
    pub source: String,
    /// The dynamic criteria; all must hold.
    #[serde(default)]
    pub criteria: Vec<Criterion>,
    /// Geometric chord criteria on the settlement profile; all must hold.
    #[serde(default)]
    pub chords: Vec<ChordCriterion>,
}

impl Standard {
    /// Parse and validate a pack. `origin` names the file in messages.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ParamError> {
        let s: Standard = toml::from_str(text).map_err(|e| {
            let mut msg = e.to_string();
            if msg.contains("unknown variant") && msg.contains("metric") || msg.contains("car_body_accel") {
                msg.push_str(&format!(
                    "\nvalid metrics: {}",
                    METRICS.iter().map(|m| m.name()).collect::<Vec<_>>().join(", ")
                ));
            }
            ParamError::new(format!("standard {origin}"), msg)
        })?;
        s.validate(origin)?;
        Ok(s)
    }

    /// Check units against metrics, limits, bands.
    pub fn validate(&self, origin: &str) -> Result<(), ParamError> {
        let field = |i: usize, f: &str| format!("standard file {origin}: criteria[{i}].{f}");
        if self.name.trim().is_empty() || !self.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(ParamError::new(
                format!("standard {origin}: name"),
                "must be non-empty, letters, digits, '-' or '_' (it names the report folder)",
            ));
        }
        if self.criteria.is_empty() && self.chords.is_empty() {
            return Err(ParamError::new(
                format!("standard file {origin}: criteria"),
                "a standard needs at least one criterion or chord",
            ));
        }
        for (i, ch) in self.chords.iter().enumerate() {
            let f = |n: &str| format!("standard file {origin}: chords[{i}].{n}");
            if ch.unit.si().0 != Quantity::Length {
                return Err(ParamError::new(
                    f("unit"),
                    format!("a chord offset is a length; valid units: m, mm (got `{}`)", ch.unit.symbol()),
                ));
            }
            if !(ch.chord_m.is_finite() && ch.chord_m > 0.0) {
                return Err(ParamError::new(
                    f("chord_m"),
                    format!("must be a finite length > 0 m, got {}", ch.chord_m),
                ));
            }
            if !(ch.limit.is_finite() && ch.limit > 0.0) {
                return Err(ParamError::new(f("limit"), format!("must be a finite number > 0, got {}", ch.limit)));
            }
            if self.criteria.iter().any(|c| c.id == ch.id) || self.chords[..i].iter().any(|o| o.id == ch.id) {
                return Err(ParamError::new(f("id"), format!("duplicate id `{}`", ch.id)));
            }
        }
        for (i, c) in self.criteria.iter().enumerate() {
            if c.unit.si().0 != c.metric.quantity() {
                return Err(ParamError::new(
                    field(i, "unit"),
                    format!(
                        "unit `{}` does not fit metric `{}`; valid units: {}",
                        c.unit.symbol(),
                        c.metric.name(),
                        c.metric.valid_units().join(", ")
                    ),
                ));
            }
            if !(c.limit.is_finite() && c.limit > 0.0) {
                return Err(ParamError::new(
                    field(i, "limit"),
                    format!("must be a finite number > 0, got {}", c.limit),
                ));
            }
            if c.plus_static_wheel_load && c.metric.quantity() != Quantity::Force {
                return Err(ParamError::new(field(i, "plus_static_wheel_load"), "only applies to force metrics"));
            }
            let mut last = f64::NEG_INFINITY;
            for (j, cap) in c.speed_caps.iter().enumerate() {
                let v = cap.up_to_km_h.unwrap_or(f64::INFINITY);
                if !(v > last) || !(cap.limit.is_finite() && cap.limit > 0.0) {
                    return Err(ParamError::new(
                        field(i, &format!("speed_caps[{j}]")),
                        "bands must increase in speed and have finite limits > 0",
                    ));
                }
                if cap.up_to_km_h.is_none() && j + 1 != c.speed_caps.len() {
                    return Err(ParamError::new(
                        field(i, &format!("speed_caps[{j}]")),
                        "only the last band may omit up_to_km_h",
                    ));
                }
                last = v;
            }
            if self.criteria[..i].iter().any(|o| o.id == c.id) {
                return Err(ParamError::new(field(i, "id"), format!("duplicate id `{}`", c.id)));
            }
        }
        Ok(())
    }

    /// Index of a criterion by id: the dynamic criteria first, then the chords.
    pub fn criterion_index(&self, id: &str) -> Option<usize> {
        self.criteria.iter().map(|c| &c.id).chain(self.chords.iter().map(|c| &c.id)).position(|c| c == id)
    }

    /// Letter tag of a criterion in tables, `[a]`, `[b]`, … (empty for an unknown id).
    pub fn letter(&self, id: &str) -> String {
        self.criterion_index(id).map(|i| format!("[{}]", (b'a' + i as u8) as char)).unwrap_or_default()
    }

    /// A built-in pack by name, or a file path.
    pub fn builtin(name: &str) -> Option<Result<Self, ParamError>> {
        BUILTIN.iter().find(|(n, _)| *n == name).map(|(n, t)| Self::from_toml(t, &format!("{n} (built in)")))
    }
}

/// The result of one criterion for one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CriterionResult {
    /// Criterion id.
    pub id: String,
    /// Metric name.
    pub metric: String,
    /// Value in the criterion's unit (`None` when the run has no such value).
    pub value: Option<f64>,
    /// Effective limit in the criterion's unit.
    pub limit: f64,
    /// Unit.
    pub unit: String,
    /// (limit − value)/limit.
    pub margin: Option<f64>,
    /// value ≤ limit.
    pub pass: bool,
}

/// Judge a finished run against every criterion of a pack.
pub fn evaluate(standard: &Standard, r: &RunResult, speed_km_h: f64) -> Vec<CriterionResult> {
    standard
        .criteria
        .iter()
        .map(|c| {
            let (_, f) = c.unit.si();
            let lim = c.limit_si(speed_km_h, r.static_wheel_load_n);
            let v = c.metric.value(r);
            CriterionResult {
                id: c.id.clone(),
                metric: c.metric.name().to_string(),
                value: v.map(|v| v / f),
                limit: lim / f,
                unit: c.unit.symbol().to_string(),
                margin: v.map(|v| (lim - v) / lim),
                pass: v.is_some_and(|v| v <= lim),
            }
        })
        .collect()
}

/// Judge a settlement profile against the chord criteria of a pack (speed-independent).
pub fn evaluate_chords(standard: &Standard, s: &Settlement) -> Vec<CriterionResult> {
    standard
        .chords
        .iter()
        .map(|ch| {
            let (_, f) = ch.unit.si();
            let lim = ch.limit * f;
            let (v, _) = chord_offset_max(s, ch.chord_m);
            CriterionResult {
                id: ch.id.clone(),
                metric: format!("chord_offset_{}m", ch.chord_m),
                value: Some(v / f),
                limit: ch.limit,
                unit: ch.unit.symbol().to_string(),
                margin: Some((lim - v) / lim),
                pass: v <= lim,
            }
        })
        .collect()
}

/// Stops a run as soon as a dynamic criterion is exceeded; remembers which.
#[derive(Debug, Clone)]
pub struct LimitWatch {
    limits: Vec<(usize, Metric, f64)>,
    p0_n: f64,
    /// Index of the first criterion exceeded, if any.
    pub exceeded: Option<usize>,
}

impl LimitWatch {
    /// Watch the dynamic criteria of `standard` at a speed.
    pub fn new(standard: &Standard, speed_km_h: f64, p0_n: f64) -> Self {
        let limits = standard
            .criteria
            .iter()
            .enumerate()
            .filter(|(_, c)| c.metric.is_dynamic())
            .map(|(i, c)| (i, c.metric, c.limit_si(speed_km_h, p0_n)))
            .collect();
        Self { limits, p0_n, exceeded: None }
    }
}

impl Observer for LimitWatch {
    #[inline]
    fn on_step(&mut self, s: &StepView<'_>) -> ControlFlow<()> {
        if !s.counted {
            return ControlFlow::Continue(());
        }
        for &(i, m, lim) in &self.limits {
            if m.from_maxima(s.maxima, self.p0_n).is_some_and(|v| v > lim) {
                self.exceeded = Some(i);
                return ControlFlow::Break(());
            }
        }
        ControlFlow::Continue(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_packs_parse() {
        for (n, _) in BUILTIN {
            let s = Standard::builtin(n).unwrap().unwrap();
            assert_eq!(&s.name, n);
        }
    }

    #[test]
    fn en14363_speed_caps() {
        let s = Standard::builtin("en14363").unwrap().unwrap();
        let c = &s.criteria[0];
        let q0 = 68.75e3;
        assert_eq!(c.limit_si(150.0, q0), 158.75e3);
        assert_eq!(c.limit_si(350.0, 100e3), 160e3);
        assert_eq!(c.limit_si(280.0, 100e3), 170e3);
    }

    #[test]
    fn china_limit_in_g() {
        let s = Standard::builtin("china-hsr").unwrap().unwrap();
        assert!((s.criteria[0].limit_si(300.0, 0.0) - 0.13 * 9.80665).abs() < 1e-12);
    }

    /// Closed form for a cosine trough of depth A and length λ over a chord c:
    /// (A/2)(1 − cos(πc/λ)) for c < λ (midpoint at the trough centre, both ends inside),
    /// A for c ≥ λ.
    #[test]
    fn chord_offset_of_a_cosine_trough() {
        use crate::model::CosineTrough;
        for (a, l, c) in [(0.02, 20.0, 20.0), (0.02, 30.0, 20.0), (0.015, 8.0, 20.0), (0.01, 40.0, 10.0)] {
            let s = Settlement::Cosine(CosineTrough { start_m: 50.0, wavelength_m: l, amplitude_m: a });
            let want = if c >= l { a } else { 0.5 * a * (1.0 - (std::f64::consts::PI * c / l).cos()) };
            let (got, at) = chord_offset_max(&s, c);
            assert!((got - want).abs() < 1e-6 * want, "A {a} λ {l} c {c}: {got} vs {want}");
            if c < l {
                assert!((at - 60.0 - (l - 20.0) / 2.0).abs() < 1e-2 * l, "{at}");
            }
            // The same trough as a 0.1 m sampled profile.
            let x: Vec<f64> = (0..=((l / 0.1).round() as usize)).map(|i| 50.0 + i as f64 * 0.1).collect();
            let z: Vec<f64> = x.iter().map(|&xi| s.depth_m(xi)).collect();
            let (gs, _) = chord_offset_max(&Settlement::Sampled { x_m: x, z_m: z }, c);
            assert!((gs - want).abs() < 2e-4 * want, "sampled: {gs} vs {want}");
        }
    }

    #[test]
    fn unit_mismatch_lists_valid_units() {
        let t = "name='x'\n[[criteria]]\nid='a'\nmetric='wheel_force_max'\nlimit=1.0\nunit='mm'\n";
        let e = Standard::from_toml(t, "x.toml").unwrap_err();
        assert!(e.message.contains("valid units: N, kN"), "{e}");
    }
}
