//! Runs that survive being stopped, as real `fdem run` processes: a run killed with
//! SIGKILL at random moments, or stopped by SIGTERM, and resumed with `--resume`
//! (with another thread count too) ends with the same files as the run done in one go;
//! damaged and foreign checkpoints are refused by name and the one before is used.
//!
//! "The same": as [`assert_same_run`] holds them.

use crate::common::assert_same_run;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const FDEM: &str = env!("CARGO_BIN_EXE_fdem");

/// A Brazilian disc at 2.5 mm: 820 triangles, about 9,000 samples, its first break near
/// sample 3,260, its peak near 8,200 and its post-peak stop near 8,990; 5 s on one core.
const CASE: [&str; 3] = ["cases/brazilian.toml", "--element-size", "2.5e-3"];

/// `fdem run`'s exit code for "stopped with a checkpoint, resumable".
const RESUMABLE: i32 = 75;

/// `fdem run --resume`'s exit code for "nothing to resume from: start again".
const NOT_RESUMABLE: i32 = 66;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn fdem() -> Command {
    let mut c = Command::new(FDEM);
    c.current_dir(root());
    c
}

/// `fdem run CASE` into `out` in one go, without checkpoints.
fn run_in_one_go(out: &Path, threads: usize) {
    let o = fdem()
        .args(["run"])
        .args(CASE)
        .args(["--quiet", "--checkpoint-every", "0", "--threads"])
        .arg(threads.to_string())
        .arg("--out")
        .arg(out)
        .output()
        .expect("fdem runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// `fdem run CASE` into `out` in the background, with a checkpoint every `every`.
fn start(out: &Path, threads: usize, every: &str) -> Child {
    fdem()
        .args(["run"])
        .args(CASE)
        .args(["--quiet", "--checkpoint-every", every, "--threads"])
        .arg(threads.to_string())
        .arg("--out")
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("fdem starts")
}

/// `fdem run --resume out` in the background.
fn start_resume(out: &Path, threads: usize, every: &str) -> Child {
    fdem()
        .args(["run", "--quiet", "--checkpoint-every", every, "--threads"])
        .arg(threads.to_string())
        .arg("--resume")
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("fdem starts")
}

/// `fdem run --resume out [extra]` to its end.
fn resume(out: &Path, threads: usize, extra: &[&str]) -> Output {
    fdem()
        .args(["run", "--quiet", "--threads"])
        .arg(threads.to_string())
        .args(extra)
        .arg("--resume")
        .arg(out)
        .output()
        .expect("fdem runs")
}

fn rows(out: &Path) -> usize {
    std::fs::read_to_string(out.join("series.csv")).map_or(0, |s| s.lines().count())
}

/// The length of the first `n` lines of the run in one go's `series.csv` (the header and
/// `n - 1` rows): a run of the same case has `n` lines once its file is that long (the
/// files are the same bytes), which is cheap to watch.
fn lines_bytes(one_go: &Path, n: usize) -> u64 {
    let text = std::fs::read_to_string(one_go.join("series.csv")).expect("series.csv");
    text.split_inclusive('\n')
        .take(n)
        .map(|l| l.len() as u64)
        .sum()
}

/// Wait until the run writing `out` has `n` lines of `series.csv` (as the run in one go
/// `one_go` has them) and a checkpoint.
fn wait_for(child: &mut Child, out: &Path, one_go: &Path, n: usize) {
    let bytes = lines_bytes(one_go, n);
    let len = || std::fs::metadata(out.join("series.csv")).map_or(0, |m| m.len());
    let t0 = Instant::now();
    while len() < bytes || !out.join("checkpoint").exists() {
        if let Some(status) = child.try_wait().expect("wait") {
            panic!(
                "the run ended ({status}) at {} lines, before line {n}",
                rows(out)
            );
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "the run does not progress"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
}

fn signal(child: &Child, sig: libc::c_int) {
    // SAFETY: kill(2) on the pid of a child not yet reaped
    let r = unsafe { libc::kill(child.id() as libc::pid_t, sig) };
    assert_eq!(r, 0, "kill");
}

/// The samples of a run: (first broken joint, peak stress, last) row indices.
fn landmarks(out: &Path) -> (usize, usize, usize) {
    let text = std::fs::read_to_string(out.join("series.csv")).expect("series.csv");
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let first_break = rows
        .iter()
        .position(|r| r[5] + r[6] + r[7] > 0.0)
        .expect("a joint breaks");
    let peak = (0..rows.len())
        .max_by(|&i, &j| rows[i][3].total_cmp(&rows[j][3]))
        .expect("rows");
    (first_break, peak, rows.len() - 1)
}

/// A pseudo-random number in [0, 1) from `seed` (splitmix64).
fn uniform(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *seed;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    (z ^ (z >> 31)) as f64 / 2f64.powi(64)
}

/// Killed with SIGKILL at random moments before the first break, around the peak and in
/// the post-peak stop, at 1 and 2 threads, and resumed each time (with the other thread
/// count, and the second one killed again while it resumes): every run ends with the
/// files of the run in one go, which are the same at 1 and 2 threads.
#[test]
fn killed_runs_resume_to_the_same_bits() {
    let dir = tempfile::tempdir().expect("tempdir");
    let one = dir.path().join("one_go_1");
    let two = dir.path().join("one_go_2");
    run_in_one_go(&one, 1);
    run_in_one_go(&two, 2);
    assert_same_run(&one, &two, "1 and 2 threads in one go");
    let (first_break, peak, last) = landmarks(&one);
    assert!(first_break > 800 && peak > first_break && last > peak + 500);

    let mut seed = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(28, |d| d.as_nanos() as u64);
    eprintln!("random moments from seed {seed}");
    let between =
        |seed: &mut u64, a: usize, b: usize| a + ((b - a) as f64 * uniform(seed)) as usize;
    let moments = [
        (
            "before the first break",
            between(&mut seed, 400, first_break - 100),
        ),
        (
            "around the peak",
            between(&mut seed, peak - 300, peak + 100),
        ),
        (
            "in the post-peak stop",
            between(&mut seed, peak + 100, last - 150),
        ),
    ];
    for (k, (when, row)) in moments.into_iter().enumerate() {
        let out = dir.path().join(format!("killed{k}"));
        let threads = 1 + k % 2;
        let mut child = start(&out, threads, "0.1s");
        wait_for(&mut child, &out, &one, row);
        signal(&child, libc::SIGKILL);
        child.wait().expect("reaped");
        let killed_at = rows(&out);
        let other = 3 - threads;
        if k == 1 {
            // the resume is killed too, later, and resumed again
            let mut again = start_resume(&out, other, "0.1s");
            let later = (killed_at + 400).min(last - 300);
            wait_for(&mut again, &out, &one, later);
            signal(&again, libc::SIGKILL);
            again.wait().expect("reaped");
        }
        let o = resume(&out, other, &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            o.status.success(),
            "{when} (row {row}, {killed_at} rows when killed): the resume fails: {err}"
        );
        assert_same_run(
            &one,
            &out,
            &format!("killed {when} (row {killed_at}) at {threads} threads, resumed at {other}"),
        );
    }
}

/// SIGTERM: the run writes a checkpoint at its next sample, leaves `result.nc` readable
/// and exits with the resumable code; `--resume` ends with the run's bits. A second
/// signal right after the first stops at once (128 + the signal), and the run resumes from the
/// periodic checkpoint before it to the same bits.
#[test]
fn sigterm_stops_resumably_and_a_second_signal_at_once() {
    // (also: SIGUSR2, the parent-death signal of the sweep's runs, and a SIGTERM after it
    // stop it once, with a checkpoint)
    let dir = tempfile::tempdir().expect("tempdir");
    let one = dir.path().join("one_go");
    run_in_one_go(&one, 1);
    let (first_break, peak, _) = landmarks(&one);

    let out = dir.path().join("terminated");
    let mut child = start(&out, 2, "0");
    // no periodic checkpoint: wait for rows only
    let t0 = Instant::now();
    let bytes = lines_bytes(&one, first_break);
    while std::fs::metadata(out.join("series.csv")).map_or(0, |m| m.len()) < bytes {
        assert!(child.try_wait().expect("wait").is_none(), "ended early");
        assert!(t0.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(1));
    }
    // the sweep runner's parent-death signal (its worker died), then SLURM's SIGTERM: a
    // checkpoint, not a forced exit (SIGUSR2 is never a second signal, in either order of
    // delivery)
    signal(&child, libc::SIGUSR2);
    signal(&child, libc::SIGTERM);
    let o = child.wait_with_output().expect("reaped");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(RESUMABLE), "{err}");
    assert!(err.contains("--resume"), "{err}");
    assert!(
        err.contains("fdem: stop signal (") && !err.contains("second stop signal"),
        "{err}"
    );
    assert!(out.join("checkpoint").exists() && out.join("checkpoint.json").exists());
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("json"))
            .expect("json");
    assert_eq!(s["stop_reason"], "interrupted");
    let f = netcdf::open(out.join("result.nc")).expect("the stopped run's file opens");
    assert!(f.dimension_len("time").unwrap_or(0) >= 1);
    drop(f);
    // a folder with a checkpoint is not started again by mistake
    let o = fdem()
        .args(["run"])
        .args(CASE)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("fdem runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--resume"), "{err}");
    let o = resume(&out, 1, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_same_run(&one, &out, "stopped by SIGTERM at 2 threads, resumed at 1");

    let out = dir.path().join("twice");
    let mut child = start(&out, 1, "0.1s");
    wait_for(&mut child, &out, &one, peak - 200);
    // two signals of one kind sent at once merge into one: a Ctrl-C, then a SIGTERM
    // (the exit code is 128 + the one handled second)
    signal(&child, libc::SIGINT);
    signal(&child, libc::SIGTERM);
    let o = child.wait_with_output().expect("reaped");
    let err = String::from_utf8_lossy(&o.stderr);
    let code = o.status.code();
    assert!(
        [128 + libc::SIGINT, 128 + libc::SIGTERM]
            .map(Some)
            .contains(&code),
        "exit code {code:?}: {err}"
    );
    assert!(err.contains("second stop signal"), "{err}");
    let o = resume(&out, 2, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_same_run(&one, &out, "stopped by two SIGTERMs, resumed");
}

/// A way to damage a run folder's checkpoint: its name, the reason the refusal names, and
/// the damage.
type Damage<'a> = (&'a str, &'a str, Box<dyn Fn(&Path) + 'a>);

/// Copy the files of run folder `from` into a new folder `to`.
fn copy_run(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("mkdir");
    for e in std::fs::read_dir(from).expect("read_dir") {
        let e = e.expect("entry");
        std::fs::copy(e.path(), to.join(e.file_name())).expect("copy");
    }
}

/// A run of [`CASE`] into `out`, stopped by SIGTERM near row `row` once it has a
/// checkpoint and one before it (written every 0.1 s).
fn stopped_with_two_checkpoints(out: &Path, one_go: &Path, row: usize) {
    let mut child = start(out, 2, "0.1s");
    wait_for(&mut child, out, one_go, row);
    while !out.join("checkpoint.prev").exists() {
        std::thread::sleep(Duration::from_millis(5));
    }
    signal(&child, libc::SIGTERM);
    let o = child.wait_with_output().expect("reaped");
    assert_eq!(o.status.code(), Some(RESUMABLE));
}

/// Another run's checkpoint: a finished run of the tiny case into `out`, its checkpoints
/// kept.
fn tiny_run_with_its_checkpoint(out: &Path) {
    let o = fdem()
        .args([
            "run",
            "tests/cases/tiny.toml",
            "--quiet",
            "--keep-checkpoint",
        ])
        .args(["--checkpoint-every", "0.01s", "--out"])
        .arg(out)
        .output()
        .expect("fdem runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("checkpoint").exists(), "kept");
}

/// The three damages of the checkpoint `bytes` of a run folder: truncated, one byte
/// flipped, replaced by the checkpoint of the run folder `foreign`.
fn damages<'a>(bytes: &'a [u8], foreign: &'a Path) -> [Damage<'a>; 3] {
    let ck = |d: &Path| d.join("checkpoint");
    [
        (
            "truncated",
            "truncated",
            Box::new(move |d: &Path| {
                std::fs::write(ck(d), &bytes[..bytes.len() * 2 / 3]).expect("write")
            }),
        ),
        (
            "corrupted",
            "checksum",
            Box::new(move |d: &Path| {
                let mut b = bytes.to_vec();
                let i = b.len() / 2;
                b[i] ^= 0x10;
                std::fs::write(ck(d), b).expect("write")
            }),
        ),
        (
            "foreign",
            "another case",
            Box::new(move |d: &Path| std::fs::copy(ck(foreign), ck(d)).map(drop).expect("copy")),
        ),
    ]
}

/// The copy of the stopped run folder `stopped` in `dir` with `damage` done to its
/// checkpoint: resumed past it from the one before, the refusal naming `reason`, to the
/// bits of the run in one go `one`; and without the one before, refused, saying why.
fn resumes_past_the_damage(dir: &Path, stopped: &Path, one: &Path, damage: Damage<'_>) {
    let (what, reason, damage) = damage;
    let d = dir.join(what);
    copy_run(stopped, &d);
    damage(&d);
    let o = resume(&d, 1, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{what}: {err}");
    assert!(
        err.contains("checkpoint refused") && err.to_lowercase().contains(reason),
        "{what}: the refusal names '{reason}': {err}"
    );
    assert!(err.contains("checkpoint.prev"), "{what}: {err}");
    assert_same_run(one, &d, &format!("resumed past a {what} checkpoint"));

    // without the one before, nothing to resume from: the error says why
    let d: PathBuf = dir.join(format!("{what}_alone"));
    copy_run(stopped, &d);
    damage(&d);
    std::fs::remove_file(d.join("checkpoint.prev")).expect("rm");
    let o = resume(&d, 1, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(NOT_RESUMABLE),
        "{what} alone must fail"
    );
    assert!(
        err.contains("no usable checkpoint") && err.to_lowercase().contains(reason),
        "{what} alone: {err}"
    );
}

/// A truncated, a corrupted and a foreign checkpoint: each refused with its reason, and
/// the checkpoint before it used (the run still ends with its bits); without one before,
/// the resume fails and says why. Flags that would change the run, and a case that is
/// not the run's, are refused.
#[test]
fn damaged_and_foreign_checkpoints_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let one = dir.path().join("one_go");
    run_in_one_go(&one, 2);
    let (_, peak, _) = landmarks(&one);
    // a stopped run with a checkpoint and one before it
    let stopped = dir.path().join("stopped");
    stopped_with_two_checkpoints(&stopped, &one, peak - 300);
    let foreign = dir.path().join("tiny_run");
    tiny_run_with_its_checkpoint(&foreign);

    let bytes = std::fs::read(stopped.join("checkpoint")).expect("checkpoint");
    for damage in damages(&bytes, &foreign) {
        resumes_past_the_damage(dir.path(), &stopped, &one, damage);
    }

    // the run's own flags are kept: a flag that changes it, or another case, is refused
    let o = resume(&stopped, 1, &["--element-size", "3e-3"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--element-size"), "{err}");
    assert_eq!(o.status.code(), Some(NOT_RESUMABLE), "{err}");
    let o = fdem()
        .args([
            "run",
            "cases/brazilian.toml",
            "--element-size",
            "3e-3",
            "--resume",
        ])
        .arg(&stopped)
        .output()
        .expect("fdem runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("another case"), "{err}");
    assert_eq!(o.status.code(), Some(NOT_RESUMABLE), "{err}");
    // a finished run has nothing to resume
    let o = resume(&one, 1, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no usable checkpoint"), "{err}");
    assert_eq!(o.status.code(), Some(NOT_RESUMABLE), "{err}");
}
