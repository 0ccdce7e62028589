//! Design standards as data: a pack is a TOML file with a name, edition, source and a list of
//! criteria (metric, limit with unit, where it is measured, filtering). Packs shipped in
//! `standards/` are built into the binary; users can pass their own file.
//!
//! Evaluation turns a run's maxima into a verdict per criterion, with the limit converted to
//! SI once, here.
//!
//! * [`metric`]: what a criterion measures, quantities and units;
//! * [`pack`]: the pack format and its validation;
//! * [`processing`]: filters, sliding means and statistics a criterion prescribes, on the
//!   vehicle's recorded [`history`];
//! * [`chord`]: chord rules on the settlement profile;
//! * [`evaluate`](mod@evaluate): verdicts per criterion;
//! * [`watch`]: the early-stop watch ([`LimitWatch`]).

pub mod chord;
pub mod evaluate;
pub mod history;
pub mod metric;
pub mod pack;
pub mod processing;
pub mod watch;

pub use chord::{chord_offset_max, ChordCriterion};
pub use evaluate::{evaluate, evaluate_chords, CriterionResult};
pub use history::VehicleHistory;
pub use metric::{Metric, Quantity, Unit, METRICS};
pub use pack::{Criterion, Filter, SpeedCap, Standard, BUILTIN, NO_CRITERION};
pub use processing::Processing;
pub use watch::LimitWatch;
