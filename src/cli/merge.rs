//! `slabsettle merge DIR...`: join the shards of an envelope (`envelope --shard I/N`) into the
//! envelope's result set, the same files an unsharded run writes.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;

use slabsettle::criteria::Standard;
use slabsettle::model::{TrackParams, VehicleParams};
use slabsettle::provenance::{build_id, fnv1a, Provenance};
use slabsettle::search::samples::DesignStatistic;
use slabsettle::search::verify::{refined_model, VerifyScope};
use slabsettle::search::{shard_indices, shard_of, EnvelopeConfig, PointResult};
use slabsettle::solver::{Model, SolverParams};

use super::envelope::{write_results, ShardFile};
use super::io::InputError;
use super::io::{ENVELOPE_FILES, JOURNAL};

/// Arguments of `merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// The shard folders, each holding the shard.json of `slabsettle envelope --shard I/N`.
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Output folder of the joined envelope.
    #[arg(short, long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace the results of an envelope already in --out.
    #[arg(long)]
    pub force: bool,
    /// Also write the charts and the report.
    #[arg(long)]
    pub report: bool,
    /// Certificate, as `envelope --verify [all]`: re-simulate the design values (`all`: every
    /// grid point) of the joined envelope with the refined discretisation at A* and A* + tol.
    #[arg(long, value_name = "SCOPE", num_args = 0..=1, default_missing_value = "design", value_enum)]
    pub verify: Option<super::envelope::VerifyArg>,
}

fn read_value<T: serde::de::DeserializeOwned>(v: &serde_json::Value, what: &str, file: &str) -> Result<T> {
    serde_json::from_value(v.clone()).map_err(|e| InputError(format!("{file}: its {what} cannot be read: {e}")).into())
}

/// Run `merge`.
pub fn run(a: MergeArgs) -> Result<ExitCode> {
    super::io::recover_stash(&a.out, super::io::STASH_DIR)?;
    super::io::check_out(&a.out, "--out", "merge")?;
    // The merged envelope goes into a folder of its own, never into one of its shards (it would
    // then be both, and read as either).
    if let Ok(out) = a.out.canonicalize() {
        if let Some(d) = a.dirs.iter().find(|d| d.canonicalize().is_ok_and(|d| d == out)) {
            return Err(InputError(format!(
                "--out {} is one of the shard folders being merged ({}): choose another folder",
                a.out.display(),
                d.display()
            ))
            .into());
        }
    }
    let mut shards: Vec<(String, ShardFile)> = Vec::new();
    for d in &a.dirs {
        let f = d.join("shard.json");
        let name = f.display().to_string();
        let text = super::io::read_capped_string(&f)
            .map_err(|e| InputError(format!("{name}: cannot read: {e} (is {} a shard folder?)", d.display())))?;
        let s: ShardFile =
            serde_json::from_str(&text).map_err(|e| InputError(format!("{name}: not a shard file: {e}")))?;
        if s.format != "slabsettle-envelope-shard" {
            return Err(InputError(format!("{name}: not a shard file (format `{}`)", s.format)).into());
        }
        shards.push((name, s));
    }
    let (name0, first) = &shards[0];
    // One envelope: the same inputs and build, the same number of shards.
    let this_build = fnv1a(format!("{}/{}", first.inputs_hash, build_id()).as_bytes());
    if first.config_hash != this_build {
        return Err(InputError(format!(
            "{name0} was computed by another build of slabsettle (or its inputs were edited): merge with the build that computed the shards"
        ))
        .into());
    }
    for (name, s) in &shards[1..] {
        if s.config_hash != first.config_hash || s.shard_count != first.shard_count {
            return Err(InputError(format!(
                "{name} is a shard of another envelope (configuration {}, {} shards) than {name0} (configuration {}, {} shards): foreign shards are not merged",
                s.config_hash, s.shard_count, first.config_hash, first.shard_count
            ))
            .into());
        }
    }
    // The envelope's inputs, as the shards recorded them: the grid bounds the shard count.
    let inputs = &first.inputs;
    let standard: Standard = read_value(&inputs["standard"], "standard", name0)?;
    standard.validate(name0)?;
    let cfg: EnvelopeConfig = read_value(&inputs["grid"], "grid", name0)?;
    cfg.validate().map_err(|e| InputError(format!("{name0}: its grid: {e}")))?;
    let n_points = cfg.points().len();
    let n = first.shard_count;
    if !(1..=n_points).contains(&n) {
        return Err(InputError(format!(
            "{name0}: shard_count {n} must be 1..={n_points} (the grid's points; `envelope --shard I/N` writes no other)"
        ))
        .into());
    }
    let mut by_index: Vec<Option<&str>> = vec![None; n + 1];
    for (name, s) in &shards {
        if !(1..=n).contains(&s.shard_index) {
            return Err(InputError(format!("{name}: shard {}/{n} is out of range", s.shard_index)).into());
        }
        if let Some(other) = by_index[s.shard_index] {
            return Err(InputError(format!(
                "overlapping shards: {other} and {name} are both shard {}/{n}",
                s.shard_index
            ))
            .into());
        }
        by_index[s.shard_index] = Some(name);
    }
    let missing: Vec<usize> = (1..=n).filter(|&i| by_index[i].is_none()).collect();
    if !missing.is_empty() {
        // The first ten named, and how many in all (an envelope may have hundreds of shards).
        let mut list: Vec<String> = missing.iter().take(10).map(|i| i.to_string()).collect();
        if missing.len() > 10 {
            list.push(format!("… ({} missing)", missing.len()));
        }
        return Err(InputError(format!(
            "missing shard(s) {} of {n}: merge needs every shard of the envelope",
            list.join(", ")
        ))
        .into());
    }
    let vehicle: VehicleParams = read_value(&inputs["vehicle"], "vehicle", name0)?;
    let track: TrackParams = read_value(&inputs["track"], "track", name0)?;
    let solver: SolverParams = read_value(&inputs["solver"], "solver", name0)?;
    let model = Model::new(vehicle, track, solver).map_err(|e| {
        InputError(format!("{name0}: the inputs recorded in its shard.json are refused by this build: {e}"))
    })?;
    // The inputs record the track the envelope ran on, with the base sections it added so that
    // every trough fits. The count a shard records must be that extension: the track with that
    // many sections fewer, extended to fit the grid, is the recorded track again with exactly
    // that many added. A shard that records another count was edited (or made otherwise), and is
    // refused; so is one whose recorded track does not fit its grid.
    let (_, grew) = slabsettle::search::model_for_grid(&model, &cfg)
        .map_err(|e| InputError(format!("{name0}: the grid recorded in its shard.json does not fit its track: {e}")))?;
    if grew > 0 {
        return Err(InputError(format!(
            "{name0}: its recorded track does not fit its grid without {grew} more base section(s): the shard was edited \
             or made otherwise, and is not merged"
        ))
        .into());
    }
    let added = first.base_sections_added;
    let sections = model.track.layout.base_sections;
    let consistent = added < sections && {
        let mut base = model.track.clone();
        base.layout.base_sections = sections - added;
        Model::new(model.vehicle.clone(), base, model.solver.clone())
            .ok()
            .and_then(|m| slabsettle::search::model_for_grid(&m, &cfg).ok())
            .is_some_and(|(m, grew)| grew == added && m.track == model.track)
    };
    if let Some((name, s)) = shards.iter().find(|(_, s)| s.base_sections_added != added || !consistent) {
        return Err(InputError(format!(
            "{name}: base_sections_added is {}, but its recorded track of {} base sections is not the grid's extension \
             of a track by that many: the shard was edited or made otherwise, and is not merged",
            s.base_sections_added, model.track.layout.base_sections
        ))
        .into());
    }
    // Every grid point exactly once, each from the shard it belongs to.
    let mut points: Vec<Option<PointResult>> = vec![None; n_points];
    for (name, s) in &shards {
        let mine = shard_indices(n_points, s.shard_index, n);
        for p in &s.points {
            p.validate_record(&cfg, &standard, &model.layout).map_err(|e| InputError(format!("{name}: {e}")))?;
            if shard_of(p.index, n) != s.shard_index {
                return Err(InputError(format!(
                    "{name}: point {} does not belong to shard {}/{n}",
                    p.index, s.shard_index
                ))
                .into());
            }
            if points[p.index].is_some() {
                return Err(InputError(format!("{name}: point {} appears twice", p.index)).into());
            }
            points[p.index] = Some(p.clone());
        }
        if let Some(i) = mine.iter().find(|&&i| points[i].is_none()) {
            return Err(InputError(format!(
                "{name}: shard {}/{n} lacks grid point {i} (an unfinished shard: run it again with --resume)",
                s.shard_index
            ))
            .into());
        }
    }
    let points: Vec<PointResult> = points.into_iter().map(|p| p.expect("every point checked")).collect();
    // The certificate re-simulates on the envelope's own model and rail, from the recorded inputs.
    let fine = match a.verify {
        Some(scope) => {
            if cfg.design != DesignStatistic::Worst {
                return Err(InputError(format!(
                    "--verify certifies the worst-sample design values; {name0} records --design {}",
                    cfg.design.name()
                ))
                .into());
            }
            let rail = super::IrregularityArgs::from_settings(&inputs["rail"]).ok_or_else(|| {
                InputError(format!("{name0}: its rail settings cannot be read back for --verify: {}", inputs["rail"]))
            })?;
            let mut cfg = cfg.clone();
            cfg.rail_profiles = rail.profiles(&model)?;
            Some((refined_model(&model)?, VerifyScope::from(scope), cfg))
        }
        None => None,
    };
    // Past results are never replaced without being asked.
    super::io::check_report(&a.out, "merge", a.force)?;
    if !a.force {
        if let Some(f) = std::iter::once(&JOURNAL).chain(ENVELOPE_FILES.iter()).find(|f| a.out.join(f).exists()) {
            return Err(InputError(format!(
                "--out {} already holds the results of an envelope ({f}): replace them with --force or choose another folder",
                a.out.display()
            ))
            .into());
        }
    }
    let provenance = Provenance::new(std::env::args().collect(), inputs)?;
    if provenance.inputs_hash != first.inputs_hash {
        return Err(InputError(format!("{name0}: its inputs do not match their recorded hash")).into());
    }
    if a.report {
        let own = serde_json::json!({
            "provenance": &provenance,
            "standard": &standard,
            "grid": &cfg,
            "model": { "base_sections_added": first.base_sections_added },
        });
        super::report::check_agrees(&a.out, ("envelope.json", own))?;
    }
    let verified = match &fine {
        Some((fine, scope, cfg)) => Some(super::envelope::certify(fine, *scope, &standard, cfg, &points)?),
        None => None,
    };
    std::fs::create_dir_all(&a.out)?;
    // Replaced with --force: the journal or shard file of an earlier envelope there goes with
    // its results (a later --resume would otherwise continue the old journal over the merged
    // set, and the folder would read as a shard too); put back if the set cannot be written.
    let replaced = super::envelope::envelope_set();
    super::io::Stash::put_aside(&a.out, &replaced, a.force)?.around(|| {
        write_results(
            &a.out,
            &provenance,
            &standard,
            &cfg,
            (&model, first.base_sections_added),
            &points,
            verified.as_ref(),
            a.report,
        )
    })?;
    let runs: u64 = points.iter().map(|p| u64::from(p.runs)).sum();
    println!(
        "merged {n} shards: {} points, {runs} solver runs ({:.1} per point); wrote {}",
        points.len(),
        runs as f64 / points.len() as f64,
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
