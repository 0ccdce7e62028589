//! Reading a settlement profile from CSV text: a header row naming the columns, then one point
//! per row. Every refusal names the line (1-based, the header is line 1).

use super::ProfileError;

/// Most data rows of a profile (1 km at 1 mm spacing).
pub const MAX_PROFILE_ROWS: usize = 1_000_000;

/// Read the points of a profile CSV as (line, chainage m, settlement m): the chainage column
/// `xcol` in m, the settlement column `zcol` in mm (positive downward). The two columns must
/// be distinct and each named exactly once in the header; every value must be a finite number.
/// Fields are separated by `delimiter` (`b','` for CSV).
pub fn read_profile_csv(
    bytes: &[u8],
    xcol: &str,
    zcol: &str,
    delimiter: u8,
) -> Result<Vec<(usize, f64, f64)>, ProfileError> {
    let bad = |line: usize, message: String| ProfileError { line, message };
    if xcol == zcol {
        return Err(bad(
            1,
            format!("the chainage and the settlement column are both `{xcol}` (--chainage-col / --settlement-col)"),
        ));
    }
    let mut rdr =
        csv::ReaderBuilder::new().has_headers(true).delimiter(delimiter).trim(csv::Trim::All).from_reader(bytes);
    let headers = rdr.headers().map_err(|e| bad(1, format!("bad header: {e}")))?.clone();
    let find = |name: &str| {
        let mut at = headers.iter().enumerate().filter(|(_, h)| *h == name).map(|(i, _)| i);
        match (at.next(), at.next()) {
            (Some(i), None) => Ok(i),
            (Some(i), Some(j)) => {
                Err(bad(1, format!("column `{name}` appears twice in the header (columns {} and {})", i + 1, j + 1)))
            }
            (None, _) => Err(bad(
                1,
                format!(
                    "no column `{name}` in the header ({}); name the columns with --chainage-col / --settlement-col",
                    headers.iter().collect::<Vec<_>>().join(", ")
                ),
            )),
        }
    };
    let (ix, iz) = (find(xcol)?, find(zcol)?);
    let mut out = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line() as usize);
            bad(line, e.to_string())
        })?;
        let line = rec.position().map_or(0, |p| p.line()) as usize;
        if out.len() == MAX_PROFILE_ROWS {
            return Err(bad(
                line,
                format!("more than {MAX_PROFILE_ROWS} points: not a settlement profile of one site"),
            ));
        }
        // A field over several lines is an unclosed quote in any column, which swallows the
        // rest of the file (its points would silently be lost).
        if let Some((i, s)) = rec.iter().enumerate().find(|(_, s)| s.contains(['\n', '\r'])) {
            let name = headers.get(i).unwrap_or("?");
            return Err(bad(
                line,
                format!(
                    "the value in column `{name}` runs over {} lines (`{}`): a quote (\") opened here is not closed",
                    s.lines().count(),
                    shown(s)
                ),
            ));
        }
        let field = |i: usize, name: &str| -> Result<f64, ProfileError> {
            let s = rec.get(i).unwrap_or("");
            if s.is_empty() {
                return Err(bad(line, format!("missing value in column `{name}`")));
            }
            let v: f64 =
                s.parse().map_err(|_| bad(line, format!("`{}` in column `{name}` is not a number", shown(s))))?;
            if !v.is_finite() {
                return Err(bad(line, format!("`{s}` in column `{name}` is not a finite number")));
            }
            Ok(v)
        };
        let (x, z_mm) = (field(ix, xcol)?, field(iz, zcol)?);
        let z = z_mm / 1e3;
        if !z.is_finite() {
            return Err(bad(line, format!("`{z_mm}` in column `{zcol}` is not a finite number")));
        }
        out.push((line, x, z));
    }
    Ok(out)
}

/// A field as quoted in a message: its first 40 characters, then how many more there are.
fn shown(s: &str) -> String {
    let first: String = s.chars().take(40).collect::<String>().replace(['\n', '\r'], "⏎");
    match s.chars().count() {
        n if n > 40 => format!("{first}… ({} more characters)", n - 40),
        _ => first,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// An unclosed quote swallows the rest of the file into one field: the message says so
    /// and quotes 40 characters of it, not the whole file (it once quoted 218 kB).
    #[test]
    fn an_unclosed_quote_is_named_and_the_field_shortened() {
        let mut text = String::from("chainage_m,settlement_mm\n0,0\n0.5,\"0.6699\n");
        for i in 2..20_000 {
            text.push_str(&format!("{}.0,0.0\n", i));
        }
        let e = read_profile_csv(text.as_bytes(), "chainage_m", "settlement_mm", b',').unwrap_err();
        assert_eq!(e.line, 3, "{e}");
        assert!(e.message.contains("quote (\") opened here is not closed"), "{e}");
        assert!(e.message.len() < 300, "{} bytes", e.message.len());
        // In a column the check does not read, too (the profile was cut there and passed).
        let mut noted = String::from("chainage_m,settlement_mm,note\n0,0,a\n0.5,0.1,\"open\n");
        for i in 2..60 {
            noted.push_str(&format!("{}.0,0.0,x\n", i));
        }
        let e = read_profile_csv(noted.as_bytes(), "chainage_m", "settlement_mm", b',').unwrap_err();
        assert!(e.line == 3 && e.message.contains("column `note`") && e.message.contains("not closed"), "{e}");
        let long = format!("chainage_m,settlement_mm\n0,{}\n", "x".repeat(5000));
        let e = read_profile_csv(long.as_bytes(), "chainage_m", "settlement_mm", b',').unwrap_err();
        assert!(e.message.contains("4960 more characters") && e.message.len() < 300, "{e}");
    }

    #[test]
    fn a_column_named_twice_or_both_roles_in_one_column_is_refused() {
        let e =
            read_profile_csv(b"chainage_m,settlement_mm,settlement_mm\n0,1,2\n", "chainage_m", "settlement_mm", b',')
                .unwrap_err();
        assert_eq!(e.line, 1);
        assert!(e.message.contains("appears twice"), "{e}");
        let e = read_profile_csv(b"chainage_m,settlement_mm\n0,1\n", "chainage_m", "chainage_m", b',').unwrap_err();
        assert!(e.message.contains("both `chainage_m`"), "{e}");
    }

    #[test]
    fn rows_are_read_with_their_lines() {
        let p = read_profile_csv(b"settlement_mm, chainage_m\n1.5,0\n 2 , 0.5\n", "chainage_m", "settlement_mm", b',')
            .unwrap();
        assert_eq!(p, vec![(2, 0.0, 1.5e-3), (3, 0.5, 2e-3)]);
        let e = read_profile_csv(b"chainage_m,settlement_mm\n0,1\n1,nan\n", "chainage_m", "settlement_mm", b',')
            .unwrap_err();
        assert_eq!(e.line, 3);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

        /// Arbitrary bytes never panic, and whatever is accepted is finite.
        #[test]
        fn arbitrary_bytes_never_panic_nor_yield_nan(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
            if let Ok(points) = read_profile_csv(&bytes, "chainage_m", "settlement_mm", b',') {
                prop_assert!(points.iter().all(|p| p.1.is_finite() && p.2.is_finite()));
                if let Ok(p) = super::super::Profile::new(&points, &super::super::ProfileRules::default()) {
                    prop_assert!(p.chainage_m.iter().chain(&p.settlement_m).all(|v| v.is_finite()));
                }
            }
        }

        /// Arbitrary numbers (any f64, written as Rust prints them, with NaN and infinities)
        /// never panic; an accepted profile holds only finite values; and a refusal names a line.
        #[test]
        fn arbitrary_numbers_never_panic_nor_yield_nan(rows in proptest::collection::vec((any::<f64>(), any::<f64>()), 0..40)) {
            let mut text = String::from("chainage_m,settlement_mm\n");
            for (x, z) in &rows {
                text.push_str(&format!("{x},{z}\n"));
            }
            match read_profile_csv(text.as_bytes(), "chainage_m", "settlement_mm", b',') {
                Ok(points) => {
                    prop_assert_eq!(points.len(), rows.len());
                    prop_assert!(points.iter().all(|p| p.1.is_finite() && p.2.is_finite()));
                    if let Ok(p) = super::super::Profile::new(&points, &super::super::ProfileRules::default()) {
                        prop_assert!(p.length_m().is_finite());
                    }
                }
                Err(e) => prop_assert!(e.line >= 2, "{}", e),
            }
        }

        /// Ordinary profiles, densely sampled and ordered, are accepted and read back exactly.
        #[test]
        fn ordinary_profiles_read_back(z in proptest::collection::vec(-400.0f64..400.0, 2..60)) {
            let mut text = String::from("chainage_m,settlement_mm\n");
            for (i, v) in z.iter().enumerate() {
                text.push_str(&format!("{},{v}\n", i as f64 * 0.5));
            }
            let points = read_profile_csv(text.as_bytes(), "chainage_m", "settlement_mm", b',').unwrap();
            prop_assert!(points.iter().zip(&z).all(|(p, v)| p.2 == v / 1e3));
        }
    }
}
