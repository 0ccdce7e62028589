//! How it moves: beam modes (eq. 2–6), Hertz contact, support forces with one-sided logic
//! (eq. 7–8), static equilibrium, Zhai's integrator, the coupled system and the run driver.
//!
//! Pure computation: no file or terminal I/O.

pub mod config;
pub mod contact;
pub mod fe;
pub mod fe_track;
pub mod integrator;
pub mod linalg;
pub mod modes;
pub mod railfft;
pub mod recorder;
pub mod run;
pub mod stability;
pub(crate) mod static_basis;
pub mod statics;
pub mod system;

pub use config::SolverParams;
pub use run::{simulate, Maxima, Observer, RunResult, Scenario, StaticTrack, StepView};
pub use system::{Config, Model, System};
