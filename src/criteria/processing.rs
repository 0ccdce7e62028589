//! How a criterion's quantity is processed before it is judged, as a standard prescribes it:
//! a filter (low-, high- or band-pass Butterworth, causal or zero-phase), a sliding mean over a
//! distance, and the statistic taken over the passage (max or a percentile; min is refused).
//! Given in a pack as `[criteria.processing]`; evaluated on the vehicle's recorded history
//! ([`VehicleHistory`]).
//!
//! **The pipeline**, per signal (each car-body point, each wheel): the recorded history at the
//! solver's step (every step from the start of the run, so that filters start from the static
//! equilibrium) → filter → sliding mean → the metric's per-step value (|a| for an acceleration,
//! Q for the wheel force, (P0 − Q)/P0 for the wheel load reduction) → the statistic over the
//! counted steps (after the settle time) → the largest over the signals (car-body points or
//! wheels).

use serde::{Deserialize, Serialize};

use super::history::VehicleHistory;
use super::metric::Metric;
use crate::error::ParamError;
use crate::signal::{percentile, sliding_mean, Band, Butterworth};

/// Filter kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FilterKind {
    /// No filter.
    #[default]
    None,
    /// Passes frequencies below `cutoff_hz`.
    LowPass,
    /// Passes frequencies above `cutoff_hz`.
    HighPass,
    /// Passes frequencies between `band_hz[0]` and `band_hz[1]`.
    BandPass,
}

/// Filter family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FilterFamily {
    /// Maximally flat pass band (the only family implemented).
    #[default]
    Butterworth,
}

/// Phase of the filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Forward only: the filter's phase lag is kept (as an analogue filter in a test rig).
    Causal,
    /// Forward and backward: no phase lag, gain squared (as post-processing of a record).
    ZeroPhase,
}

/// The statistic taken over the passage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Statistic {
    /// The largest value.
    #[default]
    Max,
    /// The smallest value (refused by [`Processing::validate`]: every limit is an upper bound).
    Min,
    /// The `percentile`-th percentile (linear interpolation between order statistics).
    Percentile,
}

/// Most filter order accepted.
pub const MAX_ORDER: u32 = 10;

/// Lowest filter cut-off accepted (Hz): a period of 10 s, longer than any passage a run records.
pub const MIN_FILTER_HZ: f64 = 0.1;

/// Longest sliding mean accepted (m): longer than a car (25 m) and the longest trough of the
/// envelope's grid (30 m) together.
pub const MAX_SLIDING_MEAN_M: f64 = 60.0;

/// The processing of one criterion (`[criteria.processing]` in a pack).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Processing {
    /// Filter kind. Default `none`.
    #[serde(default)]
    pub filter: FilterKind,
    /// Cut-off (Hz) of a low- or high-pass filter (−3 dB for a causal filter, −6 dB for a
    /// zero-phase one). No default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cutoff_hz: Option<f64>,
    /// Lower and upper cut-offs (Hz) of a band-pass filter. No default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub band_hz: Option<[f64; 2]>,
    /// Filter order 1..10 (a band-pass has this order in each of its high- and low-pass
    /// halves). No default: required with a filter.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub order: Option<u32>,
    /// Filter family. Default `butterworth`.
    #[serde(default)]
    pub family: FilterFamily,
    /// Causal or zero-phase. No default: required with a filter.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase: Option<Phase>,
    /// Centred sliding mean over this distance (m), after the filter. Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sliding_mean_m: Option<f64>,
    /// The statistic over the passage. Default `max`.
    #[serde(default)]
    pub statistic: Statistic,
    /// The percentile (0–100) for `statistic = "percentile"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub percentile: Option<f64>,
    /// Where the processing comes from.
    #[serde(default)]
    pub source: String,
}

impl Processing {
    /// Whether it changes anything (a filter, a sliding mean, or a statistic other than max).
    pub fn is_active(&self) -> bool {
        self.filter != FilterKind::None || self.sliding_mean_m.is_some() || self.statistic != Statistic::Max
    }

    /// Check the fields that do not depend on the time step; `field(name)` names a field in
    /// messages (`field("")`: the processing table itself).
    pub fn validate(&self, metric: Metric, field: &dyn Fn(&str) -> String) -> Result<(), ParamError> {
        if !metric.is_vehicle() {
            return Err(ParamError::new(
                field(""),
                format!(
                    "metric `{}` cannot be processed: processing runs on the vehicle's recorded history \
                     (car body accelerations, wheel forces, wheel load reduction); track maxima are \
                     taken over every fastener and support and have no single history",
                    metric.name()
                ),
            ));
        }
        let pos = |name: &str, v: f64| -> Result<(), ParamError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ParamError::new(field(name), format!("must be a finite number > 0, got {}", crate::error::show(v))))
            }
        };
        match self.filter {
            FilterKind::None => {
                for (name, given) in [
                    ("cutoff_hz", self.cutoff_hz.is_some()),
                    ("band_hz", self.band_hz.is_some()),
                    ("order", self.order.is_some()),
                    ("phase", self.phase.is_some()),
                ] {
                    if given {
                        return Err(ParamError::new(
                            field(name),
                            "is given but filter = \"none\": name the filter (low_pass, high_pass, band_pass) or drop it",
                        ));
                    }
                }
            }
            kind => {
                match (kind, self.cutoff_hz, self.band_hz) {
                    (FilterKind::BandPass, None, Some([lo, hi])) => {
                        pos("band_hz", lo)?;
                        pos("band_hz", hi)?;
                        if lo >= hi {
                            return Err(ParamError::new(
                                field("band_hz"),
                                format!("the lower cut-off must be below the upper, got [{lo}, {hi}] Hz"),
                            ));
                        }
                    }
                    (FilterKind::BandPass, _, _) => {
                        return Err(ParamError::new(
                            field("band_hz"),
                            "a band_pass filter needs band_hz = [lower, upper] (Hz) and no cutoff_hz",
                        ))
                    }
                    (_, Some(f), None) => pos("cutoff_hz", f)?,
                    _ => {
                        return Err(ParamError::new(
                            field("cutoff_hz"),
                            "a low_pass or high_pass filter needs cutoff_hz (Hz) and no band_hz",
                        ))
                    }
                }
                match self.order {
                    Some(n) if (1..=MAX_ORDER).contains(&n) => {}
                    Some(n) => return Err(ParamError::new(field("order"), format!("must be 1..{MAX_ORDER}, got {n}"))),
                    None => {
                        return Err(ParamError::new(
                            field("order"),
                            format!("is required with a filter (1..{MAX_ORDER})"),
                        ))
                    }
                }
                if self.phase.is_none() {
                    return Err(ParamError::new(
                        field("phase"),
                        "is required with a filter: \"causal\" (forward only, with its phase lag) or \"zero_phase\" (forward and backward)",
                    ));
                }
            }
        }
        // A low-pass cut-off (or a band's upper edge) below MIN_FILTER_HZ passes only periods
        // longer than the passage a run records: it filters the response away and leaves any
        // criterion passing. (A high-pass cut-off, or a band's lower edge, that low lets nearly
        // everything through: no floor.)
        let upper: Option<(&str, f64)> = match self.filter {
            FilterKind::LowPass => self.cutoff_hz.map(|f| ("cutoff_hz", f)),
            FilterKind::BandPass => self.band_hz.map(|b| ("band_hz", b[1])),
            _ => None,
        };
        if let Some((name, f)) = upper.filter(|(_, f)| *f < MIN_FILTER_HZ) {
            return Err(ParamError::new(
                field(name),
                format!(
                    "upper cut-off {f} Hz is below {MIN_FILTER_HZ} Hz: it passes only periods above 10 s, longer \
                     than the passage a run records, and would filter the response away"
                ),
            ));
        }
        if let Some(d) = self.sliding_mean_m {
            pos("sliding_mean_m", d)?;
            if d > MAX_SLIDING_MEAN_M {
                return Err(ParamError::new(
                    field("sliding_mean_m"),
                    format!(
                        "{d} m is longer than {MAX_SLIDING_MEAN_M} m: a mean over more than a settlement trough and \
                         the car's length averages the response away"
                    ),
                ));
            }
        }
        if self.statistic == Statistic::Min || (self.statistic == Statistic::Percentile && self.percentile == Some(0.0))
        {
            return Err(ParamError::new(
                field("statistic"),
                format!(
                    "\"min\" (or the 0th percentile) takes the smallest per-step value of `{}`, whose limit is an \
                     upper bound: the criterion could never fail; use \"max\" or a percentile above 0",
                    metric.name()
                ),
            ));
        }
        match (self.statistic, self.percentile) {
            (Statistic::Percentile, Some(p)) if (0.0..=100.0).contains(&p) => {}
            (Statistic::Percentile, Some(p)) => {
                return Err(ParamError::new(
                    field("percentile"),
                    format!("must be 0..100, got {}", crate::error::show(p)),
                ))
            }
            (Statistic::Percentile, None) => {
                return Err(ParamError::new(
                    field("percentile"),
                    "is required with statistic = \"percentile\" (0..100)",
                ))
            }
            (_, Some(_)) => {
                return Err(ParamError::new(field("percentile"), "is given but statistic is not \"percentile\""))
            }
            _ => {}
        }
        Ok(())
    }

    /// Check the cut-offs against the Nyquist frequency 1/(2 Δt) of the recorded step `dt_s`.
    pub fn validate_sampling(&self, dt_s: f64, field: &dyn Fn(&str) -> String) -> Result<(), ParamError> {
        let nyq = 0.5 / dt_s;
        let (name, fs): (&str, Vec<f64>) = match self.filter {
            FilterKind::None => return Ok(()),
            FilterKind::BandPass => ("band_hz", self.band_hz.map(|b| b.to_vec()).unwrap_or_default()),
            _ => ("cutoff_hz", self.cutoff_hz.into_iter().collect()),
        };
        if let Some(f) = fs.iter().find(|&&f| f >= nyq) {
            return Err(ParamError::new(
                field(name),
                format!(
                    "cut-off {f} Hz is not below the Nyquist frequency {nyq:.1} Hz of the solver's time step \
                     {dt_s:.3e} s: lower the cut-off or the step (--dt, solver.max_dt_s)"
                ),
            ));
        }
        Ok(())
    }

    /// [`Processing::describe`] with its source in parentheses, if it has one.
    pub fn describe_with_source(&self) -> String {
        if self.source.is_empty() {
            self.describe()
        } else {
            format!("{} ({})", self.describe(), self.source)
        }
    }

    /// One line for tables and reports, e.g. `low-pass 20 Hz, Butterworth order 4, zero-phase;
    /// 99.85th percentile`.
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        let phase = match self.phase {
            Some(Phase::Causal) => ", causal",
            Some(Phase::ZeroPhase) => ", zero-phase",
            None => "",
        };
        let order = self.order.map(|n| format!(", Butterworth order {n}")).unwrap_or_default();
        match self.filter {
            FilterKind::None => {}
            FilterKind::LowPass => {
                parts.push(format!("low-pass {} Hz{order}{phase}", self.cutoff_hz.unwrap_or(f64::NAN)))
            }
            FilterKind::HighPass => {
                parts.push(format!("high-pass {} Hz{order}{phase}", self.cutoff_hz.unwrap_or(f64::NAN)))
            }
            FilterKind::BandPass => {
                let [lo, hi] = self.band_hz.unwrap_or([f64::NAN; 2]);
                parts.push(format!("band-pass {lo}–{hi} Hz{order}{phase}"));
            }
        }
        if let Some(d) = self.sliding_mean_m {
            parts.push(format!("sliding mean over {d} m"));
        }
        parts.push(match self.statistic {
            Statistic::Max => "max".to_string(),
            Statistic::Min => "min".to_string(),
            Statistic::Percentile => format!("{}th percentile", self.percentile.unwrap_or(f64::NAN)),
        });
        parts.join("; ")
    }

    /// The processed value (SI) of `metric` from a recorded history; `None` if no step counted.
    /// `p0_n` is the nominal static wheel load (for the wheel load reduction).
    pub fn apply(&self, metric: Metric, h: &VehicleHistory, p0_n: f64) -> Option<f64> {
        self.series(metric, h, p0_n)
            .iter()
            .filter_map(|x| self.statistic_of(x[h.first_counted.min(x.len())..].iter().copied()))
            .reduce(f64::max)
    }

    /// The metric's processed per-step values, one series per signal (car-body point or
    /// wheel), at every recorded step: filter, sliding mean, then |a|, Q or (P0 − Q)/P0.
    pub fn series(&self, metric: Metric, h: &VehicleHistory, p0_n: f64) -> Vec<Vec<f64>> {
        let filter = self.design(h.dt_s);
        let window = self.sliding_mean_m.map_or(1, |d| (d / h.step_m()).round().max(1.0) as usize);
        h.signals(metric)
            .into_iter()
            .map(|signal| {
                let mut x = signal.to_vec();
                if let Some((f, phase)) = &filter {
                    match phase {
                        Phase::Causal => f.causal(&mut x),
                        Phase::ZeroPhase => f.zero_phase(&mut x),
                    }
                }
                sliding_mean(&x, window)
                    .into_iter()
                    .map(|v| metric.per_step(v, p0_n).expect("a vehicle metric"))
                    .collect()
            })
            .collect()
    }

    /// The statistic of some per-step values; `None` for none.
    pub fn statistic_of(&self, values: impl Iterator<Item = f64>) -> Option<f64> {
        match self.statistic {
            Statistic::Max => values.reduce(f64::max),
            Statistic::Min => values.reduce(f64::min),
            Statistic::Percentile => percentile(&values.collect::<Vec<_>>(), self.percentile.unwrap_or(100.0)),
        }
    }

    fn design(&self, dt_s: f64) -> Option<(Butterworth, Phase)> {
        let band = match self.filter {
            FilterKind::None => return None,
            FilterKind::LowPass => Band::LowPass(self.cutoff_hz?),
            FilterKind::HighPass => Band::HighPass(self.cutoff_hz?),
            FilterKind::BandPass => {
                let [lo, hi] = self.band_hz?;
                Band::BandPass(lo, hi)
            }
        };
        Some((Butterworth::design(band, self.order?, dt_s), self.phase?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(n: &str) -> String {
        format!("criteria[0].processing.{n}")
    }

    fn lp(cut: f64) -> Processing {
        Processing {
            filter: FilterKind::LowPass,
            cutoff_hz: Some(cut),
            band_hz: None,
            order: Some(4),
            family: FilterFamily::Butterworth,
            phase: Some(Phase::ZeroPhase),
            sliding_mean_m: None,
            statistic: Statistic::Max,
            percentile: None,
            source: String::new(),
        }
    }

    #[test]
    fn validation_names_the_field() {
        let m = Metric::WheelForceMax;
        assert!(lp(20.0).validate(m, &field).is_ok());
        let e = Processing { order: None, ..lp(20.0) }.validate(m, &field).unwrap_err();
        assert_eq!(e.field, "criteria[0].processing.order");
        let e = Processing { cutoff_hz: Some(-1.0), ..lp(20.0) }.validate(m, &field).unwrap_err();
        assert_eq!(e.field, "criteria[0].processing.cutoff_hz");
        let e = Processing { filter: FilterKind::BandPass, ..lp(20.0) }.validate(m, &field).unwrap_err();
        assert_eq!(e.field, "criteria[0].processing.band_hz");
        let e = Processing { statistic: Statistic::Percentile, ..lp(20.0) }.validate(m, &field).unwrap_err();
        assert_eq!(e.field, "criteria[0].processing.percentile");
        let e = lp(20.0).validate(Metric::CaPressure, &field).unwrap_err();
        assert!(e.message.contains("cannot be processed"), "{e:?}");
        let e = lp(30_000.0).validate_sampling(5e-5, &field).unwrap_err();
        assert!(e.message.contains("Nyquist frequency 10000.0 Hz"), "{e:?}");
        assert!(lp(9_000.0).validate_sampling(5e-5, &field).is_ok());
    }
}
