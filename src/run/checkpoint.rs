//! Checkpoint files of a run: what a stopped run needs to go on, in one versioned,
//! checksummed file in the run's folder, written atomically, with the one before it kept.
//!
//! A checkpoint holds the identity of the run it belongs to ([`Identity`]: the solver's
//! version, a fingerprint of the case, the element size, the mesh's counts) and named
//! sections of bytes that the run driver fills (the solver's saved state, the driver's own
//! state). The file is
//!
//! ```text
//! b"FDEMCKPT" | format version (u32 LE) | body length (u64 LE) | body | checksum (u64 LE)
//! ```
//!
//! with the body the bincode of `(Identity, sections)` and the checksum 64-bit FNV-1a over
//! everything before it. Reading checks, in order, the magic, the format version, the
//! length (a truncated file), the checksum (a damaged file), and only then decodes the
//! body; [`load_latest`] then holds the identity against the run's and falls back to the
//! checkpoint before when the last one is refused, naming every refusal.
//!
//! Writing ([`write_atomic`]): the new checkpoint goes to `checkpoint.tmp`, is flushed to
//! disk (fsync), the current `checkpoint` becomes `checkpoint.prev`, the new file is
//! renamed to `checkpoint`, and the folder is flushed. A process killed at any moment
//! leaves a complete `checkpoint` or a complete `checkpoint.prev`.

use bincode::Options;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// First bytes of a checkpoint file.
pub const MAGIC: &[u8; 8] = b"FDEMCKPT";

/// The layout version of the file: a checkpoint of another version is refused.
pub const FORMAT_VERSION: u32 = 1;

/// The last checkpoint, the one before it, and the one being written.
pub const CURRENT: &str = "checkpoint";
pub const PREVIOUS: &str = "checkpoint.prev";
pub const TEMPORARY: &str = "checkpoint.tmp";
/// The run's own record (how it was started: the case as run), written by `fdem run` at
/// the start; a resume takes the run from it and refuses a checkpoint of another run.
pub const RECORD: &str = "checkpoint.json";

/// Bytes of the fixed parts: magic, version, body length, checksum.
const HEAD: usize = 8 + 4 + 8;
const TAIL: usize = 8;

/// What a checkpoint must match to continue a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Identity {
    /// the solver's version (`fdem` crate version)
    pub solver_version: String,
    /// FNV-1a of the case as parsed ([`case_fingerprint`])
    pub case_fingerprint: u64,
    /// element size the mesh was made with [m]
    pub element_size: f64,
    pub triangles: u64,
    pub joints: u64,
}

impl Identity {
    /// Why a checkpoint of identity `self` cannot continue the run of identity `run`, or
    /// `None` when it can.
    pub fn mismatch(&self, run: &Identity) -> Option<String> {
        if self.solver_version != run.solver_version {
            return Some(format!(
                "it was written by fdem {}, this is fdem {}",
                self.solver_version, run.solver_version
            ));
        }
        if self.case_fingerprint != run.case_fingerprint {
            return Some(format!(
                "it is of another case (case fingerprint {:016x}, this run's {:016x})",
                self.case_fingerprint, run.case_fingerprint
            ));
        }
        if self.element_size.to_bits() != run.element_size.to_bits() {
            return Some(format!(
                "it is of element size {:e} m, this run's is {:e} m",
                self.element_size, run.element_size
            ));
        }
        if (self.triangles, self.joints) != (run.triangles, run.joints) {
            return Some(format!(
                "its mesh has {} triangles and {} joints, this run's {} and {}",
                self.triangles, self.joints, run.triangles, run.joints
            ));
        }
        None
    }
}

impl Identity {
    /// The identity of a run of `case` on `solver`'s mesh with this fdem.
    pub fn of_run(case: &crate::setup::case::Case, solver: &crate::solver::Solver) -> Identity {
        Identity {
            solver_version: env!("CARGO_PKG_VERSION").to_string(),
            case_fingerprint: case_fingerprint(case),
            element_size: case.mesh.element_size,
            triangles: solver.n_triangles() as u64,
            joints: solver.n_joints() as u64,
        }
    }
}

/// The first checkpoint of `dir` that reads ([`CURRENT`], else [`PREVIOUS`]), before any
/// identity is known (a resume takes its case from it), and the file it came from.
pub fn read_first(dir: &Path) -> Result<(Checkpoint, PathBuf), CheckpointError> {
    let mut reasons = Vec::new();
    for (path, read) in candidates(dir) {
        match read {
            Ok(ck) => return Ok((ck, path)),
            Err(e) => reasons.push(e.to_string()),
        }
    }
    if reasons.is_empty() {
        reasons.push(format!("neither {CURRENT} nor {PREVIOUS} exists"));
    }
    Err(CheckpointError::NoneUsable {
        dir: dir.to_path_buf(),
        reasons,
    })
}

/// The checkpoint files of `dir` that exist, newest first ([`CURRENT`], [`PREVIOUS`]),
/// each read as it is reached.
fn candidates(
    dir: &Path,
) -> impl Iterator<Item = (PathBuf, Result<Checkpoint, CheckpointError>)> + '_ {
    [CURRENT, PREVIOUS]
        .into_iter()
        .map(|name| dir.join(name))
        .filter(|path| path.exists())
        .map(|path| {
            let read = Checkpoint::read(&path);
            (path, read)
        })
}

/// Whether `dir` holds a checkpoint file (good or not).
pub fn exists_in(dir: &Path) -> bool {
    [CURRENT, PREVIOUS].iter().any(|n| dir.join(n).exists())
}

/// A fingerprint of a case as parsed (its JSON form, so that comments, layout and key
/// order of the file do not count): 64-bit FNV-1a.
pub fn case_fingerprint(case: &crate::setup::case::Case) -> u64 {
    // a case always serialises (plain numbers, strings and tables)
    let text = serde_json::to_string(case).unwrap_or_default();
    fnv1a(text.as_bytes())
}

pub use crate::setup::gmsh::fnv1a;

/// A checkpoint: the identity of its run and named sections of bytes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    pub identity: Identity,
    pub sections: Vec<(String, Vec<u8>)>,
}

/// Why a checkpoint file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("cannot read or write the checkpoint {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path} is not an fdem checkpoint (no FDEMCKPT header)")]
    NotACheckpoint { path: PathBuf },
    #[error(
        "{path} is a checkpoint of format version {found}; this fdem reads version {expected}"
    )]
    Version {
        path: PathBuf,
        found: u32,
        expected: u32,
    },
    #[error("{path} is truncated: {have} bytes, its header needs {need}")]
    Truncated { path: PathBuf, have: u64, need: u64 },
    #[error("{path} is damaged: its checksum does not match its contents")]
    Damaged { path: PathBuf },
    #[error("{path} cannot be decoded: {detail}")]
    Corrupt { path: PathBuf, detail: String },
    #[error("{path} belongs to another run: {why}")]
    Foreign { path: PathBuf, why: String },
    #[error("{path} has no section '{name}'")]
    MissingSection { path: PathBuf, name: String },
    #[error("no usable checkpoint in {dir}: {}", reasons.join("; "))]
    NoneUsable { dir: PathBuf, reasons: Vec<String> },
}

/// bincode with fixed-width integers, reading no more than `limit` bytes (a length in a
/// damaged body cannot ask for more memory than the file holds).
fn codec(limit: u64) -> impl Options {
    bincode::DefaultOptions::new()
        .with_fixint_encoding()
        .with_little_endian()
        .with_limit(limit)
}

impl Checkpoint {
    /// The section `name`.
    pub fn section(&self, name: &str) -> Option<&[u8]> {
        self.sections
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, b)| b.as_slice())
    }

    /// The section `name`, or the error that names the file and the section.
    pub fn require(&self, name: &str, path: &Path) -> Result<&[u8], CheckpointError> {
        self.section(name)
            .ok_or_else(|| CheckpointError::MissingSection {
                path: path.to_path_buf(),
                name: name.to_string(),
            })
    }

    /// The file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        // serialising plain data into memory does not fail; an empty body is refused on
        // reading
        let body = codec(u64::MAX)
            .serialize(&(&self.identity, &self.sections))
            .unwrap_or_default();
        let mut out = Vec::with_capacity(HEAD + body.len() + TAIL);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(body.len() as u64).to_le_bytes());
        out.extend_from_slice(&body);
        let sum = fnv1a(&out);
        out.extend_from_slice(&sum.to_le_bytes());
        out
    }

    /// Read a checkpoint from the bytes of the file `path` (named in the errors).
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Checkpoint, CheckpointError> {
        let p = || path.to_path_buf();
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err(CheckpointError::NotACheckpoint { path: p() });
        }
        if bytes.len() < HEAD {
            return Err(CheckpointError::Truncated {
                path: p(),
                have: bytes.len() as u64,
                need: (HEAD + TAIL) as u64,
            });
        }
        let word = |at: usize, n: usize| {
            let mut b = [0u8; 8];
            b[..n].copy_from_slice(&bytes[at..at + n]);
            u64::from_le_bytes(b)
        };
        let version = word(8, 4) as u32;
        if version != FORMAT_VERSION {
            return Err(CheckpointError::Version {
                path: p(),
                found: version,
                expected: FORMAT_VERSION,
            });
        }
        let body_len = word(12, 8);
        let need = (HEAD as u64)
            .saturating_add(body_len)
            .saturating_add(TAIL as u64);
        if (bytes.len() as u64) < need {
            return Err(CheckpointError::Truncated {
                path: p(),
                have: bytes.len() as u64,
                need,
            });
        }
        if (bytes.len() as u64) > need {
            return Err(CheckpointError::Corrupt {
                path: p(),
                detail: format!("{} bytes, its header says {need}", bytes.len()),
            });
        }
        let end = HEAD + body_len as usize;
        if fnv1a(&bytes[..end]) != word(end, 8) {
            return Err(CheckpointError::Damaged { path: p() });
        }
        let (identity, sections): (Identity, Vec<(String, Vec<u8>)>) = codec(body_len)
            .deserialize(&bytes[HEAD..end])
            .map_err(|e| CheckpointError::Corrupt {
                path: p(),
                detail: e.to_string(),
            })?;
        Ok(Checkpoint { identity, sections })
    }

    /// Read the checkpoint file `path`.
    pub fn read(path: &Path) -> Result<Checkpoint, CheckpointError> {
        let bytes = std::fs::read(path).map_err(|e| CheckpointError::Io {
            path: path.to_path_buf(),
            source: e,
        })?;
        Checkpoint::from_bytes(&bytes, path)
    }
}

/// Write `ck` as the last checkpoint of the run folder `dir`, keeping the one before as
/// [`PREVIOUS`]. Returns the file's size in bytes. On an error (a full disk) the
/// checkpoints already there are left as they were.
pub fn write_atomic(dir: &Path, ck: &Checkpoint) -> Result<u64, CheckpointError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |e| CheckpointError::Io { path, source: e }
    };
    let tmp = dir.join(TEMPORARY);
    let cur = dir.join(CURRENT);
    let prev = dir.join(PREVIOUS);
    let bytes = ck.to_bytes();
    let written = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(&bytes)?;
        f.sync_all()
    })();
    if let Err(e) = written {
        // leave no half-written file behind; the checkpoints before are untouched
        let _ = std::fs::remove_file(&tmp);
        return Err(io(&tmp)(e));
    }
    if cur.exists() {
        std::fs::rename(&cur, &prev).map_err(io(&cur))?;
    }
    std::fs::rename(&tmp, &cur).map_err(io(&tmp))?;
    // the renames themselves reach the disk with the folder
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(bytes.len() as u64)
}

/// A checkpoint read back, the file it came from, and why any newer one was refused.
#[derive(Debug)]
pub struct Loaded {
    pub checkpoint: Checkpoint,
    pub file: PathBuf,
    pub refused: Vec<CheckpointError>,
}

/// The last good checkpoint of the run folder `dir` for the run `run`: [`CURRENT`], or
/// when it is missing, damaged, truncated or of another run, [`PREVIOUS`]. The error
/// names every file tried and why it was refused.
pub fn load_latest(dir: &Path, run: &Identity) -> Result<Loaded, CheckpointError> {
    let mut refused = Vec::new();
    for (path, read) in candidates(dir) {
        match read {
            Ok(ck) => match ck.identity.mismatch(run) {
                None => {
                    return Ok(Loaded {
                        checkpoint: ck,
                        file: path,
                        refused,
                    })
                }
                Some(why) => refused.push(CheckpointError::Foreign { path, why }),
            },
            Err(e) => refused.push(e),
        }
    }
    let mut reasons: Vec<String> = refused.iter().map(|e| e.to_string()).collect();
    if reasons.is_empty() {
        reasons.push(format!("neither {CURRENT} nor {PREVIOUS} exists"));
    }
    Err(CheckpointError::NoneUsable {
        dir: dir.to_path_buf(),
        reasons,
    })
}

/// Remove the checkpoints of `dir` and the run's [`RECORD`] (a finished run). Missing
/// files are not an error.
pub fn remove(dir: &Path) -> Result<(), CheckpointError> {
    for name in [CURRENT, PREVIOUS, TEMPORARY, RECORD] {
        let path = dir.join(name);
        match std::fs::remove_file(&path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(CheckpointError::Io { path, source: e }),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn identity() -> Identity {
        Identity {
            solver_version: "0.1.0".into(),
            case_fingerprint: 0x1234_5678_9abc_def0,
            element_size: 1e-3,
            triangles: 17902,
            joints: 26673,
        }
    }

    fn checkpoint(tag: u8) -> Checkpoint {
        Checkpoint {
            identity: identity(),
            sections: vec![
                ("solver".into(), vec![tag; 1000]),
                ("driver".into(), (0..=255u8).collect()),
            ],
        }
    }

    #[test]
    fn round_trip_and_the_one_before_is_kept() {
        let dir = tempfile::tempdir().expect("tempdir");
        let n = write_atomic(dir.path(), &checkpoint(1)).expect("first");
        assert_eq!(n as usize, checkpoint(1).to_bytes().len());
        write_atomic(dir.path(), &checkpoint(2)).expect("second");
        assert!(!dir.path().join(TEMPORARY).exists());
        let cur = Checkpoint::read(&dir.path().join(CURRENT)).expect("current");
        let prev = Checkpoint::read(&dir.path().join(PREVIOUS)).expect("previous");
        assert_eq!(cur, checkpoint(2));
        assert_eq!(prev, checkpoint(1));
        let l = load_latest(dir.path(), &identity()).expect("load");
        assert_eq!(l.checkpoint, checkpoint(2));
        assert!(l.refused.is_empty());
        assert_eq!(l.checkpoint.section("driver").map(<[u8]>::len), Some(256));
        assert!(l.checkpoint.require("frames", &l.file).is_err());
        remove(dir.path()).expect("remove");
        assert!(!dir.path().join(CURRENT).exists() && !dir.path().join(PREVIOUS).exists());
        remove(dir.path()).expect("removing nothing is fine");
    }

    /// A truncated checkpoint, at every length short of the whole, is refused (never a
    /// panic); `load_latest` falls back to the one before, naming the refusal.
    fn truncated_is_refused(d: &Path, good: &[u8]) {
        let cur = d.join(CURRENT);
        for len in [0, 3, 8, 15, HEAD, HEAD + 10, good.len() - 1] {
            let e = Checkpoint::from_bytes(&good[..len], &cur).expect_err("short");
            let text = e.to_string();
            assert!(
                text.contains("truncated") || text.contains("not an fdem checkpoint"),
                "{len}: {text}"
            );
        }
        std::fs::write(&cur, &good[..good.len() / 2]).expect("truncate");
        let l = load_latest(d, &identity()).expect("falls back");
        assert_eq!(l.checkpoint, checkpoint(1));
        assert_eq!(l.file, d.join(PREVIOUS));
        assert!(
            l.refused[0].to_string().contains("truncated"),
            "{:?}",
            l.refused
        );
    }

    /// Any one byte flipped, in the header, the body or the checksum, is refused; another
    /// format version is named.
    fn damaged_is_refused(d: &Path, good: &[u8]) {
        let cur = d.join(CURRENT);
        for at in [9, 13, HEAD + 5, good.len() / 2, good.len() - 3] {
            let mut bad = good.to_vec();
            bad[at] ^= 0x40;
            let e = Checkpoint::from_bytes(&bad, &cur).expect_err("flipped");
            let text = e.to_string();
            assert!(
                ["damaged", "truncated", "format version", "header says"]
                    .iter()
                    .any(|w| text.contains(w)),
                "byte {at}: {text}"
            );
        }
        let mut bad = good.to_vec();
        bad[good.len() / 2] ^= 1;
        std::fs::write(&cur, &bad).expect("damage");
        let l = load_latest(d, &identity()).expect("falls back");
        assert_eq!(l.checkpoint, checkpoint(1));
        assert!(l.refused[0].to_string().contains("damaged"));

        let mut other = good.to_vec();
        other[8..12].copy_from_slice(&7u32.to_le_bytes());
        let e = Checkpoint::from_bytes(&other, &cur).expect_err("version");
        assert!(e.to_string().contains("format version 7"), "{e}");
    }

    /// Another case, element size, solver version or mesh: each named, with both files.
    fn foreign_is_refused(d: &Path) {
        let cases: [(Identity, &str); 4] = [
            (
                Identity {
                    case_fingerprint: 1,
                    ..identity()
                },
                "another case",
            ),
            (
                Identity {
                    element_size: 1.5e-3,
                    ..identity()
                },
                "element size",
            ),
            (
                Identity {
                    solver_version: "9.9.9".into(),
                    ..identity()
                },
                "fdem 9.9.9",
            ),
            (
                Identity {
                    triangles: 5,
                    ..identity()
                },
                "triangles",
            ),
        ];
        for (run, word) in cases {
            let e = load_latest(d, &run).expect_err("foreign");
            let text = e.to_string();
            assert!(
                text.contains("belongs to another run") && text.contains(word),
                "{text}"
            );
            // both files are named
            assert!(text.contains(CURRENT) && text.contains(PREVIOUS), "{text}");
        }
    }

    #[test]
    fn truncated_damaged_and_foreign_are_refused_by_name_and_the_previous_used() {
        let dir = tempfile::tempdir().expect("tempdir");
        let d = dir.path();
        write_atomic(d, &checkpoint(1)).expect("first");
        write_atomic(d, &checkpoint(2)).expect("second");
        let cur = d.join(CURRENT);
        let good = std::fs::read(&cur).expect("read");
        truncated_is_refused(d, &good);
        damaged_is_refused(d, &good);
        std::fs::write(&cur, &good).expect("restore");
        foreign_is_refused(d);

        // nothing there
        let empty = tempfile::tempdir().expect("tempdir");
        let e = load_latest(empty.path(), &identity()).expect_err("empty");
        assert!(
            e.to_string()
                .contains("neither checkpoint nor checkpoint.prev"),
            "{e}"
        );
        // not a checkpoint at all
        let e = Checkpoint::from_bytes(b"hello, world, not a checkpoint", &cur).expect_err("junk");
        assert!(e.to_string().contains("not an fdem checkpoint"));
    }

    #[test]
    fn a_failed_write_leaves_the_checkpoints_there() {
        let dir = tempfile::tempdir().expect("tempdir");
        write_atomic(dir.path(), &checkpoint(1)).expect("first");
        // a folder where the temporary file should go: the write fails
        std::fs::create_dir(dir.path().join(TEMPORARY)).expect("block");
        let e = write_atomic(dir.path(), &checkpoint(2)).expect_err("blocked");
        assert!(e.to_string().contains(TEMPORARY), "{e}");
        let l = load_latest(dir.path(), &identity()).expect("still there");
        assert_eq!(l.checkpoint, checkpoint(1));
    }
}
