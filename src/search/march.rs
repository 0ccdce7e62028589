//! The first exceedance of a pass/fail predicate that need **not** be monotone.
//!
//! The allowable amplitude A* is defined as the *first exceedance*: the largest amplitude such
//! that every amplitude in [min, A*] passes. The dynamic response of the track is not monotone
//! in the settlement amplitude (the wheel unloading PD can rise above its limit between 20 and
//! 40 mm and fall below it again at 60 mm), so a bisection on [min, max] can land on a passing
//! amplitude above a failing window and report an unsafe value. This search never looks above
//! the first failure it has found:
//!
//! 1. It marches upward from `min`. The next step is at most `max_step`, and, once two passing
//!    probes give, for every criterion c, its relative margin m_c and the rate r_c at which that
//!    margin falls with the amplitude, at most `margin_safety · m_c / r_c` for every c: a
//!    comfortable pass allows a long step, a tight one forces a short step. The bound is taken
//!    per criterion, not on the worst margin alone: when the worst criterion changes (the car
//!    body acceleration at 16 mm, the fast-rising wheel unloading at 17.5 mm), the worst margin
//!    can fall slowly while another criterion races to its limit. Steps are never shorter than
//!    `tol`.
//! 2. At the first failing probe it steps again from the last pass, now by `tol`, until a probe
//!    fails: A* is the last pass, and the first failure found lies within `tol` above it. (A
//!    bisection of that interval would be a run or two cheaper, but where passes and failures
//!    alternate inside it, as where a criterion sits on its limit, it can settle on a pass
//!    above an unprobed failure window wider than `tol`.)
//!
//! **What it can miss.** A window of failure that lies wholly between two consecutive passing
//! probes is not seen: below A* consecutive probes are at most one march step apart, and in the
//! last interval at most `tol`. Such a window is narrower than the step taken there, which is at most
//! `max_step` and, close to a limit, at most `margin_safety · m / r`: for the criterion to climb
//! from margin m to failure inside the step h, its margin must fall faster than m / h, i.e. more
//! than 1 / `margin_safety` (default 2) times the rate r observed for that criterion just before.
//! Windows wider than `max_step` are always found.

use serde::{Deserialize, Serialize};

/// How a search ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SearchStatus {
    /// pass on every probe up to `lo`, fail at `hi` = `lo` + tol (or closer when the march
    /// step itself was within tol).
    Converged,
    /// Even the smallest argument fails: no allowable value (lo = hi = min).
    FailsAtMin,
    /// Every probe up to and including the largest argument passes: the allowable value is at
    /// least max (lo = hi = max).
    PassesAtMax,
}

/// Settings of the search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarchSettings {
    /// Bottom of the bracket.
    pub min: f64,
    /// Top of the bracket.
    pub max: f64,
    /// Width of the final bracket, and the shortest step.
    pub tol: f64,
    /// Longest step of the march.
    pub max_step: f64,
    /// Fraction of the margin-predicted distance to failure taken as the step (0 < s ≤ 1).
    pub margin_safety: f64,
}

/// What one probe says.
#[derive(Debug, Clone, PartialEq)]
pub struct Probe<T> {
    /// Every criterion holds.
    pub pass: bool,
    /// Relative margin (limit − value)/limit of every criterion, in the same order at every
    /// probe (NaN where a criterion was not evaluated; empty when nothing is known, e.g. a run
    /// stopped at its first exceedance).
    pub margins: Vec<f64>,
    /// Caller's data.
    pub payload: T,
}

/// Result of a search.
#[derive(Debug, Clone, PartialEq)]
pub struct MarchResult<T> {
    /// How it ended.
    pub status: SearchStatus,
    /// Largest argument such that every probe in [min, lo] passed (min when nothing passes).
    pub lo: f64,
    /// The first failure found (max when everything passes).
    pub hi: f64,
    /// Predicate evaluations (a supplied `known_min` is not counted).
    pub evaluations: u32,
    /// The probe at `lo` (None for FailsAtMin).
    pub at_lo: Option<T>,
    /// The probe at `hi` (None for PassesAtMax).
    pub at_hi: Option<T>,
    /// Every probe in the order made: (argument, pass).
    pub probes: Vec<(f64, bool)>,
    /// Shortest march step taken (before the bisection); `max_step` when none was shortened.
    pub min_step: f64,
}

/// Find the first exceedance in [min, max] (see the module documentation).
///
/// `eval(a)` returns the probe at `a`; `known_min` may supply the probe at `min` when it is
/// already known (shared between searches). Never evaluates an argument above the first
/// failure found, and never evaluates `max` before every smaller march step has passed.
pub fn first_exceedance<T: Clone, E>(
    s: &MarchSettings,
    known_min: Option<Probe<T>>,
    eval: impl FnMut(f64) -> Result<Probe<T>, E>,
) -> Result<MarchResult<T>, E> {
    first_exceedance_after(s, known_min, None, eval)
}

/// [`first_exceedance`] continuing a march: `before` is a pass below `min` (its argument and
/// margins), so that the first step is bounded by the margins' rates as if the march had
/// come through it. Used to continue one sample's search from where a joint search over
/// several samples stopped (every probe up to `min` known to pass).
pub fn first_exceedance_after<T: Clone, E>(
    s: &MarchSettings,
    known_min: Option<Probe<T>>,
    before: Option<(f64, Vec<f64>)>,
    mut eval: impl FnMut(f64) -> Result<Probe<T>, E>,
) -> Result<MarchResult<T>, E> {
    assert!(
        s.max > s.min && s.tol > 0.0 && s.max_step >= s.tol && s.margin_safety > 0.0 && s.margin_safety <= 1.0,
        "first_exceedance needs max > min, max_step >= tol > 0 and 0 < margin_safety <= 1"
    );
    let mut evaluations = 0;
    let mut probes = Vec::new();
    let first = match known_min {
        Some(k) => k,
        None => {
            evaluations += 1;
            eval(s.min)?
        }
    };
    probes.push((s.min, first.pass));
    if !first.pass {
        return Ok(MarchResult {
            status: SearchStatus::FailsAtMin,
            lo: s.min,
            hi: s.min,
            evaluations,
            at_lo: None,
            at_hi: Some(first.payload),
            probes,
            min_step: s.max_step,
        });
    }
    // March.
    let (mut lo, mut at_lo) = (s.min, first.payload);
    let mut margins_lo = first.margins;
    let mut prev: Option<(f64, Vec<f64>)> = before.filter(|b| b.0 < s.min); // (argument, margins) of the pass before `lo`
    let mut min_step = s.max_step;
    let (mut hi, mut at_hi) = loop {
        let mut h = s.max_step;
        if let Some((ap, mp)) = &prev {
            h = h.min(margin_step(s.margin_safety, lo - ap, mp, &margins_lo));
        }
        h = h.max(s.tol);
        min_step = min_step.min(h);
        let a = if lo + h >= s.max { s.max } else { lo + h };
        evaluations += 1;
        let p = eval(a)?;
        probes.push((a, p.pass));
        if !p.pass {
            break (a, p.payload);
        }
        if a >= s.max {
            return Ok(MarchResult {
                status: SearchStatus::PassesAtMax,
                lo: s.max,
                hi: s.max,
                evaluations,
                at_lo: Some(p.payload),
                at_hi: None,
                probes,
                min_step,
            });
        }
        prev = Some((lo, std::mem::replace(&mut margins_lo, p.margins)));
        lo = a;
        at_lo = p.payload;
    };
    // Refine the first failing interval by steps of `tol` from its passing end. A bisection
    // would be cheaper by a run or two but may land on a pass above an unprobed failure
    // window inside the interval (350 km/h, λ 7 m, position 2, where the wheel unloading sits
    // on its limit and passes and fails alternate); stepping keeps every gap below A* at most
    // one march step or `tol`.
    while hi - lo > s.tol {
        let a = lo + s.tol;
        evaluations += 1;
        let p = eval(a)?;
        probes.push((a, p.pass));
        if !p.pass {
            // hi − lo is now tol (up to rounding, which must not restart the loop).
            hi = a;
            at_hi = p.payload;
            break;
        }
        lo = a;
        at_lo = p.payload;
    }
    Ok(MarchResult {
        status: SearchStatus::Converged,
        lo,
        hi,
        evaluations,
        at_lo: Some(at_lo),
        at_hi: Some(at_hi),
        probes,
        min_step,
    })
}

/// The longest step that the margin bound allows after two passes `da` apart whose per-criterion
/// margins were `before` and are now `now`: the smallest `safety · m_c / r_c` over the criteria
/// whose margin falls (r_c > 0); infinite when none falls or the lists do not match.
fn margin_step(safety: f64, da: f64, before: &[f64], now: &[f64]) -> f64 {
    if before.len() != now.len() || da <= 0.0 {
        return f64::INFINITY;
    }
    before
        .iter()
        .zip(now)
        .filter(|(b, m)| b.is_finite() && m.is_finite())
        .map(|(b, m)| {
            let rate = (b - m) / da;
            if rate > 0.0 {
                safety * m.max(0.0) / rate
            } else {
                f64::INFINITY
            }
        })
        .fold(f64::INFINITY, f64::min)
}

/// The worst (smallest) finite relative margin of a probe; infinite when none is known.
pub fn worst_margin(margins: &[f64]) -> f64 {
    margins.iter().copied().filter(|m| m.is_finite()).fold(f64::INFINITY, f64::min)
}

/// The near-limit scan of a finished search `b` (`EnvelopeConfig::scan_step_mm`).
///
/// The march's margin bound predicts the distance to failure from the margins' rates; a
/// criterion that is jagged in the amplitude close to its limit defeats it: at 250 km/h,
/// λ 10 m, position 6 the PD rises from 0.478 at 13.33 mm to 0.59 at 14.50 mm, where both
/// probes pass, but exceeds its limit 0.6 on two windows about 0.04 mm wide between (0.6019 at
/// 14.10 mm, 0.5910 at 14.16 mm, 0.6016 at 14.20 mm). Such windows lie where a criterion is
/// close to its limit. So every interval between two consecutive passing probes at or below
/// A* (`passes`: amplitude, worst margin, payload, in any order) at either end of which the
/// worst margin is below `margin` is sampled every `step`, from the lower end upward. The
/// first failing sample ends the scan: A* becomes the pass below it (within `step`) and the
/// search is `Converged` there.
///
/// Returns the runs made and the failing amplitude, if any. A window narrower than `step`, or
/// one between two probes that are both further than `margin` from every limit, can still be
/// missed.
pub fn near_limit_scan<T: Clone, E>(
    step: f64,
    margin: f64,
    passes: &[(f64, f64, T)],
    b: &mut MarchResult<T>,
    mut eval: impl FnMut(f64) -> Result<Probe<T>, E>,
) -> Result<(u32, Option<f64>), E> {
    if step <= 0.0 || b.status == SearchStatus::FailsAtMin {
        return Ok((0, None));
    }
    let mut pts: Vec<&(f64, f64, T)> = passes.iter().filter(|p| p.0 <= b.lo).collect();
    pts.sort_by(|x, y| x.0.total_cmp(&y.0));
    pts.dedup_by(|x, y| x.0 == y.0);
    let mut runs = 0;
    for w in pts.windows(2) {
        let (p, q) = (w[0], w[1]);
        if !(p.1 < margin || q.1 < margin) {
            continue;
        }
        let (mut last_a, mut last) = (p.0, p.2.clone());
        for k in 1.. {
            let a = p.0 + f64::from(k) * step;
            // Stop short of the upper probe (known to pass), whatever the rounding.
            if a >= q.0 - 1e-9 * step {
                break;
            }
            runs += 1;
            let t = eval(a)?;
            b.probes.push((a, t.pass));
            if !t.pass {
                b.evaluations += runs;
                b.status = SearchStatus::Converged;
                b.lo = last_a;
                b.at_lo = Some(last);
                b.hi = a;
                b.at_hi = Some(t.payload);
                return Ok((runs, Some(a)));
            }
            (last_a, last) = (a, t.payload);
        }
    }
    b.evaluations += runs;
    Ok((runs, None))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn settings(tol: f64, max_step: f64) -> MarchSettings {
        MarchSettings { min: 0.0, max: 60.0, tol, max_step, margin_safety: 0.5 }
    }

    /// A synthetic criterion: value v(a) against limit 1, margin 1 − v.
    fn probe(v: f64) -> Result<Probe<()>, ()> {
        Ok(Probe { pass: v <= 1.0, margins: vec![1.0 - v], payload: () })
    }

    proptest! {
        /// A failure window [w0, w0 + w] between two passing regions (the criterion is 0.5
        /// outside and 1.5 inside; no margin warns of it) is found whenever it is at least as
        /// wide as the step bound, and the result brackets its start within tol.
        #[test]
        fn finds_a_window_wider_than_the_step(
            w0 in 0.5f64..55.0, extra in 0.0f64..3.0, max_step in 0.5f64..5.0, tol in 0.01f64..0.5,
        ) {
            let w = max_step + extra;
            let tol = tol.min(max_step);
            let r = first_exceedance(&settings(tol, max_step), None, |a| {
                probe(if a >= w0 && a <= w0 + w { 1.5 } else { 0.5 })
            })
            .unwrap();
            prop_assert_eq!(r.status, SearchStatus::Converged);
            prop_assert!(r.lo < w0 && w0 <= r.hi, "lo {} w0 {} hi {}", r.lo, w0, r.hi);
            prop_assert!(r.hi - r.lo <= tol * (1.0 + 1e-12));
            // Nothing above the first failure was probed.
            prop_assert!(r.probes.iter().all(|&(a, _)| a <= w0 + max_step + 1e-12));
        }

        /// On a monotone threshold the first exceedance is the threshold.
        #[test]
        fn brackets_a_threshold(th in 0.0f64..60.0, tol in 0.01f64..1.0) {
            let r = first_exceedance(&settings(tol, 2.5), None, |a| probe(0.5 + a / (2.0 * th.max(1e-9)))).unwrap();
            prop_assert_eq!(r.status, SearchStatus::Converged);
            prop_assert!(r.lo <= th && th < r.hi + 1e-12, "lo {} th {} hi {}", r.lo, th, r.hi);
            prop_assert!(r.hi - r.lo <= tol * (1.0 + 1e-12));
        }

        /// The margin bound shortens the steps as the criterion approaches its limit: on a
        /// linear criterion the last passing probe before the threshold lies within
        /// (1 − margin_safety)-fractions of the remaining distance, so the march does not
        /// overshoot by more than the step it allowed.
        #[test]
        fn margin_shortens_the_step(th in 10.0f64..50.0) {
            let r = first_exceedance(&settings(0.05, 5.0), None, |a| probe(a / th)).unwrap();
            prop_assert!(r.min_step < 5.0);
            prop_assert!(r.lo <= th && th < r.hi + 1e-12);
        }
    }

    #[test]
    fn out_of_range_is_reported_not_clamped() {
        let r = first_exceedance(&settings(0.25, 2.5), None, |_| probe(0.1)).unwrap();
        assert_eq!(r.status, SearchStatus::PassesAtMax);
        assert_eq!((r.lo, r.hi), (60.0, 60.0));
        let r = first_exceedance(&settings(0.25, 2.5), None, |_| probe(2.0)).unwrap();
        assert_eq!(r.status, SearchStatus::FailsAtMin);
        assert_eq!(r.evaluations, 1);
    }

    /// The 350 km/h, λ 7 m, position 2 shape: pass at 15, fail from 20 to 40, pass at 60. The
    /// bracket maximum must never be probed before the window, and the window's start is found.
    #[test]
    fn never_probes_the_maximum_first() {
        let pd = |a: f64| {
            if a < 18.0 {
                0.5 + a / 180.0
            } else if a <= 45.0 {
                1.1
            } else {
                0.95
            }
        };
        let r = first_exceedance(&settings(0.25, 2.5), None, |a| probe(pd(a))).unwrap();
        assert_eq!(r.status, SearchStatus::Converged);
        assert!(r.lo < 18.0 && r.hi >= 18.0 && r.hi - r.lo <= 0.25 + 1e-12, "{r:?}");
        assert!(r.probes.iter().all(|&(a, _)| a <= 20.5), "{:?}", r.probes);
    }

    /// The worst margin alone would hide this window: the car body criterion (0.8 of its
    /// limit, steady) is the worst up to 15 mm, then the wheel unloading races from 0.4 to 0.85
    /// of its limit in one 2.5 mm step and on into a failure window [18.33, 19.5] mm, narrower
    /// than the step. On the worst margin the rate is (0.20 − 0.15)/2.5 per mm and the next step
    /// a full 2.5 mm, straight over the window (to 20 mm, which passes); per criterion the
    /// unloading's rate 0.18 per mm bounds the step to 0.42 mm and the window is found.
    #[test]
    fn the_step_is_bounded_per_criterion_not_on_the_worst_margin() {
        let vals = |a: f64| -> [f64; 2] {
            let pd = if a < 15.0 {
                0.4
            } else if a < 18.33 {
                0.4 + 0.18 * (a - 15.0)
            } else if a <= 19.5 {
                1.2
            } else {
                0.7
            };
            [0.8, pd]
        };
        let eval = |a: f64| -> Result<Probe<()>, ()> {
            let v = vals(a);
            Ok(Probe { pass: v.iter().all(|&x| x <= 1.0), margins: v.iter().map(|x| 1.0 - x).collect(), payload: () })
        };
        let r = first_exceedance(&settings(0.1, 2.5), None, eval).unwrap();
        assert_eq!(r.status, SearchStatus::Converged);
        assert!(r.lo < 18.33 && 18.33 <= r.hi && r.hi - r.lo <= 0.1 + 1e-12, "{r:?}");
        // The worst margin alone marches over it: the same criteria reduced to their minimum.
        let worst_only = |a: f64| -> Result<Probe<()>, ()> {
            let v = vals(a);
            let m = v.iter().map(|x| 1.0 - x).fold(f64::INFINITY, f64::min);
            Ok(Probe { pass: m >= 0.0, margins: vec![m], payload: () })
        };
        let r = first_exceedance(&settings(0.1, 2.5), None, worst_only).unwrap();
        assert_eq!(r.status, SearchStatus::PassesAtMax, "the construction no longer shows the hazard");
    }

    /// A failure window wider than `tol` inside the last march step, with a pass above it: the
    /// march passes at 18.75 mm and fails at 20 mm; inside, the criterion fails on
    /// [18.85, 19.2] mm (0.35 mm > tol 0.25), passes on (19.2, 19.65) and fails above. A
    /// bisection of [18.75, 20] probes 19.375 (pass) and reports ≈ 19.5, above the window;
    /// stepping by tol from 18.75 probes 19.0 (fail) and reports 18.75.
    #[test]
    fn the_last_interval_is_stepped_not_bisected() {
        let v = |a: f64| if (18.85..=19.2).contains(&a) || a >= 19.65 { 1.5 } else { 0.5 };
        let r = first_exceedance(&settings(0.25, 1.25), None, |a| probe(v(a))).unwrap();
        assert_eq!(r.status, SearchStatus::Converged);
        assert_eq!((r.lo, r.hi), (18.75, 19.0), "{:?}", r.probes);
        // Every gap between consecutive probes below A* is at most one march step.
        let mut below: Vec<f64> = r.probes.iter().filter(|&&(a, _)| a <= r.lo).map(|&(a, _)| a).collect();
        below.sort_by(f64::total_cmp);
        assert!(below.windows(2).all(|w| w[1] - w[0] <= 1.25 + 1e-12));
    }

    #[test]
    fn known_min_is_not_counted() {
        let k = Probe { pass: true, margins: vec![0.9], payload: () };
        let r = first_exceedance(&settings(1.0, 2.0), Some(k), |a| probe(a / 10.0)).unwrap();
        assert_eq!(r.probes[0], (0.0, true));
        assert_eq!(r.evaluations as usize, r.probes.len() - 1);
    }

    fn result(status: SearchStatus, lo: f64, hi: f64) -> MarchResult<()> {
        MarchResult { status, lo, hi, evaluations: 4, at_lo: Some(()), at_hi: None, probes: vec![], min_step: 0.25 }
    }

    proptest! {
        /// A failure window at least one scan step wide inside an interval whose upper end is
        /// near the limit is always found, whatever its place in the interval and the step;
        /// A* becomes the sample (or probe) just below it, and nothing above the window's
        /// start is reported as allowable.
        #[test]
        fn the_scan_finds_every_window_wider_than_its_step(
            w0 in 13.34f64..14.4, extra in 0.0f64..0.05, step in 0.01f64..0.1,
        ) {
            let w = step + extra;
            let v = |a: f64| if (w0..=w0 + w).contains(&a) { 1.003 } else { 0.8 + 0.15 * (a - 13.33).max(0.0) };
            // Probes of the march: 13.33 mm (margin 0.2) and 14.5 mm (margin 0.0245): the
            // interval between them is near the limit at its upper end.
            let passes = vec![(0.0, 0.5, ()), (13.33, 0.2, ()), (14.5, 1.0 - v(14.5), ()), (15.0, 0.02, ())];
            prop_assume!(w0 + w < 14.5);
            let mut b = result(SearchStatus::Converged, 15.0, 15.25);
            let (runs, fail) = near_limit_scan(step, 0.03, &passes, &mut b, |a| probe(v(a))).unwrap();
            let fail = fail.expect("a window wider than the scan step is found");
            prop_assert!(fail >= w0 && fail <= w0 + w, "fail {} window {}..{}", fail, w0, w0 + w);
            prop_assert!(b.lo < w0 && fail - b.lo <= step * (1.0 + 1e-9), "{:?}", b);
            prop_assert_eq!(b.hi, fail);
            prop_assert_eq!(b.evaluations, 4 + runs);
            // The comfortable interval [0, 13.33] (margins 0.5 and 0.2) is not scanned.
            prop_assert!(b.probes.iter().all(|&(a, _)| a > 13.33));
        }
    }

    /// The 250 km/h, λ 10 m, position 6 shape with the default step: the interval [13.33,
    /// 14.5] mm is scanned because 14.5 mm is within 3 % of the limit; with a threshold of 2 %
    /// (14.5 mm's margin is 2.45 %) it is not, and the window stays hidden: the threshold is
    /// what decides.
    #[test]
    fn the_margin_threshold_decides_which_intervals_are_scanned() {
        let v = |a: f64| if (14.09..=14.15).contains(&a) { 1.003 } else { 0.8 + 0.15 * (a - 13.33).max(0.0) };
        let passes = vec![(0.0, 0.5, ()), (13.33, 0.2, ()), (14.5, 1.0 - v(14.5), ())];
        let mut b = result(SearchStatus::Converged, 14.5, 14.75);
        let (_, fail) = near_limit_scan(0.05, 0.03, &passes, &mut b, |a| probe(v(a))).unwrap();
        assert!(fail.is_some_and(|f| (14.09..=14.15).contains(&f)), "{b:?}");
        let mut c = result(SearchStatus::Converged, 14.5, 14.75);
        assert_eq!(near_limit_scan(0.05, 0.02, &passes, &mut c, |a| probe(v(a))).unwrap(), (0, None));
        assert_eq!((c.lo, c.hi, c.evaluations), (14.5, 14.75, 4));
        // Off: nothing is run.
        assert_eq!(near_limit_scan(0.0, 0.03, &passes, &mut c, |a| probe(v(a))).unwrap(), (0, None));
    }

    /// A point that passes up to the bracket maximum with a window below it: the scan turns it
    /// into a converged point below the window; one that fails at the minimum is left alone.
    #[test]
    fn the_scan_of_a_point_passing_to_the_maximum() {
        let v = |a: f64| if (40.0..=40.2).contains(&a) { 1.01 } else { 0.985 };
        let passes = vec![(0.0, 0.015, ()), (38.75, 0.015, ()), (60.0, 0.015, ())];
        let mut b = result(SearchStatus::PassesAtMax, 60.0, 60.0);
        let (_, fail) = near_limit_scan(0.05, 0.03, &passes, &mut b, |a| probe(v(a))).unwrap();
        let f = fail.unwrap();
        assert!((40.0..=40.2).contains(&f) && b.status == SearchStatus::Converged && b.lo < 40.0, "{b:?}");
        assert!(b.at_hi.is_some());
        let mut c = result(SearchStatus::FailsAtMin, 0.0, 0.0);
        assert_eq!(near_limit_scan(0.05, 0.03, &passes, &mut c, |a| probe(v(a))).unwrap(), (0, None));
    }
}
