//! `slabsettle merge DIR...`: join the shards of an envelope (`envelope --shard I/N`) into the
//! envelope's result set, the same files an unsharded run writes.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;

use slabsettle::criteria::Standard;
use slabsettle::model::{TrackParams, VehicleParams};
use slabsettle::provenance::{build_id, fnv1a, Provenance};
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
    // The base sections the envelope added so that every trough fits follow from the inputs:
    // a shard that records another count was edited (or made otherwise), and is refused.
    let (_, added) = slabsettle::search::model_for_grid(&model, &cfg)
        .map_err(|e| InputError(format!("{name0}: the grid recorded in its shard.json does not fit its track: {e}")))?;
    if let Some((name, s)) = shards.iter().find(|(_, s)| s.base_sections_added != added) {
        return Err(InputError(format!(
            "{name}: base_sections_added is {}, but its inputs make the envelope add {added} base section(s): the shard \
             was edited or made otherwise, and is not merged",
            s.base_sections_added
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
            None,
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
