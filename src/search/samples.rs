//! The envelope as a distribution over rail irregularity samples.
//!
//! With K ≥ 2 samples (`--seeds K`) every grid point is searched K + 1 times:
//!
//! * **worst**: the joint search of the envelope, where an amplitude passes only if it passes
//!   on every sample: the first exceedance of the worst rail (today's design value);
//! * **per sample**: the first exceedance A*_k of each sample k on its own. Every joint probe
//!   up to the joint A* passed on every sample, so sample k's march ([`super::march`])
//!   continues from there (and A*_k ≥ the worst by construction); a sample that failed at the
//!   joint search's first failure has A*_k = the joint A*. Runs are shared: a sample simulated
//!   at an amplitude by one search is not simulated again by another (the runs are
//!   deterministic, so a cached run is the run).
//!
//! From the K values A*_k the point reports their **median** and the **quantile** q (default
//! 0.05: the amplitude that a fraction 1 − q of rail realisations tolerate), both by linear
//! interpolation between order statistics at rank h = (K − 1) q (Hyndman & Fan's definition 7,
//! as in [`crate::signal::percentile`]). A sample whose search passed up to the bracket
//! maximum only bounds its A* from below: a statistic that draws on it (with a non-zero
//! weight) is itself a lower bound (`passes_at_max`), never a number presented as exact.
//! A sample that fails at the bracket minimum tolerates none of the bracket's amplitudes (its
//! A* is below the minimum, not at it): a statistic that draws on it with a non-zero weight
//! fails at the minimum too (`fails_at_min`, its value the minimum), also when the other order
//! statistic passed up to the maximum. (Until 2026-12-22 such a sample counted as A* = the
//! minimum: the median of one sample failing on flat track and one with A* = 5.25 mm was
//! reported as 2.625 mm, `converged`.)
//! The governing criterion of a statistic is that of the lower of the two order statistics it
//! interpolates between.
//!
//! `--design worst|median|quantile` picks the statistic of the design table
//! ([`design_view`]); the default is the worst, so the design table of `--seeds K` without
//! `--design` is the joint search's, unchanged.

use serde::{Deserialize, Serialize};

use super::march::SearchStatus;
use super::{EnvelopeConfig, PointResult};

/// The statistic of the per-sample A* that the design table reports.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DesignStatistic {
    /// The joint search: every amplitude up to A* passes on every sample (the default).
    #[default]
    Worst,
    /// The median of the per-sample A*.
    Median,
    /// The `--quantile q` of the per-sample A*.
    Quantile,
}

impl DesignStatistic {
    /// Name in the outputs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Worst => "worst",
            Self::Median => "median",
            Self::Quantile => "quantile",
        }
    }
}

/// The search of one sample at one grid point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleSearch {
    /// Index of the sample (0 for seed `--seed`, 1 for the next seed, …).
    pub sample: usize,
    /// How the search ended.
    pub status: SearchStatus,
    /// A* of this sample (mm): the first exceedance; the bracket maximum for
    /// `passes_at_max`, the minimum for `fails_at_min`.
    pub allowable_amplitude_mm: f64,
    /// The first failure found (mm).
    pub bracket_hi_mm: f64,
    /// Criterion that fails just above A* ("none" if every amplitude passes).
    pub governing: String,
    /// Amplitudes probed by this search.
    pub probes: u32,
}

/// One statistic of the per-sample A*.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleStatistic {
    /// The value (mm): a lower bound when `status` is `passes_at_max`.
    pub allowable_amplitude_mm: f64,
    /// `converged`; `passes_at_max` when it draws on a sample that passed up to the bracket
    /// maximum (the value is a lower bound); `fails_at_min` when a sample it draws on (with a
    /// non-zero weight) fails at the bracket minimum (the value is then the minimum).
    pub status: SearchStatus,
    /// Governing criterion (of the lower order statistic drawn on).
    pub governing: String,
}

/// The distribution of A* over the rail irregularity samples at one grid point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointSamples {
    /// Samples K.
    pub count: usize,
    /// The quantile q reported (0–1).
    pub quantile: f64,
    /// The search of every sample, in sample order.
    pub per_sample: Vec<SampleSearch>,
    /// Single-sample simulations made by the per-sample searches beyond those the joint
    /// search had already made (shared runs are counted once, in `runs` of the point).
    pub sample_runs: u32,
    /// The median of the per-sample A*.
    pub median: SampleStatistic,
    /// The q-quantile of the per-sample A*.
    pub quantile_value: SampleStatistic,
}

impl PointSamples {
    /// The statistic `d`; `None` for the worst, which is the point's own A*, status and
    /// governing criterion (the joint search).
    pub fn get(&self, d: DesignStatistic) -> Option<&SampleStatistic> {
        match d {
            DesignStatistic::Worst => None,
            DesignStatistic::Median => Some(&self.median),
            DesignStatistic::Quantile => Some(&self.quantile_value),
        }
    }

    /// The statistics of the per-sample searches `per_sample` (at least one).
    pub fn new(per_sample: Vec<SampleSearch>, q: f64, sample_runs: u32) -> Self {
        Self {
            count: per_sample.len(),
            quantile: q,
            median: order_statistic(&per_sample, 0.5),
            quantile_value: order_statistic(&per_sample, q),
            per_sample,
            sample_runs,
        }
    }
}

/// The q-quantile (0 ≤ q ≤ 1) of the samples' A* by Hyndman & Fan 7: linear interpolation
/// between the order statistics i and i + 1 at rank h = (K − 1) q, i = ⌊h⌋ (ties ordered by
/// sample index). See the module documentation for bounds and the governing criterion.
pub fn order_statistic(samples: &[SampleSearch], q: f64) -> SampleStatistic {
    assert!(!samples.is_empty(), "order_statistic of no samples");
    let mut v: Vec<&SampleSearch> = samples.iter().collect();
    // A sample failing at the bracket minimum ranks below one whose A* is that minimum (it
    // tolerates less), whatever the sample numbers.
    let not_failing = |s: &SampleSearch| s.status != SearchStatus::FailsAtMin;
    v.sort_by(|a, b| {
        a.allowable_amplitude_mm
            .total_cmp(&b.allowable_amplitude_mm)
            .then(not_failing(a).cmp(&not_failing(b)))
            .then(a.sample.cmp(&b.sample))
    });
    let h = (v.len() - 1) as f64 * q.clamp(0.0, 1.0);
    let i = (h.floor() as usize).min(v.len() - 1);
    let frac = h - i as f64;
    let lo = v[i];
    let (value, drawn): (f64, Vec<&SampleSearch>) = if frac > 0.0 && i + 1 < v.len() {
        let hi = v[i + 1];
        (lo.allowable_amplitude_mm + frac * (hi.allowable_amplitude_mm - lo.allowable_amplitude_mm), vec![lo, hi])
    } else {
        (lo.allowable_amplitude_mm, vec![lo])
    };
    // A sample failing at the bracket minimum tolerates no amplitude of the bracket: drawn on
    // with any weight, it makes the statistic fail there too (its value is the minimum, the
    // sorted first). This comes before the bound from above: a statistic between a sample that
    // tolerates nothing and one that passes everything is not a number either, and the safe
    // reading is the failure.
    let (value, status) = if drawn.iter().any(|s| s.status == SearchStatus::FailsAtMin) {
        (lo.allowable_amplitude_mm, SearchStatus::FailsAtMin)
    } else if drawn.iter().any(|s| s.status == SearchStatus::PassesAtMax) {
        (value, SearchStatus::PassesAtMax)
    } else {
        (value, SearchStatus::Converged)
    };
    SampleStatistic { allowable_amplitude_mm: value, status, governing: lo.governing.clone() }
}

/// The points as the design table sees them under `cfg.design` ([`statistic_view`]).
pub fn design_view(cfg: &EnvelopeConfig, points: &[PointResult]) -> Vec<PointResult> {
    statistic_view(cfg.design, points)
}

/// The points seen through the statistic `d`: for `worst` (or points without samples) the
/// points themselves; otherwise each point with its A*, bracket, status and governing
/// criterion replaced by the statistic's (its metrics at A* stay those of the joint search
/// and are not to be read as the statistic's).
pub fn statistic_view(d: DesignStatistic, points: &[PointResult]) -> Vec<PointResult> {
    points
        .iter()
        .map(|p| {
            let mut q = p.clone();
            if let Some(st) = p.samples.as_ref().and_then(|s| s.get(d)) {
                q.allowable_amplitude_mm = st.allowable_amplitude_mm;
                q.bracket_lo_mm = st.allowable_amplitude_mm;
                q.bracket_hi_mm = st.allowable_amplitude_mm;
                q.status = st.status;
                q.governing = st.governing.clone();
            }
            q
        })
        .collect()
}

/// The points seen through each statistic, in the order worst, quantile, median.
pub fn statistic_views(points: &[PointResult]) -> [Vec<PointResult>; 3] {
    [DesignStatistic::Worst, DesignStatistic::Quantile, DesignStatistic::Median].map(|d| statistic_view(d, points))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(sample: usize, a: f64, status: SearchStatus, g: &str) -> SampleSearch {
        SampleSearch {
            sample,
            status,
            allowable_amplitude_mm: a,
            bracket_hi_mm: a + 0.25,
            governing: g.into(),
            probes: 10,
        }
    }

    /// Hyndman & Fan 7 by hand: values 9, 3, 6, 12 (sorted 3, 6, 9, 12). Median: rank
    /// h = 3 · 0.5 = 1.5, 6 + 0.5 · 3 = 7.5 (the mean of the two middle ones). q = 0.05:
    /// h = 0.15, 3 + 0.15 · 3 = 3.45. q = 0: the minimum; q = 1: the maximum. These agree with
    /// R's `quantile(c(9,3,6,12), c(0.05, 0.5), type = 7)` = 3.45, 7.5.
    #[test]
    fn hyndman_fan_7_by_hand() {
        let c = SearchStatus::Converged;
        let v = vec![s(0, 9.0, c, "pd"), s(1, 3.0, c, "acc"), s(2, 6.0, c, "pd"), s(3, 12.0, c, "q")];
        let med = order_statistic(&v, 0.5);
        assert!((med.allowable_amplitude_mm - 7.5).abs() < 1e-12);
        assert_eq!(med.governing, "pd"); // the lower order statistic (6 mm, sample 2)
        assert!((order_statistic(&v, 0.05).allowable_amplitude_mm - 3.45).abs() < 1e-12);
        assert_eq!(order_statistic(&v, 0.05).governing, "acc");
        assert_eq!(order_statistic(&v, 0.0).allowable_amplitude_mm, 3.0);
        assert_eq!(order_statistic(&v, 1.0).allowable_amplitude_mm, 12.0);
        // An odd K: the median is the middle order statistic itself.
        let v3 = vec![s(0, 9.0, c, "a"), s(1, 3.0, c, "b"), s(2, 6.0, c, "c")];
        assert_eq!(order_statistic(&v3, 0.5).allowable_amplitude_mm, 6.0);
        assert_eq!(order_statistic(&v3, 0.5).governing, "c");
        // K = 2: the median is the mean of the two, not the worst (the `vals[len/2]` defect).
        let v2 = vec![s(0, 4.0, c, "a"), s(1, 8.0, c, "b")];
        assert_eq!(order_statistic(&v2, 0.5).allowable_amplitude_mm, 6.0);
    }

    /// A statistic that draws on a sample passing up to the bracket maximum is a lower bound.
    #[test]
    fn censored_samples_make_a_bound() {
        let (c, m, f) = (SearchStatus::Converged, SearchStatus::PassesAtMax, SearchStatus::FailsAtMin);
        let v = vec![s(0, 20.0, c, "pd"), s(1, 60.0, m, "none"), s(2, 60.0, m, "none")];
        // Median: the middle order statistic, 60 (passes at max): a bound.
        assert_eq!(order_statistic(&v, 0.5).status, m);
        // q = 0.05: h = 0.1, between 20 (converged) and 60 (bound) with weight 0.1: a bound.
        assert_eq!(order_statistic(&v, 0.05).status, m);
        // q = 0: only the converged sample: exact.
        assert_eq!(order_statistic(&v, 0.0).status, c);
        let v = vec![s(0, 0.0, f, "pd"), s(1, 0.0, f, "pd"), s(2, 5.0, c, "acc")];
        assert_eq!(order_statistic(&v, 0.0).status, f);
        // q = 1: only the converged sample.
        assert_eq!(order_statistic(&v, 1.0).status, c);
        assert_eq!(order_statistic(&v, 1.0).allowable_amplitude_mm, 5.0);
        // q = 0.75: h = 1.5, halfway between a sample failing on flat track and one with A* =
        // 5 mm: not 2.5 mm converged, but a failure at the minimum.
        let st = order_statistic(&v, 0.75);
        assert_eq!((st.status, st.allowable_amplitude_mm, st.governing.as_str()), (f, 0.0, "pd"));
        // Between a failure at the minimum and a pass up to the maximum: the failure.
        let v = vec![s(0, 0.0, f, "pd"), s(1, 60.0, m, "none")];
        assert_eq!(order_statistic(&v, 0.5).status, f);
        // A failing sample ranks below a converged one at the same amplitude (the bracket
        // minimum), whatever their numbers: q = 0 is the failure, q = 1 the converged sample.
        for v in [vec![s(0, 0.0, c, "acc"), s(1, 0.0, f, "pd")], vec![s(0, 0.0, f, "pd"), s(1, 0.0, c, "acc")]] {
            assert_eq!((order_statistic(&v, 0.0).status, order_statistic(&v, 0.0).governing.as_str()), (f, "pd"));
            assert_eq!(order_statistic(&v, 1.0).status, c);
        }
        // A failing sample with zero weight does not count.
        let v = vec![s(0, 0.0, f, "pd"), s(1, 4.0, c, "acc"), s(2, 8.0, c, "acc")];
        assert_eq!(order_statistic(&v, 0.5).status, c);
        assert_eq!(order_statistic(&v, 0.5).allowable_amplitude_mm, 4.0);
    }

    /// Ties are ordered by sample index, so the governing criterion does not depend on the
    /// order in which the samples are listed.
    #[test]
    fn ties_are_deterministic() {
        let c = SearchStatus::Converged;
        let a = vec![s(1, 5.0, c, "b"), s(0, 5.0, c, "a")];
        let b = vec![s(0, 5.0, c, "a"), s(1, 5.0, c, "b")];
        assert_eq!(order_statistic(&a, 0.0), order_statistic(&b, 0.0));
        assert_eq!(order_statistic(&a, 0.0).governing, "a");
    }
}
