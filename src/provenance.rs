//! Where a result comes from: the program version, the git commit it was built from, the
//! command line, and the complete effective inputs with a hash of them. Every result file
//! (`summary.json`, `envelope.json`, `check.json`, a study's JSON) carries one, so that a
//! report can be rebuilt from the results alone and a design review can trace every number;
//! each Markdown result ends with the build and the inputs hash ([`Provenance::markdown_footer`]).

use serde::Serialize;

/// Program version (Cargo.toml).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
/// Git commit of the build ("-dirty.<diff hash>" with uncommitted changes; "unknown" outside a checkout).
pub const GIT_COMMIT: &str = env!("SLABSETTLE_GIT_COMMIT");

/// Version and commit in one string: identifies the build.
pub fn build_id() -> String {
    format!("{VERSION}+{GIT_COMMIT}")
}

/// 64-bit FNV-1a of bytes as 16 hex digits: a stable, dependency-free content hash (not
/// cryptographic; it detects changes, it does not authenticate).
pub fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The provenance block of a result file. `inputs` is the complete effective input set as
/// JSON (vehicle, track, solver, standard pack, irregularity and defects, grid …, whatever the
/// command used); `inputs_hash` is [`fnv1a`] of its compact serialisation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Provenance {
    /// Program name.
    pub program: &'static str,
    /// Program version.
    pub version: &'static str,
    /// Git commit of the build.
    pub git_commit: &'static str,
    /// The command line, program name first.
    pub command_line: Vec<String>,
    /// Hash of `inputs`.
    pub inputs_hash: String,
    /// The complete effective inputs.
    pub inputs: serde_json::Value,
}

impl Provenance {
    /// Provenance of a result made from `inputs` by the command line `command_line`.
    pub fn new<T: Serialize>(command_line: Vec<String>, inputs: &T) -> Result<Self, serde_json::Error> {
        let inputs = serde_json::to_value(inputs)?;
        let inputs_hash = fnv1a(serde_json::to_string(&inputs)?.as_bytes());
        Ok(Self { program: "slabsettle", version: VERSION, git_commit: GIT_COMMIT, command_line, inputs_hash, inputs })
    }

    /// The closing line of a Markdown result (`envelope.md`, `check.md`, `study.md`,
    /// `sweep.md`): the build and the hash of the effective inputs, so that a file passed on
    /// alone can be traced; the inputs themselves and the command line are in `json_file`, the
    /// set's commit file. (Not the command line: the same envelope made whole, in shards and
    /// merged, or in a sweep, has the same Markdown.)
    pub fn markdown_footer(&self, json_file: &str) -> String {
        format!(
            "\n---\nMade by {} {} (commit {}); effective inputs hash {}. The inputs themselves and the command line \
             are in `{json_file}`.\n",
            self.program, self.version, self.git_commit, self.inputs_hash
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// FNV-1a reference values (Fowler–Noll–Vo test vectors: "" and "a").
    #[test]
    fn fnv1a_matches_the_reference_vectors() {
        assert_eq!(fnv1a(b""), "cbf29ce484222325");
        assert_eq!(fnv1a(b"a"), "af63dc4c8601ec8c");
    }

    #[test]
    fn the_hash_follows_the_inputs() {
        let a = Provenance::new(vec!["x".into()], &serde_json::json!({"speed_km_h": 300.0})).unwrap();
        let b = Provenance::new(vec!["y".into()], &serde_json::json!({"speed_km_h": 300.0})).unwrap();
        let c = Provenance::new(vec!["x".into()], &serde_json::json!({"speed_km_h": 350.0})).unwrap();
        assert_eq!(a.inputs_hash, b.inputs_hash, "the command line is recorded, not hashed");
        assert_ne!(a.inputs_hash, c.inputs_hash);
        assert!(!a.git_commit.is_empty() && a.version == env!("CARGO_PKG_VERSION"));
        let f = a.markdown_footer("x.json");
        assert!(f.contains(&a.inputs_hash) && f.contains(GIT_COMMIT) && f.contains(VERSION) && f.contains("`x.json`"));
    }
}
