//! The run's lifecycle in-process (`fdem::run::lifecycle`), as the CLI and, later, the FMU
//! drive it: a run started, stopped by its stop flag with a checkpoint and resumed ends
//! with the files of the run in one go; the run's record is written and read back, and a
//! damaged record or checkpoint is refused by name; a folder holding a run is not started
//! again by mistake.

use crate::common::assert_same_run;
use fdem::run::checkpoint;
use fdem::run::lifecycle::{Concluded, LifecycleError, RunRecord, Session};
use fdem::run::{RunOptions, StopReason};
use fdem::setup::case::Case;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Duration;

/// The tiny UCS to failure: 120 triangles, 4,231 samples, its peak at sample 4,204 and
/// its first break at 4,209; a second a run.
fn case_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cases/tiny_fail.toml")
}

fn case() -> Case {
    Case::load(&case_file()).expect("tiny_fail.toml loads")
}

fn options(case: &Case, checkpoint_every: Option<Duration>) -> RunOptions {
    RunOptions {
        checkpoint_every,
        ..RunOptions::for_case(case)
    }
}

/// A new run of the case into `out`, saving its state at the end to `state`.
fn start(out: &Path, state: Option<PathBuf>) -> Session {
    let case = case();
    let opts = options(&case, None);
    Session::start(RunRecord::new(&case_file(), case, state), out, false, opts).expect("start")
}

/// Run `session` to its end, setting its stop flag at sample `stop_at` (counted from the
/// first sample of this part).
fn run_to_end(session: &Session, stop_at: Option<usize>) -> Concluded {
    let mut solver = session.build_solver().expect("the model");
    let outputs = session.open(&mut solver).expect("the outputs");
    let flag = session.stop_flag();
    let mut n = 0;
    let end = session.run(&mut solver, outputs, &mut |_, _, _| {
        n += 1;
        if Some(n) == stop_at {
            flag.store(true, Ordering::SeqCst);
        }
    });
    session.conclude(&solver, end).expect("conclude")
}

/// A finished run's summary, its checkpoints removed.
fn finish(session: &Session, stop_at: Option<usize>) -> fdem::run::Summary {
    match run_to_end(session, stop_at) {
        Concluded::Finished { summary, .. } => {
            session.remove_checkpoints().expect("remove");
            summary
        }
        Concluded::Stopped { .. } => panic!("stopped"),
    }
}

/// The resume of the stopped run of `dir`, from its record.
fn resume(dir: &Path) -> Session {
    let rec = RunRecord::of_run_in(dir).expect("the record");
    let opts = options(&rec.case, None);
    Session::resume(rec, dir, opts)
}

/// Stopped by its flag twice (at sample 1,000, then just after the peak, its frame held
/// back unconfirmed), each time with a checkpoint of the sample it stopped at, and resumed
/// each time (once also opened and dropped before the resume that runs, as a resume killed
/// at its start): the files of the run in one go, to the bit.
#[test]
fn a_run_stopped_by_its_flag_resumes_to_the_bits_of_the_run_in_one_go() {
    let dir = tempfile::tempdir().expect("tempdir");
    let one = dir.path().join("one_go");
    let whole = finish(&start(&one, None), None);
    assert_eq!(whole.stop_reason, StopReason::PostPeak);

    let out = dir.path().join("stopped");
    let first = start(&out, None);
    let Concluded::Stopped {
        summary,
        checkpoints,
    } = run_to_end(&first, Some(1000))
    else {
        panic!("not stopped by the flag")
    };
    assert_eq!(summary.stop_reason, StopReason::Interrupted);
    assert_eq!(checkpoints.written, 1, "the checkpoint of the stop");
    assert!(out.join(checkpoint::CURRENT).exists() && out.join(checkpoint::RECORD).exists());

    // resumed: opened (and dropped), then resumed again and stopped at sample 4,206
    let second = resume(&out);
    assert!(second.is_resume());
    let mut solver = second.build_solver().expect("the model");
    let outputs = second.open(&mut solver).expect("the outputs");
    let at = outputs.resumed().expect("a resume");
    assert!(at.refused.is_empty(), "{:?}", at.refused);
    assert_eq!(at.file, out.join(checkpoint::CURRENT));
    assert_eq!(at.state.series.len(), 1000);
    drop(outputs);
    assert!(matches!(
        run_to_end(&resume(&out), Some(3206)),
        Concluded::Stopped { .. }
    ));
    assert!(
        out.join(checkpoint::PREVIOUS).exists(),
        "the first one kept"
    );

    let resumed = finish(&resume(&out), None);
    assert_eq!(resumed.steps, whole.steps);
    assert_same_run(&one, &out, "stopped twice by the flag, resumed in-process");
}

/// The record written at the start is read back as it was, from `checkpoint.json` or, when
/// that is gone, from the checkpoint; it refuses another case, naming both; a damaged record
/// and a damaged checkpoint with none before it are refused by name.
#[test]
fn the_record_is_written_and_read_back_and_a_damaged_one_refused_by_name() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("run");
    let state = dir.path().join("state").join("end.bin");
    let session = start(&out, Some(state.clone()));
    let json = |r: &RunRecord| serde_json::to_string(r).expect("json");
    let back = RunRecord::of_run_in(&out).expect("read back");
    assert_eq!(json(&back), json(session.record()));
    assert_eq!(back.save_state.as_deref(), Some(state.as_path()));
    assert!(
        back.case_text.contains("post_peak_fraction"),
        "the file's text"
    );
    assert!(
        state.parent().is_some_and(Path::is_dir),
        "the state's folder made"
    );

    // the record of the checkpoint when checkpoint.json is gone
    assert!(matches!(
        run_to_end(&session, Some(50)),
        Concluded::Stopped { .. }
    ));
    std::fs::remove_file(out.join(checkpoint::RECORD)).expect("rm");
    let from_checkpoint = RunRecord::of_run_in(&out).expect("from the checkpoint");
    assert_eq!(json(&from_checkpoint), json(session.record()));

    // another case is refused, naming the folder and both cases
    let other = case().with_element_size(5e-3);
    let e = back
        .check_case(&out, Path::new("coarser.toml"), &other)
        .expect_err("another case");
    let text = e.to_string();
    assert!(matches!(e, LifecycleError::AnotherCase { .. }), "{e:?}");
    assert!(
        text.contains("is the run of another case") && text.contains("coarser.toml"),
        "{text}"
    );
    back.check_case(&out, &case_file(), &case())
        .expect("its own case");

    // a damaged record: refused, naming the file
    std::fs::write(out.join(checkpoint::RECORD), "{ not json").expect("write");
    let e = RunRecord::of_run_in(&out).expect_err("damaged");
    assert!(matches!(e, LifecycleError::BadRecord { .. }), "{e:?}");
    let text = e.to_string();
    assert!(
        text.contains("checkpoint.json") && text.contains("the run record does not read"),
        "{text}"
    );

    // a truncated checkpoint and none before it: nothing to resume from, said by name
    let ck = out.join(checkpoint::CURRENT);
    let bytes = std::fs::read(&ck).expect("checkpoint");
    std::fs::write(&ck, &bytes[..bytes.len() / 2]).expect("truncate");
    let again = Session::resume(session.record().clone(), &out, options(&case(), None));
    let solver = again.build_solver().expect("the model");
    let e = again.load_checkpoint(&solver).expect_err("truncated");
    assert!(e.is_not_resumable(), "{e:?}");
    let chain = error_chain(&e);
    assert!(
        chain.starts_with(&format!("cannot resume the run of {}: ", out.display()))
            && chain.contains("no usable checkpoint")
            && chain.contains("checkpoint is truncated"),
        "{chain}"
    );
}

/// A folder holding a run is refused without `overwrite` (saying how to go on: resume it
/// when it has a checkpoint); with it, the run starts again and its checkpoints are gone.
#[test]
fn a_folder_holding_a_run_is_not_started_again_by_mistake() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("run");
    let session = start(&out, None);
    assert!(matches!(
        run_to_end(&session, Some(20)),
        Concluded::Stopped { .. }
    ));
    let case = case();
    let again = |overwrite| {
        let rec = RunRecord::new(&case_file(), case.clone(), None);
        Session::start(rec, &out, overwrite, options(&case, None))
    };
    let e = again(false).expect_err("a stopped run is there");
    assert!(matches!(e, LifecycleError::Occupied(_)), "{e:?}");
    let text = e.to_string();
    assert!(
        text.contains("fdem run --resume") && text.contains("series.csv"),
        "{text}"
    );
    let fresh = again(true).expect("overwrite");
    assert!(
        !out.join(checkpoint::CURRENT).exists(),
        "the checkpoints removed"
    );
    assert!(
        out.join(checkpoint::RECORD).exists(),
        "the new record written"
    );
    let summary = finish(&fresh, None);
    assert_eq!(summary.stop_reason, StopReason::PostPeak);
}

/// The error and its sources as `fdem` prints them (`{:#}` of anyhow).
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(&format!(": {s}"));
        source = s.source();
    }
    text
}
