//! The FMI 3.0 API: all 75 functions of `fmi3Functions.h`, as `extern "C"` glue over
//! [`Instance`]. This FMU is co-simulation only: `fmi3InstantiateCoSimulation` makes an
//! instance, the model-exchange and scheduled-execution ones log and return NULL, and
//! the functions of event mode, clocks, configuration mode, model exchange and
//! derivatives log and return Error. Getters and setters of types the FMU has no
//! variable of return OK for zero value references and Error otherwise. The `const _`
//! lines check each signature against fmi-sys's bindgen types of the standard's header.
//!
//! - here: the status codes, the call guard, instantiation, initialization, a step,
//!   terminate, reset and free (the lifecycle of an instance);
//! - [`values`]: Get/Set of every type;
//! - [`state`]: the FMU state and its serialisation;
//! - [`modes`]: the interfaces this FMU does not support (model exchange, scheduled
//!   execution, event mode, clocks, configuration mode, derivatives, dependencies).
#![allow(non_snake_case)]
#![allow(clippy::missing_safety_doc)]
#![allow(clippy::too_many_arguments)]

pub mod modes;
pub mod state;
pub mod values;

pub use modes::*;
pub use state::*;
pub use values::*;

use crate::ffi::{string, strings, with_instance};
use crate::instance::{mask, Instance, Refusal};
use crate::log::{Callback, Category, Logger};
use crate::status::Status;
use fmi_sys::fmi3::*;
use std::ffi::c_char;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

fn code(s: Status) -> fmi3Status {
    match s {
        Status::Ok => fmi3Status_fmi3OK,
        Status::Warning => fmi3Status_fmi3Warning,
        Status::Discard => fmi3Status_fmi3Discard,
        Status::Error => fmi3Status_fmi3Error,
        Status::Fatal => fmi3Status_fmi3Fatal,
    }
}

unsafe fn call(
    c: fmi3Instance,
    function: &str,
    allowed: u32,
    body: impl FnOnce(&mut Instance) -> Result<(), Refusal>,
) -> fmi3Status {
    // SAFETY: c is null or one of our instances (the master's contract)
    code(unsafe { with_instance(c, function, allowed, body) })
}

#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: fmi3Instance,
    loggingOn: fmi3Boolean,
    nCategories: usize,
    categories: *const fmi3String,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3SetDebugLogging", mask::ALL, |i| {
            let cats = strings(categories, nCategories, "categories")?;
            i.log
                .set_debug_logging(loggingOn, &cats)
                .map_err(|e| Refusal::error(format!("fmi3SetDebugLogging: {e}")))
        })
    }
}

fn refuse_instantiate(
    function: &str,
    name: fmi3String,
    env: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    loggingOn: fmi3Boolean,
) -> fmi3Instance {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: name is NULL or NUL-terminated (the master's contract)
        let n = unsafe { string(name, "instanceName") }
            .ok()
            .flatten()
            .unwrap_or_default();
        let log = Logger::new(
            logMessage.map_or(Callback::None, Callback::Fmi3),
            env,
            &n,
            loggingOn,
        );
        log.log(
            Status::Error,
            Category::Error,
            &format!(
                "{function}: this FMU supports co-simulation only (fmi3InstantiateCoSimulation)"
            ),
        );
    }));
    std::ptr::null_mut()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instanceName: fmi3String,
    _instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
) -> fmi3Instance {
    refuse_instantiate(
        "fmi3InstantiateModelExchange",
        instanceName,
        instanceEnvironment,
        logMessage,
        loggingOn,
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    instanceName: fmi3String,
    _instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _clockUpdate: fmi3ClockUpdateCallback,
    _lockPreemption: fmi3LockPreemptionCallback,
    _unlockPreemption: fmi3UnlockPreemptionCallback,
) -> fmi3Instance {
    refuse_instantiate(
        "fmi3InstantiateScheduledExecution",
        instanceName,
        instanceEnvironment,
        logMessage,
        loggingOn,
    )
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    resourcePath: fmi3String,
    _visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    eventModeUsed: fmi3Boolean,
    _earlyReturnAllowed: fmi3Boolean,
    _requiredIntermediateVariables: *const fmi3ValueReference,
    _nRequiredIntermediateVariables: usize,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _intermediateUpdate: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    let r = catch_unwind(AssertUnwindSafe(|| unsafe {
        let name = string(instanceName, "instanceName")
            .ok()
            .flatten()
            .unwrap_or_default();
        let log = Logger::new(
            logMessage.map_or(Callback::None, Callback::Fmi3),
            instanceEnvironment,
            &name,
            loggingOn,
        );
        let fail = |msg: String| {
            log.log(
                Status::Error,
                Category::Error,
                &format!("fmi3InstantiateCoSimulation: {msg}"),
            );
            std::ptr::null_mut()
        };
        match string(instantiationToken, "instantiationToken") {
            Ok(Some(g)) if g == crate::GUID => {}
            Ok(g) => {
                return fail(format!(
                    "instantiationToken {g:?} does not match this FMU's {} (a model description from another version?)",
                    crate::GUID
                ))
            }
            Err(e) => return fail(e.message),
        }
        if eventModeUsed {
            return fail(
                "eventModeUsed = true: this FMU has no event mode (hasEventMode is false)".into(),
            );
        }
        let resources = match string(resourcePath, "resourcePath") {
            Ok(Some(p)) if !p.is_empty() => Some(PathBuf::from(p)),
            Ok(_) => None,
            Err(e) => return fail(e.message),
        };
        Box::into_raw(Box::new(Instance::new(log, resources))) as fmi3Instance
    }));
    r.unwrap_or(std::ptr::null_mut())
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
    if instance.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| unsafe {
        let mut inst = Box::from_raw(instance as *mut Instance);
        inst.close();
        drop(inst);
    }));
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: fmi3Instance,
    _toleranceDefined: fmi3Boolean,
    _tolerance: fmi3Float64,
    startTime: fmi3Float64,
    stopTimeDefined: fmi3Boolean,
    stopTime: fmi3Float64,
) -> fmi3Status {
    unsafe {
        call(
            instance,
            "fmi3EnterInitializationMode",
            mask::ENTER_INIT,
            |i| {
                i.setup_experiment(startTime, stopTimeDefined.then_some(stopTime))?;
                i.enter_initialization()
            },
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status {
    unsafe {
        call(
            instance,
            "fmi3ExitInitializationMode",
            mask::EXIT_INIT,
            |i| i.exit_initialization(),
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(instance: fmi3Instance) -> fmi3Status {
    unsafe {
        call(instance, "fmi3Terminate", mask::TERMINATE, |i| {
            i.terminate()
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(instance: fmi3Instance) -> fmi3Status {
    unsafe { call(instance, "fmi3Reset", mask::ALL, |i| i.reset()) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    instance: fmi3Instance,
    currentCommunicationPoint: fmi3Float64,
    communicationStepSize: fmi3Float64,
    _noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    eventHandlingNeeded: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    earlyReturn: *mut fmi3Boolean,
    lastSuccessfulTime: *mut fmi3Float64,
) -> fmi3Status {
    unsafe {
        let s = with_instance(instance, "fmi3DoStep", mask::DO_STEP, |i| {
            i.do_step(
                "fmi3DoStep",
                currentCommunicationPoint,
                communicationStepSize,
            )
        });
        if !instance.is_null() {
            let _ = catch_unwind(AssertUnwindSafe(|| {
                let i = &*(instance as *const Instance);
                if !eventHandlingNeeded.is_null() {
                    *eventHandlingNeeded = false;
                }
                if !earlyReturn.is_null() {
                    *earlyReturn = false;
                }
                if !terminateSimulation.is_null() {
                    *terminateSimulation = i.cannot_continue();
                }
                if !lastSuccessfulTime.is_null() {
                    *lastSuccessfulTime = i.last_successful_time();
                }
            }));
        }
        code(s)
    }
}

// The signatures here and in `values`, `state` and `modes` are those of the standard's
// header (fmi-sys's bindgen types).
const _: fmi3GetVersionTYPE = Some(fmi3GetVersion);
const _: fmi3SetDebugLoggingTYPE = Some(fmi3SetDebugLogging);
const _: fmi3InstantiateModelExchangeTYPE = Some(fmi3InstantiateModelExchange);
const _: fmi3InstantiateCoSimulationTYPE = Some(fmi3InstantiateCoSimulation);
const _: fmi3InstantiateScheduledExecutionTYPE = Some(fmi3InstantiateScheduledExecution);
const _: fmi3FreeInstanceTYPE = Some(fmi3FreeInstance);
const _: fmi3EnterInitializationModeTYPE = Some(fmi3EnterInitializationMode);
const _: fmi3ExitInitializationModeTYPE = Some(fmi3ExitInitializationMode);
const _: fmi3EnterEventModeTYPE = Some(fmi3EnterEventMode);
const _: fmi3TerminateTYPE = Some(fmi3Terminate);
const _: fmi3ResetTYPE = Some(fmi3Reset);
const _: fmi3GetFloat32TYPE = Some(fmi3GetFloat32);
const _: fmi3GetFloat64TYPE = Some(fmi3GetFloat64);
const _: fmi3GetInt8TYPE = Some(fmi3GetInt8);
const _: fmi3GetUInt8TYPE = Some(fmi3GetUInt8);
const _: fmi3GetInt16TYPE = Some(fmi3GetInt16);
const _: fmi3GetUInt16TYPE = Some(fmi3GetUInt16);
const _: fmi3GetInt32TYPE = Some(fmi3GetInt32);
const _: fmi3GetUInt32TYPE = Some(fmi3GetUInt32);
const _: fmi3GetInt64TYPE = Some(fmi3GetInt64);
const _: fmi3GetUInt64TYPE = Some(fmi3GetUInt64);
const _: fmi3GetBooleanTYPE = Some(fmi3GetBoolean);
const _: fmi3GetStringTYPE = Some(fmi3GetString);
const _: fmi3GetBinaryTYPE = Some(fmi3GetBinary);
const _: fmi3GetClockTYPE = Some(fmi3GetClock);
const _: fmi3SetFloat32TYPE = Some(fmi3SetFloat32);
const _: fmi3SetFloat64TYPE = Some(fmi3SetFloat64);
const _: fmi3SetInt8TYPE = Some(fmi3SetInt8);
const _: fmi3SetUInt8TYPE = Some(fmi3SetUInt8);
const _: fmi3SetInt16TYPE = Some(fmi3SetInt16);
const _: fmi3SetUInt16TYPE = Some(fmi3SetUInt16);
const _: fmi3SetInt32TYPE = Some(fmi3SetInt32);
const _: fmi3SetUInt32TYPE = Some(fmi3SetUInt32);
const _: fmi3SetInt64TYPE = Some(fmi3SetInt64);
const _: fmi3SetUInt64TYPE = Some(fmi3SetUInt64);
const _: fmi3SetBooleanTYPE = Some(fmi3SetBoolean);
const _: fmi3SetStringTYPE = Some(fmi3SetString);
const _: fmi3SetBinaryTYPE = Some(fmi3SetBinary);
const _: fmi3SetClockTYPE = Some(fmi3SetClock);
const _: fmi3GetNumberOfVariableDependenciesTYPE = Some(fmi3GetNumberOfVariableDependencies);
const _: fmi3GetVariableDependenciesTYPE = Some(fmi3GetVariableDependencies);
const _: fmi3GetFMUStateTYPE = Some(fmi3GetFMUState);
const _: fmi3SetFMUStateTYPE = Some(fmi3SetFMUState);
const _: fmi3FreeFMUStateTYPE = Some(fmi3FreeFMUState);
const _: fmi3SerializedFMUStateSizeTYPE = Some(fmi3SerializedFMUStateSize);
const _: fmi3SerializeFMUStateTYPE = Some(fmi3SerializeFMUState);
const _: fmi3DeserializeFMUStateTYPE = Some(fmi3DeserializeFMUState);
const _: fmi3GetDirectionalDerivativeTYPE = Some(fmi3GetDirectionalDerivative);
const _: fmi3GetAdjointDerivativeTYPE = Some(fmi3GetAdjointDerivative);
const _: fmi3EnterConfigurationModeTYPE = Some(fmi3EnterConfigurationMode);
const _: fmi3ExitConfigurationModeTYPE = Some(fmi3ExitConfigurationMode);
const _: fmi3GetIntervalDecimalTYPE = Some(fmi3GetIntervalDecimal);
const _: fmi3GetIntervalFractionTYPE = Some(fmi3GetIntervalFraction);
const _: fmi3GetShiftDecimalTYPE = Some(fmi3GetShiftDecimal);
const _: fmi3GetShiftFractionTYPE = Some(fmi3GetShiftFraction);
const _: fmi3SetIntervalDecimalTYPE = Some(fmi3SetIntervalDecimal);
const _: fmi3SetIntervalFractionTYPE = Some(fmi3SetIntervalFraction);
const _: fmi3SetShiftDecimalTYPE = Some(fmi3SetShiftDecimal);
const _: fmi3SetShiftFractionTYPE = Some(fmi3SetShiftFraction);
const _: fmi3EvaluateDiscreteStatesTYPE = Some(fmi3EvaluateDiscreteStates);
const _: fmi3UpdateDiscreteStatesTYPE = Some(fmi3UpdateDiscreteStates);
const _: fmi3EnterContinuousTimeModeTYPE = Some(fmi3EnterContinuousTimeMode);
const _: fmi3CompletedIntegratorStepTYPE = Some(fmi3CompletedIntegratorStep);
const _: fmi3SetTimeTYPE = Some(fmi3SetTime);
const _: fmi3SetContinuousStatesTYPE = Some(fmi3SetContinuousStates);
const _: fmi3GetContinuousStateDerivativesTYPE = Some(fmi3GetContinuousStateDerivatives);
const _: fmi3GetEventIndicatorsTYPE = Some(fmi3GetEventIndicators);
const _: fmi3GetContinuousStatesTYPE = Some(fmi3GetContinuousStates);
const _: fmi3GetNominalsOfContinuousStatesTYPE = Some(fmi3GetNominalsOfContinuousStates);
const _: fmi3GetNumberOfEventIndicatorsTYPE = Some(fmi3GetNumberOfEventIndicators);
const _: fmi3GetNumberOfContinuousStatesTYPE = Some(fmi3GetNumberOfContinuousStates);
const _: fmi3EnterStepModeTYPE = Some(fmi3EnterStepMode);
const _: fmi3GetOutputDerivativesTYPE = Some(fmi3GetOutputDerivatives);
const _: fmi3DoStepTYPE = Some(fmi3DoStep);
const _: fmi3ActivateModelPartitionTYPE = Some(fmi3ActivateModelPartition);

/// Number of exported FMI 3 functions (each has a signature check above).
pub const N_FUNCTIONS: usize = 75;
