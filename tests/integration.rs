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

/// Every file of `tests/` is a module here: a new test file that is not listed would never run
/// (`autotests = false`), so its absence fails.
#[test]
fn every_test_file_is_a_module_of_this_binary() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests");
    let me = std::fs::read_to_string(format!("{dir}/integration.rs")).unwrap();
    let mut files = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        if name.ends_with(".rs") && name != "integration.rs" {
            files += 1;
            assert!(
                me.contains(&format!("#[path = \"{name}\"]")),
                "tests/{name} is not a module of tests/integration.rs"
            );
        }
    }
    assert!(files >= 20, "{files} test files found in {dir}");
}
