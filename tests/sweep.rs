//! `slabsettle sweep`: a combination equals the plain envelope with the same inputs, byte for
//! byte; the summary lists every combination; a resumed sweep recomputes nothing; shards
//! joined by `--resume` give the unsharded summary; an existing sweep is not replaced unasked.

mod common;

use std::path::Path;
use std::process::Command;

use common::tmp;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slabsettle"))
}

fn run(args: &[&str], dir: &Path) -> std::process::Output {
    let o = bin().args(args).current_dir(dir).output().unwrap();
    o
}

fn ok(o: &std::process::Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// The grid of every envelope here: 300 km/h, λ 20 m, position 1, bracket 0–30 mm, with the
/// coarse solver (CI time; the plain envelope below uses it too).
fn campaign() -> String {
    format!(
        "[envelope]\nsolver = {:?}\nspeeds_km_h = [300]\nwavelengths_m = [20]\npositions = [1]\namp_max_mm = 30\n\
         scan_step_mm = 0.25\n\n[vary]\ntrack.fastener.stiffness_n_per_m = [4e7, 6e7]\n",
        common::COARSE_SOLVER
    )
}

#[test]
fn a_combination_is_the_plain_envelope_and_the_summary_lists_them_all() {
    let dir = tmp("sweep");
    std::fs::write(dir.join("c.toml"), campaign()).unwrap();
    ok(&run(&["sweep", "c.toml", "-o", "out", "-q"], &dir));
    // 6e7 N/m is the default fastener stiffness: combination 2 is the plain envelope (same solver file).
    ok(&run(
        &[
            "envelope",
            "--speeds",
            "300",
            "--wavelengths",
            "20",
            "--positions",
            "1",
            "--amp-max",
            "30",
            // As the campaign's scan_step_mm (a coarser near-limit scan than the default, for
            // CI time; the byte-for-byte comparison below also shows that the key is honoured).
            "--scan-step",
            "0.25",
            "--solver",
            common::COARSE_SOLVER,
            "-o",
            "plain",
            "-q",
        ],
        &dir,
    ));
    let read = |p: &str| std::fs::read(dir.join(p)).unwrap();
    for f in ["envelope.csv", "design_table.csv", "envelope.md"] {
        assert!(read(&format!("plain/{f}")) == read(&format!("out/002/{f}")), "{f} differs from the plain envelope");
    }
    let json = |p: &str| {
        let mut v: serde_json::Value = serde_json::from_slice(&read(p)).unwrap();
        v["provenance"].as_object_mut().unwrap().remove("command_line");
        v
    };
    assert_eq!(json("plain/envelope.json"), json("out/002/envelope.json"), "envelope.json beyond the command line");
    // Combination 1 is another track: its fastener forces differ.
    let csv1 = String::from_utf8(read("out/001/envelope.csv")).unwrap();
    assert_ne!(csv1, String::from_utf8(read("out/002/envelope.csv")).unwrap());
    let track1 = String::from_utf8(read("out/001/track.toml")).unwrap();
    assert!(track1.contains("stiffness_n_per_m = 40000000.0"), "{track1}");

    // The summary: one row per combination and design value, the varied path as a column.
    let sweep_csv = String::from_utf8(read("out/sweep.csv")).unwrap();
    let lines: Vec<&str> = sweep_csv.lines().collect();
    assert_eq!(lines[0], "combination,folder,track.fastener.stiffness_n_per_m,speed_km_h,wavelength_m,a_star_mm,status,position,governing");
    assert_eq!(lines.len(), 3, "{sweep_csv}");
    let plain_design = String::from_utf8(read("plain/design_table.csv")).unwrap();
    let a_star = plain_design.lines().nth(1).unwrap().split(',').nth(1).unwrap().to_string();
    assert!(lines[2].starts_with(&format!("2,002,60000000.0,300,20,{a_star},converged,1,")), "{}", lines[2]);
    let sj: serde_json::Value = serde_json::from_slice(&read("out/sweep.json")).unwrap();
    assert_eq!(sj["format"], "slabsettle-sweep");
    assert_eq!(sj["combinations"].as_array().unwrap().len(), 2);
    assert_eq!(sj["combinations"][1]["inputs_hash"], json("plain/envelope.json")["provenance"]["inputs_hash"]);
    assert!(dir.join("out/chart-01.svg").exists());
    assert!(String::from_utf8(read("out/sweep.md")).unwrap().contains("| 2 | 002 | 60000000.0 |"));

    // Not replaced unasked.
    let o = run(&["sweep", "c.toml", "-o", "out", "-q"], &dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("already holds a sweep"));

    // Resumed: nothing is recomputed (the journals do not grow) and the summary is the same.
    let journals = |d: &str| (read(&format!("{d}/001/journal.jsonl")), read(&format!("{d}/002/journal.jsonl")));
    let before = journals("out");
    ok(&run(&["sweep", "c.toml", "-o", "out", "--resume", "-q"], &dir));
    assert!(journals("out") == before, "a resumed sweep recomputed points");
    assert!(read("out/sweep.csv") == sweep_csv.as_bytes());

    // Two shards, then --resume on the joined folder: the same summary, no recomputation.
    for s in ["1/2", "2/2"] {
        let o = run(&["sweep", "c.toml", "-o", "sharded", "--shard", s, "-q"], &dir);
        ok(&o);
        if s == "1/2" {
            assert!(!dir.join("sharded/002").exists(), "shard 1/2 computed combination 2");
            assert!(!dir.join("sharded/sweep.csv").exists(), "a shard wrote the summary");
        }
    }
    let before = journals("sharded");
    ok(&run(&["sweep", "c.toml", "-o", "sharded", "--resume", "-q"], &dir));
    assert!(journals("sharded") == before);
    let strip = |s: &str| s.replace("sharded", "out");
    assert_eq!(strip(&String::from_utf8(read("sharded/sweep.csv")).unwrap()), sweep_csv);
    for c in ["001", "002"] {
        assert!(read(&format!("sharded/{c}/envelope.csv")) == read(&format!("out/{c}/envelope.csv")));
    }

    // A sweep whose journals are gone (as in a committed one) has nothing to resume: refused,
    // and nothing is removed (it once removed the summary, then failed in the first combination).
    std::fs::remove_file(dir.join("sharded/001/journal.jsonl")).unwrap();
    let o = run(&["sweep", "c.toml", "-o", "sharded", "--resume", "-q"], &dir);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("combination 001") && e.contains("no journal.jsonl"), "{e}");
    assert!(dir.join("sharded/sweep.csv").exists() && dir.join("sharded/001/envelope.json").exists());

    // A resume with a changed campaign is refused before anything changes: a varied value
    // (its track.toml would differ) or the grid (the journals belong to other inputs). It once
    // removed the summary and rewrote a combination's track.toml, then refused.
    let files = |d: &str| common::files(&dir.join(d));
    let subfiles = |d: &str| [files(d), files(&format!("{d}/001")), files(&format!("{d}/002"))];
    let before = subfiles("out");
    for (name, changed) in [
        ("c2.toml", campaign().replace("[4e7, 6e7]", "[4e7, 5e7]")),
        ("c3.toml", campaign().replace("amp_max_mm = 30", "amp_max_mm = 25")),
    ] {
        std::fs::write(dir.join(name), changed).unwrap();
        let o = run(&["sweep", name, "-o", "out", "--resume", "-q"], &dir);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {e}");
        assert!(e.contains("combination 00"), "{name}: {e}");
        assert!(subfiles("out") == before, "{name}: the sweep was changed before the refusal");
    }
    // Nor does a sweep share a folder with another command's results.
    let o = run(&["sweep", "c.toml", "-o", "out/001", "--force", "-q"], &dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot share a folder"));
}

/// A forced sweep whose second combination fails (the static state cannot converge in one
/// Newton iteration: exit 3) leaves the earlier campaign as it was, every file byte for byte:
/// its summary and combination folders are put aside while it runs and put back. Before, the
/// first combination was replaced, the second's inputs rewritten beside its old results, and
/// the summary removed.
#[test]
fn a_failed_forced_sweep_leaves_the_earlier_campaign() {
    let dir = tmp("sweep-force-fails");
    let head = format!(
        "[envelope]\nsolver = {:?}\nspeeds_km_h = [300]\nwavelengths_m = [20]\npositions = [1]\namp_max_mm = 30\n\
         tol_mm = 1\n\n[vary]\n",
        common::COARSE_SOLVER
    );
    std::fs::write(dir.join("good.toml"), format!("{head}solver.static_max_iterations = [50, 60]\n")).unwrap();
    std::fs::write(dir.join("bad.toml"), format!("{head}solver.static_max_iterations = [50, 1]\n")).unwrap();
    ok(&run(&["sweep", "good.toml", "-o", "out", "-q"], &dir));
    fn files(d: &Path, into: &mut Vec<(String, Vec<u8>)>) {
        for e in std::fs::read_dir(d).unwrap().map(|e| e.unwrap()) {
            if e.path().is_dir() {
                files(&e.path(), into);
            } else {
                into.push((e.path().display().to_string(), std::fs::read(e.path()).unwrap()));
            }
        }
    }
    let snapshot = || {
        let mut v = Vec::new();
        files(&dir.join("out"), &mut v);
        v.sort();
        v
    };
    // A file of the user's in a combination folder is not part of the set: it stays.
    std::fs::write(dir.join("out/001/notes.txt"), "keep").unwrap();
    let before = snapshot();
    assert!(before.iter().any(|(n, _)| n.ends_with("sweep.json")) && before.len() > 10);
    let names = |v: &[(String, Vec<u8>)]| v.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
    // A shard that fails puts its combination back and leaves the summary, which still
    // describes the campaign.
    let o = run(&["sweep", "bad.toml", "-o", "out", "-q", "--force", "--shard", "2/2"], &dir);
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    let after = snapshot();
    assert_eq!(names(&after), names(&before), "the same files, the summary and its chart too");
    assert!(after == before, "every file as before");
    let o = run(&["sweep", "bad.toml", "-o", "out", "-q", "--force"], &dir);
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("combination 002"), "{err}");
    // Combination 001 was computed anew before 002 failed: its points are kept beside the
    // earlier set, under a name of their own (002 finished none: nothing is kept there).
    let failed = dir.join("out/001/journal.failed.jsonl");
    assert!(err.contains("the earlier results were put back") && err.contains("journal.failed.jsonl"), "{err}");
    let kept = std::fs::read_to_string(&failed).unwrap();
    assert_eq!(kept.lines().count(), 2, "its header and its one point: {kept}");
    std::fs::remove_file(&failed).unwrap();
    let after = snapshot();
    assert_eq!(names(&after), names(&before), "the same files, nothing left aside");
    assert!(after == before, "every file as before");
    // A forced sweep of more combinations than the earlier campaign had: the folder it made
    // goes when it fails, so that the earlier campaign can still be resumed.
    std::fs::write(dir.join("one.toml"), format!("{head}solver.static_max_iterations = [50]\n")).unwrap();
    ok(&run(&["sweep", "one.toml", "-o", "one", "-q"], &dir));
    let o = run(&["sweep", "bad.toml", "-o", "one", "-q", "--force"], &dir);
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!dir.join("one/002").exists(), "the new combination's folder is left behind");
    std::fs::remove_file(dir.join("one/001/journal.failed.jsonl")).unwrap();
    ok(&run(&["sweep", "one.toml", "-o", "one", "-q", "--resume"], &dir));
    // A forced sweep that succeeds replaces the sets, keeps the user's file and leaves nothing
    // aside.
    ok(&run(&["sweep", "good.toml", "-o", "out", "-q", "--force"], &dir));
    assert_eq!(std::fs::read_to_string(dir.join("out/001/notes.txt")).unwrap(), "keep");
    let left = snapshot();
    assert!(!left.iter().any(|(n, _)| n.contains(".replaced")), "{:?}", left.iter().map(|x| &x.0).collect::<Vec<_>>());
    // A shard of another campaign that succeeds puts the summary aside for good: it never comes
    // back over the combination the shard replaced; the unsharded resume that writes the new
    // summary removes it.
    std::fs::write(dir.join("other.toml"), format!("{head}solver.static_max_iterations = [55, 60]\n")).unwrap();
    ok(&run(&["sweep", "other.toml", "-o", "out", "-q", "--force", "--shard", "1/2"], &dir));
    assert!(!dir.join("out/sweep.json").exists() && dir.join("out/.replaced-by-sweep/sweep.json").exists());
    let o = run(&["sweep", "good.toml", "-o", "out", "-q"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!dir.join("out/sweep.json").exists(), "the earlier summary came back over a replaced combination");
    ok(&run(&["sweep", "other.toml", "-o", "out", "-q", "--force", "--shard", "2/2"], &dir));
    ok(&run(&["sweep", "other.toml", "-o", "out", "-q", "--resume"], &dir));
    assert!(dir.join("out/sweep.json").exists() && !dir.join("out/.replaced-by-sweep").exists());
}
