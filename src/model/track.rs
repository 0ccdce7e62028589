//! CRTS I slab track parameters (one rail, half the structure) and the derived layout of
//! fasteners, slabs, CA mortar springs, base sections and subgrade springs.
//!
//! Default values: the issue's data set, with sources in `docs/sources.md`
//! section 2 (rail CHN60 confirmed; fastener 60 MN/m the usual Zhai slab value, unconfirmed;
//! slab 4.962 m and fastener bay 0.629 m confirmed; CA mortar 6e9 N/m³ computed from
//! E = 300 MPa over 50 mm; base 3.0 m × 0.3 m and one section per 3 slabs commonly used,
//! unconfirmed; subgrade K30 = 190 MPa/m, unconfirmed).

use serde::{Deserialize, Serialize};

use super::{count_in, within};
use crate::error::ParamError;

/// The rail: CHN60, Euler beam (eq. 1, 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RailParams {
    /// Young's modulus (Pa). Default 2.059e11.
    pub youngs_modulus_pa: f64,
    /// Second moment of area for vertical bending (m⁴). Default 3.217e-5.
    pub second_moment_m4: f64,
    /// Mass per unit length (kg/m). Default 60.64.
    pub mass_per_length_kg_per_m: f64,
}

impl Default for RailParams {
    fn default() -> Self {
        Self { youngs_modulus_pa: 2.059e11, second_moment_m4: 3.217e-5, mass_per_length_kg_per_m: 60.64 }
    }
}

/// Rail fasteners: linear spring–dampers in tension and compression (eq. 7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FastenerParams {
    /// Vertical stiffness per fastener (N/m). Default 60e6.
    pub stiffness_n_per_m: f64,
    /// Vertical damping per fastener (N·s/m). Default 5.0e4.
    pub damping_n_s_per_m: f64,
    /// Fastener spacing on a slab (m). Default 0.629.
    pub spacing_m: f64,
    /// Distance of the first fastener from the slab start (m). Default 0.2795.
    pub first_offset_m: f64,
    /// Fasteners per slab. Default 8.
    pub per_slab: usize,
}

impl Default for FastenerParams {
    fn default() -> Self {
        Self {
            stiffness_n_per_m: 60e6,
            damping_n_s_per_m: 5.0e4,
            spacing_m: 0.629,
            first_offset_m: 0.2795,
            per_slab: 8,
        }
    }
}

/// Track slab: free–free Euler beam (eq. 3, 5), half the slab width (one rail).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SlabParams {
    /// Slab length (m). Default 4.962.
    pub length_m: f64,
    /// Gap between consecutive slabs (m). Default 0.070.
    pub gap_m: f64,
    /// Half width carried by one rail (m). Default 1.2.
    pub half_width_m: f64,
    /// Thickness (m). Default 0.19.
    pub thickness_m: f64,
    /// Young's modulus (Pa). Default 3.6e10 (C60).
    pub youngs_modulus_pa: f64,
    /// Density (kg/m³). Default 2 500.
    pub density_kg_per_m3: f64,
}

impl Default for SlabParams {
    fn default() -> Self {
        Self {
            length_m: 4.962,
            gap_m: 0.070,
            half_width_m: 1.2,
            thickness_m: 0.19,
            youngs_modulus_pa: 3.6e10,
            density_kg_per_m3: 2500.0,
        }
    }
}

/// CA mortar layer: discrete spring–dampers between slab and base, no tension.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CaMortarParams {
    /// Stiffness per unit area (N/m³). Default 6.0e9 (E 300 MPa / 0.05 m).
    pub stiffness_n_per_m3: f64,
    /// Damping per unit area (N·s/m³). Default 1.0e5.
    pub damping_n_s_per_m3: f64,
    /// Half width of the mortar layer (m). Default 1.2.
    pub half_width_m: f64,
    /// Springs per slab, at the centres of equal segments. Default 16.
    pub springs_per_slab: usize,
}

impl Default for CaMortarParams {
    fn default() -> Self {
        Self { stiffness_n_per_m3: 6.0e9, damping_n_s_per_m3: 1.0e5, half_width_m: 1.2, springs_per_slab: 16 }
    }
}

/// Concrete base section: free–free Euler beam (eq. 4, 6) spanning several slabs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BaseParams {
    /// Slabs per base section; base joints are in line with slab gaps. Default 3.
    pub slabs_per_section: usize,
    /// Half width (m). Default 1.5.
    pub half_width_m: f64,
    /// Thickness (m). Default 0.30.
    pub thickness_m: f64,
    /// Young's modulus (Pa). Default 3.25e10 (C40).
    pub youngs_modulus_pa: f64,
    /// Density (kg/m³). Default 2 500.
    pub density_kg_per_m3: f64,
}

impl Default for BaseParams {
    fn default() -> Self {
        Self {
            slabs_per_section: 3,
            half_width_m: 1.5,
            thickness_m: 0.30,
            youngs_modulus_pa: 3.25e10,
            density_kg_per_m3: 2500.0,
        }
    }
}

/// Subgrade: discrete spring–dampers under the base with the settlement at their foot (eq. 8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SubgradeParams {
    /// Stiffness per unit area (N/m³). Default 1.9e8 (K30 = 190 MPa/m).
    pub stiffness_n_per_m3: f64,
    /// Damping per unit area (N·s/m³). Default 1.0e5.
    pub damping_n_s_per_m3: f64,
    /// Half width of the supported base (m). Default 1.5.
    pub half_width_m: f64,
    /// Springs per base section, at the centres of equal segments. Default 48.
    pub springs_per_section: usize,
}

impl Default for SubgradeParams {
    fn default() -> Self {
        Self { stiffness_n_per_m3: 1.9e8, damping_n_s_per_m3: 1.0e5, half_width_m: 1.5, springs_per_section: 48 }
    }
}

/// Extent of the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LayoutParams {
    /// Number of base sections; the rail spans all of them from x = 0. Default 8.
    pub base_sections: usize,
    /// Base section (1-based) to which the settlement positions 1..8 refer. Default 4.
    pub settlement_section: usize,
}

impl Default for LayoutParams {
    fn default() -> Self {
        Self { base_sections: 8, settlement_section: 4 }
    }
}

/// All track parameters.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackParams {
    /// Rail.
    pub rail: RailParams,
    /// Fasteners.
    pub fastener: FastenerParams,
    /// Track slabs.
    pub slab: SlabParams,
    /// CA mortar.
    pub ca_mortar: CaMortarParams,
    /// Concrete base.
    pub base: BaseParams,
    /// Subgrade.
    pub subgrade: SubgradeParams,
    /// Model extent.
    pub layout: LayoutParams,
}

impl TrackParams {
    /// Reject impossible values, naming the field.
    pub fn validate(&self) -> Result<(), ParamError> {
        let r = |name: &str, v: f64, lo: f64, hi: f64, unit: &str| within(&format!("track.{name}"), v, lo, hi, unit);
        r("rail.youngs_modulus_pa", self.rail.youngs_modulus_pa, 1e11, 3e11, "Pa")?;
        r("rail.second_moment_m4", self.rail.second_moment_m4, 5e-6, 1e-4, "m⁴")?;
        r("rail.mass_per_length_kg_per_m", self.rail.mass_per_length_kg_per_m, 20.0, 100.0, "kg/m")?;
        r("fastener.stiffness_n_per_m", self.fastener.stiffness_n_per_m, 1e5, 1e12, "N/m")?;
        r("fastener.damping_n_s_per_m", self.fastener.damping_n_s_per_m, 0.0, 1e8, "N·s/m")?;
        r("fastener.spacing_m", self.fastener.spacing_m, 0.3, 1.0, "m")?;
        r("fastener.first_offset_m", self.fastener.first_offset_m, 0.0, 10.0, "m")?;
        // Counts that scale the model (rail modes follow the fasteners) are bounded.
        count_in("track.fastener.per_slab", self.fastener.per_slab, 1, 20)?;
        r("slab.length_m", self.slab.length_m, 1.0, 10.0, "m")?;
        r("slab.gap_m", self.slab.gap_m, 1e-3, 1.0, "m")?;
        r("slab.half_width_m", self.slab.half_width_m, 0.3, 2.5, "m")?;
        r("slab.thickness_m", self.slab.thickness_m, 0.05, 1.0, "m")?;
        r("slab.youngs_modulus_pa", self.slab.youngs_modulus_pa, 1e9, 1e15, "Pa")?;
        r("slab.density_kg_per_m3", self.slab.density_kg_per_m3, 500.0, 1e4, "kg/m³")?;
        r("ca_mortar.stiffness_n_per_m3", self.ca_mortar.stiffness_n_per_m3, 1e6, 1e14, "N/m³")?;
        r("ca_mortar.damping_n_s_per_m3", self.ca_mortar.damping_n_s_per_m3, 0.0, 1e10, "N·s/m³")?;
        r("ca_mortar.half_width_m", self.ca_mortar.half_width_m, 0.1, 2.5, "m")?;
        count_in("track.ca_mortar.springs_per_slab", self.ca_mortar.springs_per_slab, 2, 64)?;
        count_in("track.base.slabs_per_section", self.base.slabs_per_section, 1, 8)?;
        r("base.half_width_m", self.base.half_width_m, 0.3, 5.0, "m")?;
        r("base.thickness_m", self.base.thickness_m, 0.05, 2.0, "m")?;
        r("base.youngs_modulus_pa", self.base.youngs_modulus_pa, 1e9, 1e15, "Pa")?;
        r("base.density_kg_per_m3", self.base.density_kg_per_m3, 500.0, 1e4, "kg/m³")?;
        r("subgrade.stiffness_n_per_m3", self.subgrade.stiffness_n_per_m3, 1e6, 1e13, "N/m³")?;
        r("subgrade.damping_n_s_per_m3", self.subgrade.damping_n_s_per_m3, 0.0, 1e10, "N·s/m³")?;
        r("subgrade.half_width_m", self.subgrade.half_width_m, 0.3, 5.0, "m")?;
        // The mortar lies between slab and base, so it is no wider than either.
        let narrower = self.slab.half_width_m.min(self.base.half_width_m);
        if self.ca_mortar.half_width_m > narrower {
            return Err(ParamError::new(
                "track.ca_mortar.half_width_m",
                format!(
                    "the CA mortar lies between the slab ({} m) and the base ({} m) and cannot be wider than either, \
                     got {} m",
                    self.slab.half_width_m, self.base.half_width_m, self.ca_mortar.half_width_m
                ),
            ));
        }
        count_in("track.subgrade.springs_per_section", self.subgrade.springs_per_section, 2, 256)?;
        count_in("track.layout.base_sections", self.layout.base_sections, 1, 60)?;
        if self.layout.settlement_section == 0 || self.layout.settlement_section > self.layout.base_sections {
            return Err(ParamError::new(
                "track.layout.settlement_section",
                format!(
                    "must be between 1 and base_sections = {}, got {}",
                    self.layout.base_sections, self.layout.settlement_section
                ),
            ));
        }
        let last = self.fastener.first_offset_m + (self.fastener.per_slab - 1) as f64 * self.fastener.spacing_m;
        if last > self.slab.length_m {
            return Err(ParamError::new(
                "track.fastener.first_offset_m",
                format!(
                    "the last fastener at {last:.4} m from the slab start (first_offset_m + (per_slab-1)*spacing_m) lies beyond the slab length {} m",
                    self.slab.length_m
                ),
            ));
        }
        Ok(())
    }
}

/// Geometry derived from [`TrackParams`]: where every fastener, slab, base and spring is.
/// Positions are along the track (m) from the left rail end x = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackLayout {
    /// Rail length l_r (m): the rail is simply supported at x = 0 and x = l_r.
    pub rail_length_m: f64,
    /// Number of slabs.
    pub n_slabs: usize,
    /// Number of base sections.
    pub n_bases: usize,
    /// Slabs per base section.
    pub slabs_per_base: usize,
    /// Slab length (m).
    pub slab_length_m: f64,
    /// Base section length (m).
    pub base_length_m: f64,
    /// Start of each slab (m).
    pub slab_start_m: Vec<f64>,
    /// Start of each base section (m).
    pub base_start_m: Vec<f64>,
    /// Fastener positions on one slab, from its start (m).
    pub fastener_local_m: Vec<f64>,
    /// All fastener positions (m), slab by slab.
    pub fastener_x_m: Vec<f64>,
    /// CA spring positions on one slab, from its start (m).
    pub ca_local_m: Vec<f64>,
    /// CA spring positions on one base section, from its start (m), slab by slab.
    pub ca_base_local_m: Vec<f64>,
    /// All CA spring positions (m), slab by slab.
    pub ca_x_m: Vec<f64>,
    /// Tributary length of one CA spring (m).
    pub ca_tributary_m: f64,
    /// Subgrade spring positions on one base section, from its start (m).
    pub sg_local_m: Vec<f64>,
    /// All subgrade spring positions (m), base by base.
    pub sg_x_m: Vec<f64>,
    /// Tributary length of one subgrade spring (m).
    pub sg_tributary_m: f64,
    /// Section (0-based) to which the settlement positions refer.
    pub settlement_section: usize,
}

impl TrackLayout {
    /// Build the layout from validated parameters.
    pub fn new(p: &TrackParams) -> Result<Self, ParamError> {
        p.validate()?;
        let pitch = p.slab.length_m + p.slab.gap_m;
        let spb = p.base.slabs_per_section;
        let n_bases = p.layout.base_sections;
        let n_slabs = n_bases * spb;
        let base_length = spb as f64 * p.slab.length_m + (spb - 1) as f64 * p.slab.gap_m;
        let slab_start: Vec<f64> = (0..n_slabs).map(|i| i as f64 * pitch).collect();
        let base_start: Vec<f64> = (0..n_bases).map(|b| (b * spb) as f64 * pitch).collect();
        let fastener_local: Vec<f64> =
            (0..p.fastener.per_slab).map(|j| p.fastener.first_offset_m + j as f64 * p.fastener.spacing_m).collect();
        let nca = p.ca_mortar.springs_per_slab;
        let ca_trib = p.slab.length_m / nca as f64;
        let ca_local: Vec<f64> = (0..nca).map(|j| (j as f64 + 0.5) * ca_trib).collect();
        let nsg = p.subgrade.springs_per_section;
        let sg_trib = base_length / nsg as f64;
        let sg_local: Vec<f64> = (0..nsg).map(|j| (j as f64 + 0.5) * sg_trib).collect();
        let ca_base_local: Vec<f64> =
            (0..spb).flat_map(|s| ca_local.iter().map(move |&x| s as f64 * pitch + x)).collect();
        let fastener_x = slab_start.iter().flat_map(|&s| fastener_local.iter().map(move |&x| s + x)).collect();
        let ca_x = slab_start.iter().flat_map(|&s| ca_local.iter().map(move |&x| s + x)).collect();
        let sg_x = base_start.iter().flat_map(|&s| sg_local.iter().map(move |&x| s + x)).collect();
        Ok(Self {
            rail_length_m: n_slabs as f64 * pitch,
            n_slabs,
            n_bases,
            slabs_per_base: spb,
            slab_length_m: p.slab.length_m,
            base_length_m: base_length,
            slab_start_m: slab_start,
            base_start_m: base_start,
            fastener_local_m: fastener_local,
            fastener_x_m: fastener_x,
            ca_local_m: ca_local,
            ca_base_local_m: ca_base_local,
            ca_x_m: ca_x,
            ca_tributary_m: ca_trib,
            sg_local_m: sg_local,
            sg_x_m: sg_x,
            sg_tributary_m: sg_trib,
            settlement_section: p.layout.settlement_section - 1,
        })
    }

    /// Trough start x0 (m) for the paper's position 1..=8 across the settlement section:
    /// position 1 = start of the section, 8 = its end, the others equally spaced.
    pub fn trough_start_for_position(&self, position: u32) -> Result<f64, ParamError> {
        if !(1..=8).contains(&position) {
            return Err(ParamError::new("position", format!("must be an integer 1..8, got {position}")));
        }
        let start = self.base_start_m[self.settlement_section];
        Ok(start + (position - 1) as f64 / 7.0 * self.base_length_m)
    }

    /// Number of fasteners.
    pub fn n_fasteners(&self) -> usize {
        self.fastener_x_m.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_layout_matches_the_issue() {
        let l = TrackLayout::new(&TrackParams::default()).unwrap();
        assert_eq!(l.n_slabs, 24);
        assert_eq!(l.n_fasteners(), 192);
        assert!((l.rail_length_m - 120.768).abs() < 1e-9);
        assert!((l.base_length_m - 15.026).abs() < 1e-9);
        assert!((l.base_start_m[3] - 45.288).abs() < 1e-9);
        assert!((l.slab_start_m[5] - 5.032 * 5.0).abs() < 1e-9);
        // fasteners equally spaced at 0.629 m across slab joints
        for w in l.fastener_x_m.windows(2) {
            assert!((w[1] - w[0] - 0.629).abs() < 1e-9);
        }
        assert!((l.trough_start_for_position(8).unwrap() - (45.288 + 15.026)).abs() < 1e-9);
        assert!(l.trough_start_for_position(9).is_err());
    }

    #[test]
    fn fastener_beyond_slab_is_rejected() {
        let mut p = TrackParams::default();
        p.fastener.per_slab = 9;
        assert_eq!(p.validate().unwrap_err().field, "track.fastener.first_offset_m");
    }
}
