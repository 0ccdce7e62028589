//! The pack format and its validation: a pack is a TOML file with a name, edition, source
//! and a list of criteria (metric, limit with unit, where it is measured, filtering) and chord
//! rules. Packs shipped in `standards/` are built into the binary.

use serde::{Deserialize, Serialize};

use super::chord::ChordCriterion;
use super::metric::{Metric, Quantity, Unit, METRICS};
use super::processing::Processing;
use crate::error::ParamError;

/// Shortest chord of a chord criterion (m): about two fastener bays.
pub const MIN_CHORD_M: f64 = 1.0;

/// Longest chord of a chord criterion (m): the 300 m chord of the long-wave track geometry
/// surveys of high-speed lines, the longest any survey uses. The chord offset of a cosine
/// trough is sampled at λ/4000 over λ + chord ([`super::chord::chord_offset_max`]), so the
/// bound also bounds that work (about 10⁶ samples for the shortest trough a model resolves).
pub const MAX_CHORD_M: f64 = 300.0;

/// The id that means "no criterion" (`governing` of a point that passes up to the bracket
/// maximum, `envelope --expect`): no criterion may be called so.
pub const NO_CRITERION: &str = "none";

/// Check a criterion's or chord's id: non-empty, of letters, digits, '-', '_' and '.' (it
/// names the governing criterion in CSV columns and tables), and not [`NO_CRITERION`].
fn check_id(id: &str, field: impl Fn() -> String) -> Result<(), ParamError> {
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.')) {
        return Err(ParamError::new(
            field(),
            format!(
                "must be non-empty and made of letters, digits, '-', '_' or '.' (it names the governing criterion in \
                 the CSV files and tables), got {id:?}"
            ),
        ));
    }
    if id.eq_ignore_ascii_case(NO_CRITERION) {
        return Err(ParamError::new(
            field(),
            format!("`{id}` is reserved: `none` is the governing criterion of a point that passes every criterion"),
        ));
    }
    Ok(())
}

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

/// The short form `filter = "none"` of older packs: the raw peak value. Filters and other
/// processing are given in `[criteria.processing]` ([`Processing`]).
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
    /// `"none"`: the raw peak (older packs' short form; see `processing`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub filter: Option<Filter>,
    /// How the quantity is processed before it is judged (filter, sliding mean, statistic);
    /// absent: the raw peak of the simulated history.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub processing: Option<Processing>,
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
        let processed = match self.active_processing() {
            Some(p) => format!("; processed: {}", p.describe_with_source()),
            None => String::new(),
        };
        format!(
            "{}: {} ≤ {} {u}{q0}{caps}; measured at {}{processed}; {} — {}",
            self.id,
            self.metric.name(),
            self.limit,
            self.measured_at,
            self.status,
            self.source
        )
    }

    /// The processing, if it changes anything (a filter, a sliding mean or a statistic other
    /// than the maximum).
    pub fn active_processing(&self) -> Option<&Processing> {
        self.processing.as_ref().filter(|p| p.is_active())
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
    /// Where the pack came from and the line of each criterion's keys, for messages (not
    /// part of the pack).
    #[serde(skip)]
    pub located: Located,
}

/// The origin of a pack and the lines of its criteria's keys.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Located {
    /// The file (or built-in name) in messages.
    pub origin: String,
    /// Per criterion: (key, 1-based line), the key dotted within the criterion
    /// (`processing.cutoff_hz`); the empty key is the `[[criteria]]` header.
    pub lines: Vec<Vec<(String, usize)>>,
}

impl Located {
    /// Scan a pack's text for the lines of its criteria's keys.
    fn scan(text: &str, origin: &str) -> Self {
        let mut lines: Vec<Vec<(String, usize)>> = Vec::new();
        let mut table: Option<&str> = None; // None: not inside a criterion
        for (i, raw) in text.lines().enumerate() {
            let l = raw.trim();
            if l.starts_with('[') {
                let name = l.trim_start_matches('[').split(']').next().unwrap_or("").trim();
                if l.starts_with("[[") && name == "criteria" {
                    lines.push(vec![(String::new(), i + 1)]);
                    table = Some("");
                } else if let (Some(sub), true) = (name.strip_prefix("criteria."), !l.starts_with("[[")) {
                    table = Some(sub);
                    if let Some(c) = lines.last_mut() {
                        c.push((sub.to_string(), i + 1));
                    }
                } else {
                    table = None;
                }
            } else if let (Some(t), Some((key, _))) = (table, l.split_once('=')) {
                let key = key.trim().trim_matches('"');
                if let Some(c) = lines.last_mut() {
                    let dotted = if t.is_empty() { key.to_string() } else { format!("{t}.{key}") };
                    c.push((dotted, i + 1));
                }
            }
        }
        Self { origin: origin.to_string(), lines }
    }

    /// The line of criterion `i`'s `key` (or of the nearest enclosing table, or its header).
    pub fn line(&self, i: usize, key: &str) -> Option<usize> {
        let c = self.lines.get(i)?;
        let mut k = key;
        loop {
            if let Some((_, l)) = c.iter().find(|(n, _)| n == k) {
                return Some(*l);
            }
            match k.rsplit_once('.') {
                Some((head, _)) => k = head,
                None => return c.first().map(|(_, l)| *l),
            }
        }
    }

    /// `standard file F, line L: criteria[i].key` for a message.
    pub fn field(&self, i: usize, key: &str) -> String {
        match self.line(i, key) {
            Some(l) => format!("standard file {}, line {l}: criteria[{i}].{key}", self.origin),
            None => format!("standard file {}: criteria[{i}].{key}", self.origin),
        }
    }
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
        let mut s = s;
        s.located = Located::scan(text, origin);
        s.validate(origin)?;
        Ok(s)
    }

    /// Check every processed criterion's cut-offs against the Nyquist frequency of the
    /// solver's step `dt_s` (s), and that the step is uniform (`ca_substeps` = 1); before any
    /// run.
    pub fn validate_sampling(&self, dt_s: f64, ca_substeps: usize) -> Result<(), ParamError> {
        for (i, c) in self.criteria.iter().enumerate() {
            let Some(p) = c.active_processing() else { continue };
            if ca_substeps != 1 {
                return Err(ParamError::new(
                    "solver.ca_substeps",
                    format!(
                        "criterion `{}` is processed ({}), which needs a uniform record: solver.ca_substeps must be 1, got {ca_substeps}",
                        c.id,
                        p.describe()
                    ),
                ));
            }
            p.validate_sampling(dt_s, &|k| self.located.field(i, &format!("processing.{k}")))?;
        }
        Ok(())
    }

    /// Whether any criterion is processed (then runs record the vehicle's history and the
    /// early stop ignores those criteria).
    pub fn needs_history(&self) -> bool {
        self.criteria.iter().any(|c| c.active_processing().is_some())
    }

    /// Check units against metrics, limits, bands.
    pub fn validate(&self, origin: &str) -> Result<(), ParamError> {
        let located = if self.located.origin.is_empty() { Located::scan("", origin) } else { self.located.clone() };
        let field = |i: usize, f: &str| located.field(i, f);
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
            check_id(&ch.id, || f("id"))?;
            if !(ch.chord_m.is_finite() && ch.chord_m >= MIN_CHORD_M) {
                return Err(ParamError::new(
                    f("chord_m"),
                    format!(
                        "must be a finite length of at least {MIN_CHORD_M} m (a chord shorter than a fastener bay or \
                         two says nothing about a settlement), got {}",
                        crate::error::show(ch.chord_m)
                    ),
                ));
            }
            if ch.chord_m > MAX_CHORD_M {
                return Err(ParamError::new(
                    f("chord_m"),
                    format!(
                        "must be at most {MAX_CHORD_M} m (the long-wave chord of high-speed track surveys, the longest \
                         in use), got {} m",
                        crate::error::show(ch.chord_m)
                    ),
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
            check_id(&c.id, || field(i, "id"))?;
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
            if c.metric == Metric::WheelLoadReduction && c.limit >= 1.0 {
                return Err(ParamError::new(
                    field(i, "limit"),
                    format!(
                        "the wheel load reduction ΔP/P0 is at most 1 (the wheel lifts): a limit of {} can never be \
                         exceeded",
                        c.limit
                    ),
                ));
            }
            if c.plus_static_wheel_load && c.metric.quantity() != Quantity::Force {
                return Err(ParamError::new(field(i, "plus_static_wheel_load"), "only applies to force metrics"));
            }
            let mut last = f64::NEG_INFINITY;
            for (j, cap) in c.speed_caps.iter().enumerate() {
                let v = cap.up_to_km_h.unwrap_or(f64::INFINITY);
                if let Some(u) = cap.up_to_km_h {
                    crate::solver::config::check_speed_km_h(&field(i, &format!("speed_caps[{j}].up_to_km_h")), u)?;
                }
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
            if let Some(p) = &c.processing {
                p.validate(c.metric, &|k| {
                    if k.is_empty() {
                        field(i, "processing")
                    } else {
                        field(i, &format!("processing.{k}"))
                    }
                })?;
                if c.filter.is_some() && p.filter != super::processing::FilterKind::None {
                    return Err(ParamError::new(
                        field(i, "filter"),
                        "filter = \"none\" contradicts processing.filter: drop the short form",
                    ));
                }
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

    #[test]
    fn a_chord_longer_than_any_survey_is_refused() {
        let t = |c: f64| format!("name='x'\n[[chords]]\nid='c'\nchord_m={c:?}\nlimit=12.5\nunit='mm'\n");
        let e = Standard::from_toml(&t(1e9), "x.toml").unwrap_err();
        assert_eq!(e.field, "standard file x.toml: chords[0].chord_m");
        assert!(e.message.contains("at most 300 m"), "{e}");
        assert!(Standard::from_toml(&t(MAX_CHORD_M), "x.toml").is_ok());
    }

    #[test]
    fn criterion_and_chord_ids_must_be_plain_and_not_none() {
        let crit = |id: &str| {
            format!("name='x'\n[[criteria]]\nid={id:?}\nmetric='wheel_load_reduction'\nlimit=0.6\nunit='-'\n")
        };
        let chord = |id: &str| format!("name='x'\n[[chords]]\nid={id:?}\nchord_m=20.0\nlimit=12.5\nunit='mm'\n");
        for id in ["", "none", "None", "a,b\nc", "a b", "pd\"", "é"] {
            let e = Standard::from_toml(&crit(id), "x.toml").unwrap_err();
            assert!(e.field.ends_with("criteria[0].id"), "{id:?}: {e}");
            let e = Standard::from_toml(&chord(id), "x.toml").unwrap_err();
            assert_eq!(e.field, "standard file x.toml: chords[0].id", "{id:?}: {e}");
        }
        for id in ["pd", "chord-20m", "EN_14363.a", "c2"] {
            assert!(Standard::from_toml(&crit(id), "x.toml").is_ok(), "{id}");
            assert!(Standard::from_toml(&chord(id), "x.toml").is_ok(), "{id}");
        }
    }
}
