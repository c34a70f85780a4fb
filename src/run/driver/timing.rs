//! The run's time axis: the sample interval ([`sample_interval`]), the estimated stop
//! time, the next communication point (the regular one or a schedule change, as fmpy's
//! co-simulation loop takes them), the stop rules in the order they are checked, and the
//! progress toward the stop.

use super::{RunError, RunOptions, SeriesRow, StopReason};
use crate::setup::case::{isclose, Case, Loading, StopRule};
use crate::solver::records::Observables;

/// Samples of the series up to the estimated stop time when the interval is automatic.
/// Runs that stop on the post-peak rule end at 20-50 % of that estimate (Brazilian disc,
/// UCS), so this gives them 2,000-5,000 samples, and always more than 1,000.
pub const AUTO_SAMPLES: f64 = 10000.0;

/// Axial strain used to estimate the stop time when the case gives neither an end time nor
/// an end strain [1].
pub const FALLBACK_STOP_STRAIN: f64 = 0.01;

/// Estimated simulated time at which the case's stop rule ends the run [s]: the end time;
/// else the time to reach `end_axial_strain`; else the time to reach a strain of
/// [`FALLBACK_STOP_STRAIN`]. When both an end time and an end strain are given, the earlier.
/// `None` when it cannot be estimated (no end time and a platen that does not close).
pub fn estimated_stop_time(case: &Case) -> Option<f64> {
    let stop = &case.loading.stop;
    let v = case.loading.platen_velocity;
    let h = case.geometry.specimen_height();
    let strain_time = |eps: f64| {
        let t = eps * h / v;
        (v > 0.0 && h > 0.0 && t.is_finite() && t > 0.0).then_some(t)
    };
    let by_strain = stop.end_axial_strain.and_then(strain_time);
    match (stop.end_time.filter(|t| *t > 0.0), by_strain) {
        (Some(t), Some(s)) => Some(t.min(s)),
        (Some(t), None) => Some(t),
        (None, Some(s)) => Some(s),
        (None, None) => strain_time(FALLBACK_STOP_STRAIN),
    }
}

/// The sample interval [s]: `requested` if positive, else the estimated stop time divided
/// by [`AUTO_SAMPLES`].
pub fn sample_interval(case: &Case, requested: f64) -> Result<f64, RunError> {
    if requested > 0.0 && requested.is_finite() {
        return Ok(requested);
    }
    if requested < 0.0 || requested.is_nan() {
        return Err(RunError::InvalidCase(format!(
            "series_interval must be >= 0, got {requested:e}"
        )));
    }
    let t = estimated_stop_time(case).ok_or_else(|| {
        RunError::InvalidCase(
            "no end_time and the platen velocity is not positive: the run would never stop".into(),
        )
    })?;
    Ok(t / AUTO_SAMPLES)
}

/// Progress of a run toward its stop rule in `[0, 1]`: the larger of time / end_time and
/// strain / end_axial_strain (strain / [`FALLBACK_STOP_STRAIN`] when neither is given).
pub fn progress_fraction(case: &Case, time: f64, strain: f64) -> f64 {
    let stop = &case.loading.stop;
    let mut f: f64 = 0.0;
    if let Some(te) = stop.end_time.filter(|t| *t > 0.0) {
        f = f.max(time / te);
    }
    if let Some(es) = stop.end_axial_strain.filter(|e| *e > 0.0) {
        f = f.max(strain / es);
    }
    if stop.end_time.is_none() && stop.end_axial_strain.is_none() {
        f = strain / FALLBACK_STOP_STRAIN;
    }
    if f.is_nan() {
        0.0
    } else {
        f.clamp(0.0, 1.0)
    }
}

/// The next communication point after `now`: the next regular point `regular`, or a
/// schedule change strictly before it and not `isclose` to it, landing exactly on the
/// end time (a last sliver shorter than 1e-9 interval absorbed). Returns the point,
/// whether it is the regular one, and whether it is the end.
pub(super) fn next_point(
    loading: &Loading,
    now: f64,
    regular: f64,
    end_time: Option<f64>,
    interval: f64,
) -> (f64, bool, bool) {
    let (t, on_regular) = match loading.next_change_after(now) {
        Some(c) if c < regular && !isclose(c, regular) => (c, false),
        _ => (regular, true),
    };
    match end_time {
        Some(te) if t >= te - 1e-9 * interval => (te, on_regular, true),
        _ => (t, on_regular, false),
    }
}

/// Why the run stops after the sample `row` (`None`: it goes on), in the order the rules
/// are checked: the end time, the end strain, the post-peak drop, the step bound.
pub(super) fn stop_after(
    row: &SeriesRow,
    obs: &Observables,
    at_end: bool,
    post_peak: bool,
    stop: &StopRule,
    opts: &RunOptions,
) -> Option<StopReason> {
    if at_end {
        Some(StopReason::EndTime)
    } else if stop
        .end_axial_strain
        .is_some_and(|es| row.axial_strain >= es)
    {
        Some(StopReason::EndAxialStrain)
    } else if post_peak {
        Some(StopReason::PostPeak)
    } else if obs.steps > opts.max_steps {
        Some(StopReason::StepLimit)
    } else {
        None
    }
}
