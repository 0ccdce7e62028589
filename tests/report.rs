//! Charts and report (issue "Charts and the report"): every chart is valid SVG with its
//! title and axis labels, no text is dropped on the way to PDF, the PDF has one page per
//! report page and its text, read back with lopdf (no system tools), is in the embedded subset
//! DejaVu Sans font and holds the title, the inputs, the standard and each page's own content.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

use lopdf::content::Content;
use lopdf::{Dictionary, Document, Encoding, Object};
use slabsettle::report::{parse_svg, text_nodes};

mod common;
use common::{tmp, COARSE_SOLVER};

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

fn deref<'a>(doc: &'a Document, o: &'a Object) -> &'a Object {
    match o {
        Object::Reference(id) => doc.get_object(*id).expect("dangling reference"),
        o => o,
    }
}

/// The text of one content stream and of the form XObjects it draws (svg2pdf puts each page
/// in a form), decoded through each font's ToUnicode map by lopdf. Glyphs are concatenated
/// as drawn, so the text of one SVG `<text>` element comes out contiguous. Every font that
/// shows text is recorded by its `BaseFont` name.
fn stream_text(
    doc: &Document,
    content: &[u8],
    res: &Dictionary,
    out: &mut String,
    fonts: &mut BTreeSet<String>,
    depth: usize,
) {
    assert!(depth < 16, "form XObjects nested too deep");
    let dict = |key: &[u8]| res.get(key).ok().map(|o| deref(doc, o).as_dict().expect("resource dictionary"));
    let (font_res, xobj_res) = (dict(b"Font"), dict(b"XObject"));
    let mut enc: Option<Encoding> = None;
    for op in Content::decode(content).expect("content stream").operations {
        match op.operator.as_str() {
            "Tf" => {
                let name = op.operands[0].as_name().unwrap();
                let font = deref(doc, font_res.expect("Tf without fonts").get(name).unwrap()).as_dict().unwrap();
                fonts.insert(String::from_utf8_lossy(font.get(b"BaseFont").unwrap().as_name().unwrap()).into_owned());
                enc = Some(font.get_font_encoding(doc).expect("font encoding"));
            }
            "Tj" | "TJ" => {
                let e = enc.as_ref().expect("text shown before Tf");
                let items = match &op.operands[0] {
                    Object::Array(a) => a.clone(),
                    o => vec![o.clone()],
                };
                for it in items {
                    if let Object::String(bytes, _) = it {
                        out.push_str(&Document::decode_text(e, &bytes).expect("decodable text"));
                    }
                }
            }
            "Do" => {
                let name = op.operands[0].as_name().unwrap();
                let s = deref(doc, xobj_res.expect("Do without XObjects").get(name).unwrap()).as_stream().unwrap();
                if s.dict.get(b"Subtype").and_then(|o| o.as_name()).ok() == Some(b"Form".as_slice()) {
                    let data = s.decompressed_content().unwrap_or_else(|_| s.content.clone());
                    let r = s.dict.get(b"Resources").ok().map(|r| deref(doc, r).as_dict().unwrap()).unwrap_or(res);
                    stream_text(doc, &data, r, out, fonts, depth + 1);
                }
            }
            _ => {}
        }
    }
}

/// The PDF read back with lopdf: the text of each page and the fonts that show it.
fn pdf_text(pdf: &[u8]) -> (Vec<String>, BTreeSet<String>) {
    let doc = Document::load_mem(pdf).expect("lopdf reads the PDF");
    let mut fonts = BTreeSet::new();
    let pages = doc
        .get_pages()
        .into_values()
        .map(|pid| {
            let page = doc.get_dictionary(pid).unwrap();
            let res = deref(&doc, page.get(b"Resources").unwrap()).as_dict().unwrap();
            let mut text = String::new();
            stream_text(&doc, &doc.get_page_content(pid), res, &mut text, &mut fonts, 0);
            text
        })
        .collect();
    (pages, fonts)
}

/// Check the report: SVG and PDF page counts agree, the PDF's text is real text in the subset
/// DejaVu font, and each of `expect` is on some page (`page` given: on that page, 1-based).
fn check_report(dir: &Path, expect: &[(Option<usize>, &str)]) {
    let svg = std::fs::read_to_string(dir.join("report.svg")).unwrap();
    let tree = parse_svg(&svg).unwrap();
    assert_eq!(text_nodes(&tree), svg.matches("<text").count(), "report.svg: text dropped");
    let pdf = std::fs::read(dir.join("report.pdf")).unwrap();
    assert!(pdf.starts_with(b"%PDF-"));
    // report.svg stacks the A4 pages: one nested page <svg> per page.
    let pages = svg.matches("<svg x=\"0\" y=\"").count();
    assert!(pages >= 1, "{pages}");
    // svg2pdf drops text silently when usvg has no font; text kept as text means an embedded
    // TrueType font with a ToUnicode map (the text stays extractable).
    let raw = String::from_utf8_lossy(&pdf);
    assert!(raw.contains("/FontFile2") && raw.contains("/ToUnicode"), "no embedded font: the PDF has no text");
    let (text, fonts) = pdf_text(&pdf);
    assert_eq!(text.len(), pages, "one PDF page per report page");
    assert!(!fonts.is_empty(), "no text in the PDF");
    for f in &fonts {
        // A subset font's name is six capitals, '+', the font's name: "ABCDEF+DejaVuSans".
        let (tag, name) = f.split_once('+').unwrap_or_else(|| panic!("font {f} is not a subset"));
        assert!(tag.len() == 6 && tag.bytes().all(|b| b.is_ascii_uppercase()), "subset tag of {f}");
        assert!(name.starts_with("DejaVuSans"), "text in {f}, not DejaVu Sans");
    }
    for (i, t) in text.iter().enumerate() {
        // The running header (its "ff" is one ligature glyph, mapped back to two letters).
        let head = "allowable subgrade differential settlement, CRTS I slab track";
        assert!(t.contains(head), "page {}: no header in {t:?}", i + 1);
        assert!(t.contains(&format!("page {}", i + 1)), "page {}: no page number in {t:?}", i + 1);
    }
    for &(page, s) in expect {
        match page {
            Some(p) => assert!(text[p - 1].contains(s), "page {p} lacks `{s}`: {:?}", text[p - 1]),
            None => assert!(text.iter().any(|t| t.contains(s)), "no page contains `{s}`: {text:?}"),
        }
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
    check_report(
        &d,
        &[
            (Some(1), "Allowable subgrade settlement report"),
            (Some(1), "Vehicle (half car, one rail): car body 21931.25 kg"),
            (Some(1), "static wheel load 68.75 kN"),
            (Some(1), "Rail: smooth (no irregularity, no local defects)."),
            (Some(1), "summary.json: slabsettle"),
            (Some(1), "Standard: china-hsr"),
            (Some(1), "[b] wheel-load-reduction: wheel_load_reduction ≤ 0.6"),
            (Some(1), "Simulation: 300 km/h, cosine trough λ = 20 m, A = 20 mm"),
            (Some(1), "wheel load reduction rate PD (-)"),
            (None, "Car body vertical acceleration"),
            (None, "Wheel–rail forces"),
            (None, "Static displacements before the train arrives"),
            (None, "Static fastener forces before the train arrives"),
            (None, "Gap between concrete base and settled subgrade"),
        ],
    );
}

/// `report` on a simulate folder whose files are not one run's is refused (exit 2, the
/// disagreement named), and the folder gets no report: an emptied, cut or foreign time series,
/// or a static file missing (each once gave a report drawn from that data, exit 0).
#[test]
fn a_simulate_folder_whose_files_disagree_gets_no_report() {
    let d = tmp("sim-bad");
    let (a, b) = (d.join("a"), d.join("b"));
    run(&["simulate", "--amplitude", "20", "--record-every", "5", "--out", a.to_str().unwrap()]);
    run(&["simulate", "--amplitude", "5", "--speed", "200", "--record-every", "5", "--out", b.to_str().unwrap()]);
    let series = std::fs::read_to_string(a.join("timeseries.csv")).unwrap();
    let cut: String = series.lines().take(500).map(|l| format!("{l}\n")).collect();
    let header = format!("{}\n", series.lines().next().unwrap());
    let foreign = std::fs::read_to_string(b.join("timeseries.csv")).unwrap();
    type Spoil = Box<dyn Fn(&Path)>;
    let cases: Vec<(&str, Spoil, &str)> = vec![
        (
            "header only",
            Box::new(move |p: &Path| std::fs::write(p.join("timeseries.csv"), &header).unwrap()),
            "holds no rows",
        ),
        ("cut short", Box::new(move |p: &Path| std::fs::write(p.join("timeseries.csv"), &cut).unwrap()), "cut short"),
        (
            "another run's",
            Box::new(move |p: &Path| std::fs::write(p.join("timeseries.csv"), &foreign).unwrap()),
            "disagree",
        ),
        (
            "a static file missing",
            Box::new(|p: &Path| std::fs::remove_file(p.join("static_supports.csv")).unwrap()),
            "go together",
        ),
    ];
    for (what, spoil, needle) in cases {
        let c = d.join(what.replace(' ', "-"));
        std::fs::create_dir_all(&c).unwrap();
        for e in std::fs::read_dir(&a).unwrap() {
            let e = e.unwrap();
            std::fs::copy(e.path(), c.join(e.file_name())).unwrap();
        }
        spoil(&c);
        let o = Command::new(env!("CARGO_BIN_EXE_slabsettle")).args(["report", c.to_str().unwrap()]).output().unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {e}");
        assert!(e.contains(needle), "{what}: expected `{needle}` in {e}");
        assert!(!c.join("report.pdf").exists(), "{what}: no report");
    }
    // The unspoilt folder still gets its report, and so do folders whose record is unevenly
    // spaced (mortar substeps), a single row, or counted only after a longer settling time.
    run(&["report", a.to_str().unwrap()]);
    for (i, (solver, every)) in
        [("ca_substeps = 2\n", "5"), ("settle_time_s = 0.3\n", "5"), ("gravity_m_s2 = 9.81\n", "100000")]
            .into_iter()
            .enumerate()
    {
        let (f, o) = (d.join(format!("solver{i}.toml")), d.join(format!("ok{i}")));
        std::fs::write(&f, solver).unwrap();
        let (f, o) = (f.to_str().unwrap(), o.to_str().unwrap());
        run(&["simulate", "--amplitude", "20", "--solver", f, "--record-every", every, "--out", o, "--report"]);
    }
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
        "--solver",
        COARSE_SOLVER,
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
    check_report(
        &d,
        &[
            (Some(1), "Allowable subgrade settlement report"),
            (Some(1), "Standard: china-hsr"),
            (Some(1), "Envelope: design value A* (mm), minimum over trough positions"),
            (Some(1), "300 km/h"),
            (None, "Metric values at A*, as a fraction of their limits — 300 km/h"),
            (None, "A* (mm) by wavelength and trough position — 300 km/h"),
        ],
    );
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
            "--solver",
            COARSE_SOLVER,
            "--out",
            c.to_str().unwrap(),
            "--report",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    check_charts(&c, &["Measured settlement profile", "chainage (m)", "300 km/h FAIL"]);
    check_report(
        &c,
        &[
            (Some(1), "Allowable subgrade settlement report"),
            (Some(1), "Standard: japan-slab"),
            (Some(1), "chord-20m: mid-chord offset over 20 m ≤ 12.5 mm"),
            (Some(1), "Check of a measured settlement profile"),
            (None, "Measured settlement profile"),
            (None, "verdicts: 300 km/h FAIL"),
        ],
    );
}

/// `report` and `check --screen` take the points of envelope.json as they are: a tampered
/// point (an A* below the bracket, above it, a position or a speed off the grid) or an empty
/// point list is refused with exit 2, naming the file and the point, before any page is drawn
/// or any window screened.
#[test]
fn a_tampered_envelope_json_gets_no_report_and_screens_nothing() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/reports/china-hsr/envelope.json")).unwrap();
    let profile = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/bad/profile_ok_base.csv");
    type Tamper = fn(&mut serde_json::Value);
    let cases: [(&str, Tamper, &str); 6] = [
        ("negative", |p| p["points"][0]["allowable_at_least_mm"] = (-50.0).into(), "allowable_at_least_mm -50"),
        (
            "huge",
            |p| {
                p["points"][1]["allowable_amplitude_mm"] = 1e308.into();
                p["points"][1]["bracket_lo_mm"] = 1e308.into();
            },
            "allowable_amplitude_mm 1e308, allowable_at_least_mm 60, fails_at_min_mm null contradict status",
        ),
        ("position", |p| p["points"][0]["position"] = 99.into(), "points[0]: point 0"),
        ("speed", |p| p["points"][0]["speed_km_h"] = (-1.0).into(), "not a point of this grid"),
        ("empty", |p| p["points"] = serde_json::json!([]), "holds 0 points, its grid has 256"),
        (
            "screens-all",
            |p| {
                p["points"][0]["allowable_at_least_mm"] = 1e6.into();
                p["points"][0]["bracket_lo_mm"] = 1e6.into();
            },
            "inconsistent",
        ),
    ];
    for (name, tamper, needle) in cases {
        let d = tmp(&format!("tampered-{name}"));
        let mut j: serde_json::Value = serde_json::from_str(&text).unwrap();
        tamper(&mut j);
        let file = d.join("envelope.json");
        std::fs::write(&file, j.to_string()).unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_slabsettle")).args(["report", d.to_str().unwrap()]).output().unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "report {name}: {e}");
        assert!(e.contains("envelope.json") && e.contains(needle) && !e.contains("panicked"), "report {name}: {e}");
        assert!(!d.join("report.pdf").exists());
        let out = d.join("check");
        let o = Command::new(env!("CARGO_BIN_EXE_slabsettle"))
            .args(["check", profile, "--speeds", "350", "--standard", "china-hsr", "--joint-chainage", "0"])
            .args(["--screen", file.to_str().unwrap(), "--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "check --screen {name}: {e}");
        assert!(e.contains("--screen") && e.contains("envelope.json") && e.contains(needle), "check {name}: {e}");
        assert!(!out.exists());
    }
}

/// The report states the envelope's `--verify` certificate (here the committed default
/// envelope's), and a certificate that is not the envelope's own — a flipped verdict, another
/// A*, one missing, a scope without its list — gets no report: exit 2, naming it.
#[test]
fn the_report_states_the_certificate_and_refuses_a_tampered_one() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/reports/china-hsr/envelope.json")).unwrap();
    let j: serde_json::Value = serde_json::from_str(&text).unwrap();
    let certs = j["verification"]["design_values"].as_array().unwrap();
    let agree = certs.iter().filter(|c| c["agrees"].as_bool().unwrap()).count();
    let report = |name: &str, j: &serde_json::Value| {
        let d = tmp(&format!("certificate-{name}"));
        std::fs::write(d.join("envelope.json"), j.to_string()).unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_slabsettle")).args(["report", d.to_str().unwrap()]).output().unwrap();
        (d, o)
    };
    let (d, o) = report("as-made", &j);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let (pages, _) = pdf_text(&std::fs::read(d.join("report.pdf")).unwrap());
    // The extracted lines run together where the text wraps: compared without white space.
    let bare = |s: &str| s.split_whitespace().collect::<String>();
    let words = bare(&pages.join(""));
    let want = format!("{agree} of {} design values agree", certs.len());
    assert!(words.contains("Certificate(--verify)") && words.contains(&bare(&want)), "no `{want}` in {words}");

    type Tamper = fn(&mut serde_json::Value);
    let cases: [(&str, Tamper, &str); 5] = [
        (
            "flipped",
            |j| {
                let a = j["verification"]["design_values"][0]["agrees"].as_bool().unwrap();
                j["verification"]["design_values"][0]["agrees"] = (!a).into();
            },
            "verification.design_values[0]: agrees",
        ),
        (
            "moved",
            |j| j["verification"]["design_values"][3]["allowable_amplitude_mm"] = 1.5.into(),
            "verification.design_values[3] (",
        ),
        (
            "missing",
            |j| {
                j["verification"]["design_values"].as_array_mut().unwrap().pop();
            },
            "verification.design_values holds 31 certificates for 32 points",
        ),
        (
            "scope",
            |j| {
                j["verification"]["scope"] = "all".into();
                j["verification"].as_object_mut().unwrap().remove("points");
            },
            "scope all without its points list",
        ),
        (
            "a-point-moved",
            |j| {
                // With scope all, a point's own certificate; made a list of scope all first.
                let d = j["verification"]["design_values"].clone();
                if j["verification"]["scope"] != "all" {
                    j["verification"]["scope"] = "all".into();
                    j["verification"]["points"] = d;
                }
                j["verification"]["points"][0]["position"] = 99.into();
            },
            "verification.points",
        ),
    ];
    for (name, tamper, needle) in cases {
        let mut t = j.clone();
        tamper(&mut t);
        let (d, o) = report(name, &t);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {e}");
        assert!(e.contains("envelope.json") && e.contains(needle) && !e.contains("panicked"), "{name}: {e}");
        assert!(!d.join("report.pdf").exists());
    }
}
