//! Command-line interface: clap types, turning flags into validated library inputs, and
//! writing results. No physics here.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};

use slabsettle::model::{TrackParams, VehicleParams};
use slabsettle::solver::{Model, SolverParams};
use slabsettle::{ParamError, SimError};

mod check;
mod envelope;
mod io;
mod params;
mod report;
mod simulate;
mod standards;

pub use io::InputError;

/// Allowable subgrade differential settlement for CRTS I slab track (Zhai vehicle–track
/// coupled dynamics with track self-weight).
#[derive(Debug, Parser)]
#[command(name = "slabsettle", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Simulate one train passage over a settlement trough.
    Simulate(simulate::SimulateArgs),
    /// Allowable settlement envelope over speeds × wavelengths × trough positions.
    Envelope(envelope::EnvelopeArgs),
    /// Check a measured settlement profile against design standards (exit 0 pass, 1 fail, 2 bad input).
    Check(check::CheckArgs),
    /// List the built-in design standard packs, or show one.
    Standards(standards::StandardsArgs),
    /// Charts and an A4 report (report.svg, report.pdf) from the results in a folder.
    Report(report::ReportArgs),
    /// Print the parameters (built-in defaults, or the effective ones with files) as TOML.
    Params(params::ParamsArgs),
}

/// Parameter files shared by the commands.
#[derive(Debug, Clone, clap::Args)]
pub struct ModelArgs {
    /// Vehicle parameter file (TOML, fields of `slabsettle params vehicle`; missing fields default).
    #[arg(long, value_name = "FILE")]
    pub vehicle: Option<PathBuf>,
    /// Track parameter file (TOML, fields of `slabsettle params track`).
    #[arg(long, value_name = "FILE")]
    pub track: Option<PathBuf>,
    /// Solver parameter file (TOML, fields of `slabsettle params solver`).
    #[arg(long, value_name = "FILE")]
    pub solver: Option<PathBuf>,
}

impl ModelArgs {
    /// Load the parameter sets (defaults where no file is given).
    pub fn load(&self) -> Result<(VehicleParams, TrackParams, SolverParams)> {
        let v = match &self.vehicle {
            Some(p) => io::load_toml(p, "vehicle")?,
            None => VehicleParams::default(),
        };
        let t = match &self.track {
            Some(p) => io::load_toml(p, "track")?,
            None => TrackParams::default(),
        };
        let s = match &self.solver {
            Some(p) => io::load_toml(p, "solver")?,
            None => SolverParams::default(),
        };
        Ok((v, t, s))
    }

    /// Load and validate into a model.
    pub fn model(&self) -> Result<Model> {
        let (v, t, s) = self.load()?;
        Ok(Model::new(v, t, s)?)
    }
}

/// Parse the command line and run.
pub fn run() -> Result<ExitCode> {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            e.print().ok();
            return Ok(ExitCode::from(code));
        }
    };
    match cli.command {
        Command::Simulate(a) => simulate::run(a),
        Command::Params(a) => params::run(a),
        Command::Envelope(a) => envelope::run(a),
        Command::Standards(a) => standards::run(a),
        Command::Check(a) => check::run(a),
        Command::Report(a) => report::run(a),
    }
}

/// Exit code of an error: 2 for bad input, 3 for a failed run (numerical or I/O).
pub fn exit_code_for(err: &anyhow::Error) -> ExitCode {
    for cause in err.chain() {
        if cause.downcast_ref::<InputError>().is_some() || cause.downcast_ref::<ParamError>().is_some() {
            return ExitCode::from(2);
        }
        if let Some(e) = cause.downcast_ref::<SimError>() {
            return match e {
                SimError::Param(_) | SimError::TimeStepTooLarge { .. } => ExitCode::from(2),
                _ => ExitCode::from(3),
            };
        }
    }
    ExitCode::from(3)
}
