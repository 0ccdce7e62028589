//! # slabsettle
//!
//! Allowable subgrade differential settlement for CRTS I slab track, from Zhai's vertical
//! vehicle–track coupled dynamics with the self-weight of every track layer, after Zhang,
//! Burrow & Zhou, *An Investigation of Subgrade Differential Settlement on the Dynamic Response
//! of the Vehicle Slab-Track System* (referred to as "the paper"; the model and its equations: docs/model.md; sources:
//! docs/sources.md).
//!
//! * [`model`]: vehicle, track layout, settlement — parameters with units and defaults;
//! * [`solver`]: modes, contact, supports, static equilibrium, integrator, run driver;
//! * [`criteria`]: design standards as data and their evaluation;
//! * [`study`]: the paper's studies and the convergence study, as functions returning their rows;
//! * [`search`]: the first-exceedance search and the allowable-settlement envelope;
//! * [`signal`]: Butterworth filters, sliding means and percentiles for the criteria's processing;
//! * [`sweep`]: design sweeps: campaigns of varied parameters (paths as `slabsettle params`
//!   prints them) and their combinations;
//! * [`check`]: a measured settlement profile against standards;
//! * [`report`]: charts (SVG), the report's page assembly from result data, A4 pages and the PDF;
//! * [`output`]: the result records (summary, time series and static rows) in the units of the
//!   interface (kN, mm, MPa);
//! * [`files`]: the contents of the `envelope` and `check` result files (CSV rows, JSON record,
//!   markdown);
//! * [`provenance`]: version, commit, command line and effective inputs of every result.
//!
//! The library does no I/O; the `slabsettle` binary reads files and writes results.
#![warn(missing_docs)]

pub mod check;
pub mod criteria;
pub mod error;
pub mod files;
pub mod model;
pub mod output;
pub mod provenance;
pub mod report;
pub mod search;
pub mod signal;
pub mod solver;
pub mod study;
pub mod sweep;

pub use error::{ChartError, ParamError, SimError};
