//! The early-stop watch: ends a run at the first step where a dynamic criterion is exceeded.

use std::ops::ControlFlow;

use super::metric::Metric;
use super::pack::Standard;
use crate::solver::{Observer, StepView};

/// Stops a run as soon as a dynamic criterion is exceeded; remembers which. Processed
/// criteria are not watched: a filtered or averaged value is known only from the whole
/// history (a zero-phase filter looks ahead, a low-pass can overshoot the raw peak), so a run
/// with a processed criterion runs to its end for that criterion.
#[derive(Debug, Clone)]
pub struct LimitWatch {
    limits: Vec<(usize, Metric, f64)>,
    p0_n: f64,
    /// Index of the first criterion exceeded, if any.
    pub exceeded: Option<usize>,
}

impl LimitWatch {
    /// Watch the dynamic criteria of `standard` at a speed.
    pub fn new(standard: &Standard, speed_km_h: f64, p0_n: f64) -> Self {
        let limits = standard
            .criteria
            .iter()
            .enumerate()
            .filter(|(_, c)| c.metric.is_dynamic() && c.active_processing().is_none())
            .map(|(i, c)| (i, c.metric, c.limit_si(speed_km_h, p0_n)))
            .collect();
        Self { limits, p0_n, exceeded: None }
    }

    /// A watch of no criterion: it never stops a run (a run made to its end).
    pub fn never() -> Self {
        Self { limits: Vec::new(), p0_n: 0.0, exceeded: None }
    }
}

impl Observer for LimitWatch {
    #[inline]
    fn on_step(&mut self, s: &StepView<'_>) -> ControlFlow<()> {
        if !s.counted {
            return ControlFlow::Continue(());
        }
        for &(i, m, lim) in &self.limits {
            if m.from_maxima(s.maxima, self.p0_n).is_some_and(|v| v > lim) {
                self.exceeded = Some(i);
                return ControlFlow::Break(());
            }
        }
        ControlFlow::Continue(())
    }
}
