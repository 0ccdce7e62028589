//! Every end-to-end test in one test binary (`cargo test --release --test integration`):
//! the harness runs them all together on its threads, so no core idles while one long test
//! of a small file finishes, and the tests are built and linked once instead of once per file.
//! Each file keeps its module, its documentation and its own copy of `common`.

#[path = "bad_input.rs"]
mod bad_input;
#[path = "check.rs"]
mod check;
#[path = "cli.rs"]
mod cli;
#[path = "components.rs"]
mod components;
#[path = "convergence.rs"]
mod convergence;
#[path = "envelope.rs"]
mod envelope;
#[path = "envelope_cli.rs"]
mod envelope_cli;
#[path = "fe_track.rs"]
mod fe_track;
#[path = "first_exceedance.rs"]
mod first_exceedance;
#[path = "irregularity.rs"]
mod irregularity;
#[path = "line_check.rs"]
mod line_check;
#[path = "processing.rs"]
mod processing;
#[path = "provenance.rs"]
mod provenance;
#[path = "report.rs"]
mod report;
#[path = "rigid_track_rk4.rs"]
mod rigid_track_rk4;
#[path = "rng_stream.rs"]
mod rng_stream;
#[path = "samples.rs"]
mod samples;
#[path = "shard.rs"]
mod shard;
#[path = "sweep.rs"]
mod sweep;
#[path = "track_statics.rs"]
mod track_statics;
#[path = "verify.rs"]
mod verify;
