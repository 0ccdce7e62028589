//! Records the git commit the binary is built from (`SLABSETTLE_GIT_COMMIT`): the full hash,
//! with "-dirty.<hash of the uncommitted diff>" when tracked files had uncommitted changes at
//! build time (so two different dirty builds of one commit are told apart, and a dirty build
//! is reproducible from the commit plus that diff), or "unknown" outside a git checkout (or
//! without git). Every result file carries it.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let o = Command::new("git").args(args).output().ok()?;
    o.status.success().then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

/// 64-bit FNV-1a as hex (the same hash as `provenance::fnv1a`).
fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

fn main() {
    let commit = match git(&["rev-parse", "HEAD"]) {
        Some(h) if !h.is_empty() => {
            // Tracked files only: untracked scratch files do not make a build dirty.
            match git(&["diff", "HEAD"]) {
                Some(d) if !d.is_empty() => format!("{h}-dirty.{}", fnv1a(d.as_bytes())),
                _ => h,
            }
        }
        _ => "unknown".to_string(),
    };
    println!("cargo:rustc-env=SLABSETTLE_GIT_COMMIT={commit}");
    // Rebuild when HEAD moves (a commit, a checkout) or the index changes (git add).
    for p in ["HEAD", "index", "packed-refs"] {
        if let Some(path) = git(&["rev-parse", "--git-path", p]) {
            println!("cargo:rerun-if-changed={path}");
        }
    }
    if let Some(r) = git(&["symbolic-ref", "-q", "HEAD"]) {
        if let Some(path) = git(&["rev-parse", "--git-path", &r]) {
            println!("cargo:rerun-if-changed={path}");
        }
    }
    // Edits to what is compiled change the dirty diff: rerun then too (cargo scans folders).
    for p in ["build.rs", "Cargo.toml", "src", "standards"] {
        println!("cargo:rerun-if-changed={p}");
    }
}
