//! Error types of the library (`thiserror`); the binary adds context with `anyhow`.

use thiserror::Error;

/// An input parameter that is impossible or outside the model.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("invalid parameter `{field}`: {message}")]
pub struct ParamError {
    /// Dotted name of the offending field, e.g. `vehicle.car_body_mass_kg`.
    pub field: String,
    /// What is wrong with it, with the value and the admissible range.
    pub message: String,
}

impl ParamError {
    /// Build an error for `field` with a message.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self { field: field.into(), message: message.into() }
    }
}

/// A number for a message: plain when of ordinary size, in exponent form when tiny or huge
/// (`1e-300`, not three hundred zeros).
pub fn show(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-3..1e7).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Errors of a simulation run.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SimError {
    /// A parameter is invalid (bad input: exit code 2 in the CLI).
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The requested time step is above the explicit integrator's stability limit.
    #[error(
        "time step dt = {dt_s:.3e} s is above the stability limit {limit_s:.3e} s of Zhai's \
         explicit method for the retained modes (highest frequency {omega_max_rad_s:.4e} rad/s; \
         the limit 2/omega is lowered by each mode's damping); use a --dt below {limit_s:.3e} s, \
         or omit --dt to choose it automatically"
    )]
    TimeStepTooLarge {
        /// Requested time step (s).
        dt_s: f64,
        /// Damped stability limit min_i Ω_crit(ξ_i)/ω_i (s).
        limit_s: f64,
        /// Highest circular frequency of the linearised system (rad/s).
        omega_max_rad_s: f64,
    },
    /// The static equilibrium solve did not converge.
    #[error("static equilibrium did not converge after {iterations} Newton iterations (residual {residual_n:.3e} N): {reason}")]
    StaticNotConverged {
        /// Iterations done.
        iterations: usize,
        /// Last residual (N).
        residual_n: f64,
        /// Why it stopped.
        reason: String,
    },
    /// The dynamic run became unstable (non-finite or absurd values).
    #[error("the run diverged at t = {time_s:.5} s: {what}")]
    Unstable {
        /// Time at which it was detected (s).
        time_s: f64,
        /// What was detected.
        what: String,
    },
    /// Two results that must agree do not (a defect of the program, not of the input).
    #[error("internal inconsistency: {0}")]
    Inconsistent(String),
}

/// A chart or report page that could not be drawn (the message says why).
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{0}")]
pub struct ChartError(pub String);
