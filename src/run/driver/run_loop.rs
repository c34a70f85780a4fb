//! The run loop: from the start ([`run`], [`run_with_checkpoints`]) or from a
//! checkpoint's [`DriverState`] ([`resume`]), sample by sample to the stop rule.

use super::summary::{summarize, ModelInfo, PostPeakDetector, SummaryInputs};
use super::timing::{next_point, sample_interval, stop_after};
use super::{RunError, RunOptions, RunOutcome, SeriesRow, StopReason};
use crate::setup::case::Case;
use crate::solver::records::{BreakEvent, Energies, Observables, SolverError};
use crate::solver::Solver;
use serde::{Deserialize, Serialize};
use std::sync::atomic::Ordering;
use std::time::Instant;

/// What the run loop drives: a specimen under the platens' loading, advanced in time
/// (implemented by [`Solver`]; a trait so the loop can be tested with a synthetic
/// specimen). Not the immutable [`setup::model::Model`](crate::setup::model::Model).
pub(super) trait LoadedSpecimen {
    fn set_inputs(&mut self, platen_velocity: f64, platen_friction: f64)
        -> Result<(), SolverError>;
    /// the confining pressure [Pa]
    fn set_confining_pressure(&mut self, p: f64) -> Result<(), SolverError>;
    fn advance_to(&mut self, t: f64) -> Result<(), SolverError>;
    fn observables(&self) -> Observables;
    fn energies(&self) -> Energies;
    /// every joint broken so far, in order
    fn break_events(&self) -> &[BreakEvent] {
        &[]
    }
}

impl LoadedSpecimen for Solver {
    fn set_inputs(&mut self, v: f64, mu: f64) -> Result<(), SolverError> {
        Solver::set_inputs(self, v, mu)
    }
    fn set_confining_pressure(&mut self, p: f64) -> Result<(), SolverError> {
        Solver::set_confining_pressure(self, p)
    }
    fn advance_to(&mut self, t: f64) -> Result<(), SolverError> {
        Solver::advance_to(self, t)
    }
    fn observables(&self) -> Observables {
        Solver::observables(self)
    }
    fn energies(&self) -> Energies {
        Solver::energies(self)
    }
    fn break_events(&self) -> &[BreakEvent] {
        Solver::break_events(self)
    }
}

/// Run `solver` under `case`'s loading and stop rule.
///
/// Sets the platen inputs from the case, records a row at the current time and then one per
/// sample interval (advancing with `advance_to`, landing exactly on each sample time and on
/// the end time) and one at every `loading.schedule` change time that falls between two
/// sample times. Before each advance it sets the inputs in effect at the current time
/// ([`Loading::inputs_at`](crate::setup::case::Loading::inputs_at)), so a change at `T` acts on
/// the step that starts at `T` and the row at `T` still shows the inputs held before it.
/// The sample times are those of fmpy's co-simulation loop fed the same schedule as a
/// piecewise input: `start + (k + 1) * interval` after `k` regular samples, or a change
/// time strictly before that and not within 1e-9 relative of it
/// ([`isclose`](crate::setup::case::isclose)). It calls `on_sample` with the solver for every
/// row, and stops on the first of: end time reached, end axial strain reached, post-peak
/// drop (see [`PostPeakDetector`]), the stop flag, or more than `opts.max_steps` steps.
/// Must be called inside the rayon pool the solver should use.
///
/// On a solver error, returns [`RunError::Solver`] with the outcome up to the last good
/// sample; when `on_sample` returns an error (an output that cannot be written), returns
/// [`RunError::Output`] with the outcome up to that sample.
pub fn run(
    solver: &mut Solver,
    case: &Case,
    opts: &RunOptions,
    on_sample: &mut dyn FnMut(&Solver, &SeriesRow, &Observables) -> Result<(), String>,
) -> Result<RunOutcome, RunError> {
    let info = ModelInfo::of(solver);
    run_model(solver, &info, case, opts, on_sample)
}

pub(super) fn run_model<M: LoadedSpecimen>(
    model: &mut M,
    info: &ModelInfo,
    case: &Case,
    opts: &RunOptions,
    on_sample: &mut dyn FnMut(&M, &SeriesRow, &Observables) -> Result<(), String>,
) -> Result<RunOutcome, RunError> {
    run_from(model, info, case, opts, None, on_sample, &mut |_, _| Ok(()))
}

/// The run loop's own state at a sample. With the solver's saved state at the same
/// sample, it is everything a stopped run needs to go on as if it had not stopped
/// ([`resume`]): the series so far, the post-peak detector, the communication points
/// reached, the step count at the start, and the wall time of the parts run so far.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriverState {
    pub series: Vec<SeriesRow>,
    pub detector: PostPeakDetector,
    pub energies: Energies,
    /// solver steps since the start of the run
    pub steps: u64,
    /// the time of the last sample [s]
    pub now: f64,
    /// regular communication points reached
    pub regular_points: u64,
    /// time and solver step count at the start of the run
    pub start: f64,
    pub start_steps: u64,
    /// wall time of the parts of the run before this one [s]
    pub wall_before_s: f64,
    /// the confining pressure the loop holds, and its hydrostatic stage
    pub confinement: Confinement,
}

/// The confining pressure the run loop sets before each advance, and the confined test's
/// hydrostatic stage ([`Loading::hydrostatic_stage`](crate::setup::case::Loading)).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Confinement {
    /// the pressure set for the step from the last sample on [Pa]
    pub pressure: f64,
    /// when the hydrostatic stage ended: the first sample at which the pressure reached
    /// the schedule's (nonzero) value [s]; from then on the pressure is the schedule's
    pub hydrostatic_end: Option<f64>,
}

impl Confinement {
    /// The pressure for the step that starts at `now` [Pa], with `axial_stress` the axial
    /// stress of the sample at `now`: the schedule's value ([`Loading::confining_at`]) once
    /// the hydrostatic stage is over or without one; during it, the axial stress, never
    /// below the pressure held before nor above the schedule's value (the stage ends when
    /// it reaches it).
    pub fn next(
        &mut self,
        loading: &crate::setup::case::Loading,
        now: f64,
        axial_stress: f64,
    ) -> f64 {
        let target = loading.confining_at(now);
        let p = if !loading.hydrostatic_stage || self.hydrostatic_end.is_some() || target <= 0.0 {
            target
        } else {
            let follow = if axial_stress.is_finite() {
                axial_stress.max(self.pressure)
            } else {
                self.pressure
            };
            if follow >= target {
                self.hydrostatic_end = Some(now);
                target
            } else {
                follow
            }
        };
        self.pressure = p;
        p
    }
}

/// Called with the solver and the loop's state at a sample when a checkpoint is due
/// ([`RunOptions::checkpoint_every`]); an error stops the run as an output error.
pub type CheckpointHook<'a, M> = dyn FnMut(&M, &DriverState) -> Result<(), String> + 'a;

/// [`run`] that also calls `checkpoint` at the first sample after every
/// [`RunOptions::checkpoint_every`] of wall time, and at the sample where the stop flag is
/// seen (a signal: the run then stops, resumable).
pub fn run_with_checkpoints(
    solver: &mut Solver,
    case: &Case,
    opts: &RunOptions,
    on_sample: &mut dyn FnMut(&Solver, &SeriesRow, &Observables) -> Result<(), String>,
    checkpoint: &mut CheckpointHook<'_, Solver>,
) -> Result<RunOutcome, RunError> {
    let info = ModelInfo::of(solver);
    run_from(solver, &info, case, opts, None, on_sample, checkpoint)
}

/// Go on with a run from `state`, the loop's state of a checkpoint, with `solver` holding
/// the solver's state of the same checkpoint: the samples after it are those the run would
/// have taken had it not stopped, to the bit, and the outcome's series and summary are
/// those of the whole run (its wall time counts every part). `on_sample` is called for the
/// new samples only.
pub fn resume(
    solver: &mut Solver,
    case: &Case,
    opts: &RunOptions,
    state: DriverState,
    on_sample: &mut dyn FnMut(&Solver, &SeriesRow, &Observables) -> Result<(), String>,
    checkpoint: &mut CheckpointHook<'_, Solver>,
) -> Result<RunOutcome, RunError> {
    let info = ModelInfo::of(solver);
    run_from(
        solver,
        &info,
        case,
        opts,
        Some(state),
        on_sample,
        checkpoint,
    )
}

/// The run loop, from the start or from a checkpoint's `resume` state.
pub(super) fn run_from<M: LoadedSpecimen>(
    model: &mut M,
    info: &ModelInfo,
    case: &Case,
    opts: &RunOptions,
    resume: Option<DriverState>,
    on_sample: &mut dyn FnMut(&M, &SeriesRow, &Observables) -> Result<(), String>,
    checkpoint: &mut CheckpointHook<'_, M>,
) -> Result<RunOutcome, RunError> {
    let interval = sample_interval(case, opts.series_interval)?;
    let wall = Instant::now();
    let resumed = resume.is_some();
    let mut st = match resume {
        Some(st) => st,
        None => DriverState::at_start(model, case.loading.stop.post_peak_fraction),
    };
    let mut run = Loop {
        model,
        info,
        case,
        opts,
        interval,
        wall,
        wall_before: st.wall_before_s,
        on_sample,
        checkpoint,
    };
    match run.drive(&mut st, resumed) {
        Ok(reason) => Ok(run.finish(st, reason)),
        Err(Failure::Solver(source)) => Err(RunError::Solver {
            source,
            partial: Box::new(run.finish(st, StopReason::SolverError)),
        }),
        // an output (a sample's or a checkpoint's) that cannot be written: the outcome so
        // far
        Err(Failure::Output(message)) => Err(RunError::Output {
            message,
            partial: Box::new(run.finish(st, StopReason::OutputError)),
        }),
    }
}

/// A series row as a checkpoint before the confinement's columns held it (bincode keeps
/// the fields in order and names none).
#[derive(Deserialize)]
struct SeriesRowBeforeConfinement {
    time: f64,
    platen_displacement: f64,
    axial_force: f64,
    axial_stress: f64,
    axial_strain: f64,
    broken_tensile: usize,
    broken_shear: usize,
    broken_mixed: usize,
    damaged_joints: usize,
    kinetic: f64,
    elastic: f64,
    fracture: f64,
    joint_coupling: f64,
    contact_residual: f64,
    friction: f64,
    damping: f64,
    external_work: f64,
    crack_length_tensile: f64,
    crack_length_shear: f64,
    crack_length_mixed: f64,
    fragments: usize,
    platen_velocity: f64,
    platen_friction: f64,
    steps: u64,
}

/// [`DriverState`] as a checkpoint before the confinement held it.
#[derive(Deserialize)]
struct DriverStateBeforeConfinement {
    series: Vec<SeriesRowBeforeConfinement>,
    detector: PostPeakDetector,
    energies: Energies,
    steps: u64,
    now: f64,
    regular_points: u64,
    start: f64,
    start_steps: u64,
    wall_before_s: f64,
}

impl DriverState {
    /// Decode the loop's state from a checkpoint's bytes (bincode), of this fdem or of one
    /// before the confinement: its rows then read as without confinement (the strains
    /// NaN, not measured), and the pressure is the schedule's at the checkpoint (such a
    /// run had no hydrostatic stage).
    pub fn decode(bytes: &[u8], loading: &crate::setup::case::Loading) -> bincode::Result<Self> {
        use bincode::Options;
        // the checkpoint's own encoding: bincode's legacy options (fixed-width integers),
        // trailing bytes refused, so that the older layout does not pass for the new one
        let opts = bincode::DefaultOptions::new()
            .with_fixint_encoding()
            .reject_trailing_bytes();
        let new = opts.deserialize::<DriverState>(bytes);
        let Err(e) = new else { return new };
        let Ok(old) = opts.deserialize::<DriverStateBeforeConfinement>(bytes) else {
            return Err(e);
        };
        let series = old
            .series
            .into_iter()
            .map(|r| SeriesRow {
                time: r.time,
                platen_displacement: r.platen_displacement,
                axial_force: r.axial_force,
                axial_stress: r.axial_stress,
                axial_strain: r.axial_strain,
                broken_tensile: r.broken_tensile,
                broken_shear: r.broken_shear,
                broken_mixed: r.broken_mixed,
                damaged_joints: r.damaged_joints,
                kinetic: r.kinetic,
                elastic: r.elastic,
                fracture: r.fracture,
                joint_coupling: r.joint_coupling,
                contact_residual: r.contact_residual,
                friction: r.friction,
                damping: r.damping,
                external_work: r.external_work,
                crack_length_tensile: r.crack_length_tensile,
                crack_length_shear: r.crack_length_shear,
                crack_length_mixed: r.crack_length_mixed,
                fragments: r.fragments,
                platen_velocity: r.platen_velocity,
                platen_friction: r.platen_friction,
                steps: r.steps,
                confining_pressure: loading.confining_at(r.time),
                lateral_strain: f64::NAN,
                volumetric_strain: f64::NAN,
            })
            .collect();
        let p = loading.confining_at(old.now);
        Ok(DriverState {
            series,
            detector: old.detector,
            energies: old.energies,
            steps: old.steps,
            now: old.now,
            regular_points: old.regular_points,
            start: old.start,
            start_steps: old.start_steps,
            wall_before_s: old.wall_before_s,
            confinement: Confinement {
                pressure: p,
                hydrostatic_end: (p > 0.0).then_some(old.start),
            },
        })
    }

    /// The loop's state at the start of a run of `model`, before its first sample.
    fn at_start<M: LoadedSpecimen>(model: &M, post_peak_fraction: Option<f64>) -> DriverState {
        let obs0 = model.observables();
        DriverState {
            series: Vec::new(),
            detector: PostPeakDetector::new(post_peak_fraction, obs0.time),
            energies: model.energies(),
            steps: 0,
            now: obs0.time,
            regular_points: 0,
            start: obs0.time,
            start_steps: obs0.steps,
            wall_before_s: 0.0,
            confinement: Confinement::default(),
        }
    }
}

/// Why the loop stopped early: the specimen refused an input or an advance, or an output
/// (the sample callback, the checkpoint hook) failed.
enum Failure {
    Solver(SolverError),
    Output(String),
}

/// A run in progress: the specimen, what it runs under, its wall clock and its callbacks.
struct Loop<'a, 'h, M> {
    model: &'a mut M,
    info: &'a ModelInfo,
    case: &'a Case,
    opts: &'a RunOptions,
    /// the sample interval [s]
    interval: f64,
    /// the wall clock of this part, and the wall time of the parts before it [s]
    wall: Instant,
    wall_before: f64,
    on_sample: &'a mut dyn FnMut(&M, &SeriesRow, &Observables) -> Result<(), String>,
    checkpoint: &'a mut CheckpointHook<'h, M>,
}

impl<M: LoadedSpecimen> Loop<'_, '_, M> {
    /// The samples to the stop: the first one (on a start, not on a resume), then one per
    /// communication point, with a checkpoint every `checkpoint_every` of wall time and at
    /// a stop by the flag. Returns why the run stopped.
    fn drive(&mut self, st: &mut DriverState, resumed: bool) -> Result<StopReason, Failure> {
        if !resumed {
            if let Some(reason) = self.first_sample(st)? {
                return Ok(reason);
            }
        }
        // Communication points as fmpy's co-simulation loop takes them: the next regular
        // point `start + (k + 1) * interval` (k = regular points reached so far), or a
        // schedule change strictly before it and not `isclose` to it; the inputs in effect
        // at the current point are set before each advance.
        let mut last_checkpoint = Instant::now();
        // a checkpoint of the current sample is written (none at the start of a resume:
        // its checkpoint is the one it resumed from)
        let mut checkpointed = resumed;
        loop {
            if self.opts.stop.load(Ordering::SeqCst) {
                // a stop by the flag (a signal) is resumable from this sample
                if !checkpointed {
                    self.write_checkpoint(st)?;
                }
                return Ok(StopReason::Interrupted);
            }
            if let Some(reason) = self.next_sample(st)? {
                return Ok(reason);
            }
            checkpointed = false;
            if self
                .opts
                .checkpoint_every
                .is_some_and(|d| last_checkpoint.elapsed() >= d)
            {
                self.write_checkpoint(st)?;
                checkpointed = true;
                last_checkpoint = Instant::now();
            }
        }
    }

    /// The sample at the start: the inputs at the start set, the first row recorded.
    /// `Some(EndTime)` when the run starts at or past its end time (it ends at once).
    fn first_sample(&mut self, st: &mut DriverState) -> Result<Option<StopReason>, Failure> {
        let loading = &self.case.loading;
        let obs0 = self.model.observables();
        let (v0, mu0) = loading.inputs_at(st.start);
        let p0 = st.confinement.next(loading, st.start, obs0.axial_stress);
        self.model
            .set_inputs(v0, mu0)
            .and_then(|()| self.model.set_confining_pressure(p0))
            .map_err(Failure::Solver)?;
        let row0 = SeriesRow::new(&obs0, &st.energies);
        st.series.push(row0);
        (self.on_sample)(self.model, &row0, &obs0).map_err(Failure::Output)?;
        st.detector.observe(&row0);
        let at_end = loading.stop.end_time.is_some_and(|te| st.start >= te);
        Ok(at_end.then_some(StopReason::EndTime))
    }

    /// Advance to the next communication point and record its sample; `Some` with the
    /// reason when a stop rule ends the run there.
    fn next_sample(&mut self, st: &mut DriverState) -> Result<Option<StopReason>, Failure> {
        let loading = &self.case.loading;
        let (t, on_regular, at_end) = next_point(
            loading,
            st.now,
            st.start + (st.regular_points + 1) as f64 * self.interval,
            loading.stop.end_time,
            self.interval,
        );
        let (v, mu) = loading.inputs_at(st.now);
        let sigma = st.series.last().map_or(f64::NAN, |r| r.axial_stress);
        let p = st.confinement.next(loading, st.now, sigma);
        self.model
            .set_inputs(v, mu)
            .and_then(|()| self.model.set_confining_pressure(p))
            .and_then(|()| self.model.advance_to(t))
            .map_err(Failure::Solver)?;
        if on_regular {
            st.regular_points += 1;
        }
        st.now = t;
        let obs = self.model.observables();
        st.energies = self.model.energies();
        st.steps = obs.steps.saturating_sub(st.start_steps);
        let row = SeriesRow::new(&obs, &st.energies);
        st.series.push(row);
        (self.on_sample)(self.model, &row, &obs).map_err(Failure::Output)?;
        let post_peak = st.detector.observe(&row);
        Ok(stop_after(
            &row,
            &obs,
            at_end,
            post_peak,
            &loading.stop,
            self.opts,
        ))
    }

    /// The checkpoint hook at the current sample, with the wall time so far counted in
    /// the state it is given.
    fn write_checkpoint(&mut self, st: &mut DriverState) -> Result<(), Failure> {
        st.wall_before_s = self.wall_before + self.wall.elapsed().as_secs_f64();
        let written = (self.checkpoint)(self.model, st);
        st.wall_before_s = self.wall_before;
        written.map_err(Failure::Output)
    }

    /// The outcome of the run ended for `reason` at the state `st`.
    fn finish(&self, st: DriverState, reason: StopReason) -> RunOutcome {
        let breaks = self.model.break_events();
        let first = &breaks[..breaks.len().min(super::summary::FIRST_BREAKS)];
        outcome(
            st.series,
            (reason, st.confinement.hydrostatic_end, first),
            st.energies,
            st.steps,
            self.case,
            self.info,
            (self.wall, self.wall_before),
        )
    }
}

/// The outcome of a run that ended for `reason`: its series and their summary.
fn outcome(
    series: Vec<SeriesRow>,
    (reason, hydrostatic_end, first_breaks): (StopReason, Option<f64>, &[BreakEvent]),
    energies: Energies,
    steps: u64,
    case: &Case,
    info: &ModelInfo,
    (wall, wall_before_s): (Instant, f64),
) -> RunOutcome {
    let summary = summarize(
        &series,
        &SummaryInputs {
            case,
            model: info,
            reason,
            final_energies: energies,
            steps,
            wall_time_s: wall_before_s + wall.elapsed().as_secs_f64(),
            hydrostatic_end,
            first_breaks,
        },
    );
    RunOutcome {
        series,
        reason,
        summary,
    }
}
