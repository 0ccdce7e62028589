//! `slabsettle sweep CAMPAIGN.toml`: an envelope per combination of varied inputs
//! ([`slabsettle::sweep`]), each in its own folder of the output (resumable like `envelope`),
//! and the design values side by side in `sweep.md/csv/json` with a chart per speed.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Parser;
use serde::Serialize;

use rayon::prelude::*;
use slabsettle::criteria::Standard;
use slabsettle::files::envelope::{check_points, point_from_json};
use slabsettle::model::{TrackParams, VehicleParams};
use slabsettle::provenance::Provenance;
use slabsettle::report::charts::{self, Series};
use slabsettle::search::budget::work_bound;
use slabsettle::search::verify::design_point;
use slabsettle::search::{cell_text, model_for_grid, EnvelopeConfig, PointResult};
use slabsettle::solver::{Model, SolverParams};
use slabsettle::sweep::{self, Campaign, Combination};

use super::io::InputError;
use super::standards::load_standard;

/// Arguments of `sweep`.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// The campaign (TOML): `combine = "product"|"zip"`, `[envelope]` settings and `[vary]`
    /// lists of values per parameter path (as `slabsettle params` prints them), parameter files
    /// (`vehicle`, `track`, `solver`) or standards (`standard`). Files are relative to it.
    #[arg(value_name = "CAMPAIGN")]
    pub campaign: PathBuf,
    /// Output folder (default `reports/sweeps/<campaign name>`): one folder per combination
    /// (`001`, `002`, …) with its envelope, and sweep.md/csv/json.
    #[arg(short, long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Continue an interrupted sweep: finished combinations are read back from their journals,
    /// the others resumed or computed.
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Start afresh in an output folder that holds a sweep, replacing its results.
    #[arg(long)]
    pub force: bool,
    /// Compute the combinations of shard I of N only (every N-th from the I-th), into the same
    /// output folder layout; after all shards, `slabsettle sweep CAMPAIGN --resume -o DIR` on
    /// the joined folder writes the summary without recomputing.
    #[arg(long, value_name = "I/N", allow_hyphen_values = true)]
    pub shard: Option<String>,
    /// Run a campaign in which a combination's envelope exceeds the work budget of 1e11 time
    /// steps (`envelope --allow-long`); passed on to each combination's envelope.
    #[arg(long)]
    pub allow_long: bool,
}

/// One combination, resolved: its inputs and the `envelope` arguments that compute it.
struct Resolved {
    combination: Combination,
    folder: String,
    standard: Standard,
    vehicle: VehicleParams,
    track: TrackParams,
    solver: SolverParams,
    /// The track layout of its envelope's model (extended to fit the grid, as `envelope` does),
    /// against which its results are read back.
    layout: slabsettle::model::TrackLayout,
    /// `slabsettle envelope …` arguments (without the program name).
    argv: Vec<String>,
}

#[derive(Parser)]
#[command(name = "slabsettle")]
struct EnvelopeOnly {
    #[command(flatten)]
    a: super::envelope::EnvelopeArgs,
}

/// `sweep.json`.
#[derive(Serialize)]
struct SweepJson<'a> {
    format: &'static str,
    provenance: &'a Provenance,
    campaign: &'a Campaign,
    combinations: Vec<CombinationJson>,
}

#[derive(Serialize)]
struct CombinationJson {
    index: usize,
    folder: String,
    values: serde_json::Map<String, serde_json::Value>,
    /// The plain `slabsettle envelope` command that computes this combination, paths as the
    /// sweep gave them (relative to the working directory of the sweep).
    envelope_command: String,
    /// Hash of the combination envelope's effective inputs (its envelope.json provenance).
    inputs_hash: String,
    design_values: Vec<DesignRow>,
}

/// One design value of one combination (`sweep.csv` row without the varied values).
#[derive(Serialize, Clone)]
struct DesignRow {
    speed_km_h: f64,
    wavelength_m: f64,
    /// Design value: the minimum of A* over the positions (mm); a lower bound for
    /// passes_at_max, the bracket minimum for fails_at_min.
    a_star_mm: f64,
    status: &'static str,
    position: u32,
    governing: String,
}

fn campaign_error(path: &Path, e: slabsettle::ParamError) -> anyhow::Error {
    InputError(format!("campaign {}: {}: {}", path.display(), e.field, e.message)).into()
}

/// Read every combination's inputs and check them (and the grid) before any work.
fn resolve(path: &Path, c: &Campaign, allow_long: bool) -> Result<(EnvelopeConfig, Vec<Resolved>)> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let rel = |f: &str| -> String {
        let p = Path::new(f);
        if p.is_absolute() {
            f.to_string()
        } else {
            dir.join(p).display().to_string()
        }
    };
    for v in &c.vary {
        let head = v.path.split('.').next().unwrap_or_default();
        if !(v.is_whole() || (["vehicle", "track", "solver"].contains(&head) && v.path.contains('.'))) {
            return Err(campaign_error(
                path,
                slabsettle::ParamError::new(
                    format!("vary.{}", v.path),
                    "unknown input: vary a parameter (vehicle.…, track.…, solver.…, as `slabsettle params` prints \
                     them), a parameter file (vehicle, track, solver) or a standard (standard)",
                ),
            ));
        }
    }
    let e = &c.envelope;
    // The grid as `envelope` flags (only those the campaign sets: the others take the
    // envelope's defaults), read by the envelope's own flag parser.
    let list = |v: &[f64]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(",");
    let num = |x: Option<f64>| x.map(|x| x.to_string());
    let positions = e.positions.as_ref().map(|p| p.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(","));
    // Each `[envelope]` key, its envelope flag and its value (when given).
    let grid: [(&str, &str, Option<String>); 9] = [
        ("speeds_km_h", "--speeds", e.speeds_km_h.as_deref().map(list)),
        ("wavelengths_m", "--wavelengths", e.wavelengths_m.as_deref().map(list)),
        ("positions", "--positions", positions),
        ("amp_min_mm", "--amp-min", num(e.amp_min_mm)),
        ("amp_max_mm", "--amp-max", num(e.amp_max_mm)),
        ("tol_mm", "--tol", num(e.tol_mm)),
        ("max_step_mm", "--max-step", num(e.max_step_mm)),
        ("scan_step_mm", "--scan-step", num(e.scan_step_mm)),
        ("scan_margin", "--scan-margin", num(e.scan_margin)),
    ];
    // An empty list is the campaign's error, not a flag's (it would reach clap as `--speeds ''`).
    if let Some((k, _, _)) = grid.iter().find(|(_, _, v)| v.as_deref() == Some("")) {
        return Err(InputError(format!(
            "campaign {}: envelope.{k}: the list is empty: give at least one value, or leave the key out for the default",
            path.display()
        ))
        .into());
    }
    let grid_flags: Vec<String> =
        grid.iter().filter_map(|(_, flag, v)| v.as_ref().map(|v| [flag.to_string(), v.clone()])).flatten().collect();
    let key = |flag: &str| grid.iter().find(|g| g.1 == flag).map_or(flag, |g| g.0).to_string();
    let parsed =
        EnvelopeOnly::try_parse_from(std::iter::once("slabsettle".to_string()).chain(grid_flags.iter().cloned()))
            .map_err(|err| {
                InputError(format!("campaign {}: [envelope]: {}", path.display(), err.to_string().trim()))
            })?;
    let cfg = super::envelope::grid_config(&parsed.a);
    cfg.validate().and_then(|()| super::envelope::check_search_flags(&parsed.a, &cfg)).map_err(|err| {
        InputError(format!("campaign {}: envelope.{}: {}", path.display(), key(&err.field), err.message))
    })?;
    // A combination's parameter file: its own, else the campaign's base file, else none.
    let load = |file: Option<&toml::Value>, base: &Option<String>| -> Option<String> {
        match (file, base) {
            (Some(v), _) => Some(rel(v.as_str().expect("checked: strings"))),
            (None, Some(b)) => Some(rel(b)),
            (None, None) => None,
        }
    };
    let combos = c.combinations().map_err(|e| campaign_error(path, e))?;
    let width = combos.len().to_string().len().max(3);
    let mut out = Vec::new();
    for combo in combos {
        let at = |e: anyhow::Error| -> anyhow::Error {
            InputError(format!("campaign {}, combination {} ({}): {e:#}", path.display(), combo.index, combo.label()))
                .into()
        };
        let vehicle_file = load(combo.get("vehicle"), &e.vehicle);
        let track_file = load(combo.get("track"), &e.track);
        let solver_file = load(combo.get("solver"), &e.solver);
        let mut vehicle: VehicleParams = match &vehicle_file {
            Some(f) => super::io::load_toml(Path::new(f), "vehicle").map_err(at)?,
            None => VehicleParams::default(),
        };
        let mut track: TrackParams = match &track_file {
            Some(f) => super::io::load_toml(Path::new(f), "track").map_err(at)?,
            None => TrackParams::default(),
        };
        let mut solver: SolverParams = match &solver_file {
            Some(f) => super::io::load_toml(Path::new(f), "solver").map_err(at)?,
            None => SolverParams::default(),
        };
        for (p, v) in combo.values.iter().filter(|(p, _)| p.contains('.')) {
            let bad = |e: slabsettle::ParamError| at(anyhow::anyhow!("{}: {}", e.field, e.message));
            match p.split('.').next() {
                Some("vehicle") => vehicle = sweep::apply(&vehicle, "vehicle", p, v).map_err(bad)?,
                Some("track") => track = sweep::apply(&track, "track", p, v).map_err(bad)?,
                _ => solver = sweep::apply(&solver, "solver", p, v).map_err(bad)?,
            }
        }
        // A refused field names its file: the base file it came from (unless the combination
        // varies that very field).
        let from = |e: slabsettle::ParamError, file: &Option<String>| -> anyhow::Error {
            let varied = combo.values.iter().any(|(p, _)| *p == e.field);
            match file {
                Some(f) if !varied => at(anyhow::Error::new(e).context(format!("file {f}"))),
                _ => at(e.into()),
            }
        };
        vehicle.validate().map_err(|e| from(e, &vehicle_file))?;
        track.validate().map_err(|e| from(e, &track_file))?;
        solver.validate().map_err(|e| from(e, &solver_file))?;
        let layout = slabsettle::model::TrackLayout::new(&track).map_err(|e| at(e.into()))?;
        let standard_name = match combo.get("standard") {
            Some(v) => {
                let s = v.as_str().expect("checked: strings");
                if Standard::builtin(s).is_some() {
                    s.to_string()
                } else {
                    rel(s)
                }
            }
            None => match &e.standard {
                Some(s) if Standard::builtin(s).is_none() => rel(s),
                Some(s) => s.clone(),
                None => "china-hsr".to_string(),
            },
        };
        let standard = load_standard(&standard_name).map_err(at)?;
        let folder = format!("{:0width$}", combo.index);
        let mut argv = vec!["envelope".to_string(), "--standard".into(), standard_name];
        argv.extend(grid_flags.iter().cloned());
        out.push(Resolved { combination: combo, folder, standard, vehicle, track, solver, layout, argv });
    }
    // Every combination's model on the grid (the troughs fit, the standard's processing suits
    // the solver's step), checked before any envelope runs, in parallel.
    out.par_iter_mut()
        .map(|r| -> Result<()> {
            let named = |e: anyhow::Error| -> anyhow::Error {
                InputError(format!(
                    "campaign {}, combination {} ({}): {e:#}",
                    path.display(),
                    r.combination.index,
                    r.combination.label()
                ))
                .into()
            };
            let m = Model::new(r.vehicle.clone(), r.track.clone(), r.solver.clone()).map_err(|e| named(e.into()))?;
            let (m, _) = model_for_grid(&m, &cfg).map_err(|e| named(e.into()))?;
            m.check_processing(&r.standard, None).map_err(|e| named(e.into()))?;
            r.layout = m.layout.clone();
            // Each combination is an envelope, bounded as one (their number is bounded too).
            let all: Vec<usize> = (0..cfg.points().len()).collect();
            let b = work_bound(&m, &cfg, &all).map_err(|e| named(e.into()))?;
            let remedy = "narrow the grid of the campaign's [envelope] (speeds_km_h, wavelengths_m, positions), raise \
                          its tol_mm or scan_step_mm, or raise the speeds";
            super::envelope::check_budget(&b, allow_long, ("its envelope", "grid point(s)"), remedy).map_err(named)
        })
        // The first refused combination in campaign order, whatever the thread count.
        .collect::<Vec<Result<()>>>()
        .into_iter()
        .collect::<Result<Vec<()>>>()?;
    Ok((cfg, out))
}

/// Parse `--shard I/N` against the number of combinations.
fn parse_shard(s: &str, n: usize) -> Result<(usize, usize)> {
    let bad = || InputError(format!("--shard must be I/N with 1 <= I <= N <= {n} (the combinations), got `{s}`"));
    let (i, k) = s.split_once('/').ok_or_else(bad)?;
    let (i, k): (usize, usize) = (i.trim().parse().map_err(|_| bad())?, k.trim().parse().map_err(|_| bad())?);
    if !(1 <= i && i <= k && k <= n) {
        return Err(bad().into());
    }
    Ok((i, k))
}

/// The points of a finished envelope folder, read back from its envelope.json and checked as
/// `report` checks them (grid, standard, track layout, each record in itself): a file edited
/// or cut short is named, not summarised.
fn read_points(dir: &Path, cfg: &EnvelopeConfig, c: &Resolved) -> Result<(String, Vec<PointResult>)> {
    let f = dir.join("envelope.json");
    let text = super::io::read_capped_string(&f).with_context(|| format!("cannot read {}", f.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{} does not parse", f.display()))?;
    let hash = v["provenance"]["inputs_hash"].as_str().unwrap_or_default().to_string();
    let points = v["points"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|p| point_from_json(p.clone()).map_err(|e| InputError(format!("{}: {e}", f.display())).into()))
        .collect::<Result<Vec<PointResult>>>()?;
    check_points(&points, cfg, &c.standard, &c.layout).map_err(|e| InputError(format!("{}: {e}", f.display())))?;
    Ok((hash, points))
}

/// The files of a combination folder that a forced sweep replaces (and puts aside meanwhile):
/// its envelope's results, journal and input files.
fn combination_set() -> Vec<&'static str> {
    let mut set: Vec<&str> = super::io::ENVELOPE_FILES.to_vec();
    set.extend([super::io::JOURNAL, "vehicle.toml", "track.toml", "solver.toml"]);
    set
}

/// Whether the summary `sweep_json` describes the combination folders of `out` as they are:
/// each combination it lists holds a finished envelope of the inputs hash it records, with no
/// stash beside it.
fn summary_matches_its_combinations(sweep_json: &Path, out: &Path) -> bool {
    let Ok(v) = super::io::read_capped_string(sweep_json).map(|t| serde_json::from_str::<serde_json::Value>(&t)) else {
        return false;
    };
    let Some(combos) = v.ok().and_then(|v| v["combinations"].as_array().cloned()) else { return false };
    !combos.is_empty()
        && combos.iter().all(|c| {
            let (Some(folder), Some(hash)) = (c["folder"].as_str(), c["inputs_hash"].as_str()) else { return false };
            let dir = out.join(folder);
            let recorded = super::io::read_capped_string(&dir.join("envelope.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
                .and_then(|e| e["provenance"]["inputs_hash"].as_str().map(String::from));
            recorded.as_deref() == Some(hash) && !dir.join(super::io::SWEEP_STASH_DIR).exists()
        })
}

/// Run `sweep`.
pub fn run(a: SweepArgs) -> Result<ExitCode> {
    let text = super::io::read_capped_string(&a.campaign)
        .map_err(|e| InputError(format!("cannot read campaign {}: {e}", a.campaign.display())))?;
    let campaign = sweep::parse(&text).map_err(|e| campaign_error(&a.campaign, e))?;
    let (cfg, combos) = resolve(&a.campaign, &campaign, a.allow_long)?;
    let shard = a.shard.as_deref().map(|s| parse_shard(s, combos.len())).transpose()?;
    let stem = a.campaign.file_stem().map_or("sweep".into(), |s| s.to_string_lossy().into_owned());
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("reports/sweeps").join(stem));
    let mine: Vec<&Resolved> =
        combos.iter().filter(|c| shard.is_none_or(|(i, n)| (c.combination.index - 1) % n == i - 1)).collect();
    // What a run killed (or a shard that failed) had put aside goes back first, so that the
    // checks below see the campaign as it was: the combinations all or none (a killed run that
    // had written into one combination leaves every stash to a run that replaces or continues
    // it), then the summary, only when every combination it lists holds exactly the envelope it
    // describes (so that an earlier summary never comes back over a combination that a run, or
    // another shard, rewrote).
    use super::io::{stale_stash, StaleStash, STASH_DIR, SWEEP_STASH_DIR};
    let dirs: Vec<PathBuf> = mine.iter().map(|c| out.join(&c.folder)).collect();
    for d in &dirs {
        // A folder of the envelope's stash name that the user made is refused before any work.
        super::io::has_stash(d, STASH_DIR)?;
    }
    let states = dirs.iter().map(|d| stale_stash(d, SWEEP_STASH_DIR)).collect::<Result<Vec<_>>>()?;
    if !states.contains(&StaleStash::Superseded) {
        for (d, st) in dirs.iter().zip(&states) {
            if *st == StaleStash::Recoverable {
                super::io::recover_stash(d, SWEEP_STASH_DIR)?;
            }
        }
    }
    recover_summary(&out)?;
    super::io::check_out(&out, "--out", "sweep")?;
    // Past results are never replaced unasked (a shard looks at its own combinations only).
    if !a.resume && !a.force {
        let taken =
            (shard.is_none() && out.join("sweep.json").exists()) || mine.iter().any(|c| out.join(&c.folder).exists());
        if taken {
            return Err(InputError(format!(
                "--out {} already holds a sweep: continue it with --resume, replace it with --force, or choose another --out folder",
                out.display()
            ))
            .into());
        }
    }
    // A resume continues journals: a combination with results but no journal (a committed
    // sweep: journals are not kept in the repository) has nothing to continue, and is refused
    // before anything is removed.
    if a.resume && !a.force {
        if let Some(c) = mine.iter().find(|c| {
            let d = out.join(&c.folder);
            !d.join(super::io::JOURNAL).exists() && super::io::ENVELOPE_FILES.iter().any(|f| d.join(f).exists())
        }) {
            return Err(InputError(format!(
                "--resume: combination {} in {} holds results but no journal.jsonl to continue: nothing to resume; \
                 replace the sweep with --force, or choose another --out folder",
                c.folder,
                out.display()
            ))
            .into());
        }
    }
    // Combination folders of another campaign would sit beside this one's summary: refused.
    if let Ok(entries) = std::fs::read_dir(&out) {
        let ours: Vec<&str> = combos.iter().map(|c| c.folder.as_str()).collect();
        let mut foreign: Vec<String> = entries
            .flatten()
            .filter(|e| e.path().is_dir())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()) && !ours.contains(&n.as_str()))
            .collect();
        foreign.sort();
        if !foreign.is_empty() {
            return Err(InputError(format!(
                "--out {} holds combination folders that this campaign ({} combinations) does not have: {}; remove them \
                 or choose another --out folder",
                out.display(),
                combos.len(),
                foreign.join(", ")
            ))
            .into());
        }
    }
    // Each combination's input files and envelope flags. A resume continues the same
    // campaign: a combination whose recorded input files differ from this campaign's is
    // refused before anything is written.
    let mut files: Vec<Vec<(&str, &str, String)>> = Vec::new();
    for c in &mine {
        let f = vec![
            ("--vehicle", "vehicle.toml", toml::to_string(&c.vehicle)?),
            ("--track", "track.toml", toml::to_string(&c.track)?),
            ("--solver", "solver.toml", toml::to_string(&c.solver)?),
        ];
        if a.resume && !a.force {
            let dir = out.join(&c.folder);
            if let Some((_, name, _)) =
                f.iter().find(|(_, name, text)| std::fs::read(dir.join(name)).is_ok_and(|old| old != text.as_bytes()))
            {
                return Err(InputError(format!(
                    "--resume: combination {} in {} was computed with another {name} than this campaign gives: the \
                     campaign changed; replace the sweep with --force, or choose another --out folder",
                    c.folder,
                    out.display()
                ))
                .into());
            }
        }
        files.push(f);
    }
    let argv_of = |c: &Resolved, dir: &Path| -> Vec<String> {
        // The program name, then the envelope's flags (argv[0] of `c.argv` is the subcommand).
        let mut argv: Vec<String> = vec!["slabsettle".into()];
        argv.extend(c.argv[1..].iter().cloned());
        for (flag, name) in [("--vehicle", "vehicle.toml"), ("--track", "track.toml"), ("--solver", "solver.toml")] {
            argv.extend([flag.to_string(), dir.join(name).display().to_string()]);
        }
        argv.extend(["--out".to_string(), dir.display().to_string()]);
        argv.push(if a.resume { "--resume" } else { "--force" }.into());
        if a.allow_long {
            argv.push("--allow-long".into());
        }
        argv
    };
    let parse = |argv: &[String]| {
        EnvelopeOnly::try_parse_from(argv).map_err(|e| anyhow::anyhow!("internal: envelope arguments: {e}"))
    };
    // A resume checks every combination's journal against its inputs (and every other check
    // of `envelope`) before the summary is removed or any folder changed.
    if a.resume {
        for c in &mine {
            let dir = out.join(&c.folder);
            if dir.join(super::io::JOURNAL).exists() {
                super::envelope::check_only(parse(&argv_of(c, &dir))?.a)
                    .with_context(|| format!("combination {} ({})", c.folder, c.combination.label()))?;
            }
        }
    }
    // The summary of an earlier run goes first (its commit file first), so that it never
    // describes folders that are being recomputed. A run that replaces a campaign (not a
    // resume) puts the set of each combination it recomputes aside in that combination's folder
    // (its envelope files, journal and input files; nothing else in the folder is touched), and
    // the summary too when it is not a shard (shards run side by side in one folder and write
    // no summary); all are put back if it fails, so that a failing combination never leaves the
    // earlier campaign half replaced.
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    use super::io::{clear_stale_stash, Stash};
    // The summary and its charts, its commit file first.
    let remove_summary = || -> Result<()> {
        let charts = super::io::chart_names(super::io::MAX_CHARTS);
        for f in super::io::SWEEP_FILES.iter().rev().copied().chain(charts.iter().map(String::as_str)) {
            super::io::remove_if_present(&out.join(f))?;
        }
        Ok(())
    };
    let mut stashes: Vec<Stash> = Vec::new();
    if a.resume {
        // A resume continues what a killed forced run began: what it had put aside goes.
        remove_summary()?;
        if shard.is_none() {
            clear_stale_stash(&out, SWEEP_STASH_DIR, true)?;
        }
        for c in &mine {
            clear_stale_stash(&out.join(&c.folder), SWEEP_STASH_DIR, true)?;
        }
    } else {
        if shard.is_none() {
            stashes.push(Stash::put_aside_in(&out, &super::io::SWEEP_FILES, SWEEP_STASH_DIR, true)?);
        } else if !super::io::has_stash(&out, SWEEP_STASH_DIR)? || out.join("sweep.json").exists() {
            // A shard puts the summary aside too, but does not own it: other shards may be
            // replacing their combinations at the same time. It goes back when every
            // combination is again the one it describes (this shard failed and put its own
            // back, and no other shard replaced one or is replacing one): at the end of a
            // failed shard, or at the start of the next sweep run there; the unsharded run
            // that writes the new summary removes it. (A summary is there beside
            // a stash only when a run wrote it after the stash was made: that one is kept.)
            let _aside_for_good = Stash::put_aside_in(&out, &super::io::SWEEP_FILES, SWEEP_STASH_DIR, true)?;
        }
        let set = combination_set();
        for c in &mine {
            let dir = out.join(&c.folder);
            let s = if dir.exists() {
                Stash::put_aside_in(&dir, &set, SWEEP_STASH_DIR, true)
            } else {
                Ok(Stash::new_folder(&dir))
            };
            match s {
                Ok(s) => stashes.push(s),
                Err(e) => {
                    // Put back what was already put aside, and stop before any work.
                    return super::io::around_all(stashes, || Err(e));
                }
            }
        }
    }
    let work = || -> Result<ExitCode> {
        let mut commands: Vec<String> = Vec::new();
        for (k, (c, f)) in mine.iter().zip(&files).enumerate() {
            let dir = out.join(&c.folder);
            std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
            for (_, name, text) in f {
                super::io::write_set(&dir, &[(name, text.clone().into_bytes())], &[name])?;
            }
            let argv = argv_of(c, &dir);
            commands.push(
                std::iter::once("slabsettle envelope".to_string())
                    .chain(argv[1..].iter().filter(|x| *x != "--resume" && *x != "--force").cloned())
                    .collect::<Vec<_>>()
                    .join(" "),
            );
            status!("combination {} ({}/{}): {}", c.folder, k + 1, mine.len(), c.combination.label());
            let e = parse(&argv)?;
            // Errors keep their kind (an input error exits 2), named by the combination.
            let code = super::envelope::run(e.a)
                .with_context(|| format!("combination {} ({})", c.folder, c.combination.label()))?;
            if code != ExitCode::SUCCESS {
                // Not reached today (a combination's envelope has no --expect); an error, so
                // that the earlier campaign goes back rather than being taken as replaced.
                anyhow::bail!("combination {} ({}): its envelope did not succeed", c.folder, c.combination.label());
            }
        }
        if let Some((i, n)) = shard {
            println!(
            "shard {i}/{n}: {} of {} combinations computed in {}; when every shard is done, `slabsettle sweep {} --resume -o {}` writes the summary",
            mine.len(),
            combos.len(),
            out.display(),
            a.campaign.display(),
            out.display()
        );
            return Ok(ExitCode::SUCCESS);
        }
        write_summary(&a, &out, &campaign, &cfg, &combos, &commands)?;
        Ok(ExitCode::SUCCESS)
    };
    let r = super::io::around_all(stashes, work);
    if r.is_err() && shard.is_some() {
        if let Err(e) = recover_summary(&out) {
            eprintln!("warning: the summary put aside in {} was not put back: {e:#}", out.display());
        }
    }
    r
}

/// Put back the summary put aside in `out` when it is whole and describes every combination
/// folder as it is ([`summary_matches_its_combinations`]).
fn recover_summary(out: &Path) -> Result<()> {
    use super::io::{stale_stash, StaleStash, SWEEP_STASH_DIR};
    if stale_stash(out, SWEEP_STASH_DIR)? == StaleStash::Recoverable
        && summary_matches_its_combinations(&out.join(SWEEP_STASH_DIR).join("sweep.json"), out)
    {
        super::io::recover_stash(out, SWEEP_STASH_DIR)?;
    }
    Ok(())
}

/// sweep.csv, sweep.md, sweep.json and a chart per speed, from the combinations' envelopes.
fn write_summary(
    a: &SweepArgs,
    out: &Path,
    campaign: &Campaign,
    cfg: &EnvelopeConfig,
    combos: &[Resolved],
    commands: &[String],
) -> Result<()> {
    let paths: Vec<String> = campaign.vary.iter().map(|v| v.path.clone()).collect();
    let mut json_combos = Vec::new();
    let mut csv = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["combination".to_string(), "folder".into()];
    header.extend(paths.iter().cloned());
    header.extend(["speed_km_h", "wavelength_m", "a_star_mm", "status", "position", "governing"].map(String::from));
    csv.write_record(&header)?;
    let mut md = format!(
        "# Sweep {}\n\nEach combination is an envelope in its own folder (its envelope.md has the full tables). \
         Grid: speeds {:?} km/h, wavelengths {:?} m, positions {:?}; bracket {}–{} mm, tolerance {} mm. \
         Design value: the minimum of A* over the positions (≥: every amplitude up to the bracket maximum passes). \
         Combine: {:?}.\n\n| # | folder | {} |\n|---:|---|{}\n",
        a.campaign.display(),
        cfg.speeds_km_h,
        cfg.wavelengths_m,
        cfg.positions,
        cfg.amp_min_mm,
        cfg.amp_max_mm,
        cfg.tol_mm,
        campaign.combine,
        paths.join(" | "),
        "---|".repeat(paths.len())
    );
    let mut all_points: Vec<Vec<PointResult>> = Vec::new();
    for (c, envelope_command) in combos.iter().zip(commands) {
        let dir = out.join(&c.folder);
        let (hash, points) = read_points(&dir, &cfg, c)
            .map_err(|e| InputError(format!("combination {} ({}): {e:#}", c.folder, c.combination.label())))?;
        let vals: Vec<String> = c.combination.values.iter().map(|(_, v)| sweep::value_text(v)).collect();
        md.push_str(&format!("| {} | {} | {} |\n", c.combination.index, c.folder, vals.join(" | ")));
        let mut rows = Vec::new();
        for &v in &cfg.speeds_km_h {
            for &l in &cfg.wavelengths_m {
                let Some(p) = design_point(&points, v, l) else { continue };
                let r = DesignRow {
                    speed_km_h: v,
                    wavelength_m: l,
                    a_star_mm: p.allowable_amplitude_mm,
                    status: slabsettle::files::envelope::status_name(p.status),
                    position: p.position,
                    governing: p.governing.clone(),
                };
                let mut rec = vec![c.combination.index.to_string(), c.folder.clone()];
                rec.extend(vals.iter().cloned());
                rec.extend([
                    v.to_string(),
                    l.to_string(),
                    r.a_star_mm.to_string(),
                    r.status.to_string(),
                    r.position.to_string(),
                    r.governing.clone(),
                ]);
                csv.write_record(&rec)?;
                rows.push(r);
            }
        }
        json_combos.push(CombinationJson {
            index: c.combination.index,
            folder: c.folder.clone(),
            values: c
                .combination
                .values
                .iter()
                .map(|(p, v)| (p.clone(), serde_json::to_value(v).unwrap_or(serde_json::Value::Null)))
                .collect(),
            envelope_command: envelope_command.clone(),
            inputs_hash: hash,
            design_values: rows,
        });
        all_points.push(points);
    }
    // Design values side by side, one table per speed.
    let mut charts_out = Vec::new();
    for &v in &cfg.speeds_km_h {
        md.push_str(&format!("\n## {v} km/h: design value A* (mm), governing criterion, position\n\n| λ (m) |"));
        for c in combos {
            md.push_str(&format!(" #{} |", c.combination.index));
        }
        md.push_str("\n|---:|");
        md.push_str(&"---:|".repeat(combos.len()));
        md.push('\n');
        for &l in &cfg.wavelengths_m {
            md.push_str(&format!("| {l} |"));
            for (c, points) in combos.iter().zip(&all_points) {
                let cell = design_point(points, v, l)
                    .map_or("-".to_string(), |p| format!("{} (pos {})", cell_text(&c.standard, p), p.position));
                md.push_str(&format!(" {cell} |"));
            }
            md.push('\n');
        }
        let curves: Vec<(String, Vec<(f64, f64)>)> = combos
            .iter()
            .zip(&all_points)
            .map(|(c, points)| {
                let pts = cfg
                    .wavelengths_m
                    .iter()
                    .filter_map(|&l| design_point(points, v, l).map(|p| (l, p.allowable_amplitude_mm)))
                    .collect();
                let vals: Vec<String> = c.combination.values.iter().map(|(_, v)| sweep::value_text(v)).collect();
                (format!("#{} {}", c.combination.index, vals.join(", ")), pts)
            })
            .collect();
        let series: Vec<Series> = curves.iter().map(|(l, p)| Series { label: l.clone(), points: p }).collect();
        charts_out.push(
            charts::line_chart(
                &format!("Design curves of the sweep — {v} km/h"),
                "settlement wavelength λ (m)",
                "design value A* (mm)",
                &series,
                false,
                false,
                &format!(
                    "Minimum of A* over positions {:?}, one curve per combination ({}).",
                    cfg.positions,
                    paths.join(", ")
                ),
                None,
            )
            .map_err(|e| anyhow::anyhow!(e))?,
        );
    }
    let mut legends: Vec<String> = Vec::new();
    for c in combos {
        let l = format!("{}: {}", c.standard.name, slabsettle::files::envelope::legend(&c.standard));
        if !legends.contains(&l) {
            legends.push(l);
        }
    }
    md.push_str(&format!("\nCriteria (letters): {}.\n", legends.join("; ")));
    #[derive(Serialize)]
    struct Inputs<'a> {
        campaign: &'a Campaign,
        combinations: Vec<(&'a str, &'a str)>,
    }
    let hashes: Vec<(&str, &str)> = json_combos.iter().map(|c| (c.folder.as_str(), c.inputs_hash.as_str())).collect();
    let provenance = Provenance::new(std::env::args().collect(), &Inputs { campaign, combinations: hashes })?;
    md.push_str(&provenance.markdown_footer("sweep.json"));
    let json = SweepJson { format: "slabsettle-sweep", provenance: &provenance, campaign, combinations: json_combos };
    let files = vec![
        ("sweep.csv", csv.into_inner()?),
        ("sweep.md", md.clone().into_bytes()),
        ("sweep.json", serde_json::to_string_pretty(&json)?.into_bytes()),
    ];
    super::io::write_set_with_charts(out, &charts_out, files, &super::io::SWEEP_FILES)?;
    print!("{md}");
    status!("wrote {}", out.display());
    Ok(())
}
