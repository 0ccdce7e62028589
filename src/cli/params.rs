//! `slabsettle params`: print parameters as TOML.

use std::process::ExitCode;

use anyhow::Result;

use super::ModelArgs;

/// Arguments of `params`.
#[derive(Debug, clap::Args)]
pub struct ParamsArgs {
    /// Which set: vehicle, track or solver (default: all three, each headed by a comment).
    #[arg(value_parser = ["vehicle", "track", "solver"])]
    pub which: Option<String>,
    #[command(flatten)]
    pub files: ModelArgs,
}

/// Run `params`.
pub fn run(a: ParamsArgs) -> Result<ExitCode> {
    let (v, t, s) = a.files.load()?;
    a.files.model()?;
    let show = |name: &str| a.which.as_deref().is_none_or(|w| w == name);
    let mut out = String::new();
    if show("vehicle") {
        if a.which.is_none() {
            out.push_str("# ---- vehicle: save as a file for --vehicle (half vehicle, SI units) ----\n");
        }
        out.push_str(&toml::to_string(&v)?);
    }
    if show("track") {
        if a.which.is_none() {
            out.push_str("\n# ---- track: save as a file for --track (one rail, half structure, SI units) ----\n");
        }
        out.push_str(&toml::to_string(&t)?);
    }
    if show("solver") {
        if a.which.is_none() {
            out.push_str("\n# ---- solver: save as a file for --solver ----\n");
        }
        out.push_str(&toml::to_string(&s)?);
    }
    print!("{out}");
    Ok(ExitCode::SUCCESS)
}
