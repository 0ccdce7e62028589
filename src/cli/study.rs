//! `slabsettle study NAME`: the paper's studies with this model, our numbers side by
//! side with the paper's (`study.csv`, `study.md` in `reports/studies/NAME/`). The studies and
//! their rendering are in [`slabsettle::study`]; this runs one and writes it out.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;

use serde::Serialize;

use slabsettle::model::{TrackParams, VehicleParams};
use slabsettle::provenance::Provenance;
use slabsettle::solver::SolverParams;
use slabsettle::study::{amplitude, convergence, position, sensitivity, verify, wavelength, Rendered, StudyJson};

use super::ModelArgs;

/// Arguments of `study`.
#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    /// verify, amplitude, wavelength, position, convergence or sensitivity.
    #[arg(value_parser = ["verify", "amplitude", "wavelength", "position", "convergence", "sensitivity"])]
    pub name: String,
    /// Output folder (default `reports/studies/NAME`).
    #[arg(short, long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace the results of an earlier run in the output folder (refused without it: past
    /// results are never replaced unasked).
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub files: ModelArgs,
}

/// The effective inputs of a study (the provenance of `study.json`); its cases are fixed by
/// the study and listed in its rows.
#[derive(Serialize)]
struct StudyInputs<'a> {
    study: &'a str,
    vehicle: &'a VehicleParams,
    track: &'a TrackParams,
    solver: &'a SolverParams,
}

/// Run `study`.
pub fn run_study(a: StudyArgs) -> Result<ExitCode> {
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("reports/studies").join(&a.name));
    super::io::check_out(&out, "--out", "study")?;
    super::io::check_replace(&out, "study", a.force)?;
    let model = a.files.model()?;
    model.stability(true);
    let Rendered { csv, md, charts } = match a.name.as_str() {
        "verify" => verify::render(&model, &verify::run_study(&model)?)?,
        "amplitude" => amplitude::render(&model, &amplitude::run_study(&model)?)?,
        "wavelength" => wavelength::render(&model, &wavelength::run_study(&model)?)?,
        "sensitivity" => sensitivity::render(&model, &sensitivity::run_study(&model)?)?,
        "convergence" => convergence::render(&model, &convergence::run(&model, &convergence::default_cases())?),
        _ => position::render(&model, &position::run_study(&model)?)?,
    };
    let mut cmd = format!("cargo run --release -- study {} --force", a.name);
    for (flag, f) in [("--vehicle", &a.files.vehicle), ("--track", &a.files.track), ("--solver", &a.files.solver)] {
        if let Some(f) = f {
            cmd.push_str(&format!(" {flag} {}", f.display()));
        }
    }
    if let Some(o) = &a.out {
        cmd.push_str(&format!(" --out {}", o.display()));
    }
    let files: Vec<String> = super::io::chart_names(charts.len()).iter().map(|n| format!("`{n}`")).collect();
    let charts_line = if files.is_empty() { String::new() } else { format!("\nCharts: {}.\n", files.join(", ")) };
    let inputs = StudyInputs { study: &a.name, vehicle: &model.vehicle, track: &model.track, solver: &model.solver };
    let provenance = Provenance::new(std::env::args().collect(), &inputs)?;
    let footer = provenance.markdown_footer("study.json");
    let md = format!("{md}{charts_line}Regenerate with `{cmd}` (replaces `{}`).\n{footer}", out.display());
    let json = StudyJson::new(&a.name, &csv, &provenance)
        .map_err(|e| anyhow::anyhow!("study {}: study.csv does not parse back: {e}", a.name))?;
    // One set, study.json last as its commit; charts of an earlier, longer study go with it.
    let files = vec![
        ("study.csv", csv.into_bytes()),
        ("study.md", md.clone().into_bytes()),
        ("study.json", serde_json::to_string_pretty(&json)?.into_bytes()),
    ];
    super::io::write_set_with_charts(&out, &charts, files, &super::io::STUDY_FILES)?;
    print!("{md}");
    Ok(ExitCode::SUCCESS)
}
