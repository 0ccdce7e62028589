//! Charts and report (issue "Charts and the report"): every chart is valid SVG with its
//! title and axis labels, no text is dropped on the way to PDF, the PDF has one page per
//! report page and its text contains the title and the standard's name.

use std::path::{Path, PathBuf};
use std::process::Command;

use slabsettle::report::{parse_svg, text_nodes};

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("report-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_slabsettle")).args(args).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
}

/// Parse every chart: valid SVG, every `<text>` kept by usvg with the embedded font, and the
/// expected titles and labels present.
fn check_charts(dir: &Path, expect: &[&str]) -> usize {
    let mut all = String::new();
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if name.starts_with("chart-") && name.ends_with(".svg") {
            let svg = std::fs::read_to_string(&p).unwrap();
            let tree = parse_svg(&svg).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(text_nodes(&tree), svg.matches("<text").count(), "{name}: text dropped");
            all.push_str(&svg);
            n += 1;
        }
    }
    for s in expect {
        assert!(all.contains(s), "no chart contains `{s}`");
    }
    n
}

/// Pages of a PDF written by pdf-writer (`/Type /Page` objects, not `/Pages`).
fn pdf_pages(pdf: &[u8]) -> usize {
    let s = String::from_utf8_lossy(pdf);
    s.matches("/Type /Page").count() - s.matches("/Type /Pages").count()
}

/// The PDF's text as pdftotext reads it, where poppler-utils is installed (a developer's
/// extra check; the tests need only the Rust toolchain).
fn pdf_text(pdf: &Path) -> Option<String> {
    let o = Command::new("pdftotext").arg(pdf).arg("-").output().ok()?;
    assert!(o.status.success());
    Some(String::from_utf8_lossy(&o.stdout).into_owned())
}

fn check_report(dir: &Path, standard: &str) {
    let svg = std::fs::read_to_string(dir.join("report.svg")).unwrap();
    let tree = parse_svg(&svg).unwrap();
    assert_eq!(text_nodes(&tree), svg.matches("<text").count(), "report.svg: text dropped");
    let pdf = std::fs::read(dir.join("report.pdf")).unwrap();
    assert!(pdf.starts_with(b"%PDF-"));
    // report.svg stacks the A4 pages: one nested page <svg> per page.
    let pages = svg.matches("<svg x=\"0\" y=\"").count();
    assert!(pages >= 1, "{pages}");
    assert_eq!(pdf_pages(&pdf), pages, "one PDF page per report page");
    // svg2pdf drops text silently when usvg has no font; text kept as text means an embedded
    // TrueType font with a ToUnicode map (the text stays extractable).
    let raw = String::from_utf8_lossy(&pdf);
    assert!(raw.contains("/FontFile2") && raw.contains("/ToUnicode"), "no embedded font: the PDF has no text");
    assert!(raw.contains("DejaVu"), "the embedded font is DejaVu Sans");
    match pdf_text(&dir.join("report.pdf")) {
        Some(text) => {
            assert!(text.contains("Allowable subgrade settlement report"), "{text}");
            assert!(text.contains(standard), "standard name missing from the PDF text");
        }
        None => eprintln!("pdftotext not installed: PDF text not read back (font embedding checked)"),
    }
}

#[test]
fn simulate_report() {
    let d = tmp("sim");
    run(&[
        "simulate",
        "--amplitude",
        "20",
        "--position",
        "8",
        "--record-every",
        "5",
        "--out",
        d.to_str().unwrap(),
        "--report",
    ]);
    let n = check_charts(
        &d,
        &[
            "Car body vertical acceleration",
            "acceleration (m/s²",
            "Wheel–rail forces",
            "wheel–rail force (kN)",
            "Static displacements before the train arrives",
            "Static fastener forces before the train arrives",
            "Gap between concrete base and settled subgrade",
            "settlement (mm)",
            "slab joints (thin) and base joints (thick)",
            "china-hsr",
        ],
    );
    assert_eq!(n, 5);
    check_report(&d, "china-hsr");
}

#[test]
fn envelope_and_check_reports() {
    let d = tmp("env");
    run(&[
        "envelope",
        "--speeds",
        "300",
        "--wavelengths",
        "8,20",
        "--positions",
        "1,8",
        "--amp-max",
        "30",
        "--tol",
        "2",
        "--out",
        d.to_str().unwrap(),
        "--report",
    ]);
    check_charts(
        &d,
        &[
            "Allowable settlement amplitude — china-hsr",
            "settlement wavelength λ (m)",
            "allowable amplitude A* (mm)",
            "A* (mm) by wavelength and trough position — 300 km/h",
            "marker: governed by",
        ],
    );
    check_report(&d, "china-hsr");
    let c = tmp("chk");
    let profile = format!("{}/tests/data/measured_like.csv", env!("CARGO_MANIFEST_DIR"));
    let o = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
        .args([
            "check",
            &profile,
            "--speeds",
            "300",
            "--standard",
            "japan-slab",
            "--out",
            c.to_str().unwrap(),
            "--report",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    check_charts(&c, &["Measured settlement profile", "chainage (m)", "300 km/h FAIL"]);
    check_report(&c, "japan-slab");
}
