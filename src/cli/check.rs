//! `slabsettle check PROFILE.csv`: a measured settlement profile against design standards.
//! Exit code 0 if everything passes, 1 if any criterion fails, 2 on bad input.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use serde::Serialize;

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use slabsettle::check::{run_check_planned, Alignment, LineSettings, Profile, ProfileRules, ScreenTable};
use slabsettle::criteria::Standard;
use slabsettle::files::check::{markdown, CheckJson};
use slabsettle::model::{TrackParams, VehicleParams};
use slabsettle::provenance::{fnv1a, Provenance};
use slabsettle::solver::SolverParams;

use super::envelope::check_budget;
use super::io::{write_set_with_charts, InputError};
use super::standards::load_standard;
use super::ModelArgs;

/// Arguments of `check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// Settlement profile: CSV with a header row; chainage (m) and settlement (mm, positive
    /// downward) columns. `-` reads it from standard input.
    pub profile: PathBuf,
    /// Field delimiter of the profile (one ASCII character, e.g. `;` or `tab`).
    #[arg(long, default_value = ",", value_name = "CHAR")]
    pub delimiter: String,
    /// Print the verdicts as JSON (the content of check.json) on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Name of the chainage column (m).
    #[arg(long, default_value = "chainage_m", value_name = "NAME")]
    pub chainage_col: String,
    /// Name of the settlement column (mm, positive = down).
    #[arg(long, default_value = "settlement_mm", value_name = "NAME")]
    pub settlement_col: String,
    /// Largest allowed spacing between profile points (m).
    #[arg(long, default_value_t = 1.0, value_name = "M", allow_hyphen_values = true)]
    pub max_spacing: f64,
    /// Place the profile start this far (m) after the start of the settlement base section,
    /// instead of trying the 8 alignments across one base section (worst governs).
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub offset: Option<f64>,
    /// Chainage (m) of one base-section joint of the line: every window is placed so that the
    /// line's joints fall on the model's (instead of trying the 8 alignments).
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub joint_chainage: Option<f64>,
    /// Window length (m): a longer profile is checked in overlapping windows of this length,
    /// stitched by chainage.
    #[arg(long, default_value_t = slabsettle::check::line::DEFAULT_WINDOW_M, value_name = "M", allow_hyphen_values = true)]
    pub window: f64,
    /// Screening of windows in which nothing can exceed a limit: `auto` (the committed default
    /// envelope's design table, when the inputs are the defaults and china-hsr), `none`, an
    /// envelope.json (its inputs are checked against the check's), or a design_table.csv of an
    /// envelope of the same standard and inputs (not checked).
    #[arg(long, default_value = "auto", value_name = "auto|none|FILE")]
    pub screen: String,
    /// Speeds (km/h), comma separated.
    #[arg(
        long,
        value_delimiter = ',',
        action = clap::ArgAction::Set,
        default_value = "200,250,300,350",
        value_name = "KMH,..",
        allow_hyphen_values = true
    )]
    pub speeds: Vec<f64>,
    /// Standard packs (built-in names or TOML files); repeat or comma-separate for several.
    #[arg(long, value_delimiter = ',', action = clap::ArgAction::Set, default_value = "china-hsr,japan-slab", value_name = "NAME|FILE")]
    pub standard: Vec<String>,
    /// Output folder.
    #[arg(short, long, default_value = "reports/check", value_name = "DIR")]
    pub out: PathBuf,
    /// Also write the charts and the report (report.svg, report.pdf) into the output folder.
    #[arg(long)]
    pub report: bool,
    /// Replace the results of an earlier run in the output folder (refused without it: past
    /// results are never replaced unasked).
    #[arg(long)]
    pub force: bool,
    /// Run a check whose worst-case work exceeds the budget of 1e11 time steps (as
    /// `envelope --allow-long`).
    #[arg(long)]
    pub allow_long: bool,
    #[command(flatten)]
    pub files: ModelArgs,
    #[command(flatten)]
    pub rail: super::IrregularityArgs,
}

/// The effective inputs of a check (the provenance of `check.json`).
#[derive(Serialize)]
struct CheckInputs<'a> {
    vehicle: &'a VehicleParams,
    /// The track as given (the check extends it by whole base sections when the profile is
    /// long: `base_sections` of the result).
    track: &'a TrackParams,
    solver: &'a SolverParams,
    standards: &'a [Standard],
    rail: serde_json::Value,
    scenario: CheckScenario<'a>,
}

/// The profile and how it is placed and run.
#[derive(Serialize)]
struct CheckScenario<'a> {
    speeds_km_h: &'a [f64],
    /// The profile file as named on the command line.
    profile_file: String,
    /// FNV-1a hash of the profile file's bytes.
    profile_hash_fnv1a: String,
    chainage_col: &'a str,
    settlement_col: &'a str,
    /// Field delimiter of the profile.
    delimiter: &'a str,
    max_spacing_m: f64,
    /// Profile start after the start of the settlement base section (m); `None`: the 8
    /// positions across it, the worst governing.
    offset_m: Option<f64>,
    /// Chainage of a base-section joint (m), if given.
    joint_chainage_m: Option<f64>,
    /// Window length (m).
    window_m: f64,
    /// `--screen` as given (the table used is in the result's `screening`).
    screen: &'a str,
}

/// Parse the profile CSV (`bytes`, read from `path`): (line, chainage m, settlement m) per data row.
fn read_profile(path: &Path, bytes: &[u8], cols: (&str, &str), delimiter: u8) -> Result<Vec<(usize, f64, f64)>> {
    Ok(slabsettle::check::read_profile_csv(bytes, cols.0, cols.1, delimiter)
        .map_err(|e| InputError(format!("{}: {e}", path.display())))?)
}

/// The `--delimiter` byte: one ASCII character other than a quote or a line end, or `tab`.
fn delimiter(d: &str) -> Result<u8> {
    match d {
        "tab" | "\\t" | "\t" => Ok(b'\t'),
        _ if d.len() == 1 && d.is_ascii() && !matches!(d, "\"" | "\n" | "\r") => Ok(d.as_bytes()[0]),
        _ => Err(InputError(format!(
            "--delimiter must be one ASCII character other than a quote or a line end (or `tab`), got {d:?}"
        ))
        .into()),
    }
}

/// The profile's bytes: from the file, or from standard input for `-`.
fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    if path.as_os_str() == "-" {
        return super::io::read_capped_from(std::io::stdin().lock())
            .map_err(|e| InputError(format!("standard input: cannot read: {e}")).into());
    }
    super::io::read_capped(path).map_err(|e| InputError(format!("{}: cannot read: {e}", path.display())).into())
}

/// What to change when a check's work exceeds the budget (docs/envelope.md, "Work budget").
const CHECK_REMEDY: &str =
    "check fewer speeds (--speeds) or raise the slowest one, draw fewer rail irregularity samples (--seeds), or check \
     the line in parts";

/// Run `check`.
pub fn run(a: CheckArgs) -> Result<ExitCode> {
    super::io::check_out(&a.out, "--out", "check")?;
    super::io::check_replace(&a.out, "check", a.force)?;
    super::io::check_report(&a.out, "check", a.force)?;
    let standards: Vec<Standard> = a.standard.iter().map(|s| load_standard(s)).collect::<Result<_>>()?;
    if !(a.max_spacing.is_finite() && a.max_spacing > 0.0) {
        return Err(InputError(format!("--max-spacing must be > 0 m, got {}", a.max_spacing)).into());
    }
    let longest_chord = standards.iter().flat_map(|s| s.chords.iter().map(|c| c.chord_m)).fold(20.0, f64::max);
    let rules = ProfileRules { max_spacing_m: a.max_spacing, min_length_m: longest_chord, ..ProfileRules::default() };
    // Read once: the bytes checked are the bytes hashed in the provenance.
    let delim = delimiter(&a.delimiter)?;
    let bytes = read_bytes(&a.profile)?;
    let shown = if a.profile.as_os_str() == "-" { PathBuf::from("<stdin>") } else { a.profile.clone() };
    let points = read_profile(&shown, &bytes, (&a.chainage_col, &a.settlement_col), delim)?;
    let profile = Profile::new(&points, &rules).map_err(|e| InputError(format!("{}: {e}", shown.display())))?;
    let alignment = match a.offset {
        Some(o) if o.is_finite() => Alignment::Offset(o),
        Some(o) => return Err(InputError(format!("--offset must be finite, got {o}")).into()),
        None => Alignment::AllPositions,
    };
    let model = a.files.model()?;
    let smooth = a.rail.is_smooth();
    let screen = match a.screen.as_str() {
        "none" => None,
        "auto" => ScreenTable::default_for(&model, &standards, smooth),
        file => {
            let text = super::io::read_capped_string(std::path::Path::new(file))
                .map_err(|e| InputError(format!("--screen {file}: cannot read: {e}")))?;
            let factor = slabsettle::check::line::DEFAULT_SCREEN_FACTOR;
            Some(if file.ends_with(".json") {
                ScreenTable::from_envelope_json(&text, file, &model, &standards, smooth, factor)?
            } else {
                status!(
                    "note: --screen {file}: a design_table.csv carries no inputs; it is taken to be an envelope of this \
                     check's standard, vehicle, track and solver (give its envelope.json to have that checked)"
                );
                ScreenTable::from_design_table_csv(&text, file, factor)
                    .map_err(|e| InputError(format!("--screen: {e}")))?
            })
        }
    };
    let settings = LineSettings { window_m: a.window, joint_chainage_m: a.joint_chainage, screen };
    let plan = slabsettle::check::line::plan(&model, &profile, &alignment, &settings)?;
    let profiles = a.rail.profiles(&plan.model)?;
    check_budget(&plan.work_bound(&a.speeds, profiles.len()), a.allow_long, ("this check", "window(s)"), CHECK_REMEDY)?;
    let inputs = CheckInputs {
        vehicle: &model.vehicle,
        track: &model.track,
        solver: &model.solver,
        standards: &standards,
        rail: a.rail.settings(),
        scenario: CheckScenario {
            speeds_km_h: &a.speeds,
            profile_file: shown.display().to_string(),
            profile_hash_fnv1a: fnv1a(&bytes),
            chainage_col: &a.chainage_col,
            settlement_col: &a.settlement_col,
            delimiter: &a.delimiter,
            max_spacing_m: a.max_spacing,
            offset_m: a.offset,
            joint_chainage_m: a.joint_chainage,
            window_m: a.window,
            screen: &a.screen,
        },
    };
    let provenance = Provenance::new(std::env::args().collect(), &inputs)?;
    if a.report {
        super::report::check_agrees(&a.out, ("check.json", serde_json::json!({ "provenance": &provenance })))?;
    }
    let bar = if std::io::stderr().is_terminal() && !super::quiet() {
        ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} check [{elapsed_precise}] {bar:40} {pos}/{len} runs, ETA {eta}")
            .expect("valid template"),
    );
    let progress = |done: u64, total: u64| {
        bar.set_length(total);
        bar.set_position(done);
    };
    let r = run_check_planned(plan, &standards, &profile, &a.speeds, &settings, &profiles, &progress)?;
    bar.finish_and_clear();
    let md = markdown(&a.profile.display().to_string(), &standards, &profile, &r)
        + &provenance.markdown_footer("check.json");
    let json = serde_json::to_string_pretty(&CheckJson { result: &r, provenance: &provenance })?;
    // One set, check.json last as its commit (super::io::write_set). Written before the
    // verdict is printed, so that a closed stdout cannot keep it from the folder.
    let files = [
        ("check.md", md.clone().into_bytes()),
        ("exceedances.csv", slabsettle::files::check::exceedances_csv(&r.exceedances)),
        ("check.json", json.clone().into_bytes()),
    ];
    // The report of an earlier check goes with its set (see simulate).
    write_set_with_charts(
        &a.out,
        &[],
        files.into(),
        &[&super::io::CHECK_FILES[..], &super::io::REPORT_FILES[..]].concat(),
    )?;
    if a.report {
        let n = super::report::build(&a.out)?;
        status!("report: {n} pages in {}", a.out.join("report.pdf").display());
    }
    if a.json {
        println!("{json}");
    } else {
        print!("{md}");
    }
    status!("wrote {}", a.out.display());
    Ok(ExitCode::from(if r.all_pass { 0 } else { 1 }))
}
