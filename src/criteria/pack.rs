//! The pack format and its validation: a pack is a TOML file with a name, edition, source
//! and a list of criteria (metric, limit with unit, where it is measured, filtering) and chord
//! rules. Packs shipped in `standards/` are built into the binary.

use serde::{Deserialize, Serialize};

use super::chord::ChordCriterion;
use super::metric::{Metric, Quantity, Unit, METRICS};
use crate::error::ParamError;

/// The packs shipped with the program: (file name, TOML text).
pub const BUILTIN: &[(&str, &str)] = &[
    ("china-hsr", include_str!("../../standards/china-hsr.toml")),
    ("en14363", include_str!("../../standards/en14363.toml")),
    ("japan-slab", include_str!("../../standards/japan-slab.toml")),
    ("suining-chongqing", include_str!("../../standards/suining-chongqing.toml")),
];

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
