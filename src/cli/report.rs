//! `slabsettle report DIR`: charts and an A4 report (SVG + PDF) from the results in DIR
//! (`envelope.json`, the `simulate` outputs, `check.json`, whichever are there). The pages are
//! laid out by [`slabsettle::report::assemble`]; this reads the files and writes the report.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use serde_json::Value;

use slabsettle::files::envelope::check_points;
use slabsettle::report::{
    assemble, check_envelope_csv, check_simulation_files, document_svg, folder_inputs, pdf, CsvPoint, FolderInputs,
    Inputs, SimulationFiles,
};
use slabsettle::solver::Model;

use super::io::{read_csv, read_json, write_set_with_charts, InputError};

/// Arguments of `report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// Folder with results of `envelope`, `simulate` or `check`; the report is written there.
    /// The vehicle, track, solver, standard and rail settings are read from the results'
    /// provenance; the result files must agree with each other.
    pub dir: PathBuf,
    /// Not accepted: the standard is the one the results were made with (their provenance).
    #[arg(long, hide = true, value_name = "NAME|FILE")]
    pub standard: Option<String>,
    /// Not accepted: the vehicle is the one of the results.
    #[arg(long, hide = true, value_name = "FILE")]
    pub vehicle: Option<PathBuf>,
    /// Not accepted: the track is the one of the results.
    #[arg(long, hide = true, value_name = "FILE")]
    pub track: Option<PathBuf>,
    /// Not accepted: the solver settings are those of the results.
    #[arg(long, hide = true, value_name = "FILE")]
    pub solver: Option<PathBuf>,
}

/// Run `report`.
pub fn run(a: ReportArgs) -> Result<ExitCode> {
    let given: Vec<&str> = [
        ("--standard", a.standard.is_some()),
        ("--vehicle", a.vehicle.is_some()),
        ("--track", a.track.is_some()),
        ("--solver", a.solver.is_some()),
    ]
    .iter()
    .filter_map(|&(f, g)| g.then_some(f))
    .collect();
    if !given.is_empty() {
        return Err(InputError(format!(
            "report takes the vehicle, track, solver and standard from the provenance of the results in {}; {} not accepted \
             (give {} to the command that makes the results: simulate, envelope or check)",
            a.dir.display(),
            if given.len() == 1 { format!("{} is", given[0]) } else { format!("{} are", given.join(", ")) },
            if given.len() == 1 { "it" } else { "them" }
        ))
        .into());
    }
    // A folder that cannot be written is refused before the report is drawn (one without
    // results is refused by `build`, which says what it expected).
    if REPORTED.iter().any(|f| a.dir.join(f).exists()) {
        super::io::check_out(&a.dir, "DIR", "report")?;
    }
    let n = build(&a.dir)?;
    status!("wrote report.svg ({n} pages) and report.pdf in {}", a.dir.display());
    Ok(ExitCode::SUCCESS)
}

/// A tiny civil date from the system clock (UTC), for the title page.
fn today() -> String {
    let days =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs() / 86_400) as i64;
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

/// The result files a report covers.
const REPORTED: [&str; 3] = ["envelope.json", "summary.json", "check.json"];

/// Before any work, for `--report`: every check the report makes of the results already in
/// `dir` (other than `own.0`, which the command replaces), and that they agree with the inputs
/// of the command's own (`own.1`: its result file as far as that check reads it, i.e. its
/// provenance, and for an envelope its standard, grid and added base sections). Otherwise
/// the report would be refused after the computation, with the new results written.
pub fn check_agrees(dir: &Path, own: (&str, Value)) -> Result<()> {
    let others: Vec<&str> = REPORTED.into_iter().filter(|n| *n != own.0 && dir.join(n).exists()).collect();
    if !others.is_empty() {
        gather(dir, &others, Some(own)).map_err(|e| e.context("--report"))?;
    }
    Ok(())
}

/// Read and check the result files `names` in `dir` as the report draws them (with `extra`,
/// a result file not written yet, in the comparison of their inputs only).
fn gather(dir: &Path, names: &[&str], extra: Option<(&str, Value)>) -> Result<(FolderInputs, Inputs)> {
    let mut jsons: Vec<(&str, Value)> =
        names.iter().map(|&n| Ok((n, read_json::<Value>(&dir.join(n))?))).collect::<Result<_>>()?;
    let on_disk = jsons.len();
    jsons.extend(extra);
    let files: Vec<(&str, &Value)> = jsons.iter().map(|(n, v)| (*n, v)).collect();
    let bad = |e: String| InputError(format!("{}: {e}", dir.display()));
    let folder = folder_inputs(&files).map_err(|e| bad(e.0))?;
    jsons.truncate(on_disk);
    let json = |name: &str| jsons.iter().find(|(n, _)| *n == name).map(|(_, v)| v.clone());
    let mut inputs = Inputs { sources: folder.sources.clone(), rail: folder.rail.clone(), ..Inputs::default() };
    if let Some(v) = json("envelope.json") {
        let env: slabsettle::report::EnvelopeFile =
            serde_json::from_value(v).map_err(|e| bad(format!("envelope.json: {e}")))?;
        // The points are drawn as they are: each must be a point of the file's own grid,
        // consistent with its bracket, its standard and the track.
        let layout = slabsettle::model::TrackLayout::new(&folder.track)
            .map_err(|e| bad(format!("the parameters recorded in the results are invalid: {e}")))?;
        env.grid.validate().map_err(|e| bad(format!("envelope.json: its grid: {e}")))?;
        env.standard.validate("envelope.json").map_err(|e| bad(format!("envelope.json: its standard: {e}")))?;
        check_points(&env.points, &env.grid, &env.standard, &layout).map_err(|e| bad(format!("envelope.json: {e}")))?;
        if let Some(v) = &env.verification {
            v.check(&env.grid, &env.points).map_err(|e| bad(format!("envelope.json: {e}")))?;
        }
        let csv_path = dir.join("envelope.csv");
        if csv_path.exists() {
            let rows: Vec<CsvPoint> = read_csv(&csv_path)?;
            check_envelope_csv(&rows, &env.points).map_err(|e| bad(e.0))?;
        }
        inputs.envelope = Some(env);
    }
    if let Some(summary) = json("summary.json") {
        let timeseries = read_csv(&dir.join("timeseries.csv"))?;
        let (fpath, spath) = (dir.join("static_fasteners.csv"), dir.join("static_supports.csv"));
        let statics = match (fpath.exists(), spath.exists()) {
            (true, true) => Some((read_csv(&fpath)?, read_csv(&spath)?)),
            (false, false) => None,
            (f, _) => {
                let missing = if f { "static_supports.csv" } else { "static_fasteners.csv" };
                return Err(bad(format!(
                    "static_fasteners.csv and static_supports.csv go together: {missing} is missing"
                ))
                .into());
            }
        };
        let files = SimulationFiles { summary, timeseries, statics };
        check_simulation_files(&files).map_err(|e| bad(e.0))?;
        inputs.simulation = Some(files);
    }
    if let Some(v) = json("check.json") {
        inputs.check = Some(serde_json::from_value(v).map_err(|e| bad(format!("check.json: {e}")))?);
    }
    Ok((folder, inputs))
}

/// Build the report in `dir` from the result files there; returns the number of pages. The
/// inputs stated and the model drawn come from the files' provenance; a folder whose files
/// lack it or disagree with each other is refused (exit 2).
pub fn build(dir: &Path) -> Result<usize> {
    let present: Vec<&str> = REPORTED.into_iter().filter(|n| dir.join(n).exists()).collect();
    if present.is_empty() {
        return Err(InputError(format!(
            "{}: no results to report (expected envelope.json, summary.json or check.json)",
            dir.display()
        ))
        .into());
    }
    let (folder, inputs) = gather(dir, &present, None)?;
    let bad = |e: String| InputError(format!("{}: {e}", dir.display()));
    let model = Model::new(folder.vehicle, folder.track, folder.solver)
        .map_err(|e| bad(format!("the parameters recorded in the results are invalid: {e}")))?;
    let report = assemble(&inputs, &model, &folder.standard, &today())?;
    let bytes = pdf(&report.pages).map_err(anyhow::Error::msg).context("building report.pdf")?;
    // One set, report.pdf last; the charts of an earlier, longer report go with it.
    let files = vec![("report.svg", document_svg(&report.pages).into_bytes()), ("report.pdf", bytes)];
    write_set_with_charts(dir, &report.charts, files, &["report.svg", "report.pdf"])?;
    Ok(report.pages.len())
}
