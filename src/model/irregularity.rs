//! Rail surface irregularities and local defects (positive = dip, like the settlement): random
//! vertical profiles from track spectra, a dipped welded joint and a weld irregularity.
//! Everything is sampled once onto a fine grid ([`RailProfile`]) that the time-step loop
//! interpolates at the wheels.
//!
//! Spectra and the generation method: `docs/sources.md` §6; defects §7.

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::ParamError;

/// Track irregularity spectra (vertical profile).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Spectrum {
    /// German high-speed spectrum, low interference (A_v = 4.032e-7 m·rad).
    GermanLow,
    /// German high-speed spectrum, high interference (A_v = 1.080e-6 m·rad).
    GermanHigh,
    /// Chinese ballastless-track spectrum TB/T 3352-2014 (vertical), valid 2–200 m.
    ChinaBallastless,
}

impl Spectrum {
    /// Parse a CLI name.
    pub fn from_name(s: &str) -> Result<Self, ParamError> {
        match s {
            "german-low" => Ok(Spectrum::GermanLow),
            "german-high" => Ok(Spectrum::GermanHigh),
            "china-ballastless" => Ok(Spectrum::ChinaBallastless),
            _ => Err(ParamError::new(
                "--irregularity",
                format!("unknown spectrum `{s}`; valid: german-low, german-high, china-ballastless"),
            )),
        }
    }

    /// Default band (shortest, longest wavelength) in m.
    pub fn default_band_m(self) -> (f64, f64) {
        match self {
            Spectrum::ChinaBallastless => (2.0, 120.0),
            _ => (1.0, 120.0),
        }
    }

    /// One-sided PSD S(Ω) in m²/(rad/m) at spatial angular frequency Ω (rad/m).
    pub fn psd_m2_per_rad_m(self, omega: f64) -> f64 {
        let (oc, or) = (0.8246, 0.0206);
        match self {
            Spectrum::GermanLow | Spectrum::GermanHigh => {
                let av = if self == Spectrum::GermanLow { 4.032e-7 } else { 1.080e-6 };
                av * oc * oc / ((omega * omega + or * or) * (omega * omega + oc * oc))
            }
            Spectrum::ChinaBallastless => {
                // S(f) = A / f^n in mm²/(1/m), f = Ω/2π; S(Ω) = S(f)/(2π) · 1e-6 m²/mm².
                let f = omega / std::f64::consts::TAU;
                let (brk, a, n) = (
                    [0.0187, 0.0474, 0.1533],
                    [1.0544e-5, 3.5588e-3, 1.9784e-2, 3.9488e-4],
                    [3.3891, 1.9271, 1.3643, 3.4516],
                );
                let i = brk.iter().position(|&b| f < b).unwrap_or(3);
                a[i] / f.powf(n[i]) / std::f64::consts::TAU * 1e-6
            }
        }
    }

    /// Standard deviation (m) of the profile over a wavelength band, by numerical integration
    /// of the spectrum (σ² = ∫ S dΩ).
    pub fn sigma_m(self, band_m: (f64, f64)) -> f64 {
        let (w0, w1) = (std::f64::consts::TAU / band_m.1, std::f64::consts::TAU / band_m.0);
        let n = 200_000;
        let (l0, l1) = (w0.ln(), w1.ln());
        let h = (l1 - l0) / n as f64;
        let mut s = 0.0;
        for i in 0..n {
            let w = (l0 + (i as f64 + 0.5) * h).exp();
            s += self.psd_m2_per_rad_m(w) * w * h;
        }
        s.sqrt()
    }
}

/// A rail surface profile sampled on a uniform grid (positive = dip).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RailProfile {
    /// Position of the first sample (m).
    pub x0_m: f64,
    /// Sample spacing (m).
    pub dx_m: f64,
    /// Samples (m).
    pub z_m: Vec<f64>,
}

impl RailProfile {
    /// A zero profile over [x0, x1] at spacing dx.
    pub fn zeros(x0_m: f64, x1_m: f64, dx_m: f64) -> Self {
        let n = ((x1_m - x0_m) / dx_m).ceil() as usize + 1;
        Self { x0_m, dx_m, z_m: vec![0.0; n] }
    }

    /// Position of sample i (m).
    pub fn x(&self, i: usize) -> f64 {
        self.x0_m + i as f64 * self.dx_m
    }

    /// Linear interpolation; zero outside the grid.
    #[inline]
    pub fn at(&self, x: f64) -> f64 {
        let u = (x - self.x0_m) / self.dx_m;
        if !(u >= 0.0) {
            return 0.0;
        }
        let i = u as usize;
        if i + 1 >= self.z_m.len() {
            return 0.0;
        }
        let t = u - i as f64;
        self.z_m[i] * (1.0 - t) + self.z_m[i + 1] * t
    }

    /// Add a random profile from `spectrum` over `band_m` (shortest, longest wavelength):
    /// random-phase series z(x) = Σ_k sqrt(2 S(Ω_k) ΔΩ) cos(Ω_k x + φ_k), `terms` equally
    /// spaced frequencies, phases uniform from ChaCha8 seeded with `seed`. Faded in linearly
    /// from 0 at `fade_from_m` to full at `fade_to_m` (zero before).
    pub fn add_random(&mut self, spectrum: Spectrum, band_m: (f64, f64), seed: u64, terms: usize, fade_m: (f64, f64)) {
        let (w0, w1) = (std::f64::consts::TAU / band_m.1, std::f64::consts::TAU / band_m.0);
        let dw = (w1 - w0) / terms as f64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let comps: Vec<(f64, f64, f64)> = (0..terms)
            .map(|k| {
                let w = w0 + (k as f64 + 0.5) * dw;
                let amp = (2.0 * spectrum.psd_m2_per_rad_m(w) * dw).sqrt();
                let phi: f64 = rng.random::<f64>() * std::f64::consts::TAU;
                (w, amp, phi)
            })
            .collect();
        for i in 0..self.z_m.len() {
            let x = self.x(i);
            let fade = ((x - fade_m.0) / (fade_m.1 - fade_m.0).max(1e-9)).clamp(0.0, 1.0);
            if fade == 0.0 {
                continue;
            }
            let z: f64 = comps.iter().map(|&(w, a, p)| a * (w * x + p).cos()).sum();
            self.z_m[i] += fade * z;
        }
    }

    /// Add a dipped welded joint at `x_m`: a symmetric V dip of total angle `angle_rad`
    /// (2α) with `half_length_m` on each side, depth α·half_length.
    pub fn add_dipped_joint(&mut self, x_m: f64, angle_rad: f64, half_length_m: f64) {
        let alpha = 0.5 * angle_rad;
        for i in 0..self.z_m.len() {
            let s = (self.x(i) - x_m).abs();
            if s < half_length_m {
                self.z_m[i] += alpha * (half_length_m - s);
            }
        }
    }

    /// Add a weld irregularity at `x_m`: two superposed cosine dips (a/2)(1 − cos 2πs/λ), a
    /// long wave (λ1, a1) and a short wave (λ2, a2), both centred on the weld.
    pub fn add_weld(&mut self, x_m: f64, waves: [(f64, f64); 2]) {
        for (l, a) in waves {
            for i in 0..self.z_m.len() {
                let s = self.x(i) - (x_m - 0.5 * l);
                if s > 0.0 && s < l {
                    self.z_m[i] += 0.5 * a * (1.0 - (std::f64::consts::TAU * s / l).cos());
                }
            }
        }
    }

    /// Standard deviation of the samples in [x0, x1] (m).
    pub fn std_dev_m(&self, x0: f64, x1: f64) -> f64 {
        let v: Vec<f64> =
            (0..self.z_m.len()).filter(|&i| self.x(i) >= x0 && self.x(i) <= x1).map(|i| self.z_m[i]).collect();
        let n = v.len().max(1) as f64;
        let mean = v.iter().sum::<f64>() / n;
        (v.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / n).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/sources.md §6a (computed): σ(1–120 m) = 2.570 mm (German low), 4.206 mm
    /// (high); §6b: China ballastless 2–120 m 0.715 mm.
    #[test]
    fn spectrum_integrals() {
        assert!((Spectrum::GermanLow.sigma_m((1.0, 120.0)) * 1e3 - 2.570).abs() < 0.002);
        assert!((Spectrum::GermanHigh.sigma_m((1.0, 120.0)) * 1e3 - 4.206).abs() < 0.002);
        assert!((Spectrum::ChinaBallastless.sigma_m((2.0, 120.0)) * 1e3 - 0.715).abs() < 0.002);
    }

    #[test]
    fn dipped_joint_shape() {
        let mut p = RailProfile::zeros(0.0, 10.0, 0.01);
        p.add_dipped_joint(5.0, 0.005, 0.5);
        assert!((p.at(5.0) - 0.00125).abs() < 1e-9);
        assert!(p.at(4.4).abs() < 1e-12);
    }
}
