//! Design sweeps: a base set of envelope inputs and the parameters to vary, addressed by the
//! paths that `slabsettle params` prints (`track.base.thickness_m`, `vehicle.car_body_mass_kg`,
//! `solver.max_dt_s`), or whole parameter files (`vehicle`, `track`, `solver`) and standards
//! (`standard`). The lists combine as a product (every combination) or a zip (the i-th value of
//! every list together).
//!
//! Pure: the campaign text in, the combinations and the changed parameter sets out. Reading the
//! files a campaign names, running the envelopes and writing the results is the binary's.
//!
//! ```toml
//! combine = "product"            # or "zip"
//!
//! [envelope]                     # the envelope's settings (defaults as `slabsettle envelope`)
//! standard = "china-hsr"
//! speeds_km_h = [300]
//! wavelengths_m = [5, 8, 15]
//! positions = [1, 6]
//!
//! [vary]
//! track.base.thickness_m = [0.25, 0.30, 0.35]   # SI units, as the name says
//! vehicle = ["a.toml", "b.toml"]                # parameter files, relative to the campaign
//! ```

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::error::ParamError;

/// Most combinations of one campaign.
pub const MAX_COMBINATIONS: usize = 1000;

/// How the lists of `[vary]` combine.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Combine {
    /// Every combination of the values (the first path, in alphabetical order, varies slowest).
    #[default]
    Product,
    /// The i-th value of every list together (all lists of one length).
    Zip,
}

/// The envelope settings of a campaign (`[envelope]`); absent fields take the defaults of
/// `slabsettle envelope`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvelopeSettings {
    /// Standard pack: a built-in name or a TOML file (relative to the campaign). Default china-hsr.
    pub standard: Option<String>,
    /// Speeds (km/h). Default 200, 250, 300, 350.
    pub speeds_km_h: Option<Vec<f64>>,
    /// Wavelengths (m). Default 5, 6, 7, 8, 10, 15, 20, 30.
    pub wavelengths_m: Option<Vec<f64>>,
    /// Trough positions 1..8. Default all.
    pub positions: Option<Vec<u32>>,
    /// Smallest amplitude of the search bracket (mm). Default 0.
    pub amp_min_mm: Option<f64>,
    /// Largest amplitude of the search bracket (mm). Default 60.
    pub amp_max_mm: Option<f64>,
    /// Width of the final bracket (mm). Default 0.25.
    pub tol_mm: Option<f64>,
    /// Longest march step (mm). Default 1.25 (or tol_mm if larger).
    pub max_step_mm: Option<f64>,
    /// Near-limit scan step (mm; 0 = off). Default 0.05.
    pub scan_step_mm: Option<f64>,
    /// Relative margin below which a probe is near its limit, for the scan. Default 0.03.
    pub scan_margin: Option<f64>,
    /// Base vehicle parameter file (relative to the campaign). Default: the built-in vehicle.
    pub vehicle: Option<String>,
    /// Base track parameter file. Default: the built-in track.
    pub track: Option<String>,
    /// Base solver parameter file. Default: the built-in solver settings.
    pub solver: Option<String>,
}

/// One varied input: its path and its values.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Variation {
    /// `vehicle`, `track`, `solver` or `standard` (files or names), or the dotted path of one
    /// parameter (`track.base.thickness_m`).
    pub path: String,
    /// The values, as given.
    pub values: Vec<toml::Value>,
}

impl Variation {
    /// A whole input (a parameter file or a standard), not one parameter.
    pub fn is_whole(&self) -> bool {
        matches!(self.path.as_str(), "vehicle" | "track" | "solver" | "standard")
    }
}

/// A parsed campaign.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Campaign {
    /// How the lists combine.
    pub combine: Combine,
    /// The envelope settings shared by every combination.
    pub envelope: EnvelopeSettings,
    /// The varied inputs, in alphabetical order of their paths.
    pub vary: Vec<Variation>,
}

/// One combination: its 1-based index and the value of every varied path.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Combination {
    /// 1-based index in the campaign's order.
    pub index: usize,
    /// (path, value), in the order of [`Campaign::vary`].
    pub values: Vec<(String, toml::Value)>,
}

impl Combination {
    /// The value of `path` in this combination.
    pub fn get(&self, path: &str) -> Option<&toml::Value> {
        self.values.iter().find(|(p, _)| p == path).map(|(_, v)| v)
    }

    /// `path = value, …` for tables and messages.
    pub fn label(&self) -> String {
        self.values.iter().map(|(p, v)| format!("{p} = {}", value_text(v))).collect::<Vec<_>>().join(", ")
    }
}

/// A value as written in a campaign (strings without quotes).
pub fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CampaignFile {
    #[serde(default)]
    combine: Combine,
    #[serde(default)]
    envelope: EnvelopeSettings,
    vary: toml::Table,
}

/// Parse a campaign (`what` names it in messages, e.g. `campaign sweep.toml`). Unknown keys,
/// empty or non-list values, and (for `zip`) lists of different lengths are errors naming the
/// key; the parameter paths themselves are checked by [`apply`].
pub fn parse(text: &str) -> Result<Campaign, ParamError> {
    let f: CampaignFile = toml::from_str(text).map_err(|e| ParamError::new("campaign", e.to_string()))?;
    let mut vary = Vec::new();
    flatten("", &f.vary, &mut vary)?;
    if vary.is_empty() {
        return Err(ParamError::new("vary", "lists no input to vary (e.g. track.base.thickness_m = [0.25, 0.3])"));
    }
    vary.sort_by(|a, b| a.path.cmp(&b.path));
    if let Some(w) = vary.windows(2).find(|w| w[0].path == w[1].path) {
        return Err(ParamError::new(
            format!("vary.{}", w[0].path),
            "is given twice (quoted and as dotted keys are the same path)",
        ));
    }
    for v in &vary {
        if v.values.is_empty() {
            return Err(ParamError::new(format!("vary.{}", v.path), "needs at least one value"));
        }
        if v.is_whole() && v.values.iter().any(|x| !x.is_str()) {
            return Err(ParamError::new(
                format!("vary.{}", v.path),
                format!("lists {} files or names: every value must be a string", v.path),
            ));
        }
    }
    // A whole input varied and also given in [envelope]: one of the two would be dropped.
    for v in vary.iter().filter(|v| v.is_whole()) {
        let given = match v.path.as_str() {
            "standard" => f.envelope.standard.is_some(),
            "vehicle" => f.envelope.vehicle.is_some(),
            "track" => f.envelope.track.is_some(),
            "solver" => f.envelope.solver.is_some(),
            _ => false,
        };
        if given {
            return Err(ParamError::new(
                format!("vary.{}", v.path),
                format!("is also given in [envelope] ({0} = ...): the varied list would replace it; keep one", v.path),
            ));
        }
    }
    let c = Campaign { combine: f.combine, envelope: f.envelope, vary };
    let n = c.count()?;
    if n > MAX_COMBINATIONS {
        return Err(ParamError::new(
            "vary",
            format!("the campaign has {n} combinations, more than the limit of {MAX_COMBINATIONS}"),
        ));
    }
    // Two equal combinations would compute the same envelope twice.
    let combos = c.combinations()?;
    for (i, a) in combos.iter().enumerate() {
        if let Some(b) = combos[..i].iter().find(|b| b.values == a.values) {
            return Err(ParamError::new(
                "vary",
                format!("combinations {} and {} are the same ({}): list each value once", b.index, a.index, a.label()),
            ));
        }
    }
    Ok(c)
}

/// `[vary]` as dotted paths: a list is a leaf, a table a group of paths.
fn flatten(prefix: &str, t: &toml::Table, out: &mut Vec<Variation>) -> Result<(), ParamError> {
    for (k, v) in t {
        let path = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Array(a) => out.push(Variation { path, values: a.clone() }),
            toml::Value::Table(sub) => flatten(&path, sub, out)?,
            other => {
                return Err(ParamError::new(
                    format!("vary.{path}"),
                    format!("must be a list of values, e.g. {path} = [{}]", value_text(other)),
                ))
            }
        }
    }
    Ok(())
}

impl Campaign {
    /// Number of combinations (an error names a zip list whose length differs).
    pub fn count(&self) -> Result<usize, ParamError> {
        match self.combine {
            Combine::Product => Ok(self.vary.iter().fold(1usize, |n, v| n.saturating_mul(v.values.len()))),
            Combine::Zip => {
                let n = self.vary[0].values.len();
                if let Some(v) = self.vary.iter().find(|v| v.values.len() != n) {
                    return Err(ParamError::new(
                        format!("vary.{}", v.path),
                        format!(
                            "combine = \"zip\" needs lists of one length: {} has {}, {} has {n}",
                            v.path,
                            v.values.len(),
                            self.vary[0].path
                        ),
                    ));
                }
                Ok(n)
            }
        }
    }

    /// Every combination, in order: for a product the first path varies slowest.
    pub fn combinations(&self) -> Result<Vec<Combination>, ParamError> {
        let n = self.count()?;
        Ok((0..n)
            .map(|i| {
                let values = match self.combine {
                    Combine::Zip => self.vary.iter().map(|v| (v.path.clone(), v.values[i].clone())).collect(),
                    Combine::Product => {
                        let mut rest = i;
                        let mut vals: Vec<(String, toml::Value)> = self
                            .vary
                            .iter()
                            .rev()
                            .map(|v| {
                                let k = rest % v.values.len();
                                rest /= v.values.len();
                                (v.path.clone(), v.values[k].clone())
                            })
                            .collect();
                        vals.reverse();
                        vals
                    }
                };
                Combination { index: i + 1, values }
            })
            .collect())
    }
}

/// The parameter set `params` (a `vehicle`, `track` or `solver` set, `set` its name) with the
/// parameter at `path` (`set.…`, as `slabsettle params` prints it) set to `value`. An unknown
/// path, a group instead of a parameter, or a value of the wrong type is an error naming the
/// path; values are in the SI unit the name ends with (an integer is taken for a decimal
/// parameter, not the reverse).
pub fn apply<T: Serialize + DeserializeOwned>(
    params: &T,
    set: &str,
    path: &str,
    value: &toml::Value,
) -> Result<T, ParamError> {
    let field = format!("vary.{path}");
    let err = |m: String| ParamError::new(field.clone(), m);
    let rest: Vec<&str> = match path.strip_prefix(set).and_then(|r| r.strip_prefix('.')) {
        Some(r) => r.split('.').collect(),
        None => return Err(err(format!("is not a parameter of the {set} set"))),
    };
    let mut root = toml::Value::try_from(params).map_err(|e| err(format!("cannot represent the {set} set: {e}")))?;
    let mut here = &mut root;
    for (i, key) in rest.iter().enumerate() {
        let table = match here {
            toml::Value::Table(t) => t,
            _ => return Err(err(format!("`{}` is a parameter, not a group", rest[..i].join(".")))),
        };
        let known: Vec<String> = table.keys().cloned().collect();
        here = match table.get_mut(*key) {
            Some(v) => v,
            None => {
                let at = if i == 0 { set.to_string() } else { format!("{set}.{}", rest[..i].join(".")) };
                return Err(err(format!(
                    "unknown parameter `{key}` in {at} (known: {}; `slabsettle params {set}` lists them)",
                    known.join(", ")
                )));
            }
        };
    }
    let unit = unit_hint(rest.last().copied().unwrap_or_default());
    let new = match (&*here, value) {
        (toml::Value::Table(t), _) => {
            return Err(err(format!(
                "is a group of parameters; vary one of its fields: {}",
                t.keys().map(|k| format!("{path}.{k}")).collect::<Vec<_>>().join(", ")
            )))
        }
        (toml::Value::Float(_), toml::Value::Integer(i)) => toml::Value::Float(*i as f64),
        (toml::Value::Float(_), toml::Value::Float(x)) => toml::Value::Float(*x),
        (toml::Value::Integer(_), toml::Value::Integer(i)) => toml::Value::Integer(*i),
        (toml::Value::String(_), toml::Value::String(s)) => toml::Value::String(s.clone()),
        (toml::Value::Boolean(_), toml::Value::Boolean(b)) => toml::Value::Boolean(*b),
        (old, new) => return Err(err(format!("expects {}{unit}, got {} `{}`", kind(old), kind(new), value_text(new)))),
    };
    *here = new;
    root.try_into().map_err(|e: toml::de::Error| err(format!("= {}: {}", value_text(value), e.message())))
}

fn kind(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::Float(_) => "a number",
        toml::Value::Integer(_) => "an integer",
        toml::Value::String(_) => "a string",
        toml::Value::Boolean(_) => "true or false",
        toml::Value::Datetime(_) => "a date",
        toml::Value::Array(_) => "a list",
        toml::Value::Table(_) => "a table",
    }
}

/// ` in m` for a name ending in a unit suffix (the campaign's values are SI, as the names say).
fn unit_hint(name: &str) -> String {
    const UNITS: [(&str, &str); 14] = [
        ("_n_s_per_m3", "N·s/m³"),
        ("_n_s_per_m", "N·s/m"),
        ("_n_per_m3", "N/m³"),
        ("_n_per_m", "N/m"),
        ("_kg_per_m3", "kg/m³"),
        ("_kg_per_m", "kg/m"),
        ("_kg_m2", "kg·m²"),
        ("_kg", "kg"),
        ("_m4", "m⁴"),
        ("_pa", "Pa"),
        ("_s", "s"),
        ("_m", "m"),
        ("_hz", "Hz"),
        ("_rad", "rad"),
    ];
    UNITS.iter().find(|(suffix, _)| name.ends_with(suffix)).map_or(String::new(), |(_, u)| format!(" in {u}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{TrackParams, VehicleParams};

    #[test]
    fn product_and_zip_orders() {
        let c =
            parse("[vary]\ntrack.base.thickness_m = [0.25, 0.3]\ntrack.fastener.stiffness_n_per_m = [4e7, 6e7, 8e7]\n")
                .unwrap();
        assert_eq!(c.vary[0].path, "track.base.thickness_m");
        let all = c.combinations().unwrap();
        assert_eq!(all.len(), 6);
        // The first path (alphabetical) varies slowest.
        assert_eq!(all[0].label(), "track.base.thickness_m = 0.25, track.fastener.stiffness_n_per_m = 40000000.0");
        assert_eq!(all[2].get("track.fastener.stiffness_n_per_m"), Some(&toml::Value::Float(8e7)));
        assert_eq!(all[3].get("track.base.thickness_m"), Some(&toml::Value::Float(0.3)));
        let z = parse("combine = \"zip\"\n[vary]\n\"track.base.thickness_m\" = [0.25, 0.3]\nstandard = [\"china-hsr\", \"en14363\"]\n")
            .unwrap();
        let all = z.combinations().unwrap();
        assert_eq!(all.len(), 2);
        assert_eq!(all[1].label(), "standard = en14363, track.base.thickness_m = 0.3");
        let e = parse("combine = \"zip\"\n[vary]\na.x = [1, 2]\nb = [\"x\"]\n").unwrap_err();
        assert!(e.field.starts_with("vary.") && e.message.contains("one length"), "{e}");
    }

    #[test]
    fn paths_are_checked_against_the_parameter_sets() {
        let t = TrackParams::default();
        let set = |p: &str, v: toml::Value| apply(&t, "track", p, &v);
        let u = set("track.base.thickness_m", toml::Value::Float(0.35)).unwrap();
        assert_eq!(u.base.thickness_m, 0.35);
        // An integer for a decimal parameter.
        assert_eq!(
            set("track.subgrade.stiffness_n_per_m3", toml::Value::Integer(300_000_000))
                .unwrap()
                .subgrade
                .stiffness_n_per_m3,
            3e8
        );
        let e = set("track.base.thicknes_m", toml::Value::Float(0.3)).unwrap_err();
        assert_eq!(e.field, "vary.track.base.thicknes_m");
        assert!(e.message.contains("unknown parameter `thicknes_m`") && e.message.contains("thickness_m"), "{e}");
        let e = set("track.base", toml::Value::Float(0.3)).unwrap_err();
        assert!(e.message.contains("group"), "{e}");
        let e = set("track.base.thickness_m", toml::Value::String("30 cm".into())).unwrap_err();
        assert!(e.message.contains("expects a number in m") && e.message.contains("30 cm"), "{e}");
        let e = set("track.base.slabs_per_section", toml::Value::Float(2.5)).unwrap_err();
        assert!(e.message.contains("expects an integer"), "{e}");
        let e = apply(&VehicleParams::default(), "vehicle", "track.base.thickness_m", &toml::Value::Float(1.0))
            .unwrap_err();
        assert!(e.message.contains("not a parameter of the vehicle set"), "{e}");
    }

    #[test]
    fn bad_campaigns_name_the_key() {
        for (text, field, what) in [
            ("[vary]\n", "vary", "no input"),
            ("[vary]\ntrack.base.thickness_m = 0.3\n", "vary.track.base.thickness_m", "list"),
            ("[vary]\ntrack.base.thickness_m = []\n", "vary.track.base.thickness_m", "at least one"),
            ("[vary]\nvehicle = [1]\n", "vary.vehicle", "string"),
            ("[envelope]\nspeed = [300]\n[vary]\na.b = [1]\n", "campaign", "unknown field"),
            ("[vary]\n\"a.b\" = [1]\na.b = [2]\n", "vary.a.b", "twice"),
        ] {
            let e = parse(text).unwrap_err();
            assert_eq!(e.field, field, "{text}: {e}");
            assert!(e.message.contains(what), "{text}: {e}");
        }
        let many = format!("[vary]\na.x = [{}]\nb.y = [{}]\n", vec!["1"; 40].join(","), vec!["1"; 40].join(","));
        assert!(parse(&many).unwrap_err().message.contains("limit"));
    }
}
