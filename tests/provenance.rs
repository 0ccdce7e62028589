//! Provenance in every result (issue 11, item 1), through the real binary: `summary.json`,
//! `check.json` and `study.json` carry the program version, the git commit and the complete
//! effective inputs; `report DIR` states the inputs the results were made with (a non-default
//! track file, reported without `--track`), refuses a folder whose files disagree (exit 2),
//! results without provenance (exit 2) and its own model flags (exit 2).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;
use slabsettle::provenance::fnv1a;

mod common;
use common::{tmp, COARSE_SOLVER};

fn slabsettle(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_slabsettle")).args(args).output().unwrap()
}

fn run_ok(args: &[&str], code: i32) -> Output {
    let o = slabsettle(args);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    o
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// A track file from `slabsettle params track` with the base 0.35 m thick (default 0.3 m) and
/// the fasteners at 45 MN/m (default 60 MN/m).
fn track_file(dir: &Path) -> PathBuf {
    let o = run_ok(&["params", "track"], 0);
    let text = String::from_utf8(o.stdout).unwrap();
    let mut section = String::new();
    let mut out = String::new();
    let mut changed = 0;
    for line in text.lines() {
        if line.starts_with('[') {
            section = line.to_string();
        }
        let line = match (section.as_str(), line.split(" = ").next()) {
            ("[base]", Some("thickness_m")) => {
                changed += 1;
                "thickness_m = 0.35".to_string()
            }
            ("[fastener]", Some("stiffness_n_per_m")) => {
                changed += 1;
                "stiffness_n_per_m = 45000000.0".to_string()
            }
            _ => line.to_string(),
        };
        out.push_str(&line);
        out.push('\n');
    }
    assert_eq!(changed, 2, "params track has no [base] thickness_m / [fastener] stiffness_n_per_m:\n{text}");
    let p = dir.join("mytrack.toml");
    std::fs::write(&p, out).unwrap();
    p
}

/// The text of every `<text>` element of an SVG, joined with spaces (a wrapped paragraph
/// reads as one line again).
fn svg_text(p: &Path) -> String {
    let svg = std::fs::read_to_string(p).unwrap();
    let mut out = Vec::new();
    let mut rest = svg.as_str();
    while let Some(i) = rest.find("<text") {
        let after = &rest[i..];
        let open = after.find('>').unwrap() + 1;
        let close = after.find("</text>").unwrap();
        out.push(
            after[open..close].replace("&amp;", "&").replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", "\""),
        );
        rest = &after[close..];
    }
    out.join(" ")
}

/// The test's simulation into `out` (with a track file, and more flags), as run.
fn simulate_with(out: &Path, track: Option<&Path>, extra: &[&str]) -> Output {
    let mut args = vec![
        "simulate",
        "--amplitude",
        "10",
        "--record-every",
        "20",
        "--solver",
        COARSE_SOLVER,
        "--out",
        out.to_str().unwrap(),
    ];
    if let Some(t) = track {
        args.extend(["--track", t.to_str().unwrap()]);
    }
    args.extend(extra);
    slabsettle(&args)
}

fn simulate(out: &Path, track: Option<&Path>) {
    let o = simulate_with(out, track, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
}

fn envelope(out: &Path) {
    run_ok(
        &[
            "envelope",
            "--speeds",
            "300",
            "--wavelengths",
            "20",
            "--positions",
            "1,5",
            "--amp-max",
            "20",
            "--tol",
            "1",
            "--solver",
            COARSE_SOLVER,
            "--out",
            out.to_str().unwrap(),
        ],
        0,
    );
}

fn assert_provenance(p: &Value, file: &str) {
    let prov = &p["provenance"];
    assert_eq!(prov["program"], "slabsettle", "{file}");
    assert_eq!(prov["version"], env!("CARGO_PKG_VERSION"), "{file}");
    let commit = prov["git_commit"].as_str().unwrap_or_else(|| panic!("{file}: no git_commit"));
    assert!(commit == "unknown" || commit.len() >= 40, "{file}: git_commit {commit}");
    let hash = prov["inputs_hash"].as_str().unwrap();
    assert_eq!(hash, fnv1a(serde_json::to_string(&prov["inputs"]).unwrap().as_bytes()), "{file}: hash of the inputs");
    assert!(prov["command_line"].as_array().unwrap().len() > 2, "{file}");
    for k in ["vehicle", "track", "solver"] {
        assert!(prov["inputs"][k].is_object(), "{file}: no inputs.{k}");
    }
}

/// The closing line of a Markdown result names the build and the inputs hash of its JSON
/// commit file (a Markdown file passed on alone can be traced to them).
fn assert_md_footer(md: &Path, json: &Value, json_file: &str) {
    let text = std::fs::read_to_string(md).unwrap();
    let prov = &json["provenance"];
    let line = format!(
        "Made by slabsettle {} (commit {}); effective inputs hash {}. The inputs themselves and the command line are in `{json_file}`.",
        prov["version"].as_str().unwrap(),
        prov["git_commit"].as_str().unwrap(),
        prov["inputs_hash"].as_str().unwrap()
    );
    assert!(text.contains(&line), "{}: no line {line:?} in\n{text}", md.display());
}

#[test]
fn summary_json_carries_the_effective_inputs() {
    let d = tmp("sum");
    let t = track_file(&d);
    let out = d.join("run");
    simulate(&out, Some(&t));
    let s = json(&out.join("summary.json"));
    assert_provenance(&s, "summary.json");
    // The existing fields stay, first, in their order; provenance comes last.
    let raw = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(raw.starts_with("{\n  \"speed_km_h\": 300.0,\n  \"wavelength_m\""), "{}", &raw[..80]);
    assert!(raw.find("\"stopped_early\"").unwrap() < raw.find("\"provenance\"").unwrap());
    // No wall-clock time in a result file: the same inputs give the same bytes.
    assert!(!raw.contains("run_time_s"));
    assert!(s["wheel_force_max_kn"].as_f64().unwrap() > 60.0);
    let inp = &s["provenance"]["inputs"];
    assert_eq!(inp["track"]["base"]["thickness_m"], 0.35);
    assert_eq!(inp["track"]["fastener"]["stiffness_n_per_m"], 45e6);
    assert_eq!(inp["vehicle"]["car_body_mass_kg"], 21931.25);
    assert_eq!(inp["standard"]["name"], "china-hsr");
    assert!(inp["standard"]["criteria"].as_array().unwrap().len() >= 3, "the pack's full content");
    assert_eq!(inp["scenario"]["speed_km_h"], 300.0);
    assert_eq!(inp["scenario"]["amplitude_mm"], 10.0);
    assert_eq!(inp["scenario"]["wavelength_m"], 20.0);
    assert_eq!(inp["scenario"]["position"], 1);
    assert_eq!(inp["scenario"]["trough_start_m"], s["trough_start_m"]);
    assert!(inp["rail"]["irregularity"].is_null() && inp["rail"]["seed"] == 1, "{}", inp["rail"]);
    assert!(s["provenance"]["command_line"].as_array().unwrap().iter().any(|a| a == t.to_str().unwrap()));
}

#[test]
fn check_and_study_json_carry_the_effective_inputs() {
    let d = tmp("chk");
    let profile = format!("{}/tests/data/measured_like.csv", env!("CARGO_MANIFEST_DIR"));
    let out = d.join("check");
    run_ok(
        &[
            "check",
            &profile,
            "--speeds",
            "300",
            "--standard",
            "japan-slab",
            "--offset",
            "0",
            "--irregularity",
            "german-low",
            "--seed",
            "7",
            "--solver",
            COARSE_SOLVER,
            "--out",
            out.to_str().unwrap(),
        ],
        1,
    );
    let c = json(&out.join("check.json"));
    assert_provenance(&c, "check.json");
    assert_md_footer(&out.join("check.md"), &c, "check.json");
    assert!(c["dynamic"].is_array() && c["all_pass"] == false, "the existing fields stay");
    let inp = &c["provenance"]["inputs"];
    assert_eq!(inp["standards"][0]["name"], "japan-slab");
    assert!(inp["standards"][0]["chords"].as_array().is_some_and(|a| !a.is_empty()), "the pack's full content");
    assert_eq!(inp["scenario"]["profile_file"], profile.as_str());
    assert_eq!(inp["scenario"]["profile_hash_fnv1a"], fnv1a(&std::fs::read(&profile).unwrap()).as_str());
    assert_eq!(inp["scenario"]["speeds_km_h"], serde_json::json!([300.0]));
    assert_eq!(inp["scenario"]["offset_m"], 0.0);
    assert_eq!(inp["rail"]["irregularity"], "german-low");
    assert_eq!(inp["rail"]["seed"], 7);

    let st = d.join("study");
    run_ok(&["study", "position", "--solver", COARSE_SOLVER, "--out", st.to_str().unwrap()], 0);
    let s = json(&st.join("study.json"));
    assert_provenance(&s, "study.json");
    assert_md_footer(&st.join("study.md"), &s, "study.json");
    let md = std::fs::read_to_string(st.join("study.md")).unwrap();
    assert!(md.contains("Regenerate with `cargo run --release -- study position --force --solver"), "{md}");
    assert_eq!(s["study"], "position");
    assert_eq!(s["provenance"]["inputs"]["study"], "position");
    let csv = std::fs::read_to_string(st.join("study.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert_eq!(s["columns"].as_array().unwrap().len(), header.len());
    assert_eq!(s["rows"].as_array().unwrap().len(), csv.lines().count() - 1, "one row per study.csv row");
    let first: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let row = &s["rows"][0];
    assert_eq!(row["position"], 1);
    assert_eq!(row[header[1]].as_f64().unwrap(), first[1].parse::<f64>().unwrap(), "{}", header[1]);
}

/// Results made with a non-default track file and reported without `--track`: the Inputs page
/// states that track (and not the default one), and the provenance of the result.
#[test]
fn report_states_the_track_the_results_were_made_with() {
    let d = tmp("rep");
    let t = track_file(&d);
    let out = d.join("run");
    simulate(&out, Some(&t));
    run_ok(&["report", out.to_str().unwrap()], 0);
    let text = svg_text(&out.join("report.svg"));
    assert!(text.contains("base sections of 3 slabs, 1.5 × 0.35 m"), "{text}");
    assert!(text.contains("fasteners 45 MN/m"), "{text}");
    assert!(!text.contains("fasteners 60 MN/m") && !text.contains("1.5 × 0.3 m"), "default track stated: {text}");
    let hash = json(&out.join("summary.json"))["provenance"]["inputs_hash"].as_str().unwrap().to_string();
    assert!(text.contains(&format!("inputs hash {hash}")), "{text}");
    assert!(text.contains("Rail: smooth"), "{text}");
    // The same with the default track says the default track.
    let def = d.join("default");
    simulate(&def, None);
    run_ok(&["report", def.to_str().unwrap()], 0);
    let text = svg_text(&def.join("report.svg"));
    assert!(text.contains("fasteners 60 MN/m") && text.contains("1.5 × 0.3 m"), "{text}");
    // report's own model flags are refused: the results say what they were made with.
    for flag in ["--track", "--vehicle", "--solver", "--standard"] {
        let o = slabsettle(&["report", out.to_str().unwrap(), flag, t.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flag}: {err}");
        assert!(err.contains(&format!("{flag} is not accepted")) && err.contains("provenance"), "{flag}: {err}");
    }
}

fn refused(dir: &Path, expect: &[&str]) {
    let o = slabsettle(&["report", dir.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for s in expect {
        assert!(err.contains(s), "`{s}` not in: {err}");
    }
    assert!(!dir.join("report.svg").exists() && !dir.join("report.pdf").exists(), "a report was written: {err}");
}

/// A folder whose result files disagree is refused with exit 2, naming the files and what
/// differs; so are results without provenance and edited inputs.
#[test]
fn mismatched_folders_are_refused() {
    let d = tmp("mis");
    let t = track_file(&d);
    let env = d.join("env");
    envelope(&env);
    assert_md_footer(&env.join("envelope.md"), &json(&env.join("envelope.json")), "envelope.json");
    // The envelope alone is reported.
    run_ok(&["report", env.to_str().unwrap()], 0);
    for f in ["report.svg", "report.pdf"] {
        std::fs::remove_file(env.join(f)).unwrap();
    }
    let copy = |name: &str| {
        let to = d.join(name);
        std::fs::create_dir_all(&to).unwrap();
        for e in std::fs::read_dir(&env).unwrap() {
            let p = e.unwrap().path();
            std::fs::copy(&p, to.join(p.file_name().unwrap())).unwrap();
        }
        to
    };

    // summary.json made with another track in the envelope's folder.
    let mixed = copy("mixed");
    simulate(&mixed, Some(&t));
    refused(
        &mixed,
        &[
            "envelope.json",
            "summary.json",
            "disagree",
            "track.base.thickness_m: 0.3 vs 0.35",
            "track.fastener.stiffness_n_per_m",
        ],
    );

    // The same simulation with the envelope's (default) track agrees.
    let same = copy("same");
    simulate(&same, None);
    run_ok(&["report", same.to_str().unwrap()], 0);
    // `--report` with inputs that disagree with the folder's is refused before the run, and
    // nothing is written (it once computed and wrote the results, then refused the report).
    let before = common::files(&same);
    let o = simulate_with(&same, Some(&t), &["--report", "--force"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("--report") && e.contains("track.base.thickness_m: 0.3 vs 0.35"), "{e}");
    assert!(common::files(&same) == before, "refused: nothing written");

    // envelope.csv of another run: one row's A* differs from envelope.json.
    let csvd = copy("csv");
    let text = std::fs::read_to_string(csvd.join("envelope.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let col = lines[0].split(',').position(|c| c == "allowable_amplitude_mm").unwrap();
    let mut cells: Vec<String> = lines[1].split(',').map(str::to_string).collect();
    let a: f64 = cells[col].parse().unwrap();
    cells[col] = format!("{}", a + 0.5);
    lines[1] = cells.join(",");
    std::fs::write(csvd.join("envelope.csv"), lines.join("\n") + "\n").unwrap();
    refused(&csvd, &["envelope.csv and envelope.json disagree", "row 1", &format!("A* {} mm", a + 0.5)]);

    // envelope.csv with a row less.
    let short = copy("short");
    std::fs::write(short.join("envelope.csv"), text.lines().take(2).collect::<Vec<_>>().join("\n") + "\n").unwrap();
    refused(&short, &["envelope.csv and envelope.json disagree", "1 rows vs 2 points"]);

    // Results without provenance (an old folder).
    let old = copy("old");
    let mut j = json(&old.join("envelope.json"));
    j.as_object_mut().unwrap().remove("provenance");
    std::fs::write(old.join("envelope.json"), serde_json::to_string_pretty(&j).unwrap()).unwrap();
    refused(&old, &["envelope.json has no provenance", "rerun"]);

    // Inputs edited after the run: the hash no longer matches.
    let edited = copy("edited");
    let mut j = json(&edited.join("envelope.json"));
    j["provenance"]["inputs"]["track"]["base"]["thickness_m"] = serde_json::json!(0.35);
    std::fs::write(edited.join("envelope.json"), serde_json::to_string_pretty(&j).unwrap()).unwrap();
    refused(&edited, &["envelope.json", "inputs_hash", "edited"]);

    // `simulate --report` into a folder with an envelope of another track refuses the report.
    let sim_report = copy("simreport");
    let o = slabsettle(&[
        "simulate",
        "--amplitude",
        "10",
        "--record-every",
        "20",
        "--track",
        t.to_str().unwrap(),
        "--out",
        sim_report.to_str().unwrap(),
        "--report",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
}
