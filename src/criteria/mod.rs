//! Design standards as data: a pack is a TOML file with a name, edition, source and a list of
//! criteria (metric, limit with unit, where it is measured, filtering). Packs shipped in
//! `standards/` are built into the binary; users can pass their own file.
//!
//! Evaluation turns a run's maxima into a verdict per criterion, with the limit converted to
//! SI once, here.

use std::ops::ControlFlow;

use serde::{Deserialize, Serialize};

use crate::error::ParamError;
use crate::solver::{Maxima, Observer, RunResult, StepView};

/// The packs shipped with the program: (file name, TOML text).
pub const BUILTIN: &[(&str, &str)] = &[
    ("china-hsr", include_str!("../../standards/china-hsr.toml")),
    ("en14363", include_str!("../../standards/en14363.toml")),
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
    /// The criteria; all must hold.
    pub criteria: Vec<Criterion>,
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
        if self.criteria.is_empty() {
            return Err(ParamError::new(
                format!("standard {origin}: criteria"),
                "a standard needs at least one criterion",
            ));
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
    fn on_step(&mut self, s: &StepView<'_, '_>) -> ControlFlow<()> {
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

    #[test]
    fn unit_mismatch_lists_valid_units() {
        let t = "name='x'\n[[criteria]]\nid='a'\nmetric='wheel_force_max'\nlimit=1.0\nunit='mm'\n";
        let e = Standard::from_toml(t, "x.toml").unwrap_err();
        assert!(e.message.contains("valid units: N, kN"), "{e}");
    }
}
