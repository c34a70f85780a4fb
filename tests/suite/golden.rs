//! The shipped cases keep their bits: the UCS case (`cases/ucs.toml`, 60 x 120 mm) at
//! h = 2.5 mm, run by the `fdem` binary, writes the same `series.csv` (its first 24
//! columns: the confinement's four came after) and the same saved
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

/// SHA-256 of `series.csv` in its first 24 columns (the columns before the confinement's
/// four, which came later: [`first_columns`]).
const SERIES_SHA256: &str = "f371537cef4b9c4fecea8627a1a564cf418d408e2e99614d5d5cc63f9ad1c5f7";
/// SHA-256 of the state saved at the end (`fdem run --save-state`).
const STATE_SHA256: &str = "70862aa4678a519c31b43d93de13473f3bbe39bca34676da5e6835a2cbd90514";

/// The columns of `series.csv` the hash covers.
const HASHED_COLUMNS: usize = 24;

fn sha256(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    hex(&bytes)
}

fn hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The text of `series.csv` in its first [`HASHED_COLUMNS`] columns, line by line: the
/// bytes the file had before the confinement's columns were appended (a later column's
/// value cannot change an earlier one's bits).
fn first_columns(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut out = String::new();
    for line in text.lines() {
        let fields: Vec<&str> = line.split(',').collect();
        assert!(
            fields.len() >= HASHED_COLUMNS,
            "a short line in series.csv: {line}"
        );
        out.push_str(&fields[..HASHED_COLUMNS].join(","));
        out.push('\n');
    }
    out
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
    let series = hex(first_columns(&out.join("series.csv")).as_bytes());
    let saved = sha256(&state);
    assert_eq!(
        (series.as_str(), saved.as_str()),
        (SERIES_SHA256, STATE_SHA256),
        "the 2.5 mm UCS run no longer gives the committed bits (series.csv, saved state): \
         new hashes series {series}, state {saved}"
    );
}
