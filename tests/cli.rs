//! End-to-end tests of the `slabsettle` binary: outputs, exit codes and error messages
//! (acceptance 10).

use std::path::PathBuf;
use std::process::{Command, Output};

mod common;
use common::{tmp, COARSE_SOLVER};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slabsettle"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run slabsettle")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Bad input: exit code 2, a message containing `needle`, no panic, nothing written.
fn assert_bad_input(args: &[&str], needle: &str) {
    let out = tmp("bad");
    let out_s = out.join("o");
    let mut all: Vec<&str> = args.to_vec();
    let o = out_s.to_str().unwrap().to_string();
    all.extend(["--out", &o]);
    let r = run(&all);
    let e = stderr(&r);
    assert_eq!(r.status.code(), Some(2), "args {args:?}: stderr {e}");
    assert!(e.contains(needle), "args {args:?}: expected `{needle}` in: {e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(!out_s.exists(), "nothing may be written on bad input");
}

#[test]
fn simulate_writes_all_outputs() {
    let out = tmp("ok");
    let r = run(&[
        "simulate",
        "--speed",
        "250",
        "--wavelength",
        "10",
        "--amplitude",
        "10",
        "--position",
        "3",
        "--out",
        out.to_str().unwrap(),
        "--record-every",
        "10",
    ]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(stdout.contains("wheel load reduction rate PD"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in [
        "car_body_accel_centre_max_m_s2",
        "car_body_accel_bogie_max_m_s2",
        "wheel_load_reduction_max",
        "wheel_force_max_kn",
        "wheel_force_min_kn",
        "fastener_compression_max_static_kn",
        "fastener_tension_max_static_kn",
        "ca_pressure_max_static_mpa",
        "base_gap_max_static_mm",
        "fastener_compression_max_kn",
        "fastener_tension_max_kn",
        "ca_pressure_max_mpa",
        "base_gap_max_mm",
        "static_residual_n",
        "dt_s",
    ] {
        assert!(summary[key].is_number(), "summary.json key {key}: {:?}", summary[key]);
    }
    assert!(summary["static_residual_n"].as_f64().unwrap() < 1e-3);
    // The discretisation is stated in words, and the modal mode counts are null for the
    // default finite-element slabs and bases (they have no modes); the rail's are given.
    let d = summary["discretisation"].as_str().unwrap();
    assert!(d.starts_with("finite-element slabs and bases") && d.contains("4 rail modes per fastener bay"), "{d}");
    assert!(stdout.contains(d), "the terminal states it too: {stdout}");
    assert!(summary["slab_modes"].is_null() && summary["base_modes"].is_null());
    assert_eq!(summary["rail_modes"].as_u64(), Some(4 * 192));
    let wf = summary["wheel_force_max_kn"].as_f64().unwrap();
    assert!(wf > 68.0 && wf < 250.0, "{wf}");
    let fast = std::fs::read_to_string(out.join("static_fasteners.csv")).unwrap();
    assert!(fast.starts_with("x_m,rail_disp_mm,slab_disp_mm,fastener_force_kn\n"));
    assert_eq!(fast.lines().count(), 1 + 192);
    let sup = std::fs::read_to_string(out.join("static_supports.csv")).unwrap();
    assert_eq!(sup.lines().count(), 1 + 24 * 16 + 8 * 48);
    let ts = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    assert!(ts.lines().next().unwrap().starts_with("t_s,car_x_m,car_accel_centre_m_s2"));
    assert!(ts.lines().count() > 100);
    // no temporary files left behind
    assert!(std::fs::read_dir(&out).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().ends_with(".tmp")));
}

#[test]
fn rigid_track_has_no_track_outputs() {
    let out = tmp("rigid");
    let r = run(&["simulate", "--rigid-track", "--amplitude", "20", "--out", out.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(summary["fastener_compression_max_kn"].is_null());
    assert!(!out.join("static_fasteners.csv").exists());
    assert_eq!(summary["discretisation"], "rigid track");
    assert_eq!(summary["rail_modes"].as_u64(), Some(0));
    assert!(summary["slab_modes"].is_null());
}

/// With the paper's modal discretisation the summary gives its mode counts and says so.
#[test]
fn modal_discretisation_is_stated_with_its_modes() {
    let d = tmp("modal-summary");
    let solver = d.join("solver.toml");
    std::fs::write(&solver, "discretisation = \"modal\"\nrail_modes_per_bay = 1\nslab_modes = 4\nbase_modes = 6\n")
        .unwrap();
    let out = d.join("o");
    let r = run(&[
        "simulate",
        "--solver",
        solver.to_str().unwrap(),
        "--wavelength",
        "20",
        "--amplitude",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let text = summary["discretisation"].as_str().unwrap();
    assert!(
        text.starts_with("modal slabs and bases (4 and 6 modes)") && text.contains("1 rail modes per fastener bay"),
        "{text}"
    );
    assert_eq!((summary["slab_modes"].as_u64(), summary["base_modes"].as_u64()), (Some(4), Some(6)));
    assert_eq!(summary["rail_modes"].as_u64(), Some(192));
}

/// `simulate` writes its files as one set: the stale files of an earlier run's set (here the
/// static profiles of a flexible-track run, absent from a rigid-track run) and the temporary
/// files of a killed run are gone, the summary is the new one.
#[test]
fn simulate_replaces_its_result_set_whole() {
    let out = tmp("set");
    // The stale files include an earlier run's report: it must not stay beside the new results.
    for f in [
        "static_fasteners.csv",
        "static_supports.csv",
        ".summary.json.4242.tmp",
        ".timeseries.csv.4242.tmp",
        "report.pdf",
        "report.svg",
        "chart-01.svg",
        "chart-07.svg",
    ] {
        std::fs::write(out.join(f), "stale").unwrap();
    }
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let first =
        ["simulate", "--rigid-track", "--amplitude", "20", "--record-every", "50", "--out", out.to_str().unwrap()];
    // The folder's report would go with the new set: only when asked.
    let before = common::files(&out);
    let r = run(&first);
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    assert!(stderr(&r).contains("holds a report (report.pdf)") && stderr(&r).contains("--force"), "{}", stderr(&r));
    assert!(common::files(&out) == before, "refused: nothing changed");
    let r = run(&[&first[..], &["--force"]].concat());
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let mut names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    names.sort();
    assert_eq!(names, ["notes.txt", "summary.json", "timeseries.csv"], "one set, nothing stale, nothing temporary");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["rigid_track"], true);
    // Its results are not replaced unasked: refused before the run, nothing changed; --force
    // replaces them.
    let again =
        ["simulate", "--rigid-track", "--amplitude", "10", "--record-every", "50", "--out", out.to_str().unwrap()];
    let before = common::files(&out);
    let r = run(&again);
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    assert!(
        stderr(&r).contains("already holds the results of an earlier `slabsettle simulate`")
            && stderr(&r).contains("--force")
    );
    assert!(common::files(&out) == before, "refused: nothing changed");
    let r = run(&[&again[..], &["--force"]].concat());
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    // A study or a sweep does not share the folder (their charts would replace its report's).
    let r = run(&["study", "verify", "--out", out.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    assert!(stderr(&r).contains("cannot share a folder"), "{}", stderr(&r));
}

/// An unusable --out is a usage error (exit 2) found before the computation, which leaves
/// nothing behind; before, simulate computed the whole run and then failed with exit 3.
#[test]
fn unusable_out_is_refused_first() {
    let d = tmp("out");
    let file = d.join("a-file");
    std::fs::write(&file, "x").unwrap();
    for out in [file.clone(), file.join("below")] {
        let t0 = std::time::Instant::now();
        let r = run(&["simulate", "--amplitude", "20", "--out", out.to_str().unwrap()]);
        assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
        assert!(stderr(&r).contains("--out") && stderr(&r).contains("is a file"), "{}", stderr(&r));
        assert!(t0.elapsed().as_secs_f64() < 0.5 * 60.0);
        assert!(!stdout_of(&r).contains("wheel load reduction"), "no run was made");
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1, "no probe or other file left");
}

fn stdout_of(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Work-scaling flags are refused with their range before any work (a tiny speed used to run
/// for ever; 1e9 km/h was blamed on the settlement; -300 was read as the flag -3; a zero
/// --record-every was accepted).
#[test]
fn work_scaling_flags_are_bounded() {
    assert_bad_input(&["simulate", "--speed", "1e-300"], "must be a speed in 1..600 km/h, got 1e-300 km/h");
    assert_bad_input(&["simulate", "--speed", "1e9"], "invalid parameter `--speed`");
    assert_bad_input(&["simulate", "--speed", "-300"], "invalid parameter `--speed`");
    assert_bad_input(&["simulate", "--record-every", "0"], "--record-every");
    assert_bad_input(&["simulate", "--dt", "1e-12"], "time steps, more than the limit of 20000000");
    let profile = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/cosine_trough.csv");
    assert_bad_input(&["check", profile, "--offset", "1000"], "invalid parameter `--offset`");
    assert_bad_input(&["check", profile, "--offset=-100"], "invalid parameter `--offset`");
    assert_bad_input(&["check", profile, "--settlement-col", "chainage_m"], "both `chainage_m`");
}

#[test]
fn unknown_toml_field_is_rejected() {
    let d = tmp("toml");
    let f = d.join("v.toml");
    std::fs::write(&f, "car_body_mass_kg = 20000.0\nwheel_radius = 0.43\n").unwrap();
    assert_bad_input(&["simulate", "--vehicle", f.to_str().unwrap()], "unknown field `wheel_radius`");
    let f = d.join("t.toml");
    std::fs::write(&f, "[rail]\nyoungs_modulus_pa = \"steel\"\n").unwrap();
    assert_bad_input(&["simulate", "--track", f.to_str().unwrap()], "line 2");
    assert_bad_input(&["simulate", "--track", "/nonexistent/track.toml"], "cannot read track file");
}

#[test]
fn impossible_parameters_are_rejected_with_the_field_name() {
    let d = tmp("neg");
    let f = d.join("v.toml");
    std::fs::write(&f, "wheelset_mass_kg = -925.0\n").unwrap();
    assert_bad_input(&["simulate", "--vehicle", f.to_str().unwrap()], "vehicle.wheelset_mass_kg");
    let f = d.join("s.toml");
    std::fs::write(&f, "slab_modes = 1\n").unwrap();
    assert_bad_input(&["simulate", "--solver", f.to_str().unwrap()], "solver.slab_modes");
}

#[test]
fn speed_must_be_positive() {
    assert_bad_input(&["simulate", "--speed=0"], "--speed");
    assert_bad_input(&["simulate", "--speed=-300"], "--speed");
    assert_bad_input(&["simulate", "--speed", "NaN"], "--speed");
}

#[test]
fn trough_outside_the_model_is_rejected() {
    assert_bad_input(&["simulate", "--amplitude", "20", "--x0", "200"], "outside the modelled track");
    assert_bad_input(&["simulate", "--amplitude", "20", "--wavelength", "30", "--position", "8"], "lengthen the model");
    assert_bad_input(&["simulate", "--amplitude", "20", "--position", "9"], "--position");
    assert_bad_input(&["simulate", "--amplitude=-5"], "--amplitude");
}

#[test]
fn time_step_above_the_stability_limit_is_refused() {
    // The limit the library computes (damped: with the finite-element default, that of its
    // explicit fasteners) is the one stated.
    let (omega_max, limit) = slabsettle::solver::Model::default_model().stability(true);
    assert!(limit < 2.0 / omega_max, "damping lowers the limit below 2/ω_max");
    assert_bad_input(&["simulate", "--dt", "1e-3"], &format!("above the stability limit {limit:.3e} s"));
    // Between the damped limit and the undamped 2/ω_max: refused too.
    let band = format!("{:e}", 0.5 * (limit + 2.0 / omega_max));
    assert_bad_input(&["simulate", "--dt", &band], "above the stability limit");
    // Just below it the explicit run stays stable (no divergence, exit 0).
    let out = tmp("dt-ok");
    let dt = format!("{:e}", 0.99 * limit);
    let r =
        run(&["simulate", "--amplitude", "20", "--dt", &dt, "--record-every", "50", "--out", out.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(0), "dt = 0.99 × limit must run: {}", stderr(&r));
}

#[test]
fn trough_behind_the_train_is_rejected() {
    assert_bad_input(
        &["simulate", "--amplitude", "20", "--x0", "0.5", "--wavelength", "5"],
        "behind or under the train",
    );
    assert_bad_input(&["simulate", "--x0", "50"], "no --amplitude");
}

#[test]
fn params_prints_loadable_toml() {
    let d = tmp("params");
    for which in ["vehicle", "track", "solver"] {
        let r = run(&["params", which]);
        assert_eq!(r.status.code(), Some(0));
        let f = d.join(format!("{which}.toml"));
        std::fs::write(&f, &r.stdout).unwrap();
        let again = run(&["params", which, &format!("--{which}"), f.to_str().unwrap()]);
        assert_eq!(again.stdout, r.stdout, "{which} round-trips");
    }
    let all = String::from_utf8(run(&["params"]).stdout).unwrap();
    assert!(
        all.contains("car_body_mass_kg = 21931.25")
            && all.contains("[ca_mortar]")
            && all.contains("rail_modes_per_bay = 4")
            && all.contains("discretisation = \"finite_element\"")
    );
}

/// Same inputs → bit-identical outputs (only the measured run time differs).
#[test]
fn simulate_is_deterministic() {
    let (a, b) = (tmp("det-a"), tmp("det-b"));
    for d in [&a, &b] {
        let r = run(&[
            "simulate",
            "--amplitude",
            "15",
            "--wavelength",
            "8",
            "--position",
            "5",
            "--speed",
            "350",
            "--out",
            d.to_str().unwrap(),
        ]);
        assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    }
    for f in ["timeseries.csv", "static_fasteners.csv", "static_supports.csv"] {
        assert!(std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(), "{f} differs");
    }
    let strip = |d: &PathBuf| {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
        // The command line names the output folder; the inputs and their hash must agree.
        v["provenance"].as_object_mut().unwrap().remove("command_line");
        v
    };
    assert_eq!(strip(&a), strip(&b));
}

/// A closed pipe ends the program quietly (`slabsettle check p.csv | head -2` used to panic
/// with "failed printing to stdout: Broken pipe", exit 101) and with the verdict's exit code
/// (it used to exit 0 whatever the verdict: this check fails with the coarse solver), and the
/// status line goes to stderr so that stdout holds only the results.
#[test]
fn closed_pipe_ends_quietly_and_status_goes_to_stderr() {
    use std::io::Read;
    use std::process::Stdio;
    let out = tmp("pipe");
    let profile = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/cosine_trough.csv");
    let mut child = bin()
        .args(["check", profile, "--speeds", "200", "--solver", COARSE_SOLVER, "--out", out.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Close our end of the pipe before the program prints (it computes for a while first):
    // its first write meets a closed pipe.
    drop(child.stdout.take().unwrap());
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    let status = child.wait().unwrap();
    assert!(!err.contains("panicked") && !err.contains("Broken pipe"), "{err}");

    let r = run(&[
        "check",
        profile,
        "--speeds",
        "200",
        "--solver",
        COARSE_SOLVER,
        "--force",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(matches!(r.status.code(), Some(0 | 1)), "{}", stderr(&r));
    assert_eq!(status.code(), r.status.code(), "exit {:?} into a closed pipe: {err}", status.code());
    let so = String::from_utf8_lossy(&r.stdout);
    assert!(!so.contains("wrote "), "status lines belong on stderr: {so}");
    assert!(stderr(&r).contains("wrote "), "{}", stderr(&r));
}

/// Exit code 3 (the run failed, the input was valid) for a static equilibrium that does not
/// converge: one Newton iteration cannot settle a 20 mm trough's active set of one-sided
/// supports. Nothing is written.
#[test]
fn static_non_convergence_exits_3() {
    let dir = tmp("static-3");
    let solver = dir.join("solver.toml");
    std::fs::write(&solver, "static_max_iterations = 1\n").unwrap();
    let out = dir.join("o");
    let r =
        run(&["simulate", "--amplitude", "20", "--solver", solver.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let e = stderr(&r);
    assert_eq!(r.status.code(), Some(3), "{e}");
    assert!(e.contains("static equilibrium did not converge after 1 Newton iterations"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(!out.exists(), "a failed run writes nothing");
}

/// A RAYON_NUM_THREADS that is not a thread count is refused like a bad --jobs (rayon would
/// ignore it silently); --jobs, when given, decides.
#[test]
fn a_bad_rayon_num_threads_is_refused() {
    for v in ["abc", "-3", " 2"] {
        let r = bin().args(["params", "vehicle"]).env("RAYON_NUM_THREADS", v).output().unwrap();
        let e = stderr(&r);
        assert_eq!(r.status.code(), Some(2), "{v}: {e}");
        assert!(e.contains("RAYON_NUM_THREADS") && e.contains(&format!("{v:?}")), "{v}: {e}");
    }
    let r = bin().args(["--jobs", "1", "params", "vehicle"]).env("RAYON_NUM_THREADS", "abc").output().unwrap();
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    // Empty and 0 are rayon's "the default".
    for v in ["", "0"] {
        let r = bin().args(["params", "vehicle"]).env("RAYON_NUM_THREADS", v).output().unwrap();
        assert_eq!(r.status.code(), Some(0), "{v:?}: {}", stderr(&r));
    }
}

/// A subgrade far too soft to carry any track is refused before any work, exit 2, naming the
/// field and the accepted range (docs/model.md, "Accepted ranges"). At 1e-6 N/m³ the shared
/// static factorisation was singular (this once panicked, exit 101, then exit 3 "lost its
/// support" after the run had started). Nothing is written.
#[test]
fn a_subgrade_that_cannot_carry_the_track_is_refused() {
    let dir = tmp("soft-subgrade-3");
    let track = dir.join("track.toml");
    std::fs::write(&track, "[subgrade]\nstiffness_n_per_m3 = 1e-6\n").unwrap();
    let out = dir.join("o");
    let r = run(&["simulate", "--track", track.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let e = stderr(&r);
    assert_eq!(r.status.code(), Some(2), "{e}");
    assert!(e.contains("track.subgrade.stiffness_n_per_m3") && e.contains("must lie within 1e6..1e13 N/m³"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(!out.exists(), "a refused input writes nothing");
}

/// Exit code 3 for a numerical blow-up. The stability limit is that of the system linearised
/// with the Hertz springs at the static wheel load; with one rail mode per bay and the
/// lightest wheelset the accepted ranges allow (100 kg per wheel) the explicit step at
/// 0.995 × the limit diverges within 0.011 s, long before the dipped joint at 50 m
/// (measured 2026-12-20; at 0.93 × the limit the run reaches the joint). The message says
/// so and names the settings of the time step; nothing is written. With the paper's modal
/// discretisation (Zhai's explicit step for every body): the finite-element default, whose
/// limit is that of its explicit fasteners, ran this case to the end (measured 2026-12-15).
#[test]
fn numerical_blow_up_exits_3() {
    use slabsettle::model::{TrackParams, VehicleParams};
    use slabsettle::solver::{Model, SolverParams};
    let dir = tmp("blowup-3");
    let (vehicle, solver) = (dir.join("vehicle.toml"), dir.join("solver.toml"));
    std::fs::write(&vehicle, "wheelset_mass_kg = 100.0\n").unwrap();
    std::fs::write(&solver, "discretisation = \"modal\"\nrail_modes_per_bay = 1\n").unwrap();
    let v = VehicleParams { wheelset_mass_kg: 100.0, ..VehicleParams::default() };
    let s = SolverParams {
        discretisation: slabsettle::solver::config::Discretisation::Modal,
        rail_modes_per_bay: 1,
        ..SolverParams::default()
    };
    let (_, limit) = Model::new(v, TrackParams::default(), s).unwrap().stability(true);
    let dt = format!("{:e}", 0.995 * limit);
    let out = dir.join("o");
    let r = run(&[
        "simulate",
        "--vehicle",
        vehicle.to_str().unwrap(),
        "--solver",
        solver.to_str().unwrap(),
        "--speed",
        "350",
        "--dipped-joint",
        "50",
        "--joint-angle",
        "0.05",
        "--dt",
        &dt,
        "--out",
        out.to_str().unwrap(),
    ]);
    let e = stderr(&r);
    assert_eq!(r.status.code(), Some(3), "{e}");
    assert!(e.contains("the run diverged at t =") && e.contains("more than 20 static wheel loads"), "{e}");
    assert!(e.contains("simulate --dt") && e.contains("solver.max_dt_s"), "{e}");
    let t: f64 = e.split("at t = ").nth(1).and_then(|r| r.split(' ').next()).and_then(|v| v.parse().ok()).unwrap();
    assert!(t < 0.05, "diverged at t = {t} s, not in the first steps: {e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(!out.exists(), "a failed run writes nothing");
}

/// `study position` (eight runs in parallel) writes bit-identical files on 1 and 2 threads.
#[test]
fn study_is_bit_identical_across_thread_counts() {
    // The same --out for both runs (the command line is part of the provenance).
    let out = tmp("study-threads").join("o");
    let run = |threads: &str| {
        let _ = std::fs::remove_dir_all(&out);
        let o = bin()
            .env("RAYON_NUM_THREADS", threads)
            .args(["study", "position", "--solver", COARSE_SOLVER, "--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        common::files(&out)
    };
    let (one, two) = (run("1"), run("2"));
    assert!(one.contains_key("study.json") && one.contains_key("study.csv"), "{:?}", one.keys());
    assert_eq!(one.keys().collect::<Vec<_>>(), two.keys().collect::<Vec<_>>());
    for (name, bytes) in &one {
        assert!(bytes == &two[name], "{name} differs between 1 and 2 threads");
    }
}

/// Unix conventions: `-o` for `--out`, `-j` for threads, `--quiet` silences stderr but not the
/// results, `--json` prints summary.json's content on stdout.
#[test]
fn short_flags_quiet_and_json() {
    let out = tmp("json").join("o");
    let o = run(&[
        "-q",
        "simulate",
        "--amplitude",
        "5",
        "--record-every",
        "50",
        "--json",
        "-j",
        "1",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(stderr(&o), "", "--quiet leaves stderr empty");
    let printed: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is JSON");
    let file: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(printed, file, "--json prints summary.json");
    assert!(printed["wheel_load_reduction_max"].as_f64().unwrap() > 0.0);
    // Without --quiet the status line goes to stderr, the table to stdout.
    let o = run(&["simulate", "--amplitude", "5", "--record-every", "50", "--force", "-o", out.to_str().unwrap()]);
    assert!(stderr(&o).contains("wrote "), "{}", stderr(&o));
    assert!(stdout_of(&o).contains("wheel load reduction rate PD"));
    assert_bad_input(&["-j", "0", "simulate"], "--jobs");
}

/// `completions SHELL` and `man` print what clap_complete and clap_mangen make of the CLI.
#[test]
fn completions_and_man_page() {
    let o = run(&["completions", "bash"]);
    assert_eq!(o.status.code(), Some(0));
    let s = stdout_of(&o);
    assert!(s.contains("_slabsettle()") && s.contains("envelope") && s.contains("--wavelengths"), "{s}");
    let o = run(&["man"]);
    assert_eq!(o.status.code(), Some(0));
    let s = stdout_of(&o);
    assert!(s.contains(".TH slabsettle 1") && s.contains("simulate"), "{s}");
    // One page: the subcommands by their own names (no slabsettle-NAME(1) pages are made),
    // and the exit codes.
    assert!(s.contains("\\fBslabsettle check\\fR") && !s.contains("slabsettle-check(1)"), "{s}");
    assert!(s.contains(".SH \"EXIT STATUS\"") && s.contains("Bad input"), "{s}");
    let o = run(&["completions", "tcsh"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("invalid value 'tcsh'"), "{}", stderr(&o));
    // Value enums list their values in the help.
    let h = stdout_of(&run(&["simulate", "--help"]));
    assert!(h.contains("[possible values: german-low, german-high, china-ballastless]"), "{h}");
    assert!(h.contains("Examples:"), "{h}");
    for cmd in ["envelope", "check", "sweep", "merge", "study", "report", "params", "standards", "completions", "man"] {
        let h = stdout_of(&run(&[cmd, "--help"]));
        assert!(h.contains("Examples:\n  slabsettle "), "{cmd} --help has no examples: {h}");
    }
}

/// `check -` reads the profile from standard input, and `--delimiter` its separator: the
/// verdicts equal those of the comma-separated file.
#[test]
fn check_reads_stdin_with_a_delimiter() {
    use std::io::Write;
    let data = |n: &str| format!("{}/tests/data/{n}", env!("CARGO_MANIFEST_DIR"));
    let csv = std::fs::read_to_string(data("cosine_trough.csv")).unwrap();
    let semi = csv.replace(',', ";");
    let args = |out: &str| {
        vec![
            "check".to_string(),
            "--standard".into(),
            "china-hsr".into(),
            "--speeds".into(),
            "300".into(),
            "--offset".into(),
            "0".into(),
            "--json".into(),
            "-o".into(),
            out.into(),
        ]
    };
    let (d1, d2) = (tmp("stdin-a").join("o"), tmp("stdin-b").join("o"));
    let mut a = args(d1.to_str().unwrap());
    a.insert(1, data("cosine_trough.csv"));
    let from_file = bin().args(&a).output().unwrap();
    let mut b = args(d2.to_str().unwrap());
    b.splice(1..1, ["-".to_string(), "--delimiter".into(), ";".into()]);
    let mut child =
        bin().args(&b).stdin(std::process::Stdio::piped()).stdout(std::process::Stdio::piped()).spawn().unwrap();
    child.stdin.take().unwrap().write_all(semi.as_bytes()).unwrap();
    let from_stdin = child.wait_with_output().unwrap();
    assert_eq!(from_file.status.code(), from_stdin.status.code());
    let (x, y): (serde_json::Value, serde_json::Value) =
        (serde_json::from_slice(&from_file.stdout).unwrap(), serde_json::from_slice(&from_stdin.stdout).unwrap());
    let without_provenance = |v: &serde_json::Value| {
        let mut v = v.clone();
        v.as_object_mut().unwrap().remove("provenance");
        v
    };
    assert!(x["all_pass"].is_boolean() && x["dynamic"].is_array(), "{x}");
    assert_eq!(without_provenance(&x), without_provenance(&y), "the verdicts differ between the file and stdin");
    assert_eq!(y["provenance"]["inputs"]["scenario"]["profile_file"], "<stdin>");
    assert_eq!(y["provenance"]["inputs"]["scenario"]["delimiter"], ";");
    // The semicolon file read with the default comma delimiter is refused, naming the header.
    let mut c = args(tmp("stdin-c").join("o").to_str().unwrap());
    c.splice(1..1, ["-".to_string()]);
    let mut child =
        bin().args(&c).stdin(std::process::Stdio::piped()).stderr(std::process::Stdio::piped()).spawn().unwrap();
    child.stdin.take().unwrap().write_all(semi.as_bytes()).unwrap();
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("<stdin>"), "{}", stderr(&o));
    assert_bad_input(&["check", &data("cosine_trough.csv"), "--delimiter", "ab"], "--delimiter");
}
