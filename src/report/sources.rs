//! Where a report's inputs come from: the `provenance` blocks of the result files in a folder
//! (`envelope.json`, `summary.json`, `check.json`). A report states the vehicle, track, solver,
//! standard and rail settings the results were made with, so the files of a folder must agree
//! on them; this reads the provenance, checks each file's inputs hash, and compares the files.
//! Reading the files is the caller's.

use serde::Deserialize;
use serde_json::Value;

use crate::criteria::Standard;
use crate::files::envelope::status_name;
use crate::model::{TrackParams, VehicleParams};
use crate::provenance::fnv1a;
use crate::search::PointResult;
use crate::solver::SolverParams;

/// A folder whose results cannot be reported: no provenance, an edited file, or files that
/// disagree with each other (bad input: exit code 2 in the CLI).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct FolderError(pub String);

fn err(s: String) -> FolderError {
    FolderError(s)
}

/// The provenance of one result file, as shown on the report's Inputs page.
#[derive(Debug, Clone, PartialEq)]
pub struct Source {
    /// The file (`envelope.json`, …).
    pub file: String,
    /// Program version that wrote it.
    pub version: String,
    /// Git commit of that build.
    pub git_commit: String,
    /// Its command line.
    pub command_line: Vec<String>,
    /// Hash of its effective inputs.
    pub inputs_hash: String,
}

/// What a folder's results were made with, agreed by every result file in it.
#[derive(Debug, Clone, PartialEq)]
pub struct FolderInputs {
    /// Vehicle parameters.
    pub vehicle: VehicleParams,
    /// Track parameters (of `summary.json` if there is one, as simulated; otherwise of the
    /// envelope as searched, extended by the base sections it added; otherwise of the check).
    pub track: TrackParams,
    /// Solver parameters.
    pub solver: SolverParams,
    /// The standard whose limits the report draws: the envelope's, the simulation's, or the
    /// check's first.
    pub standard: Standard,
    /// Rail irregularity and defect settings (`IrregularityArgs::settings` of the binary).
    pub rail: Value,
    /// The provenance of each file, in the order given.
    pub sources: Vec<Source>,
}

/// The model-defining parts of one file's inputs, normalised for comparison.
struct Parts {
    file: String,
    /// (name, value) in comparison order.
    parts: Vec<(&'static str, Value)>,
    /// The track as recorded (not normalised).
    track: Value,
}

fn field<'a>(v: &'a Value, key: &str, file: &str) -> Result<&'a Value, FolderError> {
    v.get(key).ok_or_else(|| err(format!("{file}: provenance.inputs has no `{key}`")))
}

fn text(v: &Value, key: &str, file: &str) -> Result<String, FolderError> {
    v.get(key)
        .and_then(Value::as_str)
        .map(str::to_string)
        .ok_or_else(|| err(format!("{file}: provenance has no `{key}`")))
}

/// Read and check one file's provenance: present, its hash matching its inputs.
fn provenance(file: &str, json: &Value) -> Result<(Source, Value), FolderError> {
    let p = json.get("provenance").ok_or_else(|| {
        err(format!(
            "{file} has no provenance (it was written by a slabsettle without one): `report` takes the vehicle, \
             track, solver and standard from the results, so rerun the command that made {file}"
        ))
    })?;
    let inputs = p.get("inputs").cloned().ok_or_else(|| err(format!("{file}: provenance has no `inputs`")))?;
    let hash = text(p, "inputs_hash", file)?;
    let actual = fnv1a(serde_json::to_string(&inputs).expect("a JSON value serialises").as_bytes());
    if actual != hash {
        return Err(err(format!(
            "{file}: provenance.inputs_hash is {hash} but its inputs hash to {actual}: the inputs were edited after the run"
        )));
    }
    let command_line = p
        .get("command_line")
        .and_then(Value::as_array)
        .map(|a| a.iter().map(|s| s.as_str().unwrap_or("").to_string()).collect())
        .unwrap_or_default();
    let src = Source {
        file: file.to_string(),
        version: text(p, "version", file)?,
        git_commit: text(p, "git_commit", file)?,
        command_line,
        inputs_hash: hash,
    };
    Ok((src, inputs))
}

/// The places where two JSON values differ, each as `path: a vs b` (at most `max`).
fn differences(path: &str, a: &Value, b: &Value, out: &mut Vec<String>, max: usize) {
    if out.len() >= max {
        return;
    }
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                let p = format!("{path}.{k}");
                match (x.get(k), y.get(k)) {
                    (Some(u), Some(v)) => differences(&p, u, v, out, max),
                    (u, v) if out.len() < max => out.push(format!("{p}: {} vs {}", short(u), short(v))),
                    _ => {}
                }
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (i, (u, v)) in x.iter().zip(y).enumerate() {
                differences(&format!("{path}[{i}]"), u, v, out, max);
            }
        }
        _ if a == b => {}
        _ => out.push(format!("{path}: {} vs {}", short(Some(a)), short(Some(b)))),
    }
}

/// The first place where two JSON values differ.
fn first_difference(path: &str, a: &Value, b: &Value) -> Option<String> {
    let mut v = Vec::new();
    differences(path, a, b, &mut v, 1);
    v.pop()
}

fn short(v: Option<&Value>) -> String {
    match v {
        None => "absent".into(),
        Some(Value::Object(_)) => "{…}".into(),
        Some(Value::Array(a)) => format!("[{} items]", a.len()),
        Some(v) => v.to_string(),
    }
}

/// The inputs of the results in a folder: `files` are (file name, parsed JSON) of the result
/// files present (`envelope.json`, `summary.json`, `check.json`). Refused: a file without
/// provenance, a file whose inputs do not match their hash or (envelope) its own standard and
/// grid, and files that disagree on the build, vehicle, track, solver, standard or rail.
pub fn folder_inputs(files: &[(&str, &Value)]) -> Result<FolderInputs, FolderError> {
    if files.is_empty() {
        return Err(err("no result files".into()));
    }
    let mut all: Vec<(Source, Parts)> = Vec::new();
    for &(file, json) in files {
        let (src, inputs) = provenance(file, json)?;
        let standard = if file == "check.json" {
            field(&inputs, "standards", file)?
                .as_array()
                .and_then(|a| a.first())
                .cloned()
                .ok_or_else(|| err(format!("{file}: provenance.inputs.standards is empty")))?
        } else {
            field(&inputs, "standard", file)?.clone()
        };
        let track = field(&inputs, "track", file)?.clone();
        let mut normalised = track.clone();
        if file == "envelope.json" {
            for key in ["standard", "grid"] {
                let own = json.get(key).ok_or_else(|| err(format!("{file}: no `{key}`")))?;
                if let Some(d) = first_difference(key, own, field(&inputs, key, file)?) {
                    return Err(err(format!("{file}: its {key} differs from the one in its provenance ({d})")));
                }
            }
            // The envelope extends the model by whole base sections so that every trough fits;
            // compare the track as given.
            let added = json.pointer("/model/base_sections_added").and_then(Value::as_u64).unwrap_or(0);
            if let Some(n) = normalised.pointer_mut("/layout/base_sections") {
                if let Some(v) = n.as_u64() {
                    *n = Value::from(v.saturating_sub(added));
                }
            }
        }
        let parts = vec![
            ("build", Value::String(format!("{} (commit {})", src.version, src.git_commit))),
            ("vehicle", field(&inputs, "vehicle", file)?.clone()),
            ("track", normalised),
            ("solver", field(&inputs, "solver", file)?.clone()),
            ("standard", standard),
            ("rail", field(&inputs, "rail", file)?.clone()),
        ];
        all.push((src, Parts { file: file.to_string(), parts, track }));
    }
    let (_, first) = &all[0];
    let mut diffs = Vec::new();
    for (_, other) in &all[1..] {
        let mut d = Vec::new();
        for ((name, a), (_, b)) in first.parts.iter().zip(&other.parts) {
            differences(name, a, b, &mut d, 8);
        }
        if !d.is_empty() {
            diffs.push(format!("{} vs {}: {}", first.file, other.file, d.join(", ")));
        }
    }
    if !diffs.is_empty() {
        let names: Vec<&str> = all.iter().map(|(_, p)| p.file.as_str()).collect();
        return Err(err(format!(
            "the result files {} disagree, so no report can state their inputs: {}; write each run to its own folder",
            names.join(", "),
            diffs.join("; ")
        )));
    }
    let pick = |name: &str| -> &Parts { all.iter().find(|(_, p)| p.file == name).map(|(_, p)| p).unwrap_or(&all[0].1) };
    let base = pick("summary.json");
    let get = |name: &str| base.parts.iter().find(|(n, _)| *n == name).map(|(_, v)| v.clone()).expect("part");
    let parse = |what: &str| format!("{}: provenance.inputs.{what}", base.file);
    let vehicle: VehicleParams =
        serde_json::from_value(get("vehicle")).map_err(|e| err(format!("{}: {e}", parse("vehicle"))))?;
    let track: TrackParams =
        serde_json::from_value(base.track.clone()).map_err(|e| err(format!("{}: {e}", parse("track"))))?;
    let solver: SolverParams =
        serde_json::from_value(get("solver")).map_err(|e| err(format!("{}: {e}", parse("solver"))))?;
    // The standard drawn: the envelope's (what its A* were searched against) when there is one.
    let std_src = if all.iter().any(|(_, p)| p.file == "envelope.json") { pick("envelope.json") } else { base };
    let standard_value = std_src.parts.iter().find(|(n, _)| *n == "standard").map(|(_, v)| v.clone()).expect("part");
    let standard: Standard = serde_json::from_value(standard_value)
        .map_err(|e| err(format!("{}: provenance.inputs.standard: {e}", std_src.file)))?;
    Ok(FolderInputs {
        vehicle,
        track,
        solver,
        standard,
        rail: get("rail"),
        sources: all.into_iter().map(|(s, _)| s).collect(),
    })
}

/// The columns of an `envelope.csv` row that identify a point and its result.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct CsvPoint {
    /// Speed (km/h).
    pub speed_km_h: f64,
    /// Wavelength (m).
    pub wavelength_m: f64,
    /// Trough position 1..8.
    pub position: u32,
    /// A* (mm); empty allowed (a row without a result value).
    pub allowable_amplitude_mm: Option<f64>,
    /// Governing criterion.
    pub governing: String,
    /// Search status.
    pub status: String,
}

/// The files of a `simulate` folder must be one run's: `timeseries.csv` non-empty, from the
/// first step, one recorded interval (`--record-every` steps) apart, ending within one interval
/// of the run's end, with the car where its speed puts it; the static files there exactly when
/// the track is flexible. A file of another run, cut short or garbled is refused. (With
/// `solver.ca_substeps` > 1 the recorded steps are not equally spaced: only the ends are
/// checked.)
pub fn check_simulation_files(f: &super::assemble::SimulationFiles) -> Result<(), FolderError> {
    let which = "timeseries.csv and summary.json disagree";
    let v = &f.summary;
    let num = |x: &Value, k: &str| x[k].as_f64().ok_or_else(|| err(format!("summary.json: no number `{k}`")));
    let (dt, duration, speed, x0) =
        (num(v, "dt_s")?, num(v, "duration_s")?, num(v, "speed_km_h")? / 3.6, num(v, "car_start_m")?);
    let inputs = &v["provenance"]["inputs"];
    let every = inputs["scenario"]["record_every"].as_f64().unwrap_or(1.0);
    let uniform = inputs["solver"]["ca_substeps"].as_u64().unwrap_or(1) <= 1;
    let interval = every * dt;
    let t = &f.timeseries;
    let (Some(first), Some(last)) = (t.first(), t.last()) else {
        return Err(err("timeseries.csv holds no rows".into()));
    };
    let close = |a: f64, b: f64, scale: f64| (a - b).abs() <= 1e-6 * scale;
    if uniform {
        if !close(first.t_s, dt, dt) {
            return Err(err(format!(
                "{which}: the series starts at {} s; the run's first step is at {dt} s",
                first.t_s
            )));
        }
        if let Some((i, _)) = t.windows(2).enumerate().find(|(_, w)| !close(w[1].t_s - w[0].t_s, interval, dt)) {
            return Err(err(format!(
                "{which}: rows {} and {} (lines {} and {}) are not one recorded interval ({interval} s) apart",
                i + 1,
                i + 2,
                i + 2,
                i + 3
            )));
        }
    }
    if !(last.t_s <= duration + 1e-6 * dt && duration - last.t_s < interval + 1e-6 * dt) {
        return Err(err(format!(
            "{which}: the series ends at {} s, the run at {duration} s (one row every {interval} s); they come from \
             different runs or the file is cut short",
            last.t_s
        )));
    }
    if let Some(r) = t.iter().find(|r| !close(r.car_x_m, x0 + speed * r.t_s, 1.0)) {
        return Err(err(format!(
            "{which}: at {} s the car is at {} m, where {} km/h from {x0} m puts it at {} m",
            r.t_s,
            r.car_x_m,
            speed * 3.6,
            x0 + speed * r.t_s
        )));
    }
    let rigid = v["rigid_track"].as_bool().unwrap_or(false);
    if f.statics.is_some() == rigid {
        return Err(err(format!(
            "the static track files (static_fasteners.csv, static_supports.csv) {} for a {} track",
            if rigid { "are there" } else { "are missing" },
            if rigid { "rigid" } else { "flexible" }
        )));
    }
    Ok(())
}

/// `envelope.csv` must hold the points of `envelope.json`, row for row.
pub fn check_envelope_csv(rows: &[CsvPoint], points: &[PointResult]) -> Result<(), FolderError> {
    let which = "envelope.csv and envelope.json disagree";
    if rows.len() != points.len() {
        return Err(err(format!(
            "{which}: {} rows vs {} points; they come from different runs (write each run to its own folder)",
            rows.len(),
            points.len()
        )));
    }
    for (i, (r, p)) in rows.iter().zip(points).enumerate() {
        let same = r.speed_km_h == p.speed_km_h
            && r.wavelength_m == p.wavelength_m
            && r.position == p.position
            && r.allowable_amplitude_mm.is_none_or(|a| a == p.allowable_amplitude_mm)
            && r.governing == p.governing
            && r.status == status_name(p.status);
        if !same {
            return Err(err(format!(
                "{which} at row {} (line {}): csv {} km/h, λ {} m, position {}, A* {} mm, {} / {}; json {} km/h, λ {} m, position {}, A* {} mm, {} / {}; they come from different runs",
                i + 1,
                i + 2,
                r.speed_km_h,
                r.wavelength_m,
                r.position,
                r.allowable_amplitude_mm.map_or("(empty)".into(), |a| a.to_string()),
                r.governing,
                r.status,
                p.speed_km_h,
                p.wavelength_m,
                p.position,
                p.allowable_amplitude_mm,
                p.governing,
                status_name(p.status)
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::provenance::Provenance;
    use serde_json::json;

    fn file(track_thickness: f64, extra: &str) -> Value {
        let mut track = serde_json::to_value(TrackParams::default()).unwrap();
        track["base"]["thickness_m"] = json!(track_thickness);
        let inputs = json!({
            "vehicle": VehicleParams::default(),
            "track": track,
            "solver": SolverParams::default(),
            "standard": {"name": "x"},
            "standards": [{"name": "x"}],
            "rail": {"irregularity": null, "extra": extra},
        });
        let p = Provenance::new(vec!["slabsettle".into()], &inputs).unwrap();
        json!({ "provenance": p })
    }

    #[test]
    fn agreeing_files_give_their_inputs() {
        let (a, b) = (file(0.35, ""), file(0.35, ""));
        let f = folder_inputs(&[("summary.json", &a), ("summary.json", &b)]).unwrap();
        assert_eq!(f.track.base.thickness_m, 0.35);
        assert_eq!(f.standard.name, "x");
        assert_eq!(f.sources.len(), 2);
    }

    #[test]
    fn disagreeing_files_are_refused_with_the_difference() {
        let (a, b) = (file(0.35, ""), file(0.3, ""));
        let e = folder_inputs(&[("summary.json", &a), ("check.json", &b)]).unwrap_err().0;
        assert!(e.contains("track.base.thickness_m: 0.35 vs 0.3"), "{e}");
        assert!(e.contains("summary.json") && e.contains("check.json"), "{e}");
        let (a, b) = (file(0.3, "a"), file(0.3, "b"));
        let e = folder_inputs(&[("summary.json", &a), ("summary.json", &b)]).unwrap_err().0;
        assert!(e.contains("rail.extra"), "{e}");
    }

    #[test]
    fn missing_or_edited_provenance_is_refused() {
        let e = folder_inputs(&[("summary.json", &json!({"speed_km_h": 300.0}))]).unwrap_err().0;
        assert!(e.contains("summary.json has no provenance"), "{e}");
        let mut a = file(0.3, "");
        a["provenance"]["inputs"]["track"]["base"]["thickness_m"] = json!(0.4);
        let e = folder_inputs(&[("summary.json", &a)]).unwrap_err().0;
        assert!(e.contains("inputs were edited"), "{e}");
    }
}
