//! The result files of a settlement check: `check.json` ([`CheckJson`]: the
//! [`crate::check::CheckResult`] fields and the provenance) and the text of `check.md`.

use std::fmt::Write as _;

use serde::Serialize;

use crate::check::{CheckResult, Exceedance, Profile};
use crate::criteria::Standard;
use crate::provenance::Provenance;

/// `check.json`: the [`CheckResult`] fields at the top level, in their order, then the
/// `provenance` block (the complete effective inputs, the profile file's name and content hash
/// among them).
#[derive(Debug, Clone, Serialize)]
pub struct CheckJson<'a> {
    /// The check's result.
    #[serde(flatten)]
    pub result: &'a CheckResult,
    /// Where the result comes from.
    pub provenance: &'a Provenance,
}

/// `exceedances.csv`: every zone of the line where a criterion fails (the header alone when
/// none does).
pub fn exceedances_csv(z: &[Exceedance]) -> Vec<u8> {
    let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
    w.write_record([
        "chainage_from_m",
        "chainage_to_m",
        "speed_km_h",
        "standard",
        "criterion",
        "value",
        "limit",
        "unit",
        "margin",
        "beyond_profile",
    ])
    .expect("in-memory CSV");
    for e in z {
        w.serialize(e).expect("in-memory CSV");
    }
    w.into_inner().expect("in-memory CSV")
}

/// The windows and the screen in words, for check.md.
fn line_markdown(r: &CheckResult) -> String {
    let mut s = String::new();
    let n = r.windows.len();
    if n > 1 {
        let _ = writeln!(
            s,
            "Line: {n} overlapping windows of {} m, stitched by chainage (each window owns the chainage from the run-out \
             after its start to a vehicle length before its end). {} window × speed runs simulated, {} screened.\n",
            r.window_m, r.windows_simulated, r.windows_screened
        );
    }
    let rough: Vec<String> = r
        .windows
        .iter()
        .flat_map(|w| {
            [(w.start_departure_mm, "start", w.from_m), (w.end_departure_mm, "end", w.to_m)]
                .into_iter()
                .filter(|d| d.0 > 1e3 * crate::check::line::CUT_TOLERANCE_M)
                .map(move |(d, which, c)| format!("window {} {which} at {c:.1} m ({d:.2} mm)", w.index))
        })
        .collect();
    if !rough.is_empty() {
        let _ = writeln!(
            s,
            "Cuts where no flat point was found (the profile cut off departs from the held end value by more than {} mm \
             within a base section; a longer --window may avoid them): {}.\n",
            1e3 * crate::check::line::CUT_TOLERANCE_M,
            rough.join(", ")
        );
    }
    let _ = writeln!(
        s,
        "Alignment with the joints: {}.\n",
        match r.joint_chainage_m {
            Some(x) =>
                format!("a base-section joint at chainage {x} m (--joint-chainage), the others every base section"),
            None if r.alignments.len() > 1 =>
                "not given: the worst of the 8 alignments across a base section governs".to_string(),
            None => "the profile start at the given --offset".to_string(),
        }
    );
    match &r.screening {
        Some(t) => {
            let _ = writeln!(
                s,
                "Screening: a window is not simulated at a speed when, at every wavelength λ of the design table, its largest \
                 mid-chord offset (sag or hog) over a chord λ is below {} × the design value A*(λ) of that speed; source: {}.\n",
                t.factor, t.source
            );
            let _ = writeln!(s, "| speed (km/h) | bound per λ: λ m → {} × A* (mm) |\n|---:|---|", t.factor);
            for sp in &t.speeds {
                let b: Vec<String> = sp.design_mm.iter().map(|(l, a)| format!("{l} → {:.2}", t.factor * a)).collect();
                let _ = writeln!(s, "| {} | {} |", sp.speed_km_h, b.join(", "));
            }
            let _ = writeln!(s);
        }
        None if r.windows.len() == 1 => {
            let _ = writeln!(s, "Screening: not applied (the profile fits one window, which is always simulated).\n");
        }
        None => {
            let _ = writeln!(
                s,
                "Screening: off — every window simulated (`--screen none`, or `--screen auto` with inputs other than the \
                 built-in vehicle, track, solver and china-hsr on smooth rail, for which the committed envelope's design \
                 table holds: pass `--screen design_table.csv` of an envelope of these inputs to screen).\n"
            );
        }
    }
    if !r.exceedances.is_empty() {
        let _ = writeln!(s, "## Zones that fail\n\n| from (m) | to (m) | speed (km/h) | standard | criterion | value | limit | margin |\n|---:|---:|---:|---|---|---:|---:|---:|");
        for e in &r.exceedances {
            let _ = writeln!(
                s,
                "| {:.2} | {:.2}{} | {} | {} | {} | {:.4} {} | {} {} | {:.1} % |",
                e.chainage_from_m,
                e.chainage_to_m,
                if e.beyond_profile { " †" } else { "" },
                e.speed_km_h,
                e.standard,
                e.criterion,
                e.value,
                e.unit,
                e.limit,
                e.unit,
                100.0 * e.margin
            );
        }
        if r.exceedances.iter().any(|e| e.beyond_profile) {
            let _ = writeln!(
                s,
                "\n† The zone reaches beyond the measured profile, where the track is held at the profile's end value: \
                 the vehicle still responds there to the settlement it has just passed (or, with rail irregularity \
                 samples, to the rail alone). Column `beyond_profile` of exceedances.csv."
            );
        }
        let _ = writeln!(s);
    }
    s
}

/// PASS or FAIL.
pub fn verdict(pass: bool) -> &'static str {
    if pass {
        "PASS"
    } else {
        "FAIL"
    }
}

/// `check.md`: the profile (`name`: the file it was read from), the geometric criteria and one
/// table per speed.
pub fn markdown(name: &str, standards: &[Standard], profile: &Profile, r: &CheckResult) -> String {
    let mut s = String::new();
    let zmax = profile.settlement_m.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let _ = writeln!(s, "# Settlement check — {name}\n");
    let _ = writeln!(
        s,
        "Profile: {} points over {:.3} m, largest settlement {:.2} mm. Standards: {}. {} Model: {} base sections. {} solver runs.\n",
        profile.chainage_m.len(),
        profile.length_m(),
        zmax * 1e3,
        standards.iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join(", "),
        if r.alignments.len() > 1 {
            format!(
                "Alignments tried: {} (start of the profile, or of each window, on the model, m; position 1–8 across the \
                 settlement base section, about 2.15 m apart — alignments in between are not tried).",
                r.alignments
                    .iter()
                    .map(|a| format!("{}: {:.3}", a.position, a.profile_start_m))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        } else {
            format!(
                "Profile start on the model: {:.3} m{}.",
                r.alignments.first().map_or(f64::NAN, |a| a.profile_start_m),
                if r.windows.len() > 1 { " (the first window; the others follow the joints)" } else { "" }
            )
        },
        r.base_sections,
        r.runs
    );
    s.push_str(&line_markdown(r));
    if !r.geometric.is_empty() {
        let _ = writeln!(s, "## Geometric criteria (any speed)\n");
        let _ =
            writeln!(s, "| standard | criterion | value | limit | margin | verdict |\n|---|---|---:|---:|---:|---|");
        for g in &r.geometric {
            let (st, c) = (&g.standard, &g.result);
            let _ = writeln!(
                s,
                "| {st} | {} ({}) | {:.3} {} | {} {} | {:.1} % | {} |",
                c.id,
                c.metric,
                c.value.unwrap_or(f64::NAN),
                c.unit,
                c.limit,
                c.unit,
                100.0 * c.margin.unwrap_or(f64::NAN),
                verdict(c.pass)
            );
        }
        let _ = writeln!(s);
    }
    for &v in &r.speeds_km_h {
        let rows: Vec<_> = r.dynamic.iter().filter(|d| d.speed_km_h == v).collect();
        if rows.is_empty() {
            continue;
        }
        let _ = writeln!(s, "## {v} km/h\n");
        let _ = writeln!(s, "| standard | criterion | value | limit | margin | verdict | governing alignment |\n|---|---|---:|---:|---:|---|---|");
        for d in rows {
            let c = &d.result;
            let al = if d.screened {
                "every window screened".to_string()
            } else if d.position > 0 {
                format!("position {} (start {:.3} m)", d.position, d.profile_start_m)
            } else {
                format!("start {:.3} m", d.profile_start_m)
            };
            let al = match (r.windows.len() > 1, d.window, d.chainage_m) {
                (true, Some(w), Some(c)) => format!("{al}, window {w}, peak at chainage {c:.2} m"),
                _ => al,
            };
            let al = match d.median_value {
                Some(m) => format!("{al}; median over samples {m:.4} {}", c.unit),
                None => al,
            };
            let al = match d.samples {
                Some(st) => format!(
                    "{al}; {:.0} % of {} samples pass, margins median {:.1} %, worst {:.1} %",
                    100.0 * st.pass_fraction,
                    st.count,
                    100.0 * st.median_margin,
                    100.0 * st.worst_margin
                ),
                None => al,
            };
            // A processed criterion: the raw peak beside the processed value judged.
            let raw = match &c.processing {
                Some(p) => {
                    format!(" (raw peak {}; processed: {p})", c.raw_value.map_or("n/a".into(), |x| format!("{x:.4}")))
                }
                None => String::new(),
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} {}{raw} | {:.4} {} | {} | {} | {al} |",
                d.standard,
                c.id,
                c.value.map_or("n/a".into(), |x| format!("{x:.4}")),
                c.unit,
                c.limit,
                c.unit,
                c.margin.map_or("n/a".into(), |m| format!("{:.1} %", 100.0 * m)),
                verdict(c.pass)
            );
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(
        s,
        "**Highest speed up to which every criterion passes (every checked speed up to it passes): {}.** Overall: {}.",
        r.highest_passing_speed_km_h.map_or("none of the speeds checked".to_string(), |v| format!("{v} km/h")),
        if r.all_pass { "PASS at every speed" } else { "FAIL" }
    );
    if !r.geometric.iter().all(|g| g.result.pass) && r.dynamic.iter().any(|_| true) {
        let _ = writeln!(
            s,
            "The geometric criteria fail whatever the speed; the dynamic criteria alone pass up to {}.",
            r.highest_dynamic_passing_speed_km_h
                .map_or("none of the speeds checked".to_string(), |v| format!("{v} km/h"))
        );
    }
    s
}
