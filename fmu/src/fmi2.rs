//! The FMI 2.0 co-simulation API: all 34 functions of `fmi2Functions.h` (common and
//! co-simulation), as `extern "C"` glue over [`Instance`]. Every function checks its
//! allowed states, catches panics and logs a refusal once; the ones this FMU does not
//! support (input/output derivatives, asynchronous steps, directional derivatives) log
//! and return Error. The `const _` lines check each signature against fmi-sys's bindgen
//! types of the standard's header.
#![allow(non_snake_case)]
#![allow(clippy::missing_safety_doc)]

use crate::ffi::{
    resource_uri_to_path, slice, slice_mut, state, string, strings, unsupported, with_instance,
};
use crate::instance::{mask, Instance, Refusal};
use crate::log::{Callback, Category, Logger};
use crate::status::Status;
use fmi_sys::fmi2::*;
use std::ffi::c_char;
use std::panic::{catch_unwind, AssertUnwindSafe};

fn code(s: Status) -> fmi2Status {
    match s {
        Status::Ok => fmi2Status_fmi2OK,
        Status::Warning => fmi2Status_fmi2Warning,
        Status::Discard => fmi2Status_fmi2Discard,
        Status::Error => fmi2Status_fmi2Error,
        Status::Fatal => fmi2Status_fmi2Fatal,
    }
}

unsafe fn call(
    c: fmi2Component,
    function: &str,
    allowed: u32,
    body: impl FnOnce(&mut Instance) -> Result<(), Refusal>,
) -> fmi2Status {
    // SAFETY: c is null or one of our instances (the master's contract)
    code(unsafe { with_instance(c, function, allowed, body) })
}

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetDebugLogging", mask::ALL, |i| {
            let cats = strings(categories, nCategories, "categories")?;
            i.log
                .set_debug_logging(loggingOn != 0, &cats)
                .map_err(|e| Refusal::error(format!("fmi2SetDebugLogging: {e}")))
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    let r = catch_unwind(AssertUnwindSafe(|| unsafe {
        let (callback, env) = if functions.is_null() {
            (Callback::None, std::ptr::null_mut())
        } else {
            let f = &*functions;
            (
                f.logger.map_or(Callback::None, Callback::Fmi2),
                f.componentEnvironment,
            )
        };
        let name = string(instanceName, "instanceName")
            .ok()
            .flatten()
            .unwrap_or_default();
        let log = Logger::new(callback, env, &name, loggingOn != 0);
        let fail = |msg: String| {
            log.log(
                Status::Error,
                Category::Error,
                &format!("fmi2Instantiate: {msg}"),
            );
            std::ptr::null_mut()
        };
        if fmuType != fmi2Type_fmi2CoSimulation {
            return fail(
                "this FMU supports co-simulation only (fmuType = fmi2CoSimulation)".into(),
            );
        }
        match string(fmuGUID, "fmuGUID") {
            Ok(Some(g)) if g == crate::GUID => {}
            Ok(g) => {
                return fail(format!(
                    "fmuGUID {g:?} does not match this FMU's {} (a model description from another version?)",
                    crate::GUID
                ))
            }
            Err(e) => return fail(e.message),
        }
        let resources = match string(fmuResourceLocation, "fmuResourceLocation") {
            Ok(Some(uri)) if !uri.is_empty() => match resource_uri_to_path(&uri) {
                Some(p) => Some(p),
                None => return fail(format!("fmuResourceLocation {uri:?} is not a file: URI")),
            },
            Ok(_) => None,
            Err(e) => return fail(e.message),
        };
        let inst = Box::new(Instance::new(log, resources));
        Box::into_raw(inst) as fmi2Component
    }));
    r.unwrap_or(std::ptr::null_mut())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| unsafe {
        let mut inst = Box::from_raw(c as *mut Instance);
        inst.close();
        drop(inst);
    }));
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    _toleranceDefined: fmi2Boolean,
    _tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetupExperiment", mask::SETUP, |i| {
            i.setup_experiment(startTime, (stopTimeDefined != 0).then_some(stopTime))
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    unsafe {
        call(c, "fmi2EnterInitializationMode", mask::ENTER_INIT, |i| {
            i.enter_initialization()
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    unsafe {
        call(c, "fmi2ExitInitializationMode", mask::EXIT_INIT, |i| {
            i.exit_initialization()
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    unsafe { call(c, "fmi2Terminate", mask::TERMINATE, |i| i.terminate()) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    unsafe { call(c, "fmi2Reset", mask::ALL, |i| i.reset()) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetReal", mask::GET, |i| {
            let vrs = slice(vr, nvr, "vr")?;
            let out = slice_mut(value, nvr, "value")?;
            if vrs.contains(&crate::vars::vr::TIME) {
                return Err(Refusal::error(
                    "fmi2GetReal: value reference 0 (time) is FMI 3 only",
                ));
            }
            i.get_real(vrs, out)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetInteger", mask::GET, |i| {
            i.get_integer(slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetBoolean", mask::GET, |i| {
            let vrs = slice(vr, nvr, "vr")?;
            let out = slice_mut(value, nvr, "value")?;
            let mut b = vec![false; nvr];
            i.get_boolean(vrs, &mut b)?;
            for (o, v) in out.iter_mut().zip(b) {
                *o = v as fmi2Boolean;
            }
            Ok(())
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetString", mask::GET, |i| {
            let vrs = slice(vr, nvr, "vr")?;
            let out = slice_mut(value, nvr, "value")?;
            let s = i.get_string(vrs)?;
            for (o, v) in out.iter_mut().zip(s) {
                *o = v.as_ptr();
            }
            Ok(())
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetReal", mask::ALL, |i| {
            i.set_real(
                "fmi2SetReal",
                slice(vr, nvr, "vr")?,
                slice(value, nvr, "value")?,
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetInteger", mask::ALL, |i| {
            i.set_integer(
                "fmi2SetInteger",
                slice(vr, nvr, "vr")?,
                slice(value, nvr, "value")?,
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetBoolean", mask::ALL, |i| {
            let v: Vec<bool> = slice(value, nvr, "value")?
                .iter()
                .map(|&b| b != 0)
                .collect();
            i.set_boolean("fmi2SetBoolean", slice(vr, nvr, "vr")?, &v)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetString", mask::ALL, |i| {
            let v = strings(value, nvr, "value")?;
            i.set_string("fmi2SetString", slice(vr, nvr, "vr")?, &v)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetFMUstate", mask::GET_STATE, |i| {
            state::get(i, "fmi2GetFMUstate", FMUstate)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetFMUstate", mask::SET_STATE, |i| {
            state::set(i, "fmi2SetFMUstate", FMUstate)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2FreeFMUstate", mask::FREE_STATE, |_| {
            state::free(FMUstate)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2SerializedFMUstateSize", mask::SERIALIZE, |_| {
            state::size("fmi2SerializedFMUstateSize", FMUstate, size)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2SerializeFMUstate", mask::SERIALIZE, |_| {
            state::serialize(
                "fmi2SerializeFMUstate",
                FMUstate,
                serializedState as *mut u8,
                size,
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2DeSerializeFMUstate", mask::SERIALIZE, |_| {
            state::deserialize(
                "fmi2DeSerializeFMUstate",
                serializedState as *const u8,
                size,
                FMUstate,
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    _vUnknown_ref: *const fmi2ValueReference,
    _nUnknown: usize,
    _vKnown_ref: *const fmi2ValueReference,
    _nKnown: usize,
    _dvKnown: *const fmi2Real,
    _dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetDirectionalDerivative", mask::ALL, |_| {
            unsupported(
                "fmi2GetDirectionalDerivative",
                "providesDirectionalDerivative is false",
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetRealInputDerivatives", mask::ALL, |_| {
            unsupported(
                "fmi2SetRealInputDerivatives",
                "canInterpolateInputs is false: inputs are held over each step",
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetRealOutputDerivatives", mask::ALL, |_| {
            unsupported(
                "fmi2GetRealOutputDerivatives",
                "maxOutputDerivativeOrder is 0",
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2DoStep", mask::DO_STEP, |i| {
            i.do_step(
                "fmi2DoStep",
                currentCommunicationPoint,
                communicationStepSize,
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    unsafe {
        call(c, "fmi2CancelStep", mask::ALL, |_| {
            unsupported(
                "fmi2CancelStep",
                "steps are synchronous (canRunAsynchronuously is false)",
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    _value: *mut fmi2Status,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetStatus", mask::STATUS, |_| {
            Err(Refusal::error(format!(
                "fmi2GetStatus: status kind {s} is not provided: steps are synchronous and never pending"
            )))
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetRealStatus", mask::STATUS, |i| {
            if s != fmi2StatusKind_fmi2LastSuccessfulTime {
                return Err(Refusal::error(format!(
                    "fmi2GetRealStatus: status kind {s} has no real value (only fmi2LastSuccessfulTime)"
                )));
            }
            if value.is_null() {
                return Err(Refusal::error("fmi2GetRealStatus: value is NULL"));
            }
            *value = i.last_successful_time();
            Ok(())
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    _value: *mut fmi2Integer,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetIntegerStatus", mask::STATUS, |_| {
            Err(Refusal::error(format!(
                "fmi2GetIntegerStatus: status kind {s} has no integer value"
            )))
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetBooleanStatus", mask::STATUS, |i| {
            if s != fmi2StatusKind_fmi2Terminated {
                return Err(Refusal::error(format!(
                    "fmi2GetBooleanStatus: status kind {s} has no boolean value (only fmi2Terminated)"
                )));
            }
            if value.is_null() {
                return Err(Refusal::error("fmi2GetBooleanStatus: value is NULL"));
            }
            *value = i.cannot_continue() as fmi2Boolean;
            Ok(())
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    _value: *mut fmi2String,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetStringStatus", mask::STATUS, |_| {
            Err(Refusal::error(format!(
                "fmi2GetStringStatus: status kind {s} is not provided: steps are never pending"
            )))
        })
    }
}

// The signatures above are those of the standard's header (fmi-sys's bindgen types).
const _: fmi2GetTypesPlatformTYPE = Some(fmi2GetTypesPlatform);
const _: fmi2GetVersionTYPE = Some(fmi2GetVersion);
const _: fmi2SetDebugLoggingTYPE = Some(fmi2SetDebugLogging);
const _: fmi2InstantiateTYPE = Some(fmi2Instantiate);
const _: fmi2FreeInstanceTYPE = Some(fmi2FreeInstance);
const _: fmi2SetupExperimentTYPE = Some(fmi2SetupExperiment);
const _: fmi2EnterInitializationModeTYPE = Some(fmi2EnterInitializationMode);
const _: fmi2ExitInitializationModeTYPE = Some(fmi2ExitInitializationMode);
const _: fmi2TerminateTYPE = Some(fmi2Terminate);
const _: fmi2ResetTYPE = Some(fmi2Reset);
const _: fmi2GetRealTYPE = Some(fmi2GetReal);
const _: fmi2GetIntegerTYPE = Some(fmi2GetInteger);
const _: fmi2GetBooleanTYPE = Some(fmi2GetBoolean);
const _: fmi2GetStringTYPE = Some(fmi2GetString);
const _: fmi2SetRealTYPE = Some(fmi2SetReal);
const _: fmi2SetIntegerTYPE = Some(fmi2SetInteger);
const _: fmi2SetBooleanTYPE = Some(fmi2SetBoolean);
const _: fmi2SetStringTYPE = Some(fmi2SetString);
const _: fmi2GetFMUstateTYPE = Some(fmi2GetFMUstate);
const _: fmi2SetFMUstateTYPE = Some(fmi2SetFMUstate);
const _: fmi2FreeFMUstateTYPE = Some(fmi2FreeFMUstate);
const _: fmi2SerializedFMUstateSizeTYPE = Some(fmi2SerializedFMUstateSize);
const _: fmi2SerializeFMUstateTYPE = Some(fmi2SerializeFMUstate);
const _: fmi2DeSerializeFMUstateTYPE = Some(fmi2DeSerializeFMUstate);
const _: fmi2GetDirectionalDerivativeTYPE = Some(fmi2GetDirectionalDerivative);
const _: fmi2SetRealInputDerivativesTYPE = Some(fmi2SetRealInputDerivatives);
const _: fmi2GetRealOutputDerivativesTYPE = Some(fmi2GetRealOutputDerivatives);
const _: fmi2DoStepTYPE = Some(fmi2DoStep);
const _: fmi2CancelStepTYPE = Some(fmi2CancelStep);
const _: fmi2GetStatusTYPE = Some(fmi2GetStatus);
const _: fmi2GetRealStatusTYPE = Some(fmi2GetRealStatus);
const _: fmi2GetIntegerStatusTYPE = Some(fmi2GetIntegerStatus);
const _: fmi2GetBooleanStatusTYPE = Some(fmi2GetBooleanStatus);
const _: fmi2GetStringStatusTYPE = Some(fmi2GetStringStatus);

/// Names of the 34 exported FMI 2 functions (checked by a test against the library).
pub const FUNCTIONS: [&str; 34] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];
