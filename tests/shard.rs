//! Envelopes larger than one machine: `envelope --shard I/N` computes a deterministic subset of
//! the grid into its own folder; `merge` checks that the shards belong to one envelope and
//! cover its grid exactly once, and writes the result set of an unsharded run.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::tmp;

const GRID: &[&str] = &[
    "--speeds",
    "300",
    "--wavelengths",
    "20,30",
    "--positions",
    "1,2",
    "--amp-max",
    "30",
    "--max-step",
    "5",
    "--scan-step",
    "0.25",
    // The coarse solver (CI time): shards and the unsharded run use the same settings.
    "--solver",
    common::COARSE_SOLVER,
    "-q",
];

fn run(args: &[&str], extra: &[&str], out: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_slabsettle")).args(args).args(extra).arg("-o").arg(out).output().unwrap()
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Refused with exit 2, the message naming `needle`, nothing written.
fn refused(o: &Output, needle: &str, out: &Path) {
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains(needle), "expected `{needle}` in: {e}");
    assert!(!out.exists(), "nothing may be written");
}

#[test]
fn three_shards_merged_equal_the_unsharded_envelope() {
    let d = tmp("shards");
    let full = d.join("full");
    ok(&run(&["envelope", "--tol", "1"], GRID, &full));
    let shard = |i: usize, tol: &str| {
        let out = d.join(format!("s{i}-{tol}"));
        ok(&run(&["envelope", "--tol", tol, "--shard", &format!("{i}/3")], GRID, &out));
        out
    };
    let s: Vec<_> = (1..=3).map(|i| shard(i, "1")).collect();
    // Each shard holds its interleaved subset: points 0 and 3, 1, 2 of the 4.
    let counts: Vec<usize> = s
        .iter()
        .map(|p| {
            let j: serde_json::Value = serde_json::from_slice(&std::fs::read(p.join("shard.json")).unwrap()).unwrap();
            j["points"].as_array().unwrap().len()
        })
        .collect();
    assert_eq!(counts, vec![2, 1, 1]);
    let merged = d.join("merged");
    let args: Vec<&str> = ["merge"].into_iter().chain(s.iter().map(|p| p.to_str().unwrap())).collect();
    ok(&run(&args, &[], &merged));
    for f in ["envelope.csv", "design_table.csv", "envelope.md"] {
        assert!(
            std::fs::read(full.join(f)).unwrap() == std::fs::read(merged.join(f)).unwrap(),
            "{f} differs from the unsharded run"
        );
    }
    // envelope.json: byte for byte but for the command line in its provenance.
    let read = |p: &Path| {
        let mut v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(p.join("envelope.json")).unwrap()).unwrap();
        v["provenance"].as_object_mut().unwrap().remove("command_line");
        v
    };
    assert_eq!(read(&full), read(&merged));
    // Refusals, each naming the culprit, nothing written.
    let (a, b, c) = (s[0].to_str().unwrap(), s[1].to_str().unwrap(), s[2].to_str().unwrap());
    let o = d.join("x1");
    refused(&run(&["merge", a, b], &[], &o), "missing shard(s) 3 of 3", &o);
    let o = d.join("x2");
    refused(&run(&["merge", a, a, c], &[], &o), "overlapping shards", &o);
    let foreign = shard(2, "0.5");
    let o = d.join("x3");
    refused(&run(&["merge", a, foreign.to_str().unwrap(), c], &[], &o), "foreign shards are not merged", &o);
    let o = d.join("x4");
    refused(&run(&["merge", a, d.to_str().unwrap(), c], &[], &o), "a shard folder?", &o);
    let o = d.join("x5");
    refused(&run(&["envelope", "--shard", "4/3"], GRID, &o), "--shard must be I/N", &o);
    // A shard file whose shard count was edited (it once panicked at usize::MAX, and listed a
    // million missing shards in 7.9 MB at 1 000 000).
    for count in ["18446744073709551615", "1000000", "0"] {
        let edited = d.join(format!("edited-{count}"));
        std::fs::create_dir_all(&edited).unwrap();
        let mut j: serde_json::Value =
            serde_json::from_slice(&std::fs::read(s[0].join("shard.json")).unwrap()).unwrap();
        j["shard_count"] = serde_json::from_str(count).unwrap();
        std::fs::write(edited.join("shard.json"), serde_json::to_string(&j).unwrap()).unwrap();
        let o = d.join(format!("x6-{count}"));
        let r = run(&["merge", edited.to_str().unwrap()], &[], &o);
        refused(&r, &format!("shard_count {count} must be 1..=4"), &o);
        assert!(r.stderr.len() < 2000, "{} bytes of message", r.stderr.len());
    }
    // A shard whose point contradicts the standard (a governing criterion the pack lacks).
    let spoiled = d.join("spoiled");
    std::fs::create_dir_all(&spoiled).unwrap();
    let mut j: serde_json::Value = serde_json::from_slice(&std::fs::read(s[0].join("shard.json")).unwrap()).unwrap();
    j["points"][0]["governing"] = "colour".into();
    std::fs::write(spoiled.join("shard.json"), j.to_string()).unwrap();
    let o = d.join("x6");
    let out = run(&["merge", spoiled.to_str().unwrap(), b, c], &[], &o);
    refused(&out, "governing = \"colour\"", &o);
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("spoiled") && e.contains("shard.json") && e.contains("point 0"), "{e}");
    // A shard whose count of added base sections was edited: the inputs give another.
    let added = d.join("added");
    std::fs::create_dir_all(&added).unwrap();
    let mut j: serde_json::Value = serde_json::from_slice(&std::fs::read(s[0].join("shard.json")).unwrap()).unwrap();
    j["base_sections_added"] = 5.into();
    std::fs::write(added.join("shard.json"), j.to_string()).unwrap();
    let o = d.join("x7");
    refused(&run(&["merge", added.to_str().unwrap(), b, c], &[], &o), "base_sections_added is 5", &o);
    // A merge does not replace past results unasked.
    let o = run(&args, &[], &merged);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    // Nor is a shard folder a place for the merge, even with --force.
    let shard_before = std::fs::read(s[0].join("shard.json")).unwrap();
    let o = run(&args, &["--force"], &s[0]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("is one of the shard folders being merged"), "{e}");
    assert!(std::fs::read(s[0].join("shard.json")).unwrap() == shard_before, "the shard is untouched");
    assert!(!s[0].join("envelope.json").exists(), "no merged results beside the shard");
    // Nor does a resume: the merged folder has no journal to continue, and its results stay
    // as they are (a resume once deleted them and started again), as a whole and as a shard.
    let before: Vec<Vec<u8>> = ["envelope.json", "envelope.csv", "design_table.csv", "envelope.md"]
        .iter()
        .map(|f| std::fs::read(merged.join(f)).unwrap())
        .collect();
    for extra in [&["--resume"][..], &["--resume", "--shard", "1/3"][..]] {
        let o = run(&["envelope", "--tol", "1"], &[GRID, extra].concat(), &merged);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {e}");
        assert!(e.contains("--resume") && e.contains("no journal.jsonl") && e.contains("--force"), "{e}");
        let after: Vec<Vec<u8>> = ["envelope.json", "envelope.csv", "design_table.csv", "envelope.md"]
            .iter()
            .map(|f| std::fs::read(merged.join(f)).unwrap())
            .collect();
        assert!(after == before, "{extra:?}: the merged results must be untouched");
        assert!(!merged.join("journal.jsonl").exists() && !merged.join("shard.json").exists());
    }
    // Merged with --force over an envelope that has a journal: the journal goes with the
    // results it replaces (a --resume once continued it over the merged set).
    assert!(full.join("journal.jsonl").exists());
    ok(&run(&args, &["--force"], &full));
    assert!(!full.join("journal.jsonl").exists(), "a stale journal stays beside the merged results");
    // `merge --report` into a folder whose simulation disagrees with the shards' inputs: refused
    // before anything is written (it wrote the merged results, then refused the report).
    let mixed = d.join("mixed");
    let vehicle = d.join("r45.toml");
    std::fs::write(&vehicle, "wheel_radius_m = 0.45\n").unwrap();
    ok(&run(
        &["simulate", "--amplitude", "5", "--record-every", "50", "--solver", common::COARSE_SOLVER, "-q"],
        &["--vehicle", vehicle.to_str().unwrap()],
        &mixed,
    ));
    let r = run(&args, &["--report"], &mixed);
    let e = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{e}");
    assert!(e.contains("--report") && e.contains("wheel_radius_m"), "{e}");
    assert!(!mixed.join("envelope.json").exists() && !mixed.join("envelope.csv").exists(), "merged results written");
    // Nor does a merge go, unasked, into a folder holding only a shard file.
    let lone = d.join("lone");
    std::fs::create_dir_all(&lone).unwrap();
    std::fs::copy(s[1].join("shard.json"), lone.join("shard.json")).unwrap();
    let o = run(&args, &[], &lone);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("(shard.json)"), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A grid whose troughs need a base section more than the track has (λ 30 m at position 8):
/// the shards record the extended track, and `merge` takes them (it once refused every such
/// shard, the default grid's among them, as edited). `merge --verify all` then certifies the
/// joined envelope exactly as the unsharded `envelope --verify all` does, byte for byte but
/// for the command line.
#[test]
fn shards_of_an_extended_track_merge_and_verify_as_the_unsharded_run() {
    const EXTENDED: &[&str] = &[
        "--speeds",
        "350",
        "--wavelengths",
        "30",
        "--positions",
        "1,8",
        "--amp-max",
        "2",
        "--tol",
        "1",
        "--scan-step",
        "0",
        "--solver",
        common::COARSE_SOLVER,
        "-q",
    ];
    let d = tmp("extended");
    let full = d.join("full");
    ok(&run(&["envelope", "--verify", "all"], EXTENDED, &full));
    let s: Vec<_> = (1..=2)
        .map(|i| {
            let out = d.join(format!("s{i}"));
            ok(&run(&["envelope", "--shard", &format!("{i}/2")], EXTENDED, &out));
            out
        })
        .collect();
    let merged = d.join("merged");
    let args: Vec<&str> =
        ["merge", "--verify", "all"].into_iter().chain(s.iter().map(|p| p.to_str().unwrap())).collect();
    ok(&run(&args, &["-q"], &merged));
    let read = |p: &Path| {
        let mut v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(p.join("envelope.json")).unwrap()).unwrap();
        v["provenance"].as_object_mut().unwrap().remove("command_line");
        v
    };
    let j = read(&merged);
    assert_eq!(j["model"]["base_sections_added"], 1, "{}", j["model"]);
    assert_eq!(j["model"]["base_sections"], 9, "the default 8 and the one added");
    assert_eq!(j["verification"]["points"].as_array().unwrap().len(), 2);
    assert_eq!(read(&full), j);
    for f in ["envelope.csv", "design_table.csv", "envelope.md"] {
        assert!(
            std::fs::read(full.join(f)).unwrap() == std::fs::read(merged.join(f)).unwrap(),
            "{f} differs from the unsharded run"
        );
    }
}
