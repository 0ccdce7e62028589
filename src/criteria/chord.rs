//! Chord rules: geometric criteria on the settlement profile itself (mid-chord offsets).

use serde::{Deserialize, Serialize};

use super::metric::Unit;
use crate::model::Settlement;

/// A geometric criterion on the settlement profile itself: the largest mid-chord offset
/// z(m) − (z(m − c/2) + z(m + c/2))/2 over every chord of length c (sag positive).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChordCriterion {
    /// Short identifier.
    pub id: String,
    /// What it is about.
    #[serde(default)]
    pub description: String,
    /// Chord length c (m).
    pub chord_m: f64,
    /// Largest allowed mid-chord offset, in `unit`.
    pub limit: f64,
    /// Unit of `limit` (a length).
    pub unit: Unit,
    /// confirmed / unconfirmed.
    #[serde(default)]
    pub status: String,
    /// Where the limit comes from.
    #[serde(default)]
    pub source: String,
}

/// Largest mid-chord offset (m) of a settlement over chords of length `chord_m`, and the
/// chord midpoint where it occurs. For a sampled (piecewise-linear) profile the offset is
/// piecewise linear in the midpoint, so it is evaluated exactly at every breakpoint; a
/// cosine trough is sampled at λ/4000.
pub fn chord_offset_max(s: &Settlement, chord_m: f64) -> (f64, f64) {
    let h = 0.5 * chord_m;
    let g = |m: f64| s.depth_m(m) - 0.5 * (s.depth_m(m - h) + s.depth_m(m + h));
    let mut best = (f64::NEG_INFINITY, 0.0);
    let mut consider = |m: f64| {
        let v = g(m);
        if v > best.0 {
            best = (v, m);
        }
    };
    match s {
        Settlement::Sampled { x_m, .. } => {
            for &x in x_m {
                consider(x);
                consider(x - h);
                consider(x + h);
            }
        }
        Settlement::Cosine(c) => {
            let n = 4000;
            let (lo, hi) = (c.start_m - h, c.start_m + c.wavelength_m + h);
            let steps = (((hi - lo) / (c.wavelength_m / n as f64)).ceil() as usize).max(1);
            for i in 0..=steps {
                consider(lo + (hi - lo) * i as f64 / steps as f64);
            }
        }
        Settlement::None | Settlement::Uniform { .. } => consider(0.0),
    }
    (best.0.max(0.0), best.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Closed form for a cosine trough of depth A and length λ over a chord c:
    /// (A/2)(1 − cos(πc/λ)) for c < λ (midpoint at the trough centre, both ends inside),
    /// A for c ≥ λ.
    #[test]
    fn chord_offset_of_a_cosine_trough() {
        use crate::model::CosineTrough;
        for (a, l, c) in [(0.02, 20.0, 20.0), (0.02, 30.0, 20.0), (0.015, 8.0, 20.0), (0.01, 40.0, 10.0)] {
            let s = Settlement::Cosine(CosineTrough { start_m: 50.0, wavelength_m: l, amplitude_m: a });
            let want = if c >= l { a } else { 0.5 * a * (1.0 - (std::f64::consts::PI * c / l).cos()) };
            let (got, at) = chord_offset_max(&s, c);
            assert!((got - want).abs() < 1e-6 * want, "A {a} λ {l} c {c}: {got} vs {want}");
            if c < l {
                assert!((at - 60.0 - (l - 20.0) / 2.0).abs() < 1e-2 * l, "{at}");
            }
            // The same trough as a 0.1 m sampled profile.
            let x: Vec<f64> = (0..=((l / 0.1).round() as usize)).map(|i| 50.0 + i as f64 * 0.1).collect();
            let z: Vec<f64> = x.iter().map(|&xi| s.depth_m(xi)).collect();
            let (gs, _) = chord_offset_max(&Settlement::Sampled { x_m: x, z_m: z }, c);
            assert!((gs - want).abs() < 2e-4 * want, "sampled: {gs} vs {want}");
        }
    }
}
