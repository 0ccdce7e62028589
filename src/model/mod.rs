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
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ParamError::new(field, format!("must be a finite number > 0, got {value}")))
    }
}

/// Check that `value` is finite and not negative.
pub(crate) fn non_negative(field: &str, value: f64) -> Result<(), ParamError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ParamError::new(field, format!("must be a finite number >= 0, got {value}")))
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
