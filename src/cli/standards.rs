//! `slabsettle standards`: list the built-in packs or show one.

use std::path::Path;
use std::process::ExitCode;

use anyhow::Result;

use slabsettle::criteria::{Standard, BUILTIN};

use super::io::InputError;

/// Arguments of `standards`.
#[derive(Debug, clap::Args)]
pub struct StandardsArgs {
    /// A built-in name or a TOML file to show (default: list the built-in packs).
    pub name: Option<String>,
}

/// Load a pack by built-in name or path.
pub fn load_standard(name: &str) -> Result<Standard> {
    if let Some(s) = Standard::builtin(name) {
        return Ok(s?);
    }
    let p = Path::new(name);
    if !p.exists() {
        let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
        return Err(InputError(format!(
            "--standard {name}: no built-in pack of that name ({}) and no such file",
            names.join(", ")
        ))
        .into());
    }
    let text = super::io::read_capped_string(p)
        .map_err(|e| InputError(format!("cannot read standard {}: {e}", p.display())))?;
    Ok(Standard::from_toml(&text, &p.display().to_string())?)
}

/// Run `standards`.
pub fn run(a: StandardsArgs) -> Result<ExitCode> {
    match a.name {
        None => {
            println!("{:<18} {:>8} {:>6}  title", "name", "dynamic", "chord");
            for (n, _) in BUILTIN {
                let s = Standard::builtin(n).expect("listed")?;
                println!("{:<18} {:>8} {:>6}  {}", s.name, s.criteria.len(), s.chords.len(), s.title);
            }
            println!(
                "\n(dynamic: criteria judged on a simulated passage; chord: geometric criteria on the settlement profile, \
                 whatever the speed)\nShow one with `slabsettle standards NAME`; pass your own pack with --standard FILE."
            );
        }
        Some(name) => {
            let s = load_standard(&name)?;
            println!("{} — {}\nedition: {}\nsource: {}\n", s.name, s.title, s.edition, s.source);
            if !s.criteria.is_empty() {
                println!("Dynamic criteria (judged on a simulated passage):");
            }
            for c in &s.criteria {
                let q0 = if c.plus_static_wheel_load { " + Q0" } else { "" };
                println!("- {}: {} <= {} {}{q0}", c.id, c.metric.name(), c.limit, c.unit.symbol());
                for k in &c.speed_caps {
                    match k.up_to_km_h {
                        Some(v) => {
                            println!("    cap {} {} up to {v} km/h", k.limit, c.unit.symbol())
                        }
                        None => println!("    cap {} {} above", k.limit, c.unit.symbol()),
                    }
                }
                let processing = match c.active_processing() {
                    Some(p) => p.describe_with_source(),
                    None => "none: the raw peak of the simulated history".to_string(),
                };
                println!("    measured at: {}; {}", c.measured_at, c.status);
                println!("    processing: {processing}");
                if !c.also_report.is_empty() {
                    let also: Vec<&str> = c.also_report.iter().map(|m| m.name()).collect();
                    println!("    also reported: {}", also.join(", "));
                }
                println!("    source: {}", c.source);
            }
            if !s.chords.is_empty() {
                println!("Geometric criteria (on the settlement profile, whatever the speed):");
            }
            for c in &s.chords {
                println!(
                    "- {}: mid-chord offset over a {} m chord <= {} {}; {}",
                    c.id,
                    c.chord_m,
                    c.limit,
                    c.unit.symbol(),
                    c.status
                );
                println!("    source: {}", c.source);
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
