//! Known envelope points, re-computed and compared (`slabsettle envelope --expect FILE`): a
//! regression check of A* for a user's CI. The file is an `envelope.csv` of an earlier run or a
//! hand-written subset with the columns `speed_km_h`, `wavelength_m`, `position`,
//! `allowable_amplitude_mm` (mm) and, optionally, `governing` and `status`.

use serde::Serialize;

use super::march::SearchStatus;
use super::PointResult;

/// One expected point, with the line of the file it came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Expected {
    /// Line of the file (1 = the header).
    pub line: usize,
    /// Train speed (km/h).
    pub speed_km_h: f64,
    /// Settlement wavelength (m).
    pub wavelength_m: f64,
    /// Trough position 1..8.
    pub position: u32,
    /// Expected first-exceedance A* (mm).
    pub allowable_amplitude_mm: f64,
    /// Expected governing criterion (empty or absent: not compared).
    pub governing: Option<String>,
    /// Expected search status (absent: not compared).
    pub status: Option<SearchStatus>,
}

/// A bad expectation file: the line (1 = header) and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {message}")]
pub struct ExpectError {
    /// Line of the file.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

/// Most points one expectation file may hold.
pub const MAX_EXPECTED: usize = 10_000;

/// Read an expectation file (CSV with a header row). Every row must name a distinct point.
pub fn read_expected(bytes: &[u8]) -> Result<Vec<Expected>, ExpectError> {
    let bad = |line: usize, message: String| ExpectError { line, message };
    let mut rdr = csv::ReaderBuilder::new().has_headers(true).trim(csv::Trim::All).from_reader(bytes);
    let headers = rdr.headers().map_err(|e| bad(1, format!("bad header: {e}")))?.clone();
    let col = |name: &str| headers.iter().position(|h| h == name);
    let need = |name: &str| col(name).ok_or_else(|| bad(1, format!("the header has no `{name}` column")));
    let (cv, cl, cp, ca) =
        (need("speed_km_h")?, need("wavelength_m")?, need("position")?, need("allowable_amplitude_mm")?);
    let (cg, cs) = (col("governing"), col("status"));
    // envelope.csv leaves A* empty where the search did not converge and gives the bracket end
    // in its own column.
    let bounds = [col("allowable_at_least_mm"), col("fails_at_min_mm")];
    let mut out: Vec<Expected> = Vec::new();
    let mut seen: std::collections::HashMap<(u64, u64, u32), usize> = std::collections::HashMap::new();
    for (i, rec) in rdr.records().enumerate() {
        let line = i + 2;
        let rec = rec.map_err(|e| bad(line, e.to_string()))?;
        let field = |c: usize, name: &str| rec.get(c).ok_or_else(|| bad(line, format!("no `{name}` field")));
        let num = |c: usize, name: &str| -> Result<f64, ExpectError> {
            let s = field(c, name)?;
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(bad(line, format!("`{name}` must be a finite number, got {s:?}"))),
            }
        };
        let position = field(cp, "position")?;
        let position: u32 = match position.parse() {
            Ok(p) if (1..=8).contains(&p) => p,
            _ => return Err(bad(line, format!("`position` must be an integer 1..8, got {position:?}"))),
        };
        let status = match cs.map(|c| field(c, "status")).transpose()? {
            None | Some("") => None,
            Some(s) => Some(serde_json::from_value::<SearchStatus>(serde_json::Value::String(s.to_string())).map_err(
                |_| bad(line, format!("`status` must be converged, fails_at_min or passes_at_max, got {s:?}")),
            )?),
        };
        let e = Expected {
            line,
            speed_km_h: num(cv, "speed_km_h")?,
            wavelength_m: num(cl, "wavelength_m")?,
            position,
            allowable_amplitude_mm: match field(ca, "allowable_amplitude_mm")? {
                "" => match bounds.iter().flatten().find(|&&c| rec.get(c).is_some_and(|v| !v.is_empty())) {
                    Some(&c) => num(c, headers.get(c).unwrap_or("bound"))?,
                    None => return Err(bad(line, "`allowable_amplitude_mm` is empty and no bound is given".into())),
                },
                _ => num(ca, "allowable_amplitude_mm")?,
            },
            governing: cg.map(|c| field(c, "governing")).transpose()?.filter(|g| !g.is_empty()).map(str::to_string),
            status,
        };
        if let Some(first) = seen.insert(e.key(), line) {
            return Err(bad(line, format!("the point {} is listed twice (also on line {first})", e.name())));
        }
        if out.len() == MAX_EXPECTED {
            return Err(bad(line, format!("more than {MAX_EXPECTED} points")));
        }
        out.push(e);
    }
    if out.is_empty() {
        return Err(bad(1, "no points listed".into()));
    }
    Ok(out)
}

impl Expected {
    fn key(&self) -> (u64, u64, u32) {
        (self.speed_km_h.to_bits(), self.wavelength_m.to_bits(), self.position)
    }

    /// "300 km/h λ 8 m position 1".
    pub fn name(&self) -> String {
        format!("{} km/h λ {} m position {}", self.speed_km_h, self.wavelength_m, self.position)
    }
}

/// An expected point against its recomputed result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// What was expected.
    pub expected: Expected,
    /// A* now (mm).
    pub allowable_amplitude_mm: f64,
    /// Governing criterion now.
    pub governing: String,
    /// Status now.
    pub status: SearchStatus,
    /// A* now − expected (mm).
    pub moved_mm: f64,
    /// Within the tolerance, same governing criterion and status (where given).
    pub agrees: bool,
    /// Why it does not agree (empty when it does).
    pub reason: String,
}

/// Compare a recomputed point with its expectation: A* within `tol_mm`, and the governing
/// criterion and the status equal where the expectation gives them.
pub fn compare(expected: &Expected, now: &PointResult, tol_mm: f64) -> Comparison {
    let moved = now.allowable_amplitude_mm - expected.allowable_amplitude_mm;
    let mut why = Vec::new();
    if moved.abs() > tol_mm {
        why.push(format!(
            "A* {:.3} → {:.3} mm ({moved:+.3} mm, beyond ±{tol_mm} mm)",
            expected.allowable_amplitude_mm, now.allowable_amplitude_mm
        ));
    }
    if let Some(g) = expected.governing.as_deref().filter(|g| *g != now.governing) {
        why.push(format!("governing criterion {} (was {g})", now.governing));
    }
    if let Some(s) = expected.status.filter(|s| *s != now.status) {
        why.push(format!("status {:?} (was {s:?})", now.status));
    }
    Comparison {
        expected: expected.clone(),
        allowable_amplitude_mm: now.allowable_amplitude_mm,
        governing: now.governing.clone(),
        status: now.status,
        moved_mm: moved,
        agrees: why.is_empty(),
        reason: why.join("; "),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_a_star_takes_its_bound() {
        let e = read_expected(
            b"speed_km_h,wavelength_m,position,allowable_amplitude_mm,allowable_at_least_mm,fails_at_min_mm,status\n\
              200,30,1,,60,,passes_at_max\n200,5,1,,,0,fails_at_min\n",
        )
        .unwrap();
        assert_eq!((e[0].allowable_amplitude_mm, e[1].allowable_amplitude_mm), (60.0, 0.0));
        let e = read_expected(b"speed_km_h,wavelength_m,position,allowable_amplitude_mm\n200,30,1,\n").unwrap_err();
        assert!(e.to_string().contains("line 2: `allowable_amplitude_mm` is empty"), "{e}");
    }

    const CSV: &[u8] = b"speed_km_h,wavelength_m,position,allowable_amplitude_mm,governing,status\n\
        300.0,8.0,1,17.5,wheel-load-reduction,converged\n350,10,4,6.25,,\n";

    #[test]
    fn reads_an_envelope_csv_subset() {
        let e = read_expected(CSV).unwrap();
        assert_eq!(e.len(), 2);
        assert_eq!((e[0].line, e[0].position, e[0].allowable_amplitude_mm), (2, 1, 17.5));
        assert_eq!(e[0].governing.as_deref(), Some("wheel-load-reduction"));
        assert_eq!(e[0].status, Some(SearchStatus::Converged));
        assert_eq!((e[1].governing.clone(), e[1].status), (None, None));
    }

    #[test]
    fn bad_files_name_the_line() {
        let cases: [(&[u8], &str); 6] = [
            (b"speed_km_h,wavelength_m,position\n300,8,1\n", "line 1: the header has no `allowable_amplitude_mm`"),
            (b"speed_km_h,wavelength_m,position,allowable_amplitude_mm\n300,8,9,1\n", "line 2: `position` must be"),
            (b"speed_km_h,wavelength_m,position,allowable_amplitude_mm\n300,8,1,nan\n", "line 2: `allowable"),
            (
                b"speed_km_h,wavelength_m,position,allowable_amplitude_mm\n300,8,1,1\n300.0,8,1,2\n",
                "line 3: the point 300 km/h λ 8 m position 1 is listed twice (also on line 2)",
            ),
            (b"speed_km_h,wavelength_m,position,allowable_amplitude_mm\n", "line 1: no points"),
            (
                b"speed_km_h,wavelength_m,position,allowable_amplitude_mm,status\n300,8,1,1,done\n",
                "line 2: `status` must be",
            ),
        ];
        for (bytes, msg) in cases {
            let e = read_expected(bytes).unwrap_err().to_string();
            assert!(e.starts_with(msg), "{e} vs {msg}");
        }
    }
}
