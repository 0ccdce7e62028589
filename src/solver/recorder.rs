//! Observers that record a run (in memory; the binary writes them out).

use std::ops::ControlFlow;

use super::run::{Observer, StepView};

/// One recorded time step (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeSample {
    /// Time (s).
    pub t_s: f64,
    /// Car-body centre position (m).
    pub car_x_m: f64,
    /// Car body acceleration at the centre (m/s²), positive downward.
    pub car_accel_centre_m_s2: f64,
    /// Car body acceleration above the front bogie centre (m/s²).
    pub car_accel_front_m_s2: f64,
    /// Car body acceleration above the rear bogie centre (m/s²).
    pub car_accel_rear_m_s2: f64,
    /// Wheel–rail forces, wheels 1 (leading) to 4 (N).
    pub wheel_force_n: [f64; 4],
    /// Car body displacement (m).
    pub car_disp_m: f64,
    /// Rail displacement under the leading wheel (m).
    pub rail_disp_wheel1_m: f64,
    /// Largest fastener compression in this step, outside the rail-end zones (N).
    pub fastener_compression_n: f64,
    /// Largest fastener tension in this step, positive (N).
    pub fastener_tension_n: f64,
}

/// Records every `every`-th step.
#[derive(Debug, Clone)]
pub struct TimeSeriesRecorder {
    /// Keep one step in `every`.
    pub every: u64,
    /// The samples.
    pub samples: Vec<TimeSample>,
    count: u64,
}

impl TimeSeriesRecorder {
    /// A recorder keeping one step in `every` (≥ 1).
    pub fn new(every: u64) -> Self {
        Self { every: every.max(1), samples: Vec::new(), count: 0 }
    }
}

impl Observer for TimeSeriesRecorder {
    fn on_step(&mut self, s: &StepView<'_>) -> ControlFlow<()> {
        self.count += 1;
        if (self.count - 1) % self.every != 0 {
            return ControlFlow::Continue(());
        }
        self.samples.push(TimeSample {
            t_s: s.t_s,
            car_x_m: s.car_x_m,
            car_accel_centre_m_s2: s.car_accel_centre_m_s2,
            car_accel_front_m_s2: s.car_accel_bogie_m_s2[0],
            car_accel_rear_m_s2: s.car_accel_bogie_m_s2[1],
            wheel_force_n: s.wheel_force_n,
            car_disp_m: s.car_disp_m,
            rail_disp_wheel1_m: s.rail_disp_wheel_m[0],
            fastener_compression_n: s.step_track.fastener_compression_max_n,
            fastener_tension_n: s.step_track.fastener_tension_max_n,
        });
        ControlFlow::Continue(())
    }
}
