//! The rows of the `simulate` result files, in the units of the interface (kN, mm, MPa):
//! `timeseries.csv`, `static_fasteners.csv` and `static_supports.csv`. Written by `simulate`,
//! read back by `report`.

use serde::{Deserialize, Serialize};

use super::{kn, mm, mpa};
use crate::solver::recorder::TimeSample;
use crate::solver::StaticTrack;

/// A row of `timeseries.csv` (read back by `report`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeriesRow {
    /// Time (s).
    pub t_s: f64,
    /// Car-body centre position (m).
    pub car_x_m: f64,
    /// Car body acceleration at the centre (m/s², positive downward).
    pub car_accel_centre_m_s2: f64,
    /// Car body acceleration above the front bogie centre (m/s²).
    pub car_accel_front_bogie_m_s2: f64,
    /// Car body acceleration above the rear bogie centre (m/s²).
    pub car_accel_rear_bogie_m_s2: f64,
    /// Wheel–rail force, wheel 1 (leading) (kN).
    pub wheel1_force_kn: f64,
    /// Wheel–rail force, wheel 2 (kN).
    pub wheel2_force_kn: f64,
    /// Wheel–rail force, wheel 3 (kN).
    pub wheel3_force_kn: f64,
    /// Wheel–rail force, wheel 4 (kN).
    pub wheel4_force_kn: f64,
    /// Car body displacement (mm).
    pub car_disp_mm: f64,
    /// Rail displacement under the leading wheel (mm).
    pub rail_disp_wheel1_mm: f64,
    /// Largest fastener compression in this step, outside the rail-end zones (kN).
    pub fastener_compression_max_kn: f64,
    /// Largest fastener tension in this step, positive (kN).
    pub fastener_tension_max_kn: f64,
}

impl SeriesRow {
    /// The row of one recorded time step (SI → interface units).
    pub fn new(s: &TimeSample) -> Self {
        Self {
            t_s: s.t_s,
            car_x_m: s.car_x_m,
            car_accel_centre_m_s2: s.car_accel_centre_m_s2,
            car_accel_front_bogie_m_s2: s.car_accel_front_m_s2,
            car_accel_rear_bogie_m_s2: s.car_accel_rear_m_s2,
            wheel1_force_kn: kn(s.wheel_force_n[0]),
            wheel2_force_kn: kn(s.wheel_force_n[1]),
            wheel3_force_kn: kn(s.wheel_force_n[2]),
            wheel4_force_kn: kn(s.wheel_force_n[3]),
            car_disp_mm: mm(s.car_disp_m),
            rail_disp_wheel1_mm: mm(s.rail_disp_wheel1_m),
            fastener_compression_max_kn: kn(s.fastener_compression_n),
            fastener_tension_max_kn: kn(s.fastener_tension_n),
        }
    }
}

/// A row of `static_fasteners.csv`: the track at rest, one row per fastener.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FastenerRow {
    /// Fastener position (m).
    pub x_m: f64,
    /// Rail displacement (mm, positive downward).
    pub rail_disp_mm: f64,
    /// Slab displacement (mm, positive downward).
    pub slab_disp_mm: f64,
    /// Fastener force (kN, + compression, − tension).
    pub fastener_force_kn: f64,
}

impl FastenerRow {
    /// The rows of a static track state, in fastener order.
    pub fn rows(st: &StaticTrack) -> Vec<Self> {
        (0..st.fastener_x_m.len())
            .map(|i| Self {
                x_m: st.fastener_x_m[i],
                rail_disp_mm: mm(st.rail_disp_m[i]),
                slab_disp_mm: mm(st.slab_disp_m[i]),
                fastener_force_kn: kn(st.fastener_force_n[i]),
            })
            .collect()
    }
}

/// A row of `static_supports.csv`: one CA mortar or subgrade spring of the track at rest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SupportRow {
    /// `ca_mortar` or `subgrade`.
    pub kind: String,
    /// Spring position (m).
    pub x_m: f64,
    /// Spring force (kN, compression positive).
    pub force_kn: f64,
    /// CA mortar pressure (MPa); CA springs only.
    pub ca_pressure_mpa: Option<f64>,
    /// Subgrade settlement (mm, positive downward); subgrade springs only.
    pub settlement_mm: Option<f64>,
    /// Displacement of the layer above the spring (mm): the slab over CA mortar, the base over
    /// the subgrade.
    pub upper_disp_mm: f64,
    /// Base displacement (mm).
    pub base_disp_mm: f64,
    /// Gap under the upper layer (mm, ≥ 0).
    pub gap_mm: f64,
}

impl SupportRow {
    /// The rows of a static track state: every CA spring, then every subgrade spring.
    pub fn rows(st: &StaticTrack) -> Vec<Self> {
        let ca = (0..st.ca_x_m.len()).map(|i| Self {
            kind: "ca_mortar".into(),
            x_m: st.ca_x_m[i],
            force_kn: kn(st.ca_force_n[i]),
            ca_pressure_mpa: Some(mpa(st.ca_pressure_pa[i])),
            settlement_mm: None,
            upper_disp_mm: mm(st.ca_slab_disp_m[i]),
            base_disp_mm: mm(st.ca_base_disp_m[i]),
            gap_mm: mm((st.ca_base_disp_m[i] - st.ca_slab_disp_m[i]).max(0.0)),
        });
        let sg = (0..st.sg_x_m.len()).map(|i| Self {
            kind: "subgrade".into(),
            x_m: st.sg_x_m[i],
            force_kn: kn(st.sg_force_n[i]),
            ca_pressure_mpa: None,
            settlement_mm: Some(mm(st.sg_settlement_m[i])),
            upper_disp_mm: mm(st.sg_base_disp_m[i]),
            base_disp_mm: mm(st.sg_base_disp_m[i]),
            gap_mm: mm(st.sg_gap_m[i]),
        });
        ca.chain(sg).collect()
    }
}
