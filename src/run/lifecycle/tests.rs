//! The texts of the lifecycle's errors that `fdem run` prints and the docs and tests quote:
//! the failures that say what was kept, and a refused resume with its reason.

use super::*;
use crate::run::driver::{summarize, ModelInfo, StopReason, SummaryInputs};
use crate::setup::case::Case;
use crate::solver::records::Energies;

fn partial() -> Box<Partial> {
    let case = Case::from_toml_str(include_str!("../../../tests/cases/tiny.toml"), "tiny.toml")
        .expect("tiny.toml");
    let row = crate::run::SeriesRow {
        time: 2.5e-4,
        ..Default::default()
    };
    let summary = summarize(
        &[row],
        &SummaryInputs {
            case: &case,
            model: &ModelInfo::default(),
            reason: StopReason::OutputError,
            final_energies: Energies::default(),
            steps: 0,
            wall_time_s: 0.0,
            hydrostatic_end: None,
            first_breaks: &[],
        },
    );
    Box::new(Partial {
        summary,
        result_nc: None,
    })
}

#[test]
fn the_failures_say_when_the_run_stopped_and_what_was_kept() {
    let out = PathBuf::from("out/tiny");
    let failed = |checkpoint_kept| LifecycleError::OutputFailed {
        message: "result.nc: no space left".into(),
        out: out.clone(),
        checkpoint_kept,
        partial: partial(),
    };
    assert_eq!(
        failed(false).to_string(),
        "result.nc: no space left; the run stopped at t = 2.5e-4 s, and the series, the \
         summary and the frames written so far are in out/tiny"
    );
    assert!(failed(true).to_string().ends_with(
        "are in out/tiny (with the last checkpoint: free the space and `fdem run --resume` it)"
    ));
    let e = LifecycleError::SolverFailed {
        error: SolverError::InvalidInput("friction NaN".into()),
        out,
        partial: partial(),
    };
    assert!(e.partial().is_some_and(|p| p.summary.end_time_s == 2.5e-4));
    let text = e.to_string();
    assert!(
        text.starts_with("the solver failed at t = 2.5e-4 s: ")
            && text.ends_with("; the series and summary so far are in out/tiny"),
        "{text}"
    );
    // the solver's error is in the text, not repeated as a source
    assert!(std::error::Error::source(&e).is_none());
}

#[test]
fn a_refused_resume_names_the_folder_and_its_reason() {
    let why = LifecycleError::NoResultState {
        path: PathBuf::from("run/checkpoint"),
    };
    let e = LifecycleError::not_resumable("run", why);
    assert!(e.is_not_resumable());
    assert_eq!(e.to_string(), "cannot resume the run of run");
    let source = std::error::Error::source(&e).map(|s| s.to_string());
    assert_eq!(
        source.as_deref(),
        Some("run/checkpoint: no result.nc state in it")
    );
    assert!(!LifecycleError::Occupied(String::new()).is_not_resumable());
}
