//! `slabsettle report DIR`: charts and an A4 report (SVG + PDF) from the results in DIR
//! (`envelope.json`, the `simulate` outputs, `check.json`, whichever are there). The pages are
//! laid out by [`slabsettle::report::assemble`]; this reads the files and writes the report.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};

use slabsettle::report::{assemble, document_svg, pdf, Inputs, SimulationFiles};
use slabsettle::solver::Model;

use super::io::{read_csv, read_json, write_atomic, InputError};
use super::standards::load_standard;
use super::ModelArgs;

/// Arguments of `report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// Folder with results of `envelope`, `simulate` or `check`; the report is written there.
    pub dir: PathBuf,
    /// Standard whose limits are drawn on the simulate charts (default: the envelope's, or
    /// china-hsr).
    #[arg(long, value_name = "NAME|FILE")]
    pub standard: Option<String>,
    #[command(flatten)]
    pub files: ModelArgs,
}

/// Run `report`.
pub fn run(a: ReportArgs) -> Result<ExitCode> {
    let model = a.files.model()?;
    let n = build(&a.dir, &model, a.standard.as_deref())?;
    eprintln!("wrote {} ({n} pages) and report.pdf in {}", "report.svg", a.dir.display());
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

/// Build the report in `dir`; returns the number of pages.
pub fn build(dir: &Path, model: &Model, standard: Option<&str>) -> Result<usize> {
    let env_path = dir.join("envelope.json");
    let sim_path = dir.join("summary.json");
    let chk_path = dir.join("check.json");
    if !env_path.exists() && !sim_path.exists() && !chk_path.exists() {
        return Err(InputError(format!(
            "{}: no results to report (expected envelope.json, summary.json or check.json)",
            dir.display()
        ))
        .into());
    }
    let mut inputs = Inputs::default();
    if env_path.exists() {
        inputs.envelope = Some(read_json(&env_path)?);
    }
    let std_pack = match (standard, &inputs.envelope) {
        (Some(s), _) => load_standard(s)?,
        (None, Some(e)) => e.standard.clone(),
        (None, None) => load_standard("china-hsr")?,
    };
    if sim_path.exists() {
        let summary = read_json(&sim_path)?;
        let timeseries = read_csv(&dir.join("timeseries.csv"))?;
        let fpath = dir.join("static_fasteners.csv");
        let statics = if fpath.exists() {
            Some((read_csv(&fpath)?, read_csv(&dir.join("static_supports.csv"))?))
        } else {
            None
        };
        inputs.simulation = Some(SimulationFiles { summary, timeseries, statics });
    }
    if chk_path.exists() {
        inputs.check = Some(read_json(&chk_path)?);
    }
    let report = assemble(&inputs, model, &std_pack, &today())?;
    for (i, ch) in report.charts.iter().enumerate() {
        write_atomic(&dir.join(format!("chart-{:02}.svg", i + 1)), ch.as_bytes())?;
    }
    write_atomic(&dir.join("report.svg"), document_svg(&report.pages).as_bytes())?;
    let bytes = pdf(&report.pages).map_err(anyhow::Error::msg).context("building report.pdf")?;
    write_atomic(&dir.join("report.pdf"), &bytes)?;
    Ok(report.pages.len())
}
