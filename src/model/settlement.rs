//! Subgrade settlement z(x) (positive downward), applied at the foot of the subgrade springs
//! (paper eq. 8).

use serde::{Deserialize, Serialize};

use crate::error::ParamError;

/// Cosine trough z(x) = (A/2)(1 − cos(2π(x − x0)/λ)) on [x0, x0 + λ], zero elsewhere
/// (docs/sources.md section 7).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CosineTrough {
    /// Start of the trough x0 (m).
    pub start_m: f64,
    /// Wavelength λ = trough length (m).
    pub wavelength_m: f64,
    /// Maximum depth A (m), positive downward.
    pub amplitude_m: f64,
}

impl CosineTrough {
    /// Depth at x (m).
    #[inline]
    pub fn depth_m(&self, x: f64) -> f64 {
        let s = x - self.start_m;
        if s <= 0.0 || s >= self.wavelength_m {
            0.0
        } else {
            0.5 * self.amplitude_m * (1.0 - (std::f64::consts::TAU * s / self.wavelength_m).cos())
        }
    }
}

/// Settlement of the subgrade surface.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Settlement {
    /// No settlement.
    #[default]
    None,
    /// The whole subgrade settles by the same depth (m) — a validation case.
    Uniform {
        /// Depth (m), positive downward.
        depth_m: f64,
    },
    /// A cosine trough.
    Cosine(CosineTrough),
    /// A sampled profile, linearly interpolated; outside the samples the end values hold (a
    /// uniform settlement beyond the profile moves the track rigidly and changes no force).
    Sampled {
        /// Chainage of the samples (m), strictly increasing.
        x_m: Vec<f64>,
        /// Settlement at the samples (m), positive downward.
        z_m: Vec<f64>,
    },
}

impl Settlement {
    /// Depth at x (m).
    pub fn depth_m(&self, x: f64) -> f64 {
        match self {
            Settlement::None => 0.0,
            Settlement::Uniform { depth_m } => *depth_m,
            Settlement::Cosine(c) => c.depth_m(x),
            Settlement::Sampled { x_m, z_m } => {
                if x_m.is_empty() {
                    return 0.0;
                }
                if x <= x_m[0] {
                    return z_m[0];
                }
                if x >= x_m[x_m.len() - 1] {
                    return z_m[z_m.len() - 1];
                }
                let i = x_m.partition_point(|&xi| xi <= x).clamp(1, x_m.len() - 1);
                let (x0, x1, z0, z1) = (x_m[i - 1], x_m[i], z_m[i - 1], z_m[i]);
                z0 + (z1 - z0) * (x - x0) / (x1 - x0)
            }
        }
    }

    /// Span [start, end] (m) where the settlement is non-zero, if it is localised.
    pub fn extent_m(&self) -> Option<(f64, f64)> {
        match self {
            Settlement::None | Settlement::Uniform { .. } => None,
            Settlement::Cosine(c) => Some((c.start_m, c.start_m + c.wavelength_m)),
            Settlement::Sampled { x_m, .. } => Some((x_m[0], x_m[x_m.len() - 1])),
        }
    }

    /// Reject non-finite or impossible settlements.
    pub fn validate(&self) -> Result<(), ParamError> {
        match self {
            Settlement::None => Ok(()),
            Settlement::Uniform { depth_m } => {
                if depth_m.is_finite() {
                    Ok(())
                } else {
                    Err(ParamError::new("settlement.depth", "must be finite"))
                }
            }
            Settlement::Cosine(c) => {
                if !(c.wavelength_m.is_finite() && c.wavelength_m > 0.0) {
                    return Err(ParamError::new(
                        "wavelength",
                        format!("must be a finite number > 0 m, got {}", c.wavelength_m),
                    ));
                }
                if !(c.amplitude_m.is_finite() && c.amplitude_m >= 0.0) {
                    return Err(ParamError::new(
                        "amplitude",
                        format!("must be a finite number >= 0, got {} m", c.amplitude_m),
                    ));
                }
                if !c.start_m.is_finite() {
                    return Err(ParamError::new("x0", "must be finite"));
                }
                Ok(())
            }
            Settlement::Sampled { x_m, z_m } => {
                if x_m.len() < 2 || x_m.len() != z_m.len() {
                    return Err(ParamError::new(
                        "settlement.profile",
                        "needs at least two (x, z) samples of equal count",
                    ));
                }
                for (i, w) in x_m.windows(2).enumerate() {
                    if !(w[1] > w[0]) {
                        return Err(ParamError::new(
                            "settlement.profile",
                            format!("chainage not strictly increasing at sample {}", i + 1),
                        ));
                    }
                }
                if x_m.iter().chain(z_m.iter()).any(|v| !v.is_finite()) {
                    return Err(ParamError::new("settlement.profile", "non-finite value"));
                }
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cosine_trough_shape() {
        let c = CosineTrough { start_m: 10.0, wavelength_m: 20.0, amplitude_m: 0.02 };
        assert_eq!(c.depth_m(9.0), 0.0);
        assert!((c.depth_m(20.0) - 0.02).abs() < 1e-15);
        assert!((c.depth_m(15.0) - 0.01).abs() < 1e-12);
        assert_eq!(c.depth_m(31.0), 0.0);
    }

    #[test]
    fn sampled_interpolates() {
        let s = Settlement::Sampled { x_m: vec![0.0, 1.0, 2.0], z_m: vec![0.0, 0.01, 0.0] };
        assert!((s.depth_m(0.5) - 0.005).abs() < 1e-15);
        assert!((s.depth_m(1.5) - 0.005).abs() < 1e-15);
        assert_eq!(s.depth_m(3.0), 0.0);
    }
}
