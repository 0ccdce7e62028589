//! The work an envelope may take, bounded before it starts.
//!
//! Each search flag is bounded on its own (`MAX_GRID_POINTS`, `MAX_MARCH_STEPS`,
//! `MAX_SCAN_SAMPLES`, `MAX_MONOTONE_SAMPLES`, the solver's `MAX_STEPS` per run), but together
//! they allowed months of work from one command line: 9 984 points at `--tol 0.006
//! --max-step 0.006 --scan-step 0.003 --check-monotone 1000`, or `--speeds 1` with runs of
//! over 6 million steps. [`work_bound`] is a bound, not an estimate: the most time steps the search
//! of [`super::search_point`] can make over the given points, from the flags and each point's
//! run length alone. An envelope whose bound exceeds [`MAX_WORK_STEPS`] is refused unless the
//! caller asks for it (`--allow-long`).

use crate::error::SimError;
use crate::solver::Model;

use super::{scenario, trough_at_position, EnvelopeConfig};

/// Most time steps an envelope may take in the worst case without being asked for
/// (`--allow-long`): 1e11 steps, about a month of processor time at 26 µs per step. The
/// default envelope's bound is 7.36e9 steps (1 684 runs per point × 256 points × 17 070 steps
/// per run on average; 31 434 at 200 km/h over λ 30 m); it makes 9 634 runs, 2.2 % of its
/// 431 104.
pub const MAX_WORK_STEPS: f64 = 1e11;

/// The most work a set of grid points can take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkBound {
    /// Grid points counted.
    pub points: usize,
    /// Most solver runs per point.
    pub runs_per_point: f64,
    /// Most time steps of one run (the longest run of the grid).
    pub steps_per_run: f64,
    /// Most solver runs in all.
    pub runs: f64,
    /// Most time steps in all.
    pub steps: f64,
}

/// Most solver runs the search of one point can make ([`super::search_point`]):
/// * the march from the bracket minimum, no step shorter than `tol` (and the stepping of the
///   last interval by `tol` within it): ⌈bracket / tol⌉ + 1 runs;
/// * once more below a `--check-monotone` sample that fails below A*;
/// * the near-limit scan, every `scan_step` at most once: ⌈bracket / scan_step⌉ + 1;
/// * the `--check-monotone` samples, and a run at the bracket minimum made again to its end;
///
/// on each of K rail irregularity samples, and with K ≥ 2 once more per sample for its own
/// search.
pub fn runs_per_point(cfg: &EnvelopeConfig) -> f64 {
    let bracket = cfg.amp_max_mm - cfg.amp_min_mm;
    let march = (bracket / cfg.tol_mm).ceil() + 1.0;
    let scan = if cfg.scan_step_mm > 0.0 { (bracket / cfg.scan_step_mm).ceil() + 1.0 } else { 0.0 };
    let per_search = 2.0 * march + scan + cfg.check_monotone as f64 + 1.0;
    let k = cfg.rail_profiles.len().max(1) as f64;
    let samples = if k >= 2.0 { 2.0 * k } else { 1.0 };
    samples * per_search
}

/// The most work the search of the grid points `indices` (into `cfg.points()`) can take on
/// `model` (already extended to fit the grid), with its automatic time step.
pub fn work_bound(model: &Model, cfg: &EnvelopeConfig, indices: &[usize]) -> Result<WorkBound, SimError> {
    let dt = model.default_dt(true);
    let points = cfg.points();
    let per_point = runs_per_point(cfg);
    let (mut steps, mut longest) = (0.0f64, 0.0f64);
    for &i in indices {
        let (speed, wavelength, position) = points[i];
        let settlement = trough_at_position(model, wavelength, position, cfg.amp_max_mm)?;
        let sc = scenario(speed, settlement);
        let (x0, x1) = crate::solver::run::car_path(model, &sc)?;
        let run = ((x1 - x0) / sc.speed_m_s / dt).ceil();
        longest = longest.max(run);
        steps += per_point * run;
    }
    Ok(WorkBound {
        points: indices.len(),
        runs_per_point: per_point,
        steps_per_run: longest,
        runs: per_point * indices.len() as f64,
        steps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default envelope's bound, by hand: bracket 60 mm, tol 0.25 mm → 241 march runs,
    /// twice; scan step 0.05 mm → 1 201; one confirmation run: 1 684 runs per point.
    /// Its 256 points at 10 000–31 434 steps per run (the reference run: 14 950) give
    /// 7.36e9 steps (printed), 13 times below the limit; the extreme flags of a bad-input
    /// campaign exceed it.
    #[test]
    fn the_default_envelope_lies_well_within_the_budget_and_the_extremes_do_not() {
        let cfg = EnvelopeConfig::default();
        assert_eq!(runs_per_point(&cfg), 2.0 * 241.0 + 1201.0 + 1.0);
        let model = Model::default_model();
        let (model, _) = super::super::model_for_grid(&model, &cfg).unwrap();
        let all: Vec<usize> = (0..cfg.points().len()).collect();
        let b = work_bound(&model, &cfg, &all).unwrap();
        println!("default envelope: {b:?}");
        assert_eq!(b.points, 256);
        assert!(b.steps > 3e9 && b.steps < MAX_WORK_STEPS / 10.0, "{b:?}");
        let extreme = EnvelopeConfig {
            tol_mm: 0.006,
            max_step_mm: 0.006,
            scan_step_mm: 0.003,
            check_monotone: 1000,
            ..EnvelopeConfig::default()
        };
        assert!(work_bound(&model, &extreme, &all).unwrap().steps > MAX_WORK_STEPS);
    }
}
