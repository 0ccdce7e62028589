//! Bisection on a pass/fail predicate that is assumed monotone: pass for small arguments,
//! fail for large ones. The invariant pass(lo) ∧ ¬pass(hi) holds throughout.

use serde::{Deserialize, Serialize};

/// How a search ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BisectStatus {
    /// pass(lo), ¬pass(hi), hi − lo ≤ tol.
    Converged,
    /// Even the smallest argument fails: no allowable value (lo = hi = min).
    FailsAtMin,
    /// Even the largest argument passes: the allowable value is at least max (lo = hi = max).
    PassesAtMax,
}

/// Result of a search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bisection<T> {
    /// How it ended.
    pub status: BisectStatus,
    /// Largest argument known to pass (the minimum when nothing passes).
    pub lo: f64,
    /// Smallest argument known to fail (the maximum when everything passes).
    pub hi: f64,
    /// Predicate evaluations.
    pub evaluations: u32,
    /// What the predicate returned at `lo` (None if `lo` was never evaluated: FailsAtMin).
    pub at_lo: Option<T>,
    /// What it returned at `hi` (None if never evaluated: PassesAtMax).
    pub at_hi: Option<T>,
}

/// Find the largest passing argument in [min, max] to within `tol`.
///
/// `eval(a)` returns (pass, payload). `known_min` may supply the result at `min` when it is
/// already known (e.g. shared between searches). The order is: min, max, then midpoints.
pub fn bisect<T: Clone, E>(
    min: f64,
    max: f64,
    tol: f64,
    known_min: Option<(bool, T)>,
    mut eval: impl FnMut(f64) -> Result<(bool, T), E>,
) -> Result<Bisection<T>, E> {
    assert!(max > min && tol > 0.0, "bisect needs max > min and tol > 0");
    let mut evaluations = 0;
    let (pass_min, p_min) = match known_min {
        Some(k) => k,
        None => {
            evaluations += 1;
            eval(min)?
        }
    };
    if !pass_min {
        return Ok(Bisection {
            status: BisectStatus::FailsAtMin,
            lo: min,
            hi: min,
            evaluations,
            at_lo: None,
            at_hi: Some(p_min),
        });
    }
    evaluations += 1;
    let (pass_max, p_max) = eval(max)?;
    if pass_max {
        return Ok(Bisection {
            status: BisectStatus::PassesAtMax,
            lo: max,
            hi: max,
            evaluations,
            at_lo: Some(p_max),
            at_hi: None,
        });
    }
    let (mut lo, mut hi) = (min, max);
    let (mut at_lo, mut at_hi) = (p_min, p_max);
    while hi - lo > tol {
        let mid = 0.5 * (lo + hi);
        evaluations += 1;
        let (pass, p) = eval(mid)?;
        if pass {
            lo = mid;
            at_lo = p;
        } else {
            hi = mid;
            at_hi = p;
        }
    }
    Ok(Bisection { status: BisectStatus::Converged, lo, hi, evaluations, at_lo: Some(at_lo), at_hi: Some(at_hi) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn run(th: f64, tol: f64) -> Bisection<()> {
        bisect::<(), ()>(0.0, 100.0, tol, None, |a| Ok((a <= th, ()))).unwrap()
    }

    proptest! {
        /// On a threshold predicate a ≤ th the result brackets th within tol.
        #[test]
        fn brackets_synthetic_threshold(th in 0.0f64..100.0, tol in 0.01f64..5.0) {
            let b = run(th, tol);
            prop_assert_eq!(b.status, BisectStatus::Converged);
            prop_assert!(b.lo <= th && th < b.hi, "lo {} th {} hi {}", b.lo, th, b.hi);
            prop_assert!(b.hi - b.lo <= tol);
            let steps = (100.0 / tol).log2().ceil() as u32;
            prop_assert_eq!(b.evaluations, 2 + steps);
        }

        /// Thresholds outside the bracket are reported, not clamped silently.
        #[test]
        fn out_of_range_thresholds(th in 100.0f64..1e6) {
            prop_assert_eq!(run(th, 0.5).status, BisectStatus::PassesAtMax);
            prop_assert_eq!(run(-th, 0.5).status, BisectStatus::FailsAtMin);
        }
    }

    #[test]
    fn known_min_saves_an_evaluation() {
        let b = bisect::<(), ()>(0.0, 64.0, 1.0, Some((true, ())), |a| Ok((a <= 10.0, ()))).unwrap();
        assert_eq!(b.evaluations, 1 + 6);
        assert_eq!((b.lo, b.hi), (10.0, 11.0));
    }
}
