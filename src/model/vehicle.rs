//! The 10-DOF half vehicle (Zhai's vertical model, paper section 2.1).
//!
//! One rail and half of the vehicle: masses and inertias are **half** the whole-car values,
//! suspension springs and dampers stay "per axle box" (primary) and "per bogie side"
//! (secondary), the convention of `docs/sources.md` section 1.
//! Default: half CRH380A, docs/sources.md section 1a (source: GitHub
//! `zzh158shallow-tech/JBG_SDITT`, `Par_Vehicle_CRH380A.m`, confirmed there); the nonlinear
//! primary damper of that file is replaced by the linear 19.6 kN·s/m of the issue.

use serde::{Deserialize, Serialize};

use super::within;
use crate::error::ParamError;

/// Vehicle parameters (half vehicle, one rail). SI units throughout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VehicleParams {
    /// Half car body mass (kg). Default 21 931.25 (CRH380A 43 862.5 / 2).
    pub car_body_mass_kg: f64,
    /// Half car body pitch inertia (kg·m²). Default 0.827e6 (1.654e6 / 2).
    pub car_body_pitch_inertia_kg_m2: f64,
    /// Half bogie frame mass (kg). Default 1 200 (2 400 / 2).
    pub bogie_mass_kg: f64,
    /// Half bogie pitch inertia (kg·m²). Default 657 (1 314 / 2).
    pub bogie_pitch_inertia_kg_m2: f64,
    /// Half wheelset mass (kg). Default 925 (1 850 / 2).
    pub wheelset_mass_kg: f64,
    /// Primary vertical stiffness per wheel (axle box) (N/m). Default 1.176e6.
    pub primary_stiffness_n_per_m: f64,
    /// Primary vertical damping per wheel (N·s/m). Default 1.96e4.
    pub primary_damping_n_s_per_m: f64,
    /// Secondary vertical stiffness per bogie (one side) (N/m). Default 0.19e6.
    pub secondary_stiffness_n_per_m: f64,
    /// Secondary vertical damping per bogie (one side) (N·s/m). Default 4.0e4.
    pub secondary_damping_n_s_per_m: f64,
    /// Half distance between bogie centres (m). Default 8.75.
    pub half_bogie_spacing_m: f64,
    /// Half wheelbase of a bogie (m). Default 1.25.
    pub half_wheelbase_m: f64,
    /// Nominal wheel rolling radius (m), enters Hertz's G. Default 0.43.
    pub wheel_radius_m: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        Self {
            car_body_mass_kg: 21_931.25,
            car_body_pitch_inertia_kg_m2: 0.827e6,
            bogie_mass_kg: 1_200.0,
            bogie_pitch_inertia_kg_m2: 657.0,
            wheelset_mass_kg: 925.0,
            primary_stiffness_n_per_m: 1.176e6,
            primary_damping_n_s_per_m: 1.96e4,
            secondary_stiffness_n_per_m: 0.19e6,
            secondary_damping_n_s_per_m: 4.0e4,
            half_bogie_spacing_m: 8.75,
            half_wheelbase_m: 1.25,
            wheel_radius_m: 0.43,
        }
    }
}

impl VehicleParams {
    /// Reject impossible values, naming the field.
    pub fn validate(&self) -> Result<(), ParamError> {
        let r = |name: &str, v: f64, lo: f64, hi: f64, unit: &str| within(&format!("vehicle.{name}"), v, lo, hi, unit);
        r("car_body_mass_kg", self.car_body_mass_kg, 1e3, 2e5, "kg")?;
        r("car_body_pitch_inertia_kg_m2", self.car_body_pitch_inertia_kg_m2, 1e4, 1e8, "kg·m²")?;
        r("bogie_mass_kg", self.bogie_mass_kg, 100.0, 2e4, "kg")?;
        r("bogie_pitch_inertia_kg_m2", self.bogie_pitch_inertia_kg_m2, 10.0, 1e5, "kg·m²")?;
        r("wheelset_mass_kg", self.wheelset_mass_kg, 100.0, 1e4, "kg")?;
        r("primary_stiffness_n_per_m", self.primary_stiffness_n_per_m, 1e4, 1e9, "N/m")?;
        r("primary_damping_n_s_per_m", self.primary_damping_n_s_per_m, 0.0, 1e7, "N·s/m")?;
        r("secondary_stiffness_n_per_m", self.secondary_stiffness_n_per_m, 1e3, 1e9, "N/m")?;
        r("secondary_damping_n_s_per_m", self.secondary_damping_n_s_per_m, 0.0, 1e7, "N·s/m")?;
        r("half_bogie_spacing_m", self.half_bogie_spacing_m, 1.0, 20.0, "m")?;
        r("half_wheelbase_m", self.half_wheelbase_m, 0.5, 3.0, "m")?;
        r("wheel_radius_m", self.wheel_radius_m, 0.2, 0.7, "m")?;
        // Each field may lie in its range while the vehicle they make is none: a 2e5 kg car body
        // on 1e3 N/m springs. The bounce frequencies of the car body on the secondary suspension
        // and of a bogie on the primary must be a rail vehicle's (default 0.66 Hz and 7.0 Hz;
        // passenger cars about 0.8–1.5 Hz and 5–10 Hz).
        let hz = |k: f64, m: f64| (2.0 * k / m).sqrt() / std::f64::consts::TAU;
        for (field, f, lo, hi, what) in [
            (
                "vehicle.secondary_stiffness_n_per_m",
                hz(self.secondary_stiffness_n_per_m, self.car_body_mass_kg),
                0.2,
                5.0,
                "the car body's bounce on the secondary suspension, √(2 k_s / M_c) / 2π",
            ),
            (
                "vehicle.primary_stiffness_n_per_m",
                hz(self.primary_stiffness_n_per_m, self.bogie_mass_kg),
                1.0,
                50.0,
                "a bogie's bounce on the primary suspension, √(2 k_p / m_t) / 2π",
            ),
        ] {
            if !(lo..=hi).contains(&f) {
                return Err(ParamError::new(
                    field,
                    format!(
                        "{what} is {f:.3} Hz with these masses and stiffnesses, outside the {lo}..{hi} Hz of a rail \
                         vehicle (docs/model.md, \"Accepted ranges\")"
                    ),
                ));
            }
        }
        if self.half_wheelbase_m >= self.half_bogie_spacing_m {
            return Err(ParamError::new(
                "vehicle.half_wheelbase_m",
                format!(
                    "must be smaller than half_bogie_spacing_m ({} m) so the bogies do not \
                     overlap, got {} m",
                    self.half_bogie_spacing_m, self.half_wheelbase_m
                ),
            ));
        }
        Ok(())
    }

    /// Masses and pitch inertias of the 10 degrees of freedom in the solver's order
    /// [Z_c, β_c, Z_t1, β_t1, Z_t2, β_t2, Z_w1..Z_w4] (kg, kg·m²).
    pub fn dof_masses(&self) -> [f64; 10] {
        [
            self.car_body_mass_kg,
            self.car_body_pitch_inertia_kg_m2,
            self.bogie_mass_kg,
            self.bogie_pitch_inertia_kg_m2,
            self.bogie_mass_kg,
            self.bogie_pitch_inertia_kg_m2,
            self.wheelset_mass_kg,
            self.wheelset_mass_kg,
            self.wheelset_mass_kg,
            self.wheelset_mass_kg,
        ]
    }

    /// Total mass of the half vehicle (kg).
    pub fn total_mass_kg(&self) -> f64 {
        self.car_body_mass_kg + 2.0 * self.bogie_mass_kg + 4.0 * self.wheelset_mass_kg
    }

    /// Nominal static wheel load P0 = (Mc/4 + Mt/2 + Mw) g (N); 68.75 kN for the default.
    pub fn static_wheel_load_n(&self, gravity_m_s2: f64) -> f64 {
        self.total_mass_kg() * gravity_m_s2 / 4.0
    }

    /// Offsets of the four wheels from the car body centre, positive forward (m):
    /// front bogie front wheel, front bogie rear wheel, rear bogie front, rear bogie rear.
    pub fn wheel_offsets_m(&self) -> [f64; 4] {
        let (lc, lt) = (self.half_bogie_spacing_m, self.half_wheelbase_m);
        [lc + lt, lc - lt, -lc + lt, -lc - lt]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_static_wheel_load_is_68_75_kn() {
        // docs/sources.md §1a: (Mc + 2Mt + 4Mw)/4 = 14.02 t axle ... P0 = 68.75 kN.
        let p0 = VehicleParams::default().static_wheel_load_n(9.81);
        assert!((p0 - 68_747.0).abs() < 5.0, "{p0}");
    }

    #[test]
    fn negative_mass_is_rejected_with_field_name() {
        let v = VehicleParams { wheelset_mass_kg: -1.0, ..Default::default() };
        let e = v.validate().unwrap_err();
        assert_eq!(e.field, "vehicle.wheelset_mass_kg");
    }
}
