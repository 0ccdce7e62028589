//! Fast rail modal sums at equally spaced fasteners.
//!
//! With fasteners at x_i = (i + δ) a and a rail of length l = L a, the rail shapes are
//! Y_k(x_i) = A sin(πk(i + δ)/L). Both sums of eq. (2) and (7),
//! z_i = Σ_k Y_k(x_i) q_k and Q_k = Σ_i F_i Y_k(x_i), are then discrete sine transforms with a
//! phase twist e^{iπkδ/L}, computed here with one complex FFT of length 2L each instead of an
//! N × NM matrix product:
//!
//! * forward: z_i = A Im Σ_m c_m e^{2πi mi/2L} with c_m = Σ_{k ≡ m (mod 2L)} q_k e^{iπkδ/L}; the
//!   imaginary part is the transform of the Hermitian h = (c − c')/(2i), c'_m = conj(c_{−m}), so
//!   displacements and velocities share one FFT (h_q + i h_q̇ → z + i ż);
//! * backward: Q_k = A Im(e^{iπkδ/L} S_{k mod 2L}), S_m = Σ_i F_i e^{2πi mi/2L}.
//!
//! The plan is made once per model; the two FFT calls per time step are the only indirect
//! calls in the loop (rustfft composes its algorithms behind `dyn Fft`).

use std::sync::Arc;

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};

/// A planned transform between rail modal coordinates and equally spaced fasteners.
#[derive(Clone)]
pub struct RailDft {
    n2: usize,
    n_fast: usize,
    amp: f64,
    twist: Vec<Complex<f64>>,
    bin: Vec<usize>,
    fft: Arc<dyn Fft<f64>>,
}

impl std::fmt::Debug for RailDft {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RailDft").field("n2", &self.n2).field("n_fast", &self.n_fast).finish()
    }
}

/// Work buffers of a [`RailDft`] (one set per running system).
#[derive(Debug, Clone)]
pub struct RailDftBuffers {
    c1: Vec<Complex<f64>>,
    c2: Vec<Complex<f64>>,
    buf: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl RailDft {
    /// Plan for `n_modes` modes of amplitude `amp` and fasteners at `x`, if they are equally
    /// spaced by `a` with l/a an integer (else `None`: use the dense product).
    pub fn plan(rail_length_m: f64, amp: f64, n_modes: usize, x: &[f64]) -> Option<Self> {
        if x.len() < 2 {
            return None;
        }
        let a = x[1] - x[0];
        let tol = 1e-9 * rail_length_m;
        if x.windows(2).any(|w| ((w[1] - w[0]) - a).abs() > tol) {
            return None;
        }
        let lf = rail_length_m / a;
        let l = lf.round();
        if (lf - l).abs() > 1e-9 * lf || l < 1.0 {
            return None;
        }
        let l = l as usize;
        let delta = x[0] / a;
        let n2 = 2 * l;
        if x.len() > n2 {
            return None;
        }
        let twist = (1..=n_modes)
            .map(|k| {
                let ph = std::f64::consts::PI * k as f64 * delta / l as f64;
                Complex::new(ph.cos(), ph.sin())
            })
            .collect();
        let bin = (1..=n_modes).map(|k| k % n2).collect();
        let fft = FftPlanner::new().plan_fft_inverse(n2);
        Some(Self { n2, n_fast: x.len(), amp, twist, bin, fft })
    }

    /// Fresh work buffers.
    pub fn buffers(&self) -> RailDftBuffers {
        let z = Complex::new(0.0, 0.0);
        RailDftBuffers {
            c1: vec![z; self.n2],
            c2: vec![z; self.n2],
            buf: vec![z; self.n2],
            scratch: vec![z; self.fft.get_inplace_scratch_len()],
        }
    }

    /// z_i = Σ_k Y_k(x_i) q_k and ż_i = Σ_k Y_k(x_i) q̇_k.
    #[inline(always)]
    pub fn forward(&self, b: &mut RailDftBuffers, q: &[f64], qd: &[f64], z: &mut [f64], zd: &mut [f64]) {
        let zero = Complex::new(0.0, 0.0);
        b.c1.fill(zero);
        b.c2.fill(zero);
        for k in 0..self.twist.len() {
            let m = self.bin[k];
            b.c1[m] += self.twist[k] * q[k];
            b.c2[m] += self.twist[k] * qd[k];
        }
        let n = self.n2;
        for m in 0..n {
            let mm = (n - m) % n;
            // h = (c − conj(c_{−m}))/(2i) for both, packed as h1 + i h2.
            let h1 = (b.c1[m] - b.c1[mm].conj()) * Complex::new(0.0, -0.5);
            let h2 = (b.c2[m] - b.c2[mm].conj()) * Complex::new(0.0, -0.5);
            b.buf[m] = h1 + Complex::new(-h2.im, h2.re);
        }
        self.fft.process_with_scratch(&mut b.buf, &mut b.scratch);
        for i in 0..self.n_fast {
            z[i] = self.amp * b.buf[i].re;
            zd[i] = self.amp * b.buf[i].im;
        }
    }

    /// out_k += scale × Σ_i F_i Y_k(x_i).
    #[inline(always)]
    pub fn backward_add(&self, b: &mut RailDftBuffers, f: &[f64], scale: f64, out: &mut [f64]) {
        let zero = Complex::new(0.0, 0.0);
        for (i, bi) in b.buf.iter_mut().enumerate() {
            *bi = if i < self.n_fast { Complex::new(f[i], 0.0) } else { zero };
        }
        self.fft.process_with_scratch(&mut b.buf, &mut b.scratch);
        let s = scale * self.amp;
        for k in 0..self.twist.len() {
            out[k] += s * (self.twist[k] * b.buf[self.bin[k]]).im;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_dense_sums() {
        // 12 bays, 12 fasteners at (i + 0.444) a, 30 modes: compare with the direct sums.
        let a = 0.629;
        let l = 12.0 * a;
        let x: Vec<f64> = (0..12).map(|i| (i as f64 + 0.4444) * a).collect();
        let nm = 30;
        let amp = 0.37;
        let plan = RailDft::plan(l, amp, nm, &x).unwrap();
        let mut b = plan.buffers();
        let q: Vec<f64> = (0..nm).map(|k| ((k * 7 % 11) as f64 - 5.0) * 1e-3).collect();
        let qd: Vec<f64> = (0..nm).map(|k| ((k * 3 % 5) as f64 - 2.0) * 1e-2).collect();
        let y = |k: usize, xi: f64| amp * (std::f64::consts::PI * k as f64 * xi / l).sin();
        let (mut z, mut zd) = (vec![0.0; 12], vec![0.0; 12]);
        plan.forward(&mut b, &q, &qd, &mut z, &mut zd);
        for i in 0..12 {
            let zz: f64 = (0..nm).map(|k| y(k + 1, x[i]) * q[k]).sum();
            let zzd: f64 = (0..nm).map(|k| y(k + 1, x[i]) * qd[k]).sum();
            assert!((z[i] - zz).abs() < 1e-14, "{} {}", z[i], zz);
            assert!((zd[i] - zzd).abs() < 1e-13);
        }
        let f: Vec<f64> = (0..12).map(|i| (i as f64 - 3.0) * 100.0).collect();
        let mut out = vec![1.0; nm];
        plan.backward_add(&mut b, &f, -1.0, &mut out);
        for k in 0..nm {
            let want = 1.0 - (0..12).map(|i| f[i] * y(k + 1, x[i])).sum::<f64>();
            assert!((out[k] - want).abs() < 1e-10, "{k}: {} {}", out[k], want);
        }
    }

    #[test]
    fn unequal_spacing_falls_back() {
        assert!(RailDft::plan(10.0, 1.0, 5, &[0.5, 1.0, 2.0]).is_none());
    }
}
