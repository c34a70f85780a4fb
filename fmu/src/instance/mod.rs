//! One FMU instance, independent of the FMI version. `fmi2.rs` and `fmi3/` are thin
//! `extern "C"` layers over [`Instance`]; everything that can be decided without C
//! pointers is decided here.
//!
//! The generic FMI state machine apart from what this model's values are, top to bottom:
//!
//! - [`lifecycle`]: the state machine itself: the allowed-phase check, refusals and panics
//!   reported, every transition (initialization, a step, terminate, reset, free, an FMU
//!   state restored); the only module that changes the phase;
//! - [`values`]: the model's values by value reference: parameters and inputs set, values
//!   and lazily computed outputs got;
//! - [`state`]: the FMU state ([`FmuState`]), its bytes, saving and restoring it;
//! - [`output`]: `result.nc` and `summary.json`;
//! - [`specimen`]: the parameters ([`Params`]), the case they name, the solver built from
//!   them and what exists beside it ([`Dynamic`]), the solver's part of a step;
//! - [`pool`]: the solver's rayon pool ([`JoinedPool`]);
//! - [`phase`]: the words of the state machine: [`Phase`], the allowed phases of each call
//!   ([`mask`]), a refused call ([`Refusal`]).
//!
//! A module uses only modules below it in this list (and this file's [`Instance`]):
//! `lifecycle` uses `state`, `output` and `specimen`; `values`, `state` and `output` use
//! `specimen`; `specimen` uses `pool`; all but `pool` use `phase`.

pub mod lifecycle;
pub mod output;
pub mod phase;
pub mod pool;
pub mod specimen;
pub mod state;
pub mod values;

#[cfg(test)]
mod tests;

pub use phase::{mask, Phase, Refusal, Res};
pub use pool::JoinedPool;
pub use specimen::{resolve_case, Dynamic, Params};
pub use state::FmuState;

use crate::log::Logger;
use crate::vars;
use specimen::{ModelKey, Running};
use std::ffi::CString;
use std::path::PathBuf;
use std::sync::Arc;

/// One FMU instance.
pub struct Instance {
    pub log: Logger,
    phase: Phase,
    params: Params,
    platen_velocity: f64,
    platen_friction: f64,
    /// the confining pressure input [Pa]; `None` until the master sets it (the case's
    /// `loading.confining_pressure` holds)
    confining_pressure: Option<f64>,
    resources: Option<PathBuf>,
    start_time: f64,
    stop_time: Option<f64>,
    running: Option<Running>,
    /// the last model built, reused by a Reset followed by the same parameters
    model_cache: Option<(ModelKey, Arc<fdem::setup::model::Model>)>,
    /// strings handed out by GetString, valid until the next GetString
    strings: Vec<CString>,
}

impl Instance {
    pub fn new(log: Logger, resources: Option<PathBuf>) -> Instance {
        Instance {
            log,
            phase: Phase::Instantiated,
            params: Params::default(),
            platen_velocity: vars::START_PLATEN_VELOCITY,
            platen_friction: vars::START_PLATEN_FRICTION,
            confining_pressure: None,
            resources,
            start_time: 0.0,
            stop_time: None,
            running: None,
            model_cache: None,
            strings: Vec::new(),
        }
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The current time [s]: the solver's, or the start time before it exists.
    pub fn time(&self) -> f64 {
        self.running
            .as_ref()
            .map_or(self.start_time, |r| r.solver.time())
    }
}
