//! `slabsettle simulate`: one passage, with summary, time series and static profiles.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;

use serde::Serialize;

use slabsettle::criteria::{evaluate, CriterionResult, Standard, VehicleHistory};
use slabsettle::model::{CosineTrough, Settlement, TrackParams, VehicleParams};
use slabsettle::output::{kmh_to_m_s, FastenerRow, SeriesRow, Summary, SummaryJson, SupportRow};
use slabsettle::provenance::Provenance;
use slabsettle::solver::recorder::TimeSeriesRecorder;
use slabsettle::solver::SolverParams;
use slabsettle::solver::{simulate, Scenario};
use slabsettle::ParamError;

use super::io::csv_bytes;
use super::ModelArgs;

/// Arguments of `simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// Train speed (km/h).
    #[arg(long, default_value_t = 300.0, value_name = "KMH", allow_hyphen_values = true)]
    pub speed: f64,
    /// Settlement wavelength λ = trough length (m), with --amplitude. Default 20.
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub wavelength: Option<f64>,
    /// Settlement amplitude A = maximum depth (mm); omitted or 0 = no settlement.
    #[arg(long, value_name = "MM", allow_hyphen_values = true)]
    pub amplitude: Option<f64>,
    /// Trough position 1..8 across the settlement base section (1 = trough starts at the
    /// section start, 8 = at its end). Default 1.
    #[arg(long, value_name = "1..8", conflicts_with = "x0", allow_negative_numbers = true)]
    pub position: Option<u32>,
    /// Trough start x0 along the model (m), instead of --position.
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub x0: Option<f64>,
    /// Output folder.
    #[arg(short, long, default_value = "reports/simulate", value_name = "DIR")]
    pub out: PathBuf,
    /// Leave out the self-weight of the track layers (the conventional model, paper Fig. 1a).
    #[arg(long)]
    pub no_self_weight: bool,
    /// Rigid track: rail fixed, settlement applied directly as the rail surface profile.
    #[arg(long)]
    pub rigid_track: bool,
    /// Time step (s); default: 0.8 × the stability limit, at most solver.max_dt_s.
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub dt: Option<f64>,
    /// Also write the charts and the report (report.svg, report.pdf) into the output folder.
    #[arg(long)]
    pub report: bool,
    /// Replace the results of an earlier run in the output folder (refused without it: past
    /// results are never replaced unasked).
    #[arg(long)]
    pub force: bool,
    /// Print the summary as JSON (the content of summary.json) on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Standard whose limits the report's charts show (recorded in summary.json's provenance).
    #[arg(long, default_value = "china-hsr", value_name = "NAME|FILE")]
    pub standard: String,
    /// Keep one time step in N in timeseries.csv.
    #[arg(long, default_value_t = 1, value_name = "N", allow_negative_numbers = true)]
    pub record_every: u64,
    #[command(flatten)]
    pub files: ModelArgs,
    #[command(flatten)]
    pub rail: super::IrregularityArgs,
}

/// The effective inputs of a passage (the provenance of `summary.json`).
#[derive(Serialize)]
struct SimulateInputs<'a> {
    vehicle: &'a VehicleParams,
    track: &'a TrackParams,
    solver: &'a SolverParams,
    /// The pack whose limits the report's charts draw (`simulate` itself judges nothing).
    standard: &'a Standard,
    rail: serde_json::Value,
    scenario: ScenarioInputs,
}

/// The passage: speed, trough and run settings as given and as placed.
#[derive(Serialize)]
struct ScenarioInputs {
    speed_km_h: f64,
    /// "none" or "cosine".
    settlement: &'static str,
    wavelength_m: Option<f64>,
    amplitude_mm: f64,
    /// Trough position 1..8 as given (`None` with --x0 or without a trough).
    position: Option<u32>,
    /// Trough start x0 as given with --x0 (m).
    x0_m: Option<f64>,
    /// Trough start x0 as placed (m).
    trough_start_m: Option<f64>,
    self_weight: bool,
    rigid_track: bool,
    /// Requested time step (s); `None`: automatic.
    dt_s: Option<f64>,
    record_every: u64,
}

/// Wavelength λ of the trough without --wavelength (m).
const DEFAULT_WAVELENGTH_M: f64 = 20.0;

/// Refuse flags that a rigid track ignores (and that would still be recorded in the
/// provenance as if applied): the self-weight of the track layers (`--no-self-weight`), which
/// only the flexible track's statics and dynamics weigh. A `--track` file is not refused: its
/// layout still places the trough (`--position`) and sets the rail length; a note says that
/// its stiffnesses and masses are not used.
fn check_rigid_track(a: &SimulateArgs) -> Result<(), ParamError> {
    if !a.rigid_track {
        return Ok(());
    }
    if a.no_self_weight {
        return Err(ParamError::new(
            "--no-self-weight",
            "applies to a flexible track only (--rigid-track has no track layers to weigh): leave out \
             --no-self-weight or --rigid-track",
        ));
    }
    if let Some(t) = &a.files.track {
        status!(
            "note: --track {}: on a rigid track (--rigid-track) only its layout is used (trough positions, rail \
             length); its stiffnesses, masses and damping are not",
            t.display()
        );
    }
    Ok(())
}

fn finite(name: &str, v: f64) -> Result<f64, ParamError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ParamError::new(name, format!("must be a finite number, got {v}")))
    }
}

/// Run `simulate`.
pub fn run(a: SimulateArgs) -> Result<ExitCode> {
    super::io::check_out(&a.out, "--out", "simulate")?;
    super::io::check_replace(&a.out, "simulate", a.force)?;
    super::io::check_report(&a.out, "simulate", a.force)?;
    let model = a.files.model()?;
    check_rigid_track(&a)?;
    let speed = a.speed;
    slabsettle::solver::config::check_speed_km_h("--speed", speed)?;
    if a.record_every == 0 {
        return Err(ParamError::new("--record-every", "must be at least 1 (keep one time step in N)").into());
    }
    let amp_mm = finite("--amplitude", a.amplitude.unwrap_or(0.0))?;
    let max_mm = slabsettle::search::MAX_AMPLITUDE_MM;
    if !(0.0..=max_mm).contains(&amp_mm) {
        return Err(ParamError::new(
            "--amplitude",
            format!("must be 0..{max_mm} mm (depth, positive downward), got {amp_mm}"),
        )
        .into());
    }
    let wavelength = finite("--wavelength", a.wavelength.unwrap_or(DEFAULT_WAVELENGTH_M))?;
    if wavelength <= 0.0 {
        return Err(ParamError::new("--wavelength", format!("must be > 0 m, got {wavelength}")).into());
    }
    let settlement = if amp_mm == 0.0 {
        if a.x0.is_some() || a.position.is_some() {
            return Err(ParamError::new(
                "--amplitude",
                "--x0/--position place a trough, but no --amplitude (depth > 0 mm) was given",
            )
            .into());
        }
        if a.wavelength.is_some() {
            return Err(ParamError::new(
                "--amplitude",
                "--wavelength shapes a trough, but no --amplitude (depth > 0 mm) was given: give it, or leave \
                 --wavelength out",
            )
            .into());
        }
        Settlement::None
    } else {
        let start = match a.x0 {
            Some(x0) => finite("--x0", x0)?,
            None => model
                .layout
                .trough_start_for_position(a.position.unwrap_or(1))
                .map_err(|e| ParamError::new("--position", e.message))?,
        };
        Settlement::Cosine(CosineTrough { start_m: start, wavelength_m: wavelength, amplitude_m: amp_mm / 1e3 })
    };
    if let Some(dt) = a.dt {
        finite("--dt", dt)?;
    }
    if a.rail.seeds != 1 {
        return Err(ParamError::new(
            "--seeds",
            "simulate runs one irregularity sample (--seed N); --seeds K is for envelope and check",
        )
        .into());
    }
    let sc = Scenario {
        speed_m_s: kmh_to_m_s(speed),
        settlement,
        self_weight: !a.no_self_weight,
        rigid_track: a.rigid_track,
        rail_profile: a.rail.profile(&model)?,
        dt_s: a.dt,
    };
    // Where the run goes, checked before any work: the trough's flag named for its place and
    // length (the library names `x0` and `wavelength`).
    slabsettle::solver::run::car_path(&model, &sc).map_err(|e| match e.field.as_str() {
        "wavelength" => ParamError::new("--wavelength", e.message),
        // Too long or too far along: the flag given, both if both are.
        "x0/wavelength" => {
            let place = if a.x0.is_some() { "--x0" } else { "--position" };
            let flag = match (a.x0.is_some() || a.position.is_some(), a.wavelength.is_some()) {
                (true, false) => place.to_string(),
                (false, true) => "--wavelength".to_string(),
                _ => format!("{place}/--wavelength"),
            };
            ParamError::new(flag, e.message)
        }
        "x0" if a.x0.is_some() => ParamError::new("--x0", e.message),
        "x0" => ParamError::new("--position", e.message),
        _ => e,
    })?;
    let standard = super::standards::load_standard(&a.standard)?;
    let (wl, x0) = match &sc.settlement {
        Settlement::Cosine(c) => (Some(c.wavelength_m), Some(c.start_m)),
        _ => (None, None),
    };
    let inputs = SimulateInputs {
        vehicle: &model.vehicle,
        track: &model.track,
        solver: &model.solver,
        standard: &standard,
        rail: a.rail.settings(),
        scenario: ScenarioInputs {
            speed_km_h: speed,
            settlement: if x0.is_some() { "cosine" } else { "none" },
            wavelength_m: wl,
            amplitude_mm: amp_mm,
            position: if x0.is_some() && a.x0.is_none() { Some(a.position.unwrap_or(1)) } else { None },
            x0_m: a.x0,
            trough_start_m: x0,
            self_weight: sc.self_weight,
            rigid_track: sc.rigid_track,
            dt_s: a.dt,
            record_every: a.record_every,
        },
    };
    model.check_processing(&standard, Some(a.dt.unwrap_or_else(|| model.default_dt(!sc.rigid_track))))?;
    let provenance = Provenance::new(std::env::args().collect(), &inputs)?;
    if a.report {
        super::report::check_agrees(&a.out, ("summary.json", serde_json::json!({ "provenance": &provenance })))?;
    }
    let mut obs = (TimeSeriesRecorder::new(a.record_every), VehicleHistory::new());
    let r = simulate(&model, &sc, &mut obs)?;
    let (rec, history) = obs;
    let summary = Summary::new(&model, &sc, &r);
    let criteria = evaluate(&standard, &r, speed, Some(&history));
    drop(history);

    let out = &a.out;
    // One set, summary.json last as its commit (super::io::write_set).
    let mut files = vec![("timeseries.csv", csv_bytes(rec.samples.iter().map(SeriesRow::new))?)];
    if let Some(st) = &r.static_track {
        files.push(("static_fasteners.csv", csv_bytes(FastenerRow::rows(st))?));
        files.push(("static_supports.csv", csv_bytes(SupportRow::rows(st))?));
    }
    let json = serde_json::to_string_pretty(&SummaryJson {
        summary: &summary,
        standard: &standard.name,
        criteria: &criteria,
        provenance: &provenance,
    })?;
    files.push(("summary.json", json.clone().into_bytes()));
    // The report of an earlier run (report.svg/pdf and its charts) goes with its set: a report is
    // only ever beside the results it was made from (`--report` makes it again).
    let set = [&super::io::SIMULATE_FILES[..], &super::io::REPORT_FILES[..]].concat();
    super::io::write_set_with_charts(out, &[], files, &set)?;
    if a.report {
        let n = super::report::build(out)?;
        status!("report: {n} pages in {}", out.join("report.pdf").display());
    }
    if a.json {
        println!("{json}");
    } else {
        print_summary(&summary);
        print_criteria(&standard.name, &criteria);
    }
    status!("wrote {}", out.display());
    if !super::stdout_closed() {
        if let Err(e) = std::io::Write::flush(&mut std::io::stdout()) {
            super::stdout_failed(e);
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn print_summary(s: &Summary) {
    let opt = |v: Option<f64>, prec: usize| v.map_or("n/a (rigid track)".to_string(), |x| format!("{x:.prec$}"));
    let settle = match (s.wavelength_m, s.amplitude_mm, s.trough_start_m) {
        (Some(l), Some(a), Some(x0)) => {
            format!("cosine trough λ = {l} m, A = {a} mm, x0 = {x0:.3} m")
        }
        _ => "none".to_string(),
    };
    println!("slabsettle simulate — {} km/h, settlement: {settle}", s.speed_km_h);
    println!(
        "model: {}{}; dt = {:.3e} s (limit {:.3e} s), {} steps{}",
        if s.rigid_track { "rigid track" } else { "flexible CRTS I track" },
        if s.self_weight { ", with self-weight" } else { ", without self-weight" },
        s.dt_s,
        s.dt_limit_s,
        s.steps,
        if s.rigid_track { String::new() } else { format!("; {}", s.discretisation) }
    );
    println!();
    println!("{:<52} {:>14}", "quantity", "value");
    println!("{:-<52} {:->14}", "", "");
    let row = |name: &str, v: String| println!("{name:<52} {v:>14}");
    row("car body accel, centre, max |a| (m/s²)", format!("{:.4}", s.car_body_accel_centre_max_m_s2));
    row("car body accel, above bogies, max |a| (m/s²)", format!("{:.4}", s.car_body_accel_bogie_max_m_s2));
    row("wheel load reduction rate PD (-)", format!("{:.4}", s.wheel_load_reduction_max));
    row("wheel-rail force, max (kN)", format!("{:.3}", s.wheel_force_max_kn));
    row("wheel-rail force, min (kN)", format!("{:.3}", s.wheel_force_min_kn));
    row("fastener compression, no train, max (kN)", opt(s.fastener_compression_max_static_kn, 3));
    row("fastener tension, no train, max (kN)", opt(s.fastener_tension_max_static_kn, 3));
    row("CA mortar pressure, no train, max (MPa)", opt(s.ca_pressure_max_static_mpa, 4));
    row("base-subgrade gap, no train, max (mm)", opt(s.base_gap_max_static_mm, 3));
    row("fastener compression, passage, max (kN)", opt(s.fastener_compression_max_kn, 3));
    row("fastener tension, passage, max (kN)", opt(s.fastener_tension_max_kn, 3));
    row("CA mortar pressure, passage, max (MPa)", opt(s.ca_pressure_max_mpa, 4));
    row("base-subgrade gap, passage, max (mm)", opt(s.base_gap_max_mm, 3));
    row("static residual, with train (N)", format!("{:.2e}", s.static_residual_n));
    row("run time (s)", format!("{:.3}", s.run_time_s));
}

/// The run judged against the standard: the value judged, and for a processed criterion the
/// raw peak beside it with what the processing did.
fn print_criteria(standard: &str, criteria: &[CriterionResult]) {
    if criteria.is_empty() {
        return;
    }
    let num = |v: Option<f64>| v.map_or("n/a".to_string(), |x| format!("{x:.4}"));
    println!();
    println!("criteria of {standard}:");
    println!(
        "{:<28} {:>11} {:>11} {:>10} {:<5} {:>8}  verdict",
        "criterion", "value", "raw peak", "limit", "unit", "margin"
    );
    for c in criteria {
        println!(
            "{:<28} {:>11} {:>11} {:>10.4} {:<5} {:>8}  {}",
            c.id,
            num(c.value),
            if c.processing.is_some() { num(c.raw_value) } else { "=".to_string() },
            c.limit,
            c.unit,
            c.margin.map_or("n/a".to_string(), |m| format!("{:.1} %", 100.0 * m)),
            if c.pass { "pass" } else { "FAIL" }
        );
        if let Some(p) = &c.processing {
            println!("{:<28} processed: {p}", "");
        }
    }
}
