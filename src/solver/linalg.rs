//! Small dense kernels for the hot path. Four independent accumulators let the compiler
//! vectorise without reassociating a single sum; the order of operations is fixed, so results
//! are bit-identical run to run.

/// Σ a_i b_i.
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut s = [0.0f64; 4];
    let chunks = n / 4;
    for c in 0..chunks {
        let i = 4 * c;
        s[0] += a[i] * b[i];
        s[1] += a[i + 1] * b[i + 1];
        s[2] += a[i + 2] * b[i + 2];
        s[3] += a[i + 3] * b[i + 3];
    }
    let mut t = (s[0] + s[1]) + (s[2] + s[3]);
    for i in 4 * chunks..n {
        t += a[i] * b[i];
    }
    t
}

/// (Σ a_i b_i, Σ a_i c_i) in one pass over `a`.
#[inline]
pub fn dot2(a: &[f64], b: &[f64], c: &[f64]) -> (f64, f64) {
    let n = a.len().min(b.len()).min(c.len());
    let (a, b, c) = (&a[..n], &b[..n], &c[..n]);
    let mut s = [0.0f64; 4];
    let mut t = [0.0f64; 4];
    let chunks = n / 4;
    for k in 0..chunks {
        let i = 4 * k;
        for l in 0..4 {
            s[l] += a[i + l] * b[i + l];
            t[l] += a[i + l] * c[i + l];
        }
    }
    let mut s0 = (s[0] + s[1]) + (s[2] + s[3]);
    let mut t0 = (t[0] + t[1]) + (t[2] + t[3]);
    for i in 4 * chunks..n {
        s0 += a[i] * b[i];
        t0 += a[i] * c[i];
    }
    (s0, t0)
}

/// y += alpha x.
#[inline]
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// y += alpha x and z += beta x in one pass over x.
#[inline]
pub fn axpy2(alpha: f64, beta: f64, x: &[f64], y: &mut [f64], z: &mut [f64]) {
    let n = x.len().min(y.len()).min(z.len());
    let (x, y, z) = (&x[..n], &mut y[..n], &mut z[..n]);
    for i in 0..n {
        y[i] += alpha * x[i];
        z[i] += beta * x[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernels() {
        let a: Vec<f64> = (0..11).map(|i| i as f64).collect();
        let b: Vec<f64> = (0..11).map(|i| 1.0 + i as f64).collect();
        let want: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        assert_eq!(dot(&a, &b), want);
        let (s, t) = dot2(&a, &b, &a);
        assert_eq!(s, want);
        assert_eq!(t, a.iter().map(|x| x * x).sum::<f64>());
        let mut y = b.clone();
        axpy(2.0, &a, &mut y);
        assert_eq!(y[3], 4.0 + 6.0);
    }
}
