//! The FMI co-simulation state machine of an instance: the check that a call is allowed
//! in the current [`Phase`], how a refusal or a panic is reported, and every transition.
//! Every change of the phase is made here; what a transition does to the specimen, the
//! files and the FMU state is a call into [`super::specimen`], [`super::output`] and
//! [`super::state`].
//!
//! ```text
//! Instantiated   --EnterInitializationMode-->              Initialization
//! Initialization --ExitInitializationMode-->               Step (Error when it fails)
//! Step           --DoStep that returns Discard-->          StepFailed
//! StepFailed, Error --SetFMUstate-->                       Step
//! Step, StepFailed  --Terminate-->                         Terminated
//! any            --a panic caught at the FFI boundary-->   Error
//! any            --Reset-->                                Instantiated
//! ```

use super::phase::{mask, Phase, Refusal, Res};
use super::specimen::Params;
use super::state::FmuState;
use super::Instance;
use crate::log::Category;
use crate::status::Status;
use crate::vars;
use fdem::run::StopReason;

impl Instance {
    /// Refuse a call in a phase its mask does not allow: Error, "illegal call sequence".
    pub fn check(&self, function: &str, allowed: u32) -> Res {
        if self.phase.is_in(allowed) {
            Ok(())
        } else {
            Err(Refusal::error(format!(
                "{function}: illegal call sequence: not allowed in the {:?} state",
                self.phase
            )))
        }
    }

    /// Log a refusal (once) and give its status.
    pub fn report(&self, r: &Refusal) -> Status {
        let cat = match r.status {
            Status::Ok => Category::Events,
            Status::Warning => Category::Warning,
            Status::Discard => Category::Discard,
            Status::Error => Category::Error,
            Status::Fatal => Category::Fatal,
        };
        self.log.log(r.status, cat, &r.message);
        r.status
    }

    /// A panic caught at the FFI boundary: the instance goes to the error state.
    pub fn poison(&mut self, function: &str, what: &str) -> Status {
        self.phase = Phase::Error;
        self.log.log(
            Status::Error,
            Category::Error,
            &format!("{function}: internal error (panic: {what}); the instance is in the error state: Reset, SetFMUstate or free it"),
        );
        Status::Error
    }

    // ---------------------------------------------------------------- set-up

    pub fn setup_experiment(&mut self, start_time: f64, stop_time: Option<f64>) -> Res {
        if !start_time.is_finite() {
            return Err(Refusal::error(format!(
                "startTime must be finite, got {start_time}"
            )));
        }
        if let Some(te) = stop_time {
            if !(te.is_finite() && te >= start_time) {
                return Err(Refusal::error(format!(
                    "stopTime must be finite and >= startTime = {start_time:e}, got {te}"
                )));
            }
        }
        self.start_time = start_time;
        self.stop_time = stop_time;
        Ok(())
    }

    pub fn enter_initialization(&mut self) -> Res {
        self.phase = Phase::Initialization;
        self.log.log(
            Status::Ok,
            Category::Events,
            &format!(
                "initialization: case {:?}, element size {:e} m, start time {:e} s{}",
                self.params.case,
                self.params.element_size,
                self.start_time,
                self.stop_time
                    .map(|t| format!(", stop time {t:e} s"))
                    .unwrap_or_default()
            ),
        );
        Ok(())
    }

    /// Build the model and open the output: Step, or Error when either fails.
    pub fn exit_initialization(&mut self) -> Res {
        if let Err(e) = self.ensure_running() {
            self.phase = Phase::Error;
            return Err(e);
        }
        let r = self.open_output();
        if let Err(e) = r {
            // the model stays usable: the master may Reset and choose another directory
            self.phase = Phase::Error;
            return Err(e);
        }
        self.phase = Phase::Step;
        Ok(())
    }

    // ---------------------------------------------------------------- stepping

    /// Advance from `t` by `h`, landing exactly on `t + h`. The communication point and
    /// the step are checked here; a Discard from the solver leaves the instance in
    /// `StepFailed`.
    pub fn do_step(&mut self, function: &str, t: f64, h: f64) -> Res {
        self.check(function, mask::DO_STEP)?;
        let stop = self.stop_time;
        let r = self
            .running
            .as_ref()
            .ok_or_else(|| Refusal::error(format!("{function}: no model")))?;
        if !(h.is_finite() && h > 0.0) {
            return Err(Refusal::error(format!(
                "{function}: communicationStepSize = {h} refused: it must be finite and > 0"
            )));
        }
        let now = r.solver.time();
        let tol = 1e-9 * h + 1e-12 * now.abs();
        if !t.is_finite() || (t - now).abs() > tol {
            return Err(Refusal::error(format!(
                "{function}: currentCommunicationPoint = {t:e} s, but the FMU is at t = {now:e} s \
                 (difference {:e} s, step size {h:e} s)",
                t - now
            )));
        }
        let target = t + h;
        if let Some(te) = stop {
            if target > te + 1e-9 * h + 1e-12 * te.abs() {
                return Err(Refusal::error(format!(
                    "{function}: the step to {target:e} s passes the stop time {te:e} s"
                )));
            }
        }
        if target <= now {
            return Err(Refusal::error(format!(
                "{function}: the step {h:e} s from {t:e} s does not advance past t = {now:e} s"
            )));
        }
        if let Err(e) = self.advance(function, t, h, target) {
            if e.status == Status::Discard {
                self.phase = Phase::StepFailed;
            }
            return Err(e);
        }
        self.record_step(function)
    }

    /// FMI 2 `fmi2Terminated` status: true once a step was discarded for good.
    pub fn cannot_continue(&self) -> bool {
        self.running.as_ref().is_some_and(|r| r.cannot_continue)
    }

    pub fn last_successful_time(&self) -> f64 {
        self.running
            .as_ref()
            .map_or(self.start_time, |r| r.last_successful_time)
    }

    // ---------------------------------------------------------------- the end

    /// Flush and close the NetCDF file (with the summary), write summary.json.
    pub fn terminate(&mut self) -> Res {
        self.phase = Phase::Terminated;
        self.close_output(StopReason::Terminated)
    }

    /// Back to the state after instantiation: parameters and inputs at their start
    /// values, no solver (the model is kept for reuse), the file closed.
    pub fn reset(&mut self) -> Res {
        let closed = self.close_output(StopReason::Interrupted);
        self.running = None;
        self.params = Params::default();
        self.platen_velocity = vars::START_PLATEN_VELOCITY;
        self.platen_friction = vars::START_PLATEN_FRICTION;
        self.confining_pressure = None;
        self.start_time = 0.0;
        self.stop_time = None;
        self.phase = Phase::Instantiated;
        closed
    }

    /// Before the instance is freed: close the file if the master did not terminate.
    pub fn close(&mut self) {
        if let Err(e) = self.close_output(StopReason::Interrupted) {
            self.report(&e);
        }
    }

    // ---------------------------------------------------------------- FMU state

    /// Restore an FMU state; from `StepFailed` or `Error`, back to `Step`.
    pub fn set_state(&mut self, s: &FmuState) -> Res {
        self.restore_state(s)?;
        if matches!(self.phase, Phase::StepFailed | Phase::Error) {
            self.phase = Phase::Step;
        }
        Ok(())
    }
}
