//! The status of a call, below every module that returns or logs one: `instance` decides
//! it, `log` names it, `ffi`, `fmi2` and `fmi3` map it to `fmi2Status` / `fmi3Status`.

/// Status of a call, mapped to `fmi2Status` / `fmi3Status` by the glue.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    Ok,
    Warning,
    Discard,
    Error,
    Fatal,
}
