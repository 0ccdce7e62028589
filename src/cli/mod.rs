//! Command-line interface: clap types, turning flags into validated library inputs, and
//! writing results. No physics here.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};

use slabsettle::model::{TrackParams, VehicleParams};
use slabsettle::solver::{Model, SolverParams};
use slabsettle::{ParamError, SimError};

/// `print!`/`println!` for the command-line faces: results go to stdout. A closed pipe
/// (`slabsettle check p.csv | head -2`) silences stdout for the rest of the program instead of
/// std's panic, and the command goes on: its result files are written and its exit code is
/// its verdict (1 when `check` fails), which a pipeline with `pipefail` sees. Status lines use
/// `eprintln!` (stderr).
macro_rules! print {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        if !$crate::cli::stdout_closed() {
            let mut out = std::io::stdout().lock();
            if let Err(e) = write!(out, $($arg)*).and_then(|_| out.flush()) {
                $crate::cli::stdout_failed(e);
            }
        }
    }};
}

macro_rules! println {
    () => { print!("\n") };
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        if !$crate::cli::stdout_closed() {
            let mut out = std::io::stdout().lock();
            if let Err(e) = writeln!(out, $($arg)*) {
                $crate::cli::stdout_failed(e);
            }
        }
    }};
}

/// A status line on stderr ("wrote …", notes, resume messages), silenced by `--quiet`. Errors
/// are printed whatever `--quiet` says.
macro_rules! status {
    ($($arg:tt)*) => {{
        if !$crate::cli::quiet() {
            eprintln!($($arg)*);
        }
    }};
}

static QUIET: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// `--quiet` was given: no status lines and no progress bar.
pub(crate) fn quiet() -> bool {
    QUIET.load(std::sync::atomic::Ordering::Relaxed)
}

/// Most worker threads `--jobs` accepts.
const MAX_JOBS: usize = 1024;

static STDOUT_CLOSED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// The reader of stdout has gone (a closed pipe): nothing more is written there.
pub(crate) fn stdout_closed() -> bool {
    STDOUT_CLOSED.load(std::sync::atomic::Ordering::Relaxed)
}

/// A write to stdout failed. A closed pipe silences stdout and the command goes on (its files
/// and its exit code still count); anything else ends it with a message (exit 2: the output
/// target is unusable). Commands write their result files before printing, so those are
/// already in place then.
pub(crate) fn stdout_failed(e: std::io::Error) {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        STDOUT_CLOSED.store(true, std::sync::atomic::Ordering::Relaxed);
        return;
    }
    eprintln!("error: cannot write to standard output: {e}");
    std::process::exit(2);
}

mod check;
mod envelope;
mod io;
mod merge;
mod params;
mod report;
mod simulate;
mod standards;
mod study;
mod sweep;

pub use io::InputError;

/// Allowable subgrade differential settlement for CRTS I slab track (Zhai vehicle–track
/// coupled dynamics with track self-weight).
#[derive(Debug, Parser)]
#[command(name = "slabsettle", version, about, long_about = None, after_help = EXAMPLES)]
struct Cli {
    /// No status lines or progress bar on stderr (results on stdout and errors still print).
    #[arg(short, long, global = true)]
    quiet: bool,
    /// Worker threads (default: one per core, or RAYON_NUM_THREADS). Results are bit-identical
    /// whatever the number.
    #[arg(short = 'j', long, global = true, value_name = "N", allow_negative_numbers = true)]
    jobs: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

const EXAMPLES: &str = "Examples:
  slabsettle simulate --speed 350 --wavelength 8 --amplitude 10 --position 6
  slabsettle envelope -o results/default --report
  slabsettle check survey.csv --speeds 250,300 --json > verdicts.json
  slabsettle study position
  slabsettle completions bash > /etc/bash_completion.d/slabsettle
  slabsettle man > slabsettle.1";

#[derive(Debug, Subcommand)]
enum Command {
    /// Simulate one train passage over a settlement trough.
    #[command(
        after_help = "Examples:\n  slabsettle simulate --amplitude 20                 # the paper's reference case\n  slabsettle simulate --speed 350 --wavelength 8 --amplitude 10 --position 6 -o run1 --report\n  slabsettle simulate --amplitude 20 --json | jq .wheel_load_reduction_max"
    )]
    Simulate(simulate::SimulateArgs),
    /// Allowable settlement envelope over speeds × wavelengths × trough positions.
    #[command(
        after_help = "Examples:\n  slabsettle envelope                                # the default grid, china-hsr\n  slabsettle envelope --speeds 300,350 --wavelengths 5,8,10 -o short --report\n  slabsettle envelope --speeds 300,350 --wavelengths 5,8,10 -o short --resume   # continue it, if interrupted\n  slabsettle envelope --verify                       # certify the design values\n  slabsettle envelope --verify all                   # certify every grid point"
    )]
    Envelope(envelope::EnvelopeArgs),
    /// Check a measured settlement profile against design standards (exit 0 pass, 1 fail, 2 bad input).
    #[command(
        after_help = "Examples:\n  slabsettle check survey.csv --speeds 250,300\n  slabsettle check survey.csv --standard china-hsr --json > verdicts.json\n  cat survey.txt | slabsettle check - --delimiter ';' --settlement-col depth_mm"
    )]
    Check(check::CheckArgs),
    /// An envelope per combination of varied inputs (a design sweep), side by side.
    #[command(
        after_help = "Examples:\n  slabsettle sweep base-thickness.toml -o sweeps/base   # one envelope per combination\n  slabsettle sweep base-thickness.toml -o sweeps/base --resume\n  slabsettle sweep base-thickness.toml -o sweeps/base --shard 2/4   # on a cluster, then --resume"
    )]
    Sweep(sweep::SweepArgs),
    /// Join the shards of an envelope (`envelope --shard I/N`) into its result set.
    #[command(
        after_help = "Examples:\n  slabsettle envelope --shard 1/3 -o shards/1   # ... 2/3, 3/3, on as many machines\n  slabsettle merge shards/1 shards/2 shards/3 -o reports/china-hsr"
    )]
    Merge(merge::MergeArgs),
    /// List the built-in design standard packs, or show one.
    #[command(
        after_help = "Examples:\n  slabsettle standards                # list the built-in packs\n  slabsettle standards en14363        # show one, with its sources"
    )]
    Standards(standards::StandardsArgs),
    /// The paper's studies (verify, amplitude, wavelength, position) side by side with its numbers, and
    /// this model's own (convergence, sensitivity).
    #[command(
        after_help = "Examples:\n  slabsettle study position           # writes reports/studies/position\n  slabsettle study convergence --solver fe.toml -o conv-fe"
    )]
    Study(study::StudyArgs),
    /// Charts and an A4 report (report.svg, report.pdf) from the results in a folder.
    #[command(
        after_help = "Examples:\n  slabsettle report reports/example   # charts, report.svg and report.pdf from the results there"
    )]
    Report(report::ReportArgs),
    /// Print the parameters (built-in defaults, or the effective ones with files) as TOML.
    #[command(
        after_help = "Examples:\n  slabsettle params track > mytrack.toml   # edit, then: slabsettle envelope --track mytrack.toml\n  slabsettle params --solver fe.toml       # the effective parameters with a file"
    )]
    Params(params::ParamsArgs),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell) on stdout.
    #[command(
        after_help = "Examples:\n  slabsettle completions bash > /etc/bash_completion.d/slabsettle\n  slabsettle completions zsh > ~/.zfunc/_slabsettle"
    )]
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Print the man page (roff) on stdout: `slabsettle man > slabsettle.1`.
    #[command(after_help = "Examples:\n  slabsettle man > slabsettle.1 && man -l slabsettle.1")]
    Man,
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

    /// Load and validate into a model; a refused field names the file it came from.
    pub fn model(&self) -> Result<Model> {
        let (v, t, s) = self.load()?;
        Model::new(v, t, s).map_err(|e| {
            let files = [("vehicle", &self.vehicle), ("track", &self.track), ("solver", &self.solver)];
            let file = files.into_iter().find(|(kind, _)| e.field.starts_with(&format!("{kind}.")));
            match file.and_then(|(kind, f)| f.as_ref().map(|f| (kind, f))) {
                Some((kind, f)) => anyhow::Error::new(e).context(format!("{kind} file {}", f.display())),
                None => e.into(),
            }
        })
    }
}

/// Shortest wavelength of a random irregularity's band (m): twice the profile's 0.01 m
/// sampling (shorter waves alias).
const MIN_BAND_M: f64 = 0.02;

/// Default total dip angle 2α of a dipped joint (rad).
const DEFAULT_JOINT_ANGLE_RAD: f64 = 0.005;
/// Default length of each side of a dipped joint's V (m).
const DEFAULT_JOINT_HALF_LENGTH_M: f64 = 0.5;

/// Rail surface irregularity and local defects (flags shared by the commands that simulate).
#[derive(Debug, Clone, clap::Args)]
pub struct IrregularityArgs {
    /// Random vertical rail irregularity from a spectrum.
    #[arg(long, value_name = "SPECTRUM", value_parser = ["german-low", "german-high", "china-ballastless"])]
    pub irregularity: Option<String>,
    /// Seed of the random irregularity (ChaCha8): same seed, same profile.
    #[arg(long, default_value_t = 1, value_name = "N", allow_negative_numbers = true)]
    pub seed: u64,
    /// Wavelength band of the random irregularity (m): shortest,longest (default 1,120; 2,120
    /// for china-ballastless).
    #[arg(long, value_delimiter = ',', action = clap::ArgAction::Set, value_name = "MIN,MAX", allow_hyphen_values = true)]
    pub band: Option<Vec<f64>>,
    /// A dipped welded joint at this position (m).
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub dipped_joint: Option<f64>,
    /// Total dip angle 2α of the joint (rad). The paper prints "5°" for its 100 km/h case, which
    /// is implausible for a weld; read as 5 ‰ = 0.005 rad. Default 0.005; with --dipped-joint only.
    #[arg(long, value_name = "RAD", allow_hyphen_values = true)]
    pub joint_angle: Option<f64>,
    /// Length of each side of the joint's V dip (m). Default 0.5; with --dipped-joint only.
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub joint_half_length: Option<f64>,
    /// A weld irregularity at this position (m): 1 m / 0.3 mm and 0.1 m / 0.2 mm cosine dips.
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub weld: Option<f64>,
    /// Number of random irregularity samples (seeds seed, seed+1, …): the worst governs
    /// (envelope, check), and check reports the median too.
    #[arg(long, default_value_t = 1, value_name = "K", allow_negative_numbers = true)]
    pub seeds: u64,
}

impl IrregularityArgs {
    /// Refuse settings that would have no effect (and would still be recorded in the
    /// provenance as if applied): a band or several seeds without a random irregularity, a
    /// joint's shape without a joint.
    fn check_applies(&self) -> Result<()> {
        let unused = |flag: &str, needs: &str| -> Result<()> {
            Err(ParamError::new(flag, format!("applies to {needs} only: give it, or leave {flag} out")).into())
        };
        if self.irregularity.is_none() {
            if self.band.is_some() {
                return unused("--band", "a random irregularity (--irregularity)");
            }
            if self.seeds > 1 {
                return unused("--seeds", "a random irregularity (--irregularity)");
            }
        }
        if self.dipped_joint.is_none() {
            if self.joint_angle.is_some() {
                return unused("--joint-angle", "a dipped joint (--dipped-joint)");
            }
            if self.joint_half_length.is_some() {
                return unused("--joint-half-length", "a dipped joint (--dipped-joint)");
            }
        }
        Ok(())
    }

    /// Total dip angle 2α of the joint (rad): the flag, or its default.
    pub fn joint_angle_rad(&self) -> f64 {
        self.joint_angle.unwrap_or(DEFAULT_JOINT_ANGLE_RAD)
    }

    /// Length of each side of the joint's V dip (m): the flag, or its default.
    pub fn joint_half_length_m(&self) -> f64 {
        self.joint_half_length.unwrap_or(DEFAULT_JOINT_HALF_LENGTH_M)
    }

    /// The samples for `--seeds K` (empty for smooth rail).
    pub fn profiles(&self, model: &Model) -> Result<Vec<std::sync::Arc<slabsettle::model::RailProfile>>> {
        if self.seeds == 0 || self.seeds > 100 {
            return Err(ParamError::new("--seeds", format!("must be 1..100, got {}", self.seeds)).into());
        }
        let k = if self.irregularity.is_some() { self.seeds } else { 1 };
        let mut v = Vec::new();
        for i in 0..k {
            let one = IrregularityArgs { seed: self.seed.wrapping_add(i), ..self.clone() };
            if let Some(p) = one.profile(model)? {
                v.push(p);
            }
        }
        Ok(v)
    }

    /// The settings recorded by [`Self::settings`], read back (`merge --verify` re-simulates
    /// with them); `None` when `v` is not such a record, or is one that this build would
    /// record otherwise.
    pub fn from_settings(v: &serde_json::Value) -> Option<Self> {
        let f = |k: &str| v.get(k).and_then(serde_json::Value::as_f64);
        let a = IrregularityArgs {
            irregularity: v.get("irregularity")?.as_str().map(str::to_string),
            seed: v.get("seed")?.as_u64()?,
            seeds: v.get("seeds")?.as_u64()?,
            band: match v.get("band_m")? {
                serde_json::Value::Null => None,
                b => Some(serde_json::from_value(b.clone()).ok()?),
            },
            dipped_joint: f("dipped_joint_m"),
            // Recorded with their defaults also without a joint, where the flags are refused.
            joint_angle: f("dipped_joint_m").and(f("joint_angle_rad")),
            joint_half_length: f("dipped_joint_m").and(f("joint_half_length_m")),
            weld: f("weld_m"),
        };
        // Read back faithfully, or not at all.
        (a.settings() == *v).then_some(a)
    }

    /// The irregularity and defect settings as recorded in a result's provenance (SI units in
    /// the key names).
    pub fn settings(&self) -> serde_json::Value {
        serde_json::json!({
            "irregularity": self.irregularity,
            "seed": self.seed,
            "seeds": self.seeds,
            "band_m": self.band,
            "dipped_joint_m": self.dipped_joint,
            "joint_angle_rad": self.joint_angle_rad(),
            "joint_half_length_m": self.joint_half_length_m(),
            "weld_m": self.weld,
        })
    }

    /// No random irregularity and no local defect: a smooth rail.
    pub fn is_smooth(&self) -> bool {
        self.irregularity.is_none() && self.dipped_joint.is_none() && self.weld.is_none()
    }

    /// The rail profile for a model, faded in over the 10 m ahead of the leading wheel's start.
    pub fn profile(&self, model: &Model) -> Result<Option<std::sync::Arc<slabsettle::model::RailProfile>>> {
        use slabsettle::model::{RailProfile, Spectrum};
        self.check_applies()?;
        if self.is_smooth() {
            return Ok(None);
        }
        let l = model.layout.rail_length_m;
        let mut p = RailProfile::zeros(0.0, l, 0.01);
        if let Some(name) = &self.irregularity {
            let sp = Spectrum::from_name(name)?;
            let band = match &self.band {
                Some(b) if b.len() == 2 && b[0] >= MIN_BAND_M && b[1] > b[0] && b.iter().all(|v| v.is_finite()) => {
                    (b[0], b[1])
                }
                Some(b) => {
                    return Err(ParamError::new(
                        "--band",
                        format!(
                            "needs two finite wavelengths {MIN_BAND_M} <= MIN < MAX (m; the profile is sampled every \
                             0.01 m), got {b:?}"
                        ),
                    )
                    .into())
                }
                None => sp.default_band_m(),
            };
            let front = model.solver.car_start_m + model.vehicle.wheel_offsets_m()[0];
            p.add_random(sp, band, self.seed, 2000, (front, front + 10.0));
        }
        if let Some(x) = self.dipped_joint {
            let (angle, half) = (self.joint_angle_rad(), self.joint_half_length_m());
            if !(x.is_finite() && x > 0.0 && x < l)
                || !(angle.is_finite() && angle > 0.0 && angle < 0.1)
                || !(half > 0.0 && half <= 5.0)
            {
                return Err(ParamError::new(
                    "--dipped-joint",
                    format!(
                        "needs a position inside the rail (0, {l:.3}) m, 0 < --joint-angle < 0.1 rad and \
                         0 < --joint-half-length <= 5 m"
                    ),
                )
                .into());
            }
            p.add_dipped_joint(x, angle, half);
        }
        if let Some(x) = self.weld {
            if !(x.is_finite() && x > 0.0 && x < l) {
                return Err(ParamError::new("--weld", format!("needs a position inside the rail (0, {l:.3}) m")).into());
            }
            p.add_weld(x, [(1.0, 0.3e-3), (0.1, 0.2e-3)]);
        }
        Ok(Some(std::sync::Arc::new(p)))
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
    QUIET.store(cli.quiet, std::sync::atomic::Ordering::Relaxed);
    // rayon ignores a RAYON_NUM_THREADS it cannot read; here it is an error like a bad --jobs.
    // Empty and 0 mean "the default", as for rayon.
    if let Some(v) = std::env::var("RAYON_NUM_THREADS").ok().filter(|v| !v.is_empty() && v != "0") {
        if cli.jobs.is_none() && !v.parse::<usize>().is_ok_and(|n| (1..=MAX_JOBS).contains(&n)) {
            return Err(ParamError::new(
                "RAYON_NUM_THREADS",
                format!("must be 1..{MAX_JOBS} worker threads (or unset), got {v:?}"),
            )
            .into());
        }
    }
    if let Some(n) = cli.jobs {
        if !(1..=MAX_JOBS).contains(&n) {
            return Err(ParamError::new("--jobs", format!("must be 1..{MAX_JOBS} worker threads, got {n}")).into());
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| anyhow::anyhow!("--jobs {n}: {e}"))?;
    }
    match cli.command {
        Command::Completions { shell } => {
            let mut buf = Vec::new();
            clap_complete::generate(shell, &mut <Cli as clap::CommandFactory>::command(), "slabsettle", &mut buf);
            print!("{}", String::from_utf8_lossy(&buf));
            Ok(ExitCode::SUCCESS)
        }
        Command::Man => {
            print!("{}", man_page()?);
            Ok(ExitCode::SUCCESS)
        }
        Command::Simulate(a) => simulate::run(a),
        Command::Params(a) => params::run(a),
        Command::Envelope(a) => envelope::run(a),
        Command::Standards(a) => standards::run(a),
        Command::Merge(a) => merge::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Check(a) => check::run(a),
        Command::Report(a) => report::run(a),
        Command::Study(a) => study::run_study(a),
    }
}

/// The man page: clap's sections, with the subcommands listed by their own names (one page:
/// clap's list points to `slabsettle-NAME(1)` pages that are not made) and the exit status.
fn man_page() -> Result<String> {
    let cmd = <Cli as clap::CommandFactory>::command();
    let man = clap_mangen::Man::new(cmd.clone());
    let mut buf = Vec::new();
    man.render_title(&mut buf)?;
    man.render_name_section(&mut buf)?;
    man.render_synopsis_section(&mut buf)?;
    man.render_description_section(&mut buf)?;
    man.render_options_section(&mut buf)?;
    // roff text: a backslash doubled, a leading dot or quote kept from reading as a request.
    let text = |t: &str| {
        let t = t.replace('\\', "\\\\");
        if t.starts_with('.') || t.starts_with('\'') {
            format!("\\&{t}")
        } else {
            t
        }
    };
    let mut roff = String::from(".SH SUBCOMMANDS\n");
    for sub in cmd.get_subcommands().filter(|s| !s.is_hide_set()) {
        roff.push_str(&format!(".TP\n\\fBslabsettle {}\\fR\n", sub.get_name()));
        if let Some(about) = sub.get_about() {
            for line in about.to_string().lines() {
                roff.push_str(&text(line));
                roff.push('\n');
            }
        }
    }
    roff.push_str(".PP\nEach subcommand's options, defaults and examples: \\fBslabsettle help\\fR \\fINAME\\fR.\n");
    roff.push_str(
        ".SH \"EXIT STATUS\"\n.TP\n0\nSuccess (for \\fBcheck\\fR: every criterion passes; for \\fBenvelope \\-\\-expect\\fR: \
         every listed point as expected).\n.TP\n1\n\\fBcheck\\fR found a failure; \\fBenvelope \\-\\-expect\\fR found a point \
         that moved.\n.TP\n2\nBad input: the flag, file, line or field is named, and nothing is written.\n.TP\n3\nA run \
         failed (a static state that does not converge, a run that diverges) or a file could not be written; \
         results that a forced run was to replace are left as they were (\\fBenvelope\\fR, \\fBmerge\\fR and \
         \\fBsweep\\fR put them back), but a \\fB\\-\\-resume\\fR continues its journal and a resumed sweep has \
         removed its summary.\n",
    );
    buf.extend_from_slice(roff.as_bytes());
    man.render_extra_section(&mut buf)?;
    man.render_version_section(&mut buf)?;
    Ok(String::from_utf8_lossy(&buf).into_owned())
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

#[cfg(test)]
mod tests {
    use super::IrregularityArgs;

    /// What a result records of its rail settings reads back to the same settings (`merge
    /// --verify` re-simulates with them); a record that this build would write otherwise reads
    /// back as nothing.
    #[test]
    fn rail_settings_read_back_as_recorded() {
        let smooth = IrregularityArgs {
            irregularity: None,
            seed: 1,
            seeds: 1,
            band: None,
            dipped_joint: None,
            joint_angle: None,
            joint_half_length: None,
            weld: None,
        };
        let random = IrregularityArgs {
            irregularity: Some("german-low".into()),
            seed: 7,
            seeds: 3,
            band: Some(vec![2.0, 80.0]),
            ..smooth.clone()
        };
        let defects = IrregularityArgs {
            dipped_joint: Some(40.0),
            joint_angle: Some(0.004),
            joint_half_length: None,
            weld: Some(55.5),
            ..smooth.clone()
        };
        for a in [&smooth, &random, &defects] {
            let back = IrregularityArgs::from_settings(&a.settings()).expect("reads back");
            assert_eq!(back.settings(), a.settings());
            assert_eq!(back.irregularity, a.irregularity);
            assert_eq!((back.seed, back.seeds, &back.band), (a.seed, a.seeds, &a.band));
            assert_eq!((back.dipped_joint, back.weld), (a.dipped_joint, a.weld));
            // A joint's shape only with a joint, where the flag may be given.
            assert_eq!(back.joint_angle.is_some(), a.dipped_joint.is_some());
            assert_eq!(back.joint_angle_rad(), a.joint_angle_rad());
        }
        let mut edited = smooth.settings();
        edited["joint_angle_rad"] = 0.3.into();
        assert!(IrregularityArgs::from_settings(&edited).is_none(), "a joint angle no smooth rail records");
        let mut edited = random.settings();
        edited["band_m"] = "wide".into();
        assert!(IrregularityArgs::from_settings(&edited).is_none());
        assert!(IrregularityArgs::from_settings(&serde_json::json!({"seed": 1})).is_none());
    }
}
