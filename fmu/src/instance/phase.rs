//! The words of the FMI state machine, below everything else in the instance: the
//! phases an instance goes through ([`Phase`]), the phases in which each call is allowed
//! ([`mask`]), and a refused or failed call ([`Refusal`]). Nothing here knows the model.

use crate::status::Status;
use serde::{Deserialize, Serialize};

/// The states of the co-simulation state machine (FMI 2 and FMI 3 CS share them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    Instantiated = 1,
    Initialization = 2,
    /// FMI 2 "stepComplete", FMI 3 "Step Mode"
    Step = 4,
    /// after a step returned Discard (FMI 2 "stepFailed")
    StepFailed = 8,
    Terminated = 16,
    /// after an internal failure (a panic, a model that could not be built)
    Error = 32,
}

impl Phase {
    /// Whether this phase is one of the `allowed` ones (a [`mask`]).
    pub fn is_in(self, allowed: u32) -> bool {
        allowed & self as u32 != 0
    }
}

/// Bit masks of the phases in which a call is allowed.
pub mod mask {
    use super::Phase::*;
    pub const ALL: u32 = Instantiated as u32
        | Initialization as u32
        | Step as u32
        | StepFailed as u32
        | Terminated as u32
        | Error as u32;
    pub const SETUP: u32 = Instantiated as u32;
    pub const ENTER_INIT: u32 = Instantiated as u32;
    pub const EXIT_INIT: u32 = Initialization as u32;
    pub const SET_PARAMETER: u32 = Instantiated as u32 | Initialization as u32;
    pub const SET_INPUT: u32 = Instantiated as u32 | Initialization as u32 | Step as u32;
    pub const GET: u32 =
        Initialization as u32 | Step as u32 | StepFailed as u32 | Terminated as u32 | Error as u32;
    pub const DO_STEP: u32 = Step as u32;
    pub const TERMINATE: u32 = Step as u32 | StepFailed as u32;
    pub const STATUS: u32 = Step as u32 | StepFailed as u32 | Terminated as u32;
    pub const GET_STATE: u32 =
        Initialization as u32 | Step as u32 | StepFailed as u32 | Terminated as u32 | Error as u32;
    pub const SET_STATE: u32 = GET_STATE;
    pub const FREE_STATE: u32 = ALL;
    pub const SERIALIZE: u32 = ALL;
}

/// A refused or failed call: the status to return and the message to log.
#[derive(Debug, Clone, PartialEq)]
pub struct Refusal {
    pub status: Status,
    pub message: String,
}

impl Refusal {
    pub fn error(message: impl Into<String>) -> Refusal {
        Refusal {
            status: Status::Error,
            message: message.into(),
        }
    }
}

pub type Res<T = ()> = Result<T, Refusal>;
