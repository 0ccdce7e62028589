//! `slabsettle envelope`: the allowable-settlement envelope with journal, resume, progress
//! bar; the result files are laid out by [`slabsettle::files::envelope`].

use std::fs::{File, OpenOptions};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;

use rayon::prelude::*;
use slabsettle::criteria::Standard;
use slabsettle::files::envelope::{
    certificate_markdown, certificate_summary, design_table, design_table_csv, markdown, EnvelopeJson, EnvelopeRow,
};
use slabsettle::provenance::{build_id, fnv1a, Provenance};
use slabsettle::search::budget::{work_bound, WorkBound, MAX_WORK_STEPS};
use slabsettle::search::expect::{compare, read_expected, Comparison};
use slabsettle::search::samples::DesignStatistic;
use slabsettle::search::verify::{points_to_verify, refined_model, verify_points, Verified, VerifyScope};
use slabsettle::search::{
    model_for_grid, run_envelope_points, search_point, shard_indices, EnvelopeConfig, PointResult,
};
use slabsettle::ParamError;

use super::io::{csv_bytes, InputError, ENVELOPE_FILES, JOURNAL};
use super::standards::load_standard;
use super::ModelArgs;

/// Arguments of `envelope`.
#[derive(Debug, clap::Args)]
pub struct EnvelopeArgs {
    /// Standard pack: a built-in name (`slabsettle standards` lists them) or a TOML file.
    #[arg(long, default_value = "china-hsr", value_name = "NAME|FILE")]
    pub standard: String,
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
    /// Settlement wavelengths (m), comma separated.
    #[arg(
        long,
        value_delimiter = ',',
        action = clap::ArgAction::Set,
        default_value = "5,6,7,8,10,15,20,30",
        value_name = "M,..",
        allow_hyphen_values = true
    )]
    pub wavelengths: Vec<f64>,
    /// Trough positions 1..8, comma separated.
    #[arg(
        long,
        value_delimiter = ',',
        action = clap::ArgAction::Set,
        default_value = "1,2,3,4,5,6,7,8",
        value_name = "P,..",
        allow_negative_numbers = true
    )]
    pub positions: Vec<u32>,
    /// Smallest amplitude of the search bracket (mm).
    #[arg(long, default_value_t = 0.0, value_name = "MM", allow_hyphen_values = true)]
    pub amp_min: f64,
    /// Largest amplitude of the search bracket (mm).
    #[arg(long, default_value_t = 60.0, value_name = "MM", allow_hyphen_values = true)]
    pub amp_max: f64,
    /// Width of the final bracket around A* (mm): A* passes, A* + tol fails.
    #[arg(long, default_value_t = 0.25, value_name = "MM", allow_hyphen_values = true)]
    pub tol: f64,
    /// Longest step of the upward march for the first exceedance (mm); the step shrinks as
    /// each criterion's margin shrinks. A failure window narrower than the step can be missed
    /// unless the near-limit scan (--scan-step) samples it. Default 1.25, or --tol if that is
    /// larger.
    #[arg(long, value_name = "MM", allow_hyphen_values = true)]
    pub max_step: Option<f64>,
    /// Also sample N equally spaced amplitudes per point: flags points where pass/fail is not
    /// monotone, and a failing sample below A* lowers A* to the first exceedance below it.
    #[arg(long, default_value_t = 0, value_name = "N", allow_negative_numbers = true)]
    pub check_monotone: usize,
    /// Near-limit scan step (mm; 0 = off, at most --tol): every interval between two passing
    /// probes below A* at either end of which a criterion is within --scan-margin of its limit
    /// is sampled every MM; a failing sample lowers A* below it and flags the point
    /// non-monotone (a criterion jagged near its limit can exceed it on windows narrower than
    /// the march step). Default 0.05, or --tol if that is smaller.
    #[arg(long, value_name = "MM", allow_hyphen_values = true)]
    pub scan_step: Option<f64>,
    /// Relative margin (0-1) below which a probe is near its limit, for --scan-step (0: no
    /// interval is scanned).
    /// Default 0.03.
    #[arg(long, value_name = "FRACTION", allow_hyphen_values = true)]
    pub scan_margin: Option<f64>,
    /// With --irregularity and --seeds K >= 2: the quantile q (0-1) of the per-sample A*
    /// reported beside the worst and the median. Default 0.05: the A* that 95 % of rail
    /// samples tolerate.
    #[arg(long, value_name = "Q", allow_hyphen_values = true)]
    pub quantile: Option<f64>,
    /// The statistic of the per-sample A* that the design table reports: worst (every
    /// amplitude up to A* passes on every sample), median, or quantile (--quantile); median and
    /// quantile need --seeds K >= 2.
    #[arg(long, value_enum, default_value_t = DesignArg::Worst)]
    pub design: DesignArg,
    /// Output folder (default `reports/<standard name>`).
    #[arg(short, long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Continue an interrupted run from the journal in the output folder.
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Start afresh in an output folder that already holds a journal or envelope results,
    /// replacing them (without it, such a folder is refused).
    #[arg(long)]
    pub force: bool,
    /// Also write the charts and the report (report.svg, report.pdf) into the output folder.
    #[arg(long)]
    pub report: bool,
    /// Certificate: re-simulate every design value (per speed and wavelength, the minimum over
    /// the positions; `--verify all`: every grid point) with a refined discretisation (every
    /// body at twice the resolution, half the time step) at A* and at A* + tol, and report
    /// whether the refined model agrees.
    #[arg(long, value_name = "SCOPE", num_args = 0..=1, default_missing_value = "design", value_enum)]
    pub verify: Option<VerifyArg>,
    /// Run an envelope whose worst-case work exceeds the budget of 1e11 time steps (about a
    /// month of processor time; the default envelope's bound is 7.4e9). Without it such an
    /// envelope is refused before any work, with its bound and what to change.
    #[arg(long)]
    pub allow_long: bool,
    /// Known points for CI: compute only the points listed in FILE (an envelope.csv of an
    /// earlier run, or a CSV with speed_km_h, wavelength_m, position, allowable_amplitude_mm and
    /// optionally governing, status) and compare. Exit 0 when every A* is within --expect-tol
    /// and the governing criterion (and status) agree, 1 naming each point that moved. Writes
    /// no files.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["speeds", "wavelengths", "positions", "resume", "force", "report", "verify", "out", "check_monotone"])]
    pub expect: Option<PathBuf>,
    /// Compute shard I of N only (e.g. `--shard 3/8` in a Slurm job array): a deterministic,
    /// interleaved subset of the grid points, into its own --out folder with its own journal
    /// and a shard.json; `slabsettle merge` joins the shards into the envelope.
    #[arg(long, value_name = "I/N", allow_hyphen_values = true, conflicts_with_all = ["verify", "report", "expect"])]
    pub shard: Option<String>,
    /// Largest accepted change of A* with --expect (mm). Default: --tol.
    #[arg(long, value_name = "MM", requires = "expect", allow_hyphen_values = true)]
    pub expect_tol: Option<f64>,
    #[command(flatten)]
    pub files: ModelArgs,
    #[command(flatten)]
    pub rail: super::IrregularityArgs,
}

/// `--design`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DesignArg {
    /// Every amplitude up to A* passes on every sample.
    Worst,
    /// The median of the per-sample A*.
    Median,
    /// The --quantile of the per-sample A*.
    Quantile,
}

impl DesignArg {
    fn statistic(self) -> DesignStatistic {
        match self {
            Self::Worst => DesignStatistic::Worst,
            Self::Median => DesignStatistic::Median,
            Self::Quantile => DesignStatistic::Quantile,
        }
    }
}

/// `--verify` SCOPE: which points the certificate re-simulates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum VerifyArg {
    /// The design values (per speed and wavelength, the minimum over the positions).
    Design,
    /// Every grid point.
    All,
}

impl From<VerifyArg> for VerifyScope {
    fn from(v: VerifyArg) -> Self {
        match v {
            VerifyArg::Design => VerifyScope::Design,
            VerifyArg::All => VerifyScope::All,
        }
    }
}

/// The sample statistics asked for need samples: `--quantile` and `--design median|quantile`
/// without K >= 2 rail irregularity samples are refused, as is `--verify` of a design table
/// that is not the worst sample's (the certificate re-simulates the joint search's values).
fn check_sample_flags(a: &EnvelopeArgs, cfg: &EnvelopeConfig) -> Result<()> {
    if a.quantile.is_some() && cfg.rail_profiles.len() < 2 {
        return Err(InputError(format!(
            "--quantile is a statistic over rail irregularity samples and needs --irregularity with --seeds K >= 2 \
             ({} sample(s) given)",
            cfg.rail_profiles.len()
        ))
        .into());
    }
    cfg.validate_samples()?;
    if a.verify.is_some() && cfg.design != DesignStatistic::Worst {
        return Err(InputError(format!(
            "--verify certifies the worst-sample design values (A* passes on every sample when re-simulated); it cannot \
             certify --design {}: run it with --design worst",
            cfg.design.name()
        ))
        .into());
    }
    Ok(())
}

/// What to change in an envelope's flags when its work exceeds the budget.
pub(crate) const ENVELOPE_REMEDY: &str = "narrow the grid (--speeds, --wavelengths, --positions), raise --tol or \
     --scan-step, lower --check-monotone, or raise the speeds (a slow train takes more steps)";

/// Refuse the work of `what` (`this envelope`) whose bound exceeds the budget unless `allowed`
/// (by `--allow-long`), saying what the bound is and what changes it (`remedy`).
pub(crate) fn check_budget(b: &WorkBound, allowed: bool, (what, units): (&str, &str), remedy: &str) -> Result<()> {
    if b.steps <= MAX_WORK_STEPS || allowed {
        return Ok(());
    }
    Err(InputError(format!(
        "{what} could take up to {:.3e} time steps ({} {units} × up to {:.0} solver runs each × up to \
         {:.0} steps per run; about {:.0} days of processor time at 26 µs per step), more than the budget of {:.0e} \
         steps. It bounds the work, it is not a forecast, but this much is more likely a \
         slip than a plan: {remedy}; or pass --allow-long to run it as it is",
        b.steps,
        b.points,
        b.runs_per_point,
        b.steps_per_run,
        b.steps * 26e-6 / 86_400.0,
        MAX_WORK_STEPS
    ))
    .into())
}

/// `shard.json`: the points one shard computed, with what `merge` needs to check and join it.
#[derive(Serialize, serde::Deserialize, Debug)]
pub(crate) struct ShardFile {
    /// `slabsettle-envelope-shard`.
    pub format: String,
    /// Hash of the inputs and the build: equal for every shard of one envelope.
    pub config_hash: String,
    /// This shard, 1-based.
    pub shard_index: usize,
    /// Shards in all.
    pub shard_count: usize,
    /// Base sections added to the model so that every trough fits.
    pub base_sections_added: usize,
    /// The effective inputs (as in envelope.json's provenance).
    pub inputs: serde_json::Value,
    /// Hash of the inputs.
    pub inputs_hash: String,
    /// The command line of the shard.
    pub command_line: Vec<String>,
    /// The shard's points, in grid order.
    pub points: Vec<PointResult>,
}

/// Parse `--shard I/N`.
fn parse_shard(s: &str, n_points: usize) -> Result<(usize, usize)> {
    let bad =
        || InputError(format!("--shard must be I/N with 1 <= I <= N <= {n_points} (the grid's points), got `{s}`"));
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if !(1 <= i && i <= n && n <= n_points) {
        return Err(bad().into());
    }
    Ok((i, n))
}

/// Journal header: identifies the run configuration the recorded points belong to.
#[derive(Serialize, serde::Deserialize, PartialEq, Debug)]
struct JournalHeader {
    journal: String,
    version: u32,
    config_hash: String,
    /// The build that wrote it (for the message when it is not continued; absent in journals
    /// written before 2026-12-22).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    build: Option<String>,
    /// The command line that started it (the same).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    command_line: Option<Vec<String>>,
}

/// The effective inputs of an envelope (its provenance; their hash keys the journal).
#[derive(Serialize)]
struct EnvelopeInputs<'a> {
    standard: &'a Standard,
    grid: &'a EnvelopeConfig,
    vehicle: &'a slabsettle::model::VehicleParams,
    track: &'a slabsettle::model::TrackParams,
    solver: &'a slabsettle::solver::config::SolverParams,
    rail: serde_json::Value,
}

/// Read the finished points of a journal, dropping an incomplete last line (a run killed
/// while writing it) and, when `repair`, rewriting the file without it. `None`: the file has
/// no complete header line (killed while creating it) and is to be started afresh.
fn read_journal(
    path: &Path,
    hash: &str,
    cfg: &EnvelopeConfig,
    (standard, layout): (&Standard, &slabsettle::model::TrackLayout),
    repair: bool,
) -> Result<Option<Vec<PointResult>>> {
    let text = super::io::read_capped_string(path)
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
        // What made it, where the journal says so.
        let made_by = match (&header.build, &header.command_line) {
            (Some(b), _) if *b != build_id() => format!(
                "It was written by build {b} (this is {}): a journal of another build is not continued, its points could \
                 differ.",
                build_id()
            ),
            (_, Some(argv)) => format!(
                "It was started by `{}` (a sweep's command when the folder is a sweep's combination): to continue it, \
                 give the same inputs (grid, search, model and standard flags, and --shard) with --resume.",
                argv.join(" ")
            ),
            _ => "It belongs to an envelope of other inputs (grid, search, model or standard flags, or --shard) or of \
                  another build."
                .to_string(),
        };
        return Err(InputError(format!(
            "--resume: journal {} belongs to a different run (configuration {} vs {}). {made_by} Otherwise replace it \
             with --force, or use another --out folder",
            path.display(),
            header.config_hash,
            hash
        ))
        .into());
    }
    // Every record must be a point of this grid, consistent in itself; a record repeated
    // identically (a duplicated line) counts once, two different records of one point are refused.
    let mut points: Vec<PointResult> = Vec::new();
    let mut line_of: std::collections::HashMap<usize, usize> = std::collections::HashMap::new();
    for (n, l) in lines.enumerate() {
        let line = n + 2;
        let bad = |msg: String| InputError(format!("journal {} line {line}: {msg}", path.display()));
        let p: PointResult = serde_json::from_str(l).map_err(|e| bad(e.to_string()))?;
        p.validate_record(cfg, standard, layout).map_err(|m| bad(format!("{m}; run with --force to start afresh")))?;
        if let Some(&first) = line_of.get(&p.index) {
            let earlier = points.iter().find(|q| q.index == p.index).expect("recorded");
            if *earlier != p {
                return Err(bad(format!(
                    "point {} is recorded twice with different results (lines {first} and {line}); run with \
                     --force to start afresh",
                    p.index
                ))
                .into());
            }
            continue;
        }
        line_of.insert(p.index, line);
        points.push(p);
    }
    if repair && complete.len() != text.len() {
        std::fs::write(path, complete).with_context(|| format!("cannot repair journal {}", path.display()))?;
    }
    Ok(Some(points))
}

/// `envelope --expect FILE`: recompute the listed points and compare them with the file.
fn run_expect(a: &EnvelopeArgs, path: &Path, standard: &Standard) -> Result<ExitCode> {
    let bytes = super::io::read_capped(path)
        .map_err(|e| InputError(format!("--expect {}: cannot read: {e}", path.display())))?;
    let expected = read_expected(&bytes).map_err(|e| InputError(format!("--expect {}: {e}", path.display())))?;
    let tol = a.expect_tol.unwrap_or(a.tol);
    if !(tol.is_finite() && tol >= 0.0) {
        return Err(InputError(format!("--expect-tol must be a finite tolerance >= 0 mm, got {tol}")).into());
    }
    let uniq = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let mut positions: Vec<u32> = expected.iter().map(|e| e.position).collect();
    positions.sort_unstable();
    positions.dedup();
    let mut cfg = grid_config(a);
    cfg.speeds_km_h = uniq(expected.iter().map(|e| e.speed_km_h).collect());
    cfg.wavelengths_m = uniq(expected.iter().map(|e| e.wavelength_m).collect());
    cfg.positions = positions;
    cfg.validate().map_err(|e| InputError(format!("--expect {}: {e}", path.display())))?;
    // Every expectation must be one the search can give, before any work.
    let ids: Vec<&str> =
        standard.criteria.iter().map(|c| c.id.as_str()).chain(standard.chords.iter().map(|c| c.id.as_str())).collect();
    for e in &expected {
        let (lo, hi) = (cfg.amp_min_mm, cfg.amp_max_mm);
        if !(lo..=hi).contains(&e.allowable_amplitude_mm) {
            return Err(InputError(format!(
                "--expect {} line {}: allowable_amplitude_mm {} mm lies outside the search range {lo}..{hi} mm \
                 (--amp-min, --amp-max)",
                path.display(),
                e.line,
                e.allowable_amplitude_mm
            ))
            .into());
        }
        if let Some(g) = e.governing.as_deref().filter(|g| *g != "none" && standard.criterion_index(g).is_none()) {
            return Err(InputError(format!(
                "--expect {} line {}: governing `{g}` is not a criterion of `{}` ({}, or none)",
                path.display(),
                e.line,
                standard.name,
                ids.join(", ")
            ))
            .into());
        }
    }
    let (model, _) = model_for_grid(&a.files.model()?, &cfg)?;
    cfg.rail_profiles = a.rail.profiles(&model)?;
    check_sample_flags(a, &cfg)?;
    let grid = cfg.points();
    let listed: Vec<usize> = expected
        .iter()
        .filter_map(|e| grid.iter().position(|p| *p == (e.speed_km_h, e.wavelength_m, e.position)))
        .collect();
    check_budget(
        &work_bound(&model, &cfg, &listed)?,
        a.allow_long,
        ("this --expect check", "grid point(s)"),
        ENVELOPE_REMEDY,
    )?;
    let results: Vec<PointResult> = expected
        .par_iter()
        .enumerate()
        .map(|(i, e)| search_point(&model, standard, &cfg, i, (e.speed_km_h, e.wavelength_m, e.position), None))
        .collect::<std::result::Result<_, _>>()?;
    let cmp: Vec<Comparison> = expected.iter().zip(&results).map(|(e, r)| compare(e, r, tol)).collect();
    println!("| point | expected A* (mm) | A* now (mm) | change (mm) | governing now | verdict |");
    println!("|---|---:|---:|---:|---|---|");
    for c in &cmp {
        println!(
            "| {} | {:.3} | {:.3} | {:+.3} | {} | {} |",
            c.expected.name(),
            c.expected.allowable_amplitude_mm,
            c.allowable_amplitude_mm,
            c.moved_mm,
            c.governing,
            if c.agrees { "agrees".to_string() } else { format!("MOVED: {}", c.reason) }
        );
    }
    let moved: Vec<&Comparison> = cmp.iter().filter(|c| !c.agrees).collect();
    for c in &moved {
        status!("moved: {} (line {}): {}", c.expected.name(), c.expected.line, c.reason);
    }
    println!("\n{} of {} points agree with {} within ±{tol} mm", cmp.len() - moved.len(), cmp.len(), path.display());
    Ok(ExitCode::from(if moved.is_empty() { 0 } else { 1 }))
}

/// Refuse a search flag without effect (and that would still be recorded in the provenance
/// as if applied): `--scan-margin` with the near-limit scan off (`--scan-step 0`).
pub(crate) fn check_search_flags(a: &EnvelopeArgs, cfg: &EnvelopeConfig) -> Result<(), ParamError> {
    if a.scan_margin.is_some() && cfg.scan_step_mm == 0.0 {
        return Err(ParamError::new(
            "--scan-margin",
            "applies to the near-limit scan (--scan-step > 0) only, which --scan-step 0 turns off: give a scan \
             step, or leave --scan-margin out",
        ));
    }
    Ok(())
}

/// The grid and search settings of the flags.
pub(crate) fn grid_config(a: &EnvelopeArgs) -> EnvelopeConfig {
    EnvelopeConfig {
        speeds_km_h: a.speeds.clone(),
        wavelengths_m: a.wavelengths.clone(),
        positions: a.positions.clone(),
        amp_min_mm: a.amp_min,
        amp_max_mm: a.amp_max,
        tol_mm: a.tol,
        max_step_mm: a.max_step.unwrap_or(EnvelopeConfig::default().max_step_mm.max(a.tol)),
        check_monotone: a.check_monotone,
        scan_step_mm: a.scan_step.unwrap_or(EnvelopeConfig::default().scan_step_mm.min(a.tol)),
        scan_margin: a.scan_margin.unwrap_or(EnvelopeConfig::default().scan_margin),
        quantile: a.quantile.unwrap_or(EnvelopeConfig::default().quantile),
        design: a.design.statistic(),
        rail_profiles: Vec::new(),
        ..EnvelopeConfig::default()
    }
}

/// The files of an envelope folder that a replacing run puts aside: its results and journal.
pub fn envelope_set() -> Vec<&'static str> {
    let mut set: Vec<&str> = ENVELOPE_FILES.to_vec();
    set.push(JOURNAL);
    set
}

/// Run `envelope`.
pub fn run(a: EnvelopeArgs) -> Result<ExitCode> {
    run_or_check(a, false)
}

/// Every check `envelope` makes before it changes anything in its folder (the flags, the
/// inputs, the folder and, with `--resume`, that its journal belongs to these inputs), and
/// nothing else: `sweep --resume` checks every combination so before it touches any.
pub fn check_only(a: EnvelopeArgs) -> Result<()> {
    run_or_check(a, true).map(|_| ())
}

fn run_or_check(a: EnvelopeArgs, check_only: bool) -> Result<ExitCode> {
    let standard = load_standard(&a.standard)?;
    if let Some(path) = &a.expect {
        return run_expect(&a, path, &standard);
    }
    if a.expect_tol.is_some() {
        return Err(
            InputError("--expect-tol applies to --expect only: give --expect FILE, or leave it out".into()).into()
        );
    }
    let cfg = grid_config(&a);
    cfg.validate()?;
    check_search_flags(&a, &cfg)?;
    let shard = a.shard.as_deref().map(|s| parse_shard(s, cfg.points().len())).transpose()?;
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("reports").join(&standard.name));
    // What a run killed before it wrote anything had put aside goes back first, so that the
    // checks below see the results as they were.
    super::io::recover_stash(&out, super::io::STASH_DIR)?;
    super::io::check_out(&out, "--out", "envelope")?;
    let journal_path = out.join(JOURNAL);
    // Past results are never replaced without being asked.
    super::io::check_report(&out, "envelope", a.resume || a.force)?;
    if !a.resume && !a.force {
        if let Some(f) = std::iter::once(&JOURNAL).chain(ENVELOPE_FILES.iter()).find(|f| out.join(f).exists()) {
            let aside = out.join(super::io::STASH_DIR);
            let stash = if aside.is_dir() {
                format!(
                    " ({} holds the results it replaces, put aside by that run, which was killed: --resume finishes \
                     it, --force replaces both)",
                    aside.display()
                )
            } else {
                String::new()
            };
            return Err(InputError(format!(
                "--out {} already holds the results of an envelope ({f}){stash}: continue its journal with --resume, \
                 replace them with --force, or choose another --out folder",
                out.display()
            ))
            .into());
        }
    }
    // A resume continues a journal; finished results without one (e.g. merged shards) are
    // never replaced by a resume, only with --force.
    if a.resume && !a.force && !journal_path.exists() {
        if let Some(f) = ENVELOPE_FILES.iter().find(|f| out.join(f).exists()) {
            return Err(InputError(format!(
                "--resume: --out {} holds results of an envelope ({f}) but no journal.jsonl to continue: \
                 nothing to resume; replace them with --force, or choose another --out folder",
                out.display()
            ))
            .into());
        }
    }
    let base = a.files.model()?;
    let (model, added) = model_for_grid(&base, &cfg)?;
    model.check_processing(&standard, None)?;
    let fine = match a.verify {
        Some(scope) => Some((refined_model(&model)?, VerifyScope::from(scope))),
        None => None,
    };
    let mut cfg = cfg;
    cfg.rail_profiles = a.rail.profiles(&model)?;
    check_sample_flags(&a, &cfg)?;
    // The whole envelope is bounded, also in a shard of it (each shard then needs --allow-long).
    let all: Vec<usize> = (0..cfg.points().len()).collect();
    let what = if shard.is_some() { "this envelope (all its shards together)" } else { "this envelope" };
    check_budget(&work_bound(&model, &cfg, &all)?, a.allow_long, (what, "grid point(s)"), ENVELOPE_REMEDY)?;
    let mine = match shard {
        Some((i, n)) => shard_indices(cfg.points().len(), i, n),
        None => all,
    };
    let inputs = EnvelopeInputs {
        standard: &standard,
        grid: &cfg,
        vehicle: &model.vehicle,
        track: &model.track,
        solver: &model.solver,
        rail: a.rail.settings(),
    };
    let provenance = Provenance::new(std::env::args().collect(), &inputs)?;
    if a.report {
        let own = serde_json::json!({
            "provenance": &provenance,
            "standard": &standard,
            "grid": &cfg,
            "model": { "base_sections_added": added },
        });
        super::report::check_agrees(&out, ("envelope.json", own))?;
    }
    // The journal belongs to these inputs and this build: a journal of another build is not
    // resumed (its points could differ).
    let config_hash = fnv1a(format!("{}/{}", provenance.inputs_hash, build_id()).as_bytes());
    // A shard's journal belongs to its shard too.
    let hash = match shard {
        Some((i, n)) => fnv1a(format!("{config_hash}/shard {i}/{n}").as_bytes()),
        None => config_hash.clone(),
    };
    let resumed = if a.resume && journal_path.exists() {
        read_journal(&journal_path, &hash, &cfg, (&standard, &model.layout), !check_only)?
    } else {
        None
    };
    if check_only {
        return Ok(ExitCode::SUCCESS);
    }
    // From here on the folder is being computed into: the results of an earlier run (and its
    // journal, unless this run continues it) are put aside, so that a killed run never leaves
    // them beside a new journal, and put back if this run fails.
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let replaced = if resumed.is_none() { envelope_set() } else { ENVELOPE_FILES.to_vec() };
    let stash = super::io::Stash::put_aside(&out, &replaced, a.force || a.resume)?;
    stash.around(|| {
        let journal = if resumed.is_some() {
            OpenOptions::new().append(true).open(&journal_path)?
        } else {
            let mut f = File::create(&journal_path).with_context(|| format!("cannot create {}", journal_path.display()))?;
            let h = JournalHeader {
                journal: "slabsettle-envelope".into(),
                version: 1,
                config_hash: hash.clone(),
                build: Some(build_id()),
                command_line: Some(provenance.command_line.clone()),
            };
            writeln!(f, "{}", serde_json::to_string(&h)?)
                .with_context(|| format!("cannot write {}", journal_path.display()))?;
            f.sync_data().ok();
            f
        };
        let done = resumed.unwrap_or_default();
        let journal = Mutex::new(journal);
        let indices = mine;
        let total = indices.len();
        let pending = total - done.len().min(total);
        let bar = points_bar("envelope", pending);
        if added > 0 {
            status!(
                "note: the model was extended by {added} base section(s) to {} so that every trough of the grid, with the run-out behind it, fits on the rail",
                model.layout.n_bases
            );
        }
        if !done.is_empty() {
            status!("resuming: {} of {total} points already in {}", done.len(), journal_path.display());
        } else if a.resume {
            status!("note: --resume: no finished point in {} yet; computing every point", out.display());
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
        let points = run_envelope_points(&model, &standard, &cfg, &indices, done, &on_point)?;
        bar.finish_and_clear();
        if let Some(e) = write_err.into_inner().expect("lock") {
            return Err(anyhow::Error::new(e).context(format!("cannot write {}", journal_path.display())));
        }
        let verified = match &fine {
            Some((fine, scope)) => Some(certify(fine, *scope, &standard, &cfg, &points)?),
            None => None,
        };
        let elapsed = clock.elapsed().as_secs_f64();
        if let Some((i, n)) = shard {
            let file = ShardFile {
                format: "slabsettle-envelope-shard".into(),
                config_hash,
                shard_index: i,
                shard_count: n,
                base_sections_added: added,
                inputs: provenance.inputs.clone(),
                inputs_hash: provenance.inputs_hash.clone(),
                command_line: provenance.command_line.clone(),
                points,
            };
            super::io::write_set(
                &out,
                &[("shard.json", serde_json::to_string_pretty(&file)?.into_bytes())],
                &["shard.json"],
            )?;
            let runs: u64 = file.points.iter().map(|p| u64::from(p.runs)).sum();
            println!(
                "shard {i}/{n}: {} of {} points, {runs} solver runs, {elapsed:.1} s wall time; wrote {} (join the shards with `slabsettle merge`)",
                file.points.len(),
                cfg.points().len(),
                out.join("shard.json").display()
            );
            return Ok(ExitCode::SUCCESS);
        }
        write_results(&out, &provenance, &standard, &cfg, (&model, added), &points, verified.as_ref(), a.report)?;
        let runs: u64 = points.iter().map(|p| u64::from(p.runs)).sum();
        let sample_runs: u64 = points.iter().filter_map(|p| p.samples.as_ref()).map(|s| u64::from(s.sample_runs)).sum();
        let per_sample = if sample_runs > 0 {
            format!(" and {sample_runs} single-sample runs of the per-sample searches")
        } else {
            String::new()
        };
        println!(
            "{} points, {} solver runs ({:.1} per point){per_sample}, {elapsed:.1} s wall time; wrote {}",
            points.len(),
            runs,
            runs as f64 / points.len() as f64,
            out.display()
        );
        Ok(ExitCode::SUCCESS)
    })
}

/// The `--verify` certificate of an envelope's `points` (made with `cfg` against `standard`) on
/// `fine`, the refined model, with its status line and progress bar (`envelope` and `merge`).
pub(crate) fn certify(
    fine: &slabsettle::solver::Model,
    scope: VerifyScope,
    standard: &Standard,
    cfg: &EnvelopeConfig,
    points: &[PointResult],
) -> Result<Verified> {
    let todo = points_to_verify(cfg, points, scope).len();
    status!(
        "verify: re-simulating {todo} {} with the refined discretisation ({})",
        match scope {
            VerifyScope::Design => "design values",
            VerifyScope::All => "grid points",
        },
        fine.solver.describe()
    );
    let bar = points_bar("verify", todo);
    let certificates = verify_points(fine, standard, cfg, points, scope, &|_| bar.inc(1))?;
    bar.finish_and_clear();
    Ok(Verified { scope, certificates })
}

/// A progress bar over `len` points on a terminal (hidden otherwise, and with `-q`).
fn points_bar(what: &str, len: usize) -> ProgressBar {
    let bar = if std::io::stderr().is_terminal() && !super::quiet() {
        ProgressBar::with_draw_target(Some(len as u64), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} {what} [{{elapsed_precise}}] {{bar:40}} {{pos}}/{{len}} points, ETA {{eta}}"
        ))
        .expect("valid template"),
    );
    bar
}

/// Write an envelope's result set (`envelope.csv`, `design_table.csv`, `envelope.md`,
/// `envelope.json` last as its commit), the report if asked, and print the design table.
#[allow(clippy::too_many_arguments)]
pub(crate) fn write_results(
    out: &Path,
    provenance: &Provenance,
    standard: &Standard,
    cfg: &EnvelopeConfig,
    (model, added): (&slabsettle::solver::Model, usize),
    points: &[PointResult],
    verified: Option<&Verified>,
    report: bool,
) -> Result<()> {
    let certs = verified.map(|v| v.certificates.as_slice());
    let csv = csv_bytes(points.iter().map(|p| EnvelopeRow::new(p, certs, standard.needs_history())))?;
    let json = EnvelopeJson::new(provenance, standard, cfg, (model, added), points, verified);
    let mut md = markdown(standard, cfg, model, added, points);
    if let Some(v) = verified {
        md.push_str(&certificate_markdown(cfg, points, v));
    }
    md.push_str(&provenance.markdown_footer("envelope.json"));
    // One set, envelope.json (what `report` reads) last as its commit.
    let files = [
        ("envelope.csv", csv),
        ("design_table.csv", design_table_csv(cfg, points)),
        ("envelope.md", md.into_bytes()),
        ("envelope.json", serde_json::to_string_pretty(&json)?.into_bytes()),
    ];
    // An earlier report goes with the set it was made from (see simulate).
    super::io::write_set_with_charts(
        out,
        &[],
        files.into(),
        &["envelope.csv", "design_table.csv", "envelope.md", "envelope.json", "report.svg", "report.pdf"],
    )?;
    if report {
        let n = super::report::build(out)?;
        status!("report: {n} pages in {}", out.join("report.pdf").display());
    }
    println!("{}", design_table(standard, cfg, points));
    if let Some(v) = verified {
        println!("{}", certificate_summary(cfg, points, v));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The budget refuses work above it, naming the bound and the way out, and lets it run
    /// with `--allow-long` or at the budget itself.
    #[test]
    fn the_work_budget_refuses_above_it_unless_asked() {
        let at = |steps: f64| WorkBound { points: 2, runs_per_point: 10.0, steps_per_run: 5.0, runs: 20.0, steps };
        assert!(check_budget(&at(MAX_WORK_STEPS), false, ("this envelope", "grid point(s)"), ENVELOPE_REMEDY).is_ok());
        assert!(
            check_budget(&at(2.0 * MAX_WORK_STEPS), true, ("this envelope", "grid point(s)"), ENVELOPE_REMEDY).is_ok()
        );
        let e = check_budget(&at(2.0 * MAX_WORK_STEPS), false, ("this envelope", "grid point(s)"), ENVELOPE_REMEDY)
            .unwrap_err();
        let m = format!("{e:#}");
        assert!(e.downcast_ref::<InputError>().is_some(), "bad input, exit 2: {m}");
        assert!(m.contains("up to 2.000e11 time steps") && m.contains("--allow-long") && m.contains("--tol"), "{m}");
    }
}
