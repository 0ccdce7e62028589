//! `slabsettle envelope`: the allowable-settlement envelope with journal, resume, progress
//! bar and the final tables.

use std::fmt::Write as _;
use std::fs::{File, OpenOptions};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;

use slabsettle::criteria::Standard;
use slabsettle::provenance::{build_id, fnv1a, Provenance};
use slabsettle::search::march::SearchStatus;
use slabsettle::search::verify::{design_point, design_points, refined_model, verify_design_values, Certificate};
use slabsettle::search::{cell_text, model_for_grid, run_envelope, EnvelopeConfig, PointResult};
use slabsettle::solver::Model;

use super::io::{csv_bytes, write_atomic, InputError};
use super::standards::load_standard;
use super::ModelArgs;

/// Arguments of `envelope`.
#[derive(Debug, clap::Args)]
pub struct EnvelopeArgs {
    /// Standard pack: a built-in name (`slabsettle standards` lists them) or a TOML file.
    #[arg(long, default_value = "china-hsr", value_name = "NAME|FILE")]
    pub standard: String,
    /// Speeds (km/h), comma separated.
    #[arg(long, value_delimiter = ',', default_value = "200,250,300,350", value_name = "KMH,..")]
    pub speeds: Vec<f64>,
    /// Settlement wavelengths (m), comma separated.
    #[arg(long, value_delimiter = ',', default_value = "5,6,7,8,10,15,20,30", value_name = "M,..")]
    pub wavelengths: Vec<f64>,
    /// Trough positions 1..8, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3,4,5,6,7,8", value_name = "P,..")]
    pub positions: Vec<u32>,
    /// Smallest amplitude of the search bracket (mm).
    #[arg(long, default_value_t = 0.0, value_name = "MM")]
    pub amp_min: f64,
    /// Largest amplitude of the search bracket (mm).
    #[arg(long, default_value_t = 60.0, value_name = "MM")]
    pub amp_max: f64,
    /// Width of the final bracket around A* (mm): A* passes, A* + tol fails.
    #[arg(long, default_value_t = 0.25, value_name = "MM")]
    pub tol: f64,
    /// Longest step of the upward march for the first exceedance (mm); the step shrinks as
    /// each criterion's margin shrinks. A failure window narrower than the step can be missed. Default 1.25, or
    /// --tol if that is larger.
    #[arg(long, value_name = "MM")]
    pub max_step: Option<f64>,
    /// Also sample N equally spaced amplitudes per point: flags points where pass/fail is not
    /// monotone, and a failing sample below A* lowers A* to the first exceedance below it.
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub check_monotone: usize,
    /// Output folder (default `reports/<standard name>`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Continue an interrupted run from the journal in the output folder.
    #[arg(long)]
    pub resume: bool,
    /// Also write the charts and the report (report.svg, report.pdf) into the output folder.
    #[arg(long)]
    pub report: bool,
    /// Certificate: re-simulate every design value (per speed and wavelength, the minimum over
    /// the positions) with a refined discretisation (every body at twice the resolution, half
    /// the time step) at A* and at A* + tol, and report whether the refined model agrees.
    #[arg(long)]
    pub verify: bool,
    #[command(flatten)]
    pub files: ModelArgs,
    #[command(flatten)]
    pub rail: super::IrregularityArgs,
}

/// Journal header: identifies the run configuration the recorded points belong to.
#[derive(Serialize, serde::Deserialize, PartialEq, Debug)]
struct JournalHeader {
    journal: String,
    version: u32,
    config_hash: String,
}

/// FNV-1a 64-bit hash (stable across runs and platforms).
/// Read the finished points of a journal, dropping an incomplete last line (a run killed
/// while writing it) and rewriting the file without it. `None`: the file has no complete
/// header line (killed while creating it) and is to be started afresh.
fn read_journal(path: &Path, hash: &str) -> Result<Option<Vec<PointResult>>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| InputError(format!("--resume: cannot read journal {}: {e}", path.display())))?;
    let complete = match text.rfind('\n') {
        Some(i) => &text[..=i],
        None => "",
    };
    let mut lines = complete.lines();
    let header: JournalHeader = match lines.next() {
        Some(l) => {
            serde_json::from_str(l).map_err(|e| InputError(format!("journal {}: bad header: {e}", path.display())))?
        }
        None => return Ok(None),
    };
    if header.config_hash != hash {
        return Err(InputError(format!(
            "journal {} belongs to a different run (configuration {} vs {}): use another --out folder or run without --resume",
            path.display(),
            header.config_hash,
            hash
        ))
        .into());
    }
    let mut points = Vec::new();
    for (n, l) in lines.enumerate() {
        let p: PointResult = serde_json::from_str(l)
            .map_err(|e| InputError(format!("journal {} line {}: {e}", path.display(), n + 2)))?;
        points.push(p);
    }
    if complete.len() != text.len() {
        std::fs::write(path, complete).with_context(|| format!("cannot repair journal {}", path.display()))?;
    }
    Ok(Some(points))
}

#[derive(Serialize)]
struct Row<'a> {
    speed_km_h: f64,
    wavelength_m: f64,
    position: u32,
    allowable_amplitude_mm: f64,
    governing: &'a str,
    runs: u32,
    status: &'a str,
    bracket_lo_mm: f64,
    bracket_hi_mm: f64,
    max_step_mm: f64,
    min_step_mm: f64,
    trough_start_m: f64,
    monotone: &'a str,
    /// "agrees" / "DISAGREES" for a design value re-simulated by --verify, else empty.
    verified: &'a str,
    car_body_accel_centre_m_s2: Option<f64>,
    car_body_accel_bogie_m_s2: Option<f64>,
    wheel_load_reduction: Option<f64>,
    wheel_force_max_kn: Option<f64>,
    wheel_force_min_kn: Option<f64>,
    fastener_compression_max_kn: Option<f64>,
    fastener_tension_max_kn: Option<f64>,
    ca_pressure_max_mpa: Option<f64>,
    base_gap_max_mm: Option<f64>,
    fastener_compression_max_static_kn: Option<f64>,
    fastener_tension_max_static_kn: Option<f64>,
}

fn status_name(s: SearchStatus) -> &'static str {
    match s {
        SearchStatus::Converged => "converged",
        SearchStatus::FailsAtMin => "fails_at_min",
        SearchStatus::PassesAtMax => "passes_at_max",
    }
}

#[derive(Serialize)]
struct ModelInfo {
    base_sections: usize,
    base_sections_added: usize,
    rail_length_m: f64,
    rail_modes: usize,
    slab_modes: usize,
    base_modes: usize,
}

/// What `allowable_amplitude_mm` means, stated in every envelope.json.
const DEFINITION: &str = "allowable_amplitude_mm is the first exceedance: the largest amplitude A* such that every \
amplitude from grid.amp_min_mm up to A* keeps every criterion within its limit (the response is not monotone in the \
amplitude; a larger amplitude that passes again does not count). Found by a march upward from amp_min_mm in steps of \
at most grid.max_step_mm (shorter where a criterion's margin is small and falling) and a bisection of the first failing interval to \
grid.tol_mm; a failure window narrower than the step taken can be missed (docs/envelope.md).";

#[derive(Serialize)]
struct EnvelopeJson<'a> {
    provenance: &'a Provenance,
    definition: &'a str,
    standard: &'a Standard,
    grid: &'a EnvelopeConfig,
    model: ModelInfo,
    solver_runs: u64,
    points: &'a [PointResult],
    #[serde(skip_serializing_if = "Option::is_none")]
    verification: Option<Verification<'a>>,
}

/// The effective inputs of an envelope (its provenance).
#[derive(Serialize)]
struct EnvelopeInputs<'a> {
    standard: &'a Standard,
    grid: &'a EnvelopeConfig,
    vehicle: &'a slabsettle::model::VehicleParams,
    track: &'a slabsettle::model::TrackParams,
    solver: &'a slabsettle::solver::config::SolverParams,
    rail: serde_json::Value,
}

/// The `--verify` certificate in envelope.json.
#[derive(Serialize)]
struct Verification<'a> {
    definition: &'static str,
    design_values: &'a [Certificate],
}

const VERIFY_DEFINITION: &str = "each design value (per speed and wavelength, the minimum of A* over the positions) \
re-simulated with the refined discretisation (rail modes per bay x2, slab/base modes or finite-element subdivisions x2, \
half the time step): it agrees when the refined model passes at pass_amplitude_mm (A*, or amp_max_mm for passes_at_max) \
and fails at fail_amplitude_mm (the first failure above A*, A* + tol; amp_min_mm for fails_at_min). Only these two \
amplitudes are re-simulated.";

fn yes_no(b: Option<bool>, yes: &str, no: &str) -> String {
    match b {
        Some(true) => yes.into(),
        Some(false) => no.into(),
        None => "–".into(),
    }
}

/// The certificate as a markdown section of envelope.md.
fn certificate_markdown(c: &[Certificate]) -> String {
    let mut s = String::from(
        "\n## Certificate: the design values with a refined discretisation (`--verify`)\n\n\
         Each design value re-simulated with every body at twice the resolution and half the time step, at A* (must \
         pass) and at the first failure above it, A* + tol (must fail). A disagreement means that the discretisation \
         moves the design value by more than the search tolerance.\n\n\
         | speed (km/h) | λ (m) | pos | A* (mm) | refined at A* | refined margin | refined at A* + tol | refined agrees |\n\
         |---:|---:|---:|---:|---|---:|---|---|\n",
    );
    for x in c {
        let pass = x.pass_amplitude_mm.map_or("–".into(), |a| format!("{a:.2} mm: {}", yes_no(x.refined_passes, "pass", "**FAIL**")));
        let fail = x.fail_amplitude_mm.map_or("–".into(), |a| {
            let crit = match (&x.refined_failed_criterion, x.refined_margin_above) {
                (Some(c), _) => format!(" ({c})"),
                (None, Some(m)) => format!(" (margin {:.1} %)", 100.0 * m),
                _ => String::new(),
            };
            format!("{a:.2} mm: {}{crit}", yes_no(x.refined_fails, "fail", "**PASS**"))
        });
        let margin = x.refined_margin.map_or("–".into(), |m| format!("{:.1} %", 100.0 * m));
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.2} | {pass} | {margin} | {fail} | {} |",
            x.speed_km_h,
            x.wavelength_m,
            x.position,
            x.allowable_amplitude_mm,
            if x.agrees { "yes" } else { "**NO**" }
        );
    }
    let bad = c.iter().filter(|x| !x.agrees).count();
    let _ = writeln!(s, "\n{} of {} design values agree with the refined discretisation.", c.len() - bad, c.len());
    s
}

/// One line for the terminal.
fn certificate_summary(c: &[Certificate]) -> String {
    let bad: Vec<String> = c
        .iter()
        .filter(|x| !x.agrees)
        .map(|x| format!("{} km/h λ {} m pos {} (A* {:.2} mm)", x.speed_km_h, x.wavelength_m, x.position, x.allowable_amplitude_mm))
        .collect();
    if bad.is_empty() {
        format!("verify: all {} design values agree with the refined discretisation", c.len())
    } else {
        format!(
            "verify: {} of {} design values DISAGREE with the refined discretisation: {}",
            bad.len(),
            c.len(),
            bad.join("; ")
        )
    }
}

/// Run `envelope`.
pub fn run(a: EnvelopeArgs) -> Result<ExitCode> {
    let standard = load_standard(&a.standard)?;
    let cfg = EnvelopeConfig {
        speeds_km_h: a.speeds.clone(),
        wavelengths_m: a.wavelengths.clone(),
        positions: a.positions.clone(),
        amp_min_mm: a.amp_min,
        amp_max_mm: a.amp_max,
        tol_mm: a.tol,
        max_step_mm: a.max_step.unwrap_or(EnvelopeConfig::default().max_step_mm.max(a.tol)),
        check_monotone: a.check_monotone,
        rail_profiles: Vec::new(),
        ..EnvelopeConfig::default()
    };
    cfg.validate()?;
    let base = a.files.model()?;
    let (model, added) = model_for_grid(&base, &cfg)?;
    let fine = if a.verify { Some(refined_model(&model)?) } else { None };
    let mut cfg = cfg;
    cfg.rail_profiles = a.rail.profiles(&model)?;
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("reports").join(&standard.name));
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let inputs = EnvelopeInputs {
        standard: &standard,
        grid: &cfg,
        vehicle: &model.vehicle,
        track: &model.track,
        solver: &model.solver,
        rail: a.rail.settings(),
    };
    let provenance = Provenance::new(std::env::args().collect(), &inputs)?;
    // The journal belongs to these inputs and this build: a journal of another build is not
    // resumed (its points could differ).
    let hash = fnv1a(format!("{}/{}", provenance.inputs_hash, build_id()).as_bytes());
    let journal_path = out.join("journal.jsonl");
    let resumed = if a.resume && journal_path.exists() { read_journal(&journal_path, &hash)? } else { None };
    let journal = if resumed.is_some() {
        OpenOptions::new().append(true).open(&journal_path)?
    } else {
        let mut f = File::create(&journal_path).with_context(|| format!("cannot create {}", journal_path.display()))?;
        let h = JournalHeader { journal: "slabsettle-envelope".into(), version: 1, config_hash: hash.clone() };
        writeln!(f, "{}", serde_json::to_string(&h)?)?;
        f.sync_data().ok();
        f
    };
    let done = resumed.unwrap_or_default();
    let journal = Mutex::new(journal);
    let total = cfg.points().len();
    let pending = total - done.len().min(total);
    let bar = if std::io::stderr().is_terminal() {
        ProgressBar::with_draw_target(Some(pending as u64), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} envelope [{elapsed_precise}] {bar:40} {pos}/{len} points, ETA {eta}")
            .expect("valid template"),
    );
    if added > 0 {
        eprintln!(
            "note: the model was extended by {added} base section(s) to {} so that every trough of the grid, with the run-out behind it, fits on the rail",
            model.layout.n_bases
        );
    }
    if !done.is_empty() {
        eprintln!("resuming: {} of {total} points already in {}", done.len(), journal_path.display());
    }
    let write_err: Mutex<Option<std::io::Error>> = Mutex::new(None);
    let clock = Instant::now();
    let on_point = |p: &PointResult| {
        let line = serde_json::to_string(p).expect("serialisable") + "\n";
        let mut f = journal.lock().expect("journal lock");
        if let Err(e) = f.write_all(line.as_bytes()).and_then(|_| f.flush()) {
            write_err.lock().expect("lock").get_or_insert(e);
        }
        bar.inc(1);
    };
    let points = run_envelope(&model, &standard, &cfg, done, &on_point)?;
    bar.finish_and_clear();
    if let Some(e) = write_err.into_inner().expect("lock") {
        return Err(anyhow::Error::new(e).context("writing the journal"));
    }
    let certificates = match &fine {
        Some(fine) => {
            let n = design_points(&cfg, &points).len();
            eprintln!(
                "verify: re-simulating {n} design values with the refined discretisation (rail/slab/base modes {}/{}/{}, time step ≤ {:e} s)",
                fine.nm, fine.ns, fine.nb, fine.solver.max_dt_s
            );
            Some(verify_design_values(fine, &standard, &cfg, &points)?)
        }
        None => None,
    };
    let elapsed = clock.elapsed().as_secs_f64();
    write_outputs(&out, &standard, &cfg, &model, added, &points, certificates.as_deref(), &provenance)?;
    if a.report {
        let n = super::report::build(&out, &model, Some(&a.standard))?;
        eprintln!("report: {n} pages in {}", out.join("report.pdf").display());
    }
    let runs: u64 = points.iter().map(|p| u64::from(p.runs)).sum();
    println!("{}", design_table(&standard, &cfg, &points));
    if let Some(c) = &certificates {
        println!("{}", certificate_summary(c));
    }
    println!(
        "{} points, {} solver runs ({:.1} per point), {elapsed:.1} s wall time; wrote {}",
        points.len(),
        runs,
        runs as f64 / points.len() as f64,
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn write_outputs(
    out: &Path,
    standard: &Standard,
    cfg: &EnvelopeConfig,
    model: &Model,
    added: usize,
    points: &[PointResult],
    certificates: Option<&[Certificate]>,
    provenance: &Provenance,
) -> Result<()> {
    let verdict = |p: &PointResult| {
        certificates
            .unwrap_or_default()
            .iter()
            .find(|c| c.speed_km_h == p.speed_km_h && c.wavelength_m == p.wavelength_m && c.position == p.position)
            .map_or("", |c| if c.agrees { "agrees" } else { "DISAGREES" })
    };
    let rows = points.iter().map(|p| {
        let m = p.at_allowable;
        Row {
            speed_km_h: p.speed_km_h,
            wavelength_m: p.wavelength_m,
            position: p.position,
            allowable_amplitude_mm: p.allowable_amplitude_mm,
            governing: &p.governing,
            runs: p.runs,
            status: status_name(p.status),
            bracket_lo_mm: p.bracket_lo_mm,
            bracket_hi_mm: p.bracket_hi_mm,
            max_step_mm: p.max_step_mm,
            min_step_mm: p.min_step_mm,
            trough_start_m: p.trough_start_m,
            monotone: match p.monotone {
                None => "",
                Some(true) => "yes",
                Some(false) => "NO",
            },
            verified: verdict(p),
            car_body_accel_centre_m_s2: m.map(|m| m.car_body_accel_centre_m_s2),
            car_body_accel_bogie_m_s2: m.map(|m| m.car_body_accel_bogie_m_s2),
            wheel_load_reduction: m.map(|m| m.wheel_load_reduction),
            wheel_force_max_kn: m.map(|m| m.wheel_force_max_kn),
            wheel_force_min_kn: m.map(|m| m.wheel_force_min_kn),
            fastener_compression_max_kn: m.map(|m| m.fastener_compression_max_kn),
            fastener_tension_max_kn: m.map(|m| m.fastener_tension_max_kn),
            ca_pressure_max_mpa: m.map(|m| m.ca_pressure_max_mpa),
            base_gap_max_mm: m.map(|m| m.base_gap_max_mm),
            fastener_compression_max_static_kn: m.map(|m| m.fastener_compression_max_static_kn),
            fastener_tension_max_static_kn: m.map(|m| m.fastener_tension_max_static_kn),
        }
    });
    write_atomic(&out.join("envelope.csv"), &csv_bytes(rows)?)?;
    let info = ModelInfo {
        base_sections: model.layout.n_bases,
        base_sections_added: added,
        rail_length_m: model.layout.rail_length_m,
        rail_modes: model.nm,
        slab_modes: model.ns,
        base_modes: model.nb,
    };
    let runs = points.iter().map(|p| u64::from(p.runs)).sum();
    let json = EnvelopeJson {
        provenance,
        definition: DEFINITION,
        standard,
        grid: cfg,
        model: info,
        solver_runs: runs,
        points,
        verification: certificates.map(|c| Verification { definition: VERIFY_DEFINITION, design_values: c }),
    };
    write_atomic(&out.join("envelope.json"), serde_json::to_string_pretty(&json)?.as_bytes())?;
    let mut md = markdown(standard, cfg, model, added, points);
    if let Some(c) = certificates {
        md.push_str(&certificate_markdown(c));
    }
    write_atomic(&out.join("envelope.md"), md.as_bytes())?;
    Ok(())
}

fn legend(standard: &Standard) -> String {
    let dynamic =
        standard.criteria.iter().map(|c| format!("{} ({} ≤ {} {})", c.id, c.metric.name(), c.limit, c.unit.symbol()));
    let chords = standard
        .chords
        .iter()
        .map(|c| format!("{} (mid-chord offset over {} m ≤ {} {})", c.id, c.chord_m, c.limit, c.unit.symbol()));
    dynamic
        .chain(chords)
        .enumerate()
        .map(|(i, s)| format!("[{}] {s}", (b'a' + i as u8) as char))
        .collect::<Vec<_>>()
        .join("; ")
}

/// Per speed and wavelength, the minimum of A* over the positions (the design value).
fn design_table(standard: &Standard, cfg: &EnvelopeConfig, points: &[PointResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Design value: allowable amplitude A* (mm), minimum over positions {:?} — standard {}",
        cfg.positions, standard.name
    );
    let _ = write!(s, "{:>12}", "λ (m)");
    for v in &cfg.speeds_km_h {
        let _ = write!(s, " {:>16}", format!("{v} km/h"));
    }
    let _ = writeln!(s);
    for &l in &cfg.wavelengths_m {
        let _ = write!(s, "{l:>12}");
        for &v in &cfg.speeds_km_h {
            let _ = write!(s, " {:>16}", minimum_cell(standard, cfg, points, v, l).0);
        }
        let _ = writeln!(s);
    }
    let _ = write!(s, "criteria: {}", legend(standard));
    s
}

fn minimum_cell(
    standard: &Standard,
    cfg: &EnvelopeConfig,
    points: &[PointResult],
    speed: f64,
    wavelength: f64,
) -> (String, u32) {
    match design_point(points, speed, wavelength) {
        Some(p) => (cell_text(standard, cfg, p), p.position),
        None => ("-".into(), 0),
    }
}

fn markdown(standard: &Standard, cfg: &EnvelopeConfig, model: &Model, added: usize, points: &[PointResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Allowable subgrade settlement envelope — {}\n", standard.name);
    let _ = writeln!(
        s,
        "Standard: **{}** — {}; edition: {}; source: {}.\n",
        standard.name, standard.title, standard.edition, standard.source
    );
    let _ = writeln!(s, "Criteria (all must hold):\n");
    for (i, c) in standard.criteria.iter().enumerate() {
        let _ = writeln!(s, "- [{}] {}", (b'a' + i as u8) as char, c.describe());
    }
    let _ = writeln!(
        s,
        "\nA* is the **first exceedance**: the largest amplitude A of a cosine trough such that every amplitude in [{}, A*] \
         keeps every criterion within its limit (the response is not monotone in A, so a larger amplitude may pass again; \
         it does not count). Search: march upward from {} mm in steps of at most {} mm, shortened as the margin of \
         any criterion shrinks, then bisection of the first failing interval to {} mm. A failure window narrower than the step can \
         be missed. The letter marks the criterion that fails just above A*. \
         Model: {} base sections ({:.3} m of rail{}), rail/slab/base modes {}/{}/{}; trough positions 1–8 across base section {} \
         (position 1 = trough starts at its start x = {:.3} m, 8 = at its end).\n",
        cfg.amp_min_mm,
        cfg.amp_min_mm,
        cfg.max_step_mm,
        cfg.tol_mm,
        model.layout.n_bases,
        model.layout.rail_length_m,
        if added > 0 { format!(", {added} added so that every trough fits") } else { String::new() },
        model.nm,
        model.ns,
        model.nb,
        model.layout.settlement_section + 1,
        model.layout.base_start_m[model.layout.settlement_section],
    );
    for &v in &cfg.speeds_km_h {
        let _ = writeln!(s, "## {v} km/h\n");
        let _ = write!(s, "| λ (m) |");
        for p in &cfg.positions {
            let _ = write!(s, " pos {p} |");
        }
        let _ = writeln!(s, " **design value** (min) |");
        let _ = write!(s, "|---:|");
        for _ in &cfg.positions {
            let _ = write!(s, "---:|");
        }
        let _ = writeln!(s, "---:|");
        for &l in &cfg.wavelengths_m {
            let _ = write!(s, "| {l} |");
            for &p in &cfg.positions {
                let c = points
                    .iter()
                    .find(|q| q.speed_km_h == v && q.wavelength_m == l && q.position == p)
                    .map_or("-".to_string(), |q| cell_text(standard, cfg, q));
                let _ = write!(s, " {c} |");
            }
            let (c, pos) = minimum_cell(standard, cfg, points, v, l);
            let _ = writeln!(s, " **{c}** (pos {pos}) |");
        }
        let _ = writeln!(s);
    }
    let runs: u64 = points.iter().map(|p| u64::from(p.runs)).sum();
    let _ = writeln!(s, "Criteria: {}.\n\n{} grid points, {} solver runs.", legend(standard), points.len(), runs);
    s
}
