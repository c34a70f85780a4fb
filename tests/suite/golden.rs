//! The shipped cases keep their bits: the UCS case (`cases/ucs.toml`, 60 x 120 mm) at
//! h = 2.5 mm, run by the `fdem` binary, writes the same `series.csv` and the same saved
//! state (`--save-state`), byte for byte, as when the hashes below were taken (on 1
//! thread here, so that the other tests have the other core; 2 threads give the same
//! bits). A study run over several commits (docs/digests.md) is one study only while
//! this holds: a change that moves these bits on purpose (a new law, a fixed bug) says
//! so in its commit, takes the new hashes from this test's message, and restarts the
//! studies whose runs it moves. A new case key must leave them alone at its default.
//!
//! About 55 s on one core (161 964 steps of 2 824 triangles).

use sha2::{Digest, Sha256};
use std::path::Path;
use std::process::Command;

const FDEM: &str = env!("CARGO_BIN_EXE_fdem");

/// SHA-256 of `series.csv`.
const SERIES_SHA256: &str = "f371537cef4b9c4fecea8627a1a564cf418d408e2e99614d5d5cc63f9ad1c5f7";
/// SHA-256 of the state saved at the end (`fdem run --save-state`).
const STATE_SHA256: &str = "70862aa4678a519c31b43d93de13473f3bbe39bca34676da5e6835a2cbd90514";

fn sha256(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[test]
fn ucs_at_2_5_mm_keeps_its_series_and_state_byte_for_byte() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("run");
    let state = dir.path().join("state.bin");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let status = Command::new(FDEM)
        .args([
            "run",
            "cases/ucs.toml",
            "--element-size",
            "2.5e-3",
            "--threads",
            "1",
        ])
        .args(["--quiet", "--no-netcdf", "--out"])
        .arg(&out)
        .arg("--save-state")
        .arg(&state)
        .current_dir(root)
        .status()
        .expect("fdem starts");
    assert!(status.success(), "fdem run failed: {status}");
    let (series, saved) = (sha256(&out.join("series.csv")), sha256(&state));
    assert_eq!(
        (series.as_str(), saved.as_str()),
        (SERIES_SHA256, STATE_SHA256),
        "the 2.5 mm UCS run no longer gives the committed bits (series.csv, saved state): \
         new hashes series {series}, state {saved}"
    );
}
