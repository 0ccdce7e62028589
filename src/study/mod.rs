//! The studies as library functions that return their data (rows with units): the paper's
//! verification cases ([`verify`]), its parameter studies ([`amplitude`], [`wavelength`],
//! [`position`]), the [`convergence`] study and the [`sensitivity`] study. Each study's `render` turns its data into the
//! text of `study.csv`, the body of `study.md` and its charts (SVG); writing them out is the
//! caller's.

pub mod amplitude;
pub mod convergence;
pub mod position;
pub mod sensitivity;
pub mod verify;
pub mod wavelength;

use crate::error::SimError;
use crate::model::Settlement;
use crate::output::kmh_to_m_s;
use crate::search::trough_at_position;
use crate::solver::{simulate, Model, RunResult, Scenario};

/// Standard gravity (m/s²), for the 0.13 g car body acceleration limit the paper quotes.
pub const G: f64 = 9.80665;

/// A study rendered as text: `study.csv`, the body of `study.md` (before the caller's footer)
/// and the charts (`chart-01.svg`, …).
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// `study.csv`.
    pub csv: String,
    /// The markdown body of `study.md`.
    pub md: String,
    /// The charts (SVG), in order.
    pub charts: Vec<String>,
}

/// `study.csv` as it is written: with the csv crate (a field is quoted where it needs it).
pub(crate) struct CsvText(csv::Writer<Vec<u8>>);

impl CsvText {
    /// A table with these columns.
    pub(crate) fn new(header: &[&str]) -> Self {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(header).expect("in-memory CSV");
        Self(w)
    }

    /// One row, field by field.
    pub(crate) fn row<S: AsRef<[u8]>>(&mut self, fields: impl IntoIterator<Item = S>) {
        self.0.write_record(fields).expect("in-memory CSV");
    }

    /// The text.
    pub(crate) fn finish(self) -> String {
        String::from_utf8(self.0.into_inner().expect("in-memory CSV")).expect("UTF-8 fields")
    }
}

/// A cosine trough of `amplitude_mm` (mm) and `wavelength_m` (m) at trough position 1..8.
fn trough(model: &Model, position: u32, wavelength_m: f64, amplitude_mm: f64) -> Result<Settlement, SimError> {
    trough_at_position(model, wavelength_m, position, amplitude_mm)
}

/// One passage at `speed_km_h` (km/h) over a settlement, smooth rail, default scenario.
fn run(model: &Model, speed_km_h: f64, s: Settlement) -> Result<RunResult, SimError> {
    simulate(model, &Scenario::new(kmh_to_m_s(speed_km_h), s), &mut ())
}

/// The Table 1 case of Zhang, Burrow & Zhou: 350 km/h over a 20 m / 20 mm trough at position
/// 1 with one sample (random-number seed `seed`) of the German low-interference irregularity
/// over `band_m` (m), faded in over the 10 m ahead of the leading wheel.
fn table1_run(model: &Model, seed: u64, band_m: (f64, f64)) -> Result<RunResult, SimError> {
    let front = model.solver.car_start_m + model.vehicle.wheel_offsets_m()[0];
    let mut p = crate::model::RailProfile::zeros(0.0, model.layout.rail_length_m, 0.01);
    p.add_random(crate::model::Spectrum::GermanLow, band_m, seed, 2000, (front, front + 10.0));
    let mut sc = Scenario::new(kmh_to_m_s(350.0), trough(model, 1, 20.0, 20.0)?);
    sc.rail_profile = Some(std::sync::Arc::new(p));
    simulate(model, &sc, &mut ())
}

/// Random-number seeds of the Table 1 case's five irregularity samples (their median is the
/// middle one).
const TABLE1_SEEDS: std::ops::RangeInclusive<u64> = 1..=5;

/// The median of an odd number of values (the middle one).
fn median_odd(mut v: Vec<f64>) -> f64 {
    assert!(v.len() % 2 == 1, "median_odd of an even count");
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The common head of a study's markdown: title and the model's discretisation.
fn header(title: &str, model: &Model) -> String {
    format!(
        "# Study: {title}\n\nModel: default half CRH380A on the default CRTS I track (README, \"The model and its data\"), {}, \
         self-weight included, one-sided CA mortar and subgrade. The paper's own parameter set is not fully published, so \
         numbers are compared for trend and order of magnitude; differences are discussed below each table.\n\n",
        model.solver.describe()
    )
}

/// `study.json`, the companion of `study.csv`: the study's name, the provenance (the complete
/// effective inputs: vehicle, track, solver) and the rows of `study.csv` as objects keyed by
/// its column names (units in the names), in `columns` order.
#[derive(Debug, Clone, serde::Serialize)]
pub struct StudyJson<'a> {
    /// The study (`verify`, `amplitude`, …).
    pub study: &'a str,
    /// The columns of `study.csv`, in order.
    pub columns: Vec<String>,
    /// The rows of `study.csv`: numbers as numbers (integers as integers), empty cells as
    /// `null`, text as strings.
    pub rows: Vec<serde_json::Map<String, serde_json::Value>>,
    /// Where the result comes from.
    pub provenance: &'a crate::provenance::Provenance,
}

impl<'a> StudyJson<'a> {
    /// The record of a study from the text of its `study.csv`.
    pub fn new(
        study: &'a str,
        csv_text: &str,
        provenance: &'a crate::provenance::Provenance,
    ) -> Result<Self, csv::Error> {
        let mut r = csv::ReaderBuilder::new().has_headers(true).from_reader(csv_text.as_bytes());
        let columns: Vec<String> = r.headers()?.iter().map(str::to_string).collect();
        let mut rows = Vec::new();
        for rec in r.records() {
            let rec = rec?;
            let row = columns
                .iter()
                .zip(rec.iter())
                .map(|(k, v)| {
                    let value = if v.is_empty() {
                        serde_json::Value::Null
                    } else {
                        let number = match v.parse::<i64>() {
                            Ok(i) => Some(serde_json::Number::from(i)),
                            Err(_) => v.parse::<f64>().ok().and_then(serde_json::Number::from_f64),
                        };
                        number.map_or_else(|| serde_json::Value::String(v.to_string()), serde_json::Value::Number)
                    };
                    (k.clone(), value)
                })
                .collect();
            rows.push(row);
        }
        Ok(Self { study, columns, rows, provenance })
    }
}

#[cfg(test)]
mod json_tests {
    use super::*;

    #[test]
    fn study_json_keeps_the_rows_of_the_csv() {
        let p = crate::provenance::Provenance::new(vec!["slabsettle".into()], &serde_json::json!({"x": 1})).unwrap();
        let j = StudyJson::new("verify", "case,ours,paper,unit,n\njoint,105.5,,kN,3\n", &p).unwrap();
        assert_eq!(j.columns, ["case", "ours", "paper", "unit", "n"]);
        assert_eq!(serde_json::to_string(&j.rows[0]["n"]).unwrap(), "3");
        assert_eq!(j.rows.len(), 1);
        assert_eq!(j.rows[0]["case"], "joint");
        assert_eq!(j.rows[0]["ours"], 105.5);
        assert!(j.rows[0]["paper"].is_null());
        assert_eq!(j.rows[0]["unit"], "kN");
    }
}
