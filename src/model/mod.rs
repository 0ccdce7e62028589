//! What the world is: the vehicle, the CRTS I track layout and the settlement.
//!
//! Pure data and geometry: no I/O, no physics integration.

pub mod irregularity;
pub mod settlement;
pub mod track;
pub mod vehicle;

pub use irregularity::{RailProfile, Spectrum};
pub use settlement::{CosineTrough, Settlement};
pub use track::{TrackLayout, TrackParams};
pub use vehicle::VehicleParams;

use crate::error::ParamError;

/// Check that `value` is finite and strictly positive.
pub(crate) fn positive(field: &str, value: f64) -> Result<(), ParamError> {
    let (lo, hi) = PHYSICAL_RANGE;
    if value.is_finite() && value > 0.0 && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(ParamError::new(
            field,
            format!("must be a finite number > 0, within {lo:e}..{hi:e} (SI units), got {}", crate::error::show(value)),
        ))
    }
}

/// The magnitudes a physical parameter may take (SI units): every default lies well inside
/// (from a rail's second moment 3.2e-5 m⁴ to its Young's modulus 2.1e11 Pa; tests stiffen the
/// track ×1e3); beyond, the model's frequencies and time step leave the range of f64
/// arithmetic (a subnormal width gave a zero frequency and an infinite time step).
pub const PHYSICAL_RANGE: (f64, f64) = (1e-9, 1e16);

/// Check that `value` is finite and not negative.
pub(crate) fn non_negative(field: &str, value: f64) -> Result<(), ParamError> {
    let hi = PHYSICAL_RANGE.1;
    if value.is_finite() && value >= 0.0 && value <= hi {
        Ok(())
    } else {
        Err(ParamError::new(
            field,
            format!("must be a finite number >= 0, at most {hi:e} (SI units), got {}", crate::error::show(value)),
        ))
    }
}

/// Check that an integer count lies in `lo..=hi` (counts that scale the model are bounded).
pub(crate) fn count_in(field: &str, value: usize, lo: usize, hi: usize) -> Result<(), ParamError> {
    if (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(ParamError::new(field, format!("must be an integer {lo}..{hi}, got {value}")))
    }
}

/// Check that an integer count is at least `min`.
pub(crate) fn at_least(field: &str, value: usize, min: usize) -> Result<(), ParamError> {
    if value >= min {
        Ok(())
    } else {
        Err(ParamError::new(field, format!("must be at least {min}, got {value}")))
    }
}
