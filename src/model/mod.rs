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

/// Check that `value` lies in `lo..=hi` (`unit`), the range within which the model is meant to be
/// used (docs/model.md, "Accepted ranges"): stiffnesses, dampings and moduli may go about
/// a thousand times beyond real tracks and vehicles either way (limit studies of a rigid or a
/// soft layer), masses and dimensions stay near real ones, gravity is the Earth's. Outside,
/// the model answers a question no track asks: fasteners 1 mm apart under a 5 m unsupported
/// rail blew up, and the early-stopping envelope reported the blow-up as a failing point.
pub(crate) fn within(field: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<(), ParamError> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(ParamError::new(
            field,
            format!(
                "must lie within {}..{} {unit} (the range the model is meant for; docs/model.md, \"Accepted ranges\"), got {}",
                compact(lo),
                compact(hi),
                crate::error::show(value)
            ),
        ))
    }
}

/// A range bound as people write it: 0.3, 100, 1e6, 1e-3.
fn compact(v: f64) -> String {
    if v == 0.0 || (0.01..1e4).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The defaults lie inside the accepted ranges, and the inputs that once gave answers to
    /// questions no track asks are refused, naming the field and the range: fasteners 1 mm
    /// apart (a blow-up the envelope reported as a failing point), gravity 1e6 m/s² (a result),
    /// a 20 kg wheelset.
    #[test]
    fn accepted_ranges_hold_the_defaults_and_refuse_the_absurd() {
        assert!(TrackParams::default().validate().is_ok());
        assert!(VehicleParams::default().validate().is_ok());
        assert!(crate::solver::SolverParams::default().validate().is_ok());
        let mut t = TrackParams::default();
        t.fastener.spacing_m = 0.001;
        let e = t.validate().unwrap_err();
        assert_eq!(e.field, "track.fastener.spacing_m");
        assert!(e.message.contains("within 0.3..1 m") && e.message.contains("got 0.001"), "{e}");
        let s = crate::solver::SolverParams { gravity_m_s2: 1e6, ..Default::default() };
        let e = s.validate().unwrap_err();
        assert_eq!(e.field, "solver.gravity_m_s2");
        assert!(e.message.contains("within 9.7..9.9 m/s²"), "{e}");
        let v = VehicleParams { wheelset_mass_kg: 20.0, ..Default::default() };
        assert!(v.validate().unwrap_err().message.contains("within 100..1e4 kg"));
        // Fields each in range that make no vehicle together: a 2e5 kg car body on 1e3 N/m
        // secondary springs bounces at √(2·1e3/2e5)/2π = 0.0159 Hz.
        let v = VehicleParams { car_body_mass_kg: 2e5, secondary_stiffness_n_per_m: 1e3, ..Default::default() };
        let e = v.validate().unwrap_err();
        assert_eq!(e.field, "vehicle.secondary_stiffness_n_per_m");
        assert!(e.message.contains("0.016 Hz") && e.message.contains("0.2..5 Hz"), "{e}");
        let v = VehicleParams { bogie_mass_kg: 2e4, primary_stiffness_n_per_m: 1e4, ..Default::default() };
        assert_eq!(v.validate().unwrap_err().field, "vehicle.primary_stiffness_n_per_m");
        // Bounds are inclusive; NaN and infinities are refused.
        assert!(within("x", 0.3, 0.3, 1.0, "m").is_ok() && within("x", 1.0, 0.3, 1.0, "m").is_ok());
        for bad in [f64::NAN, f64::INFINITY, 0.2999, 1.0001] {
            assert!(within("x", bad, 0.3, 1.0, "m").is_err(), "{bad}");
        }
    }
}
