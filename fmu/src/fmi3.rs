//! The FMI 3.0 API: all 75 functions of `fmi3Functions.h`, as `extern "C"` glue over
//! [`Instance`]. This FMU is co-simulation only: `fmi3InstantiateCoSimulation` makes an
//! instance, the model-exchange and scheduled-execution ones log and return NULL, and
//! the functions of event mode, clocks, configuration mode, model exchange and
//! derivatives log and return Error. Getters and setters of types the FMU has no
//! variable of return OK for zero value references and Error otherwise. The `const _`
//! lines check each signature against fmi-sys's bindgen types of the standard's header.
#![allow(non_snake_case)]
#![allow(clippy::missing_safety_doc)]
#![allow(clippy::too_many_arguments)]

use crate::ffi::{slice, slice_mut, state, string, strings, unsupported, with_instance};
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
pub unsafe extern "C" fn fmi3EnterEventMode(instance: fmi3Instance) -> fmi3Status {
    unsafe {
        call(instance, "fmi3EnterEventMode", mask::ALL, |_| {
            unsupported("fmi3EnterEventMode", "this FMU has no event mode")
        })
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

/// Get/Set of a type this FMU has no variable of: OK for no value references.
macro_rules! no_such_type {
    ($get:ident, $set:ident, $t:ty, $name:literal) => {
        #[no_mangle]
        pub unsafe extern "C" fn $get(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            _values: *mut $t,
            _nValues: usize,
        ) -> fmi3Status {
            unsafe {
                call(instance, stringify!($get), mask::GET, |_| {
                    no_variables(stringify!($get), $name, valueReferences, nValueReferences)
                })
            }
        }
        #[no_mangle]
        pub unsafe extern "C" fn $set(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            _values: *const $t,
            _nValues: usize,
        ) -> fmi3Status {
            unsafe {
                call(instance, stringify!($set), mask::ALL, |_| {
                    no_variables(stringify!($set), $name, valueReferences, nValueReferences)
                })
            }
        }
    };
}

unsafe fn no_variables(
    function: &str,
    ty: &str,
    vrs: *const fmi3ValueReference,
    n: usize,
) -> Result<(), Refusal> {
    if n == 0 {
        return Ok(());
    }
    // SAFETY: vrs points at n value references (the master's contract)
    let vrs = unsafe { slice(vrs, n, "valueReferences")? };
    Err(Refusal::error(format!(
        "{function}: this FMU has no {ty} variables (value references {vrs:?})"
    )))
}

no_such_type!(fmi3GetFloat32, fmi3SetFloat32, fmi3Float32, "Float32");
no_such_type!(fmi3GetInt8, fmi3SetInt8, fmi3Int8, "Int8");
no_such_type!(fmi3GetUInt8, fmi3SetUInt8, fmi3UInt8, "UInt8");
no_such_type!(fmi3GetInt16, fmi3SetInt16, fmi3Int16, "Int16");
no_such_type!(fmi3GetUInt16, fmi3SetUInt16, fmi3UInt16, "UInt16");
no_such_type!(fmi3GetUInt32, fmi3SetUInt32, fmi3UInt32, "UInt32");
no_such_type!(fmi3GetInt64, fmi3SetInt64, fmi3Int64, "Int64");
no_such_type!(fmi3GetUInt64, fmi3SetUInt64, fmi3UInt64, "UInt64");

/// FMI 3 passes the number of values too: scalars only, so it must equal the number of
/// value references.
fn check_counts(function: &str, nvr: usize, nvalues: usize) -> Result<(), Refusal> {
    if nvr != nvalues {
        return Err(Refusal::error(format!(
            "{function}: {nvr} value references but {nvalues} values (all variables are scalars)"
        )));
    }
    Ok(())
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3GetFloat64", mask::GET, |i| {
            check_counts("fmi3GetFloat64", nValueReferences, nValues)?;
            i.get_real(
                slice(valueReferences, nValueReferences, "valueReferences")?,
                slice_mut(values, nValues, "values")?,
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3SetFloat64", mask::ALL, |i| {
            check_counts("fmi3SetFloat64", nValueReferences, nValues)?;
            i.set_real(
                "fmi3SetFloat64",
                slice(valueReferences, nValueReferences, "valueReferences")?,
                slice(values, nValues, "values")?,
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetInt32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Int32,
    nValues: usize,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3GetInt32", mask::GET, |i| {
            check_counts("fmi3GetInt32", nValueReferences, nValues)?;
            i.get_integer(
                slice(valueReferences, nValueReferences, "valueReferences")?,
                slice_mut(values, nValues, "values")?,
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt32(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Int32,
    nValues: usize,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3SetInt32", mask::ALL, |i| {
            check_counts("fmi3SetInt32", nValueReferences, nValues)?;
            i.set_integer(
                "fmi3SetInt32",
                slice(valueReferences, nValueReferences, "valueReferences")?,
                slice(values, nValues, "values")?,
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetBoolean(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3GetBoolean", mask::GET, |i| {
            check_counts("fmi3GetBoolean", nValueReferences, nValues)?;
            i.get_boolean(
                slice(valueReferences, nValueReferences, "valueReferences")?,
                slice_mut(values, nValues, "values")?,
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetBoolean(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Boolean,
    nValues: usize,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3SetBoolean", mask::ALL, |i| {
            check_counts("fmi3SetBoolean", nValueReferences, nValues)?;
            i.set_boolean(
                "fmi3SetBoolean",
                slice(valueReferences, nValueReferences, "valueReferences")?,
                slice(values, nValues, "values")?,
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetString(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3String,
    nValues: usize,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3GetString", mask::GET, |i| {
            check_counts("fmi3GetString", nValueReferences, nValues)?;
            let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
            let out = slice_mut(values, nValues, "values")?;
            let s = i.get_string(vrs)?;
            for (o, v) in out.iter_mut().zip(s) {
                *o = v.as_ptr();
            }
            Ok(())
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetString(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3String,
    nValues: usize,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3SetString", mask::ALL, |i| {
            check_counts("fmi3SetString", nValueReferences, nValues)?;
            let v = strings(values, nValues, "values")?;
            i.set_string(
                "fmi3SetString",
                slice(valueReferences, nValueReferences, "valueReferences")?,
                &v,
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _valueSizes: *mut usize,
    _values: *mut fmi3Binary,
    _nValues: usize,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3GetBinary", mask::GET, |_| {
            no_variables("fmi3GetBinary", "Binary", valueReferences, nValueReferences)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _valueSizes: *const usize,
    _values: *const fmi3Binary,
    _nValues: usize,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3SetBinary", mask::ALL, |_| {
            no_variables("fmi3SetBinary", "Binary", valueReferences, nValueReferences)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetClock(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _values: *mut fmi3Clock,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3GetClock", mask::ALL, |_| {
            no_variables("fmi3GetClock", "Clock", valueReferences, nValueReferences)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetClock(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _values: *const fmi3Clock,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3SetClock", mask::ALL, |_| {
            no_variables("fmi3SetClock", "Clock", valueReferences, nValueReferences)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
    instance: fmi3Instance,
    _valueReference: fmi3ValueReference,
    _nDependencies: *mut usize,
) -> fmi3Status {
    unsafe {
        call(
            instance,
            "fmi3GetNumberOfVariableDependencies",
            mask::ALL,
            |_| {
                unsupported(
                    "fmi3GetNumberOfVariableDependencies",
                    "the model description declares no dependencies",
                )
            },
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetVariableDependencies(
    instance: fmi3Instance,
    _dependent: fmi3ValueReference,
    _elementIndicesOfDependent: *mut usize,
    _independents: *mut fmi3ValueReference,
    _elementIndicesOfIndependents: *mut usize,
    _dependencyKinds: *mut fmi3DependencyKind,
    _nDependencies: usize,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3GetVariableDependencies", mask::ALL, |_| {
            unsupported(
                "fmi3GetVariableDependencies",
                "the model description declares no dependencies",
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(
    instance: fmi3Instance,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3GetFMUState", mask::GET_STATE, |i| {
            state::get(i, "fmi3GetFMUState", FMUState)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFMUState(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3SetFMUState", mask::SET_STATE, |i| {
            state::set(i, "fmi3SetFMUState", FMUState)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(
    instance: fmi3Instance,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3FreeFMUState", mask::FREE_STATE, |_| {
            state::free(FMUState)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    unsafe {
        call(
            instance,
            "fmi3SerializedFMUStateSize",
            mask::SERIALIZE,
            |_| state::size("fmi3SerializedFMUStateSize", FMUState, size),
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    serializedState: *mut fmi3Byte,
    size: usize,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3SerializeFMUState", mask::SERIALIZE, |_| {
            state::serialize("fmi3SerializeFMUState", FMUState, serializedState, size)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    instance: fmi3Instance,
    serializedState: *const fmi3Byte,
    size: usize,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3DeserializeFMUState", mask::SERIALIZE, |_| {
            state::deserialize("fmi3DeserializeFMUState", serializedState, size, FMUState)
        })
    }
}

macro_rules! derivative_fn {
    ($name:ident) => {
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            instance: fmi3Instance,
            _unknowns: *const fmi3ValueReference,
            _nUnknowns: usize,
            _knowns: *const fmi3ValueReference,
            _nKnowns: usize,
            _seed: *const fmi3Float64,
            _nSeed: usize,
            _sensitivity: *mut fmi3Float64,
            _nSensitivity: usize,
        ) -> fmi3Status {
            unsafe {
                call(instance, stringify!($name), mask::ALL, |_| {
                    unsupported(stringify!($name), "the FMU provides no derivatives")
                })
            }
        }
    };
}

derivative_fn!(fmi3GetDirectionalDerivative);
derivative_fn!(fmi3GetAdjointDerivative);

/// Functions with only the instance argument that this FMU does not support.
macro_rules! unsupported_0 {
    ($name:ident, $why:literal) => {
        #[no_mangle]
        pub unsafe extern "C" fn $name(instance: fmi3Instance) -> fmi3Status {
            unsafe {
                call(instance, stringify!($name), mask::ALL, |_| {
                    unsupported(stringify!($name), $why)
                })
            }
        }
    };
}

unsupported_0!(
    fmi3EnterConfigurationMode,
    "the FMU has no structural parameters"
);
unsupported_0!(
    fmi3ExitConfigurationMode,
    "the FMU has no structural parameters"
);
unsupported_0!(
    fmi3EvaluateDiscreteStates,
    "co-simulation without event mode"
);
unsupported_0!(fmi3EnterContinuousTimeMode, "model exchange only");
unsupported_0!(
    fmi3EnterStepMode,
    "the FMU has no event mode, so it never leaves step mode"
);

#[no_mangle]
pub unsafe extern "C" fn fmi3GetIntervalDecimal(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _intervals: *mut fmi3Float64,
    _qualifiers: *mut fmi3IntervalQualifier,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3GetIntervalDecimal", mask::ALL, |_| {
            unsupported("fmi3GetIntervalDecimal", "the FMU has no clocks")
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetIntervalFraction(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _counters: *mut fmi3UInt64,
    _resolutions: *mut fmi3UInt64,
    _qualifiers: *mut fmi3IntervalQualifier,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3GetIntervalFraction", mask::ALL, |_| {
            unsupported("fmi3GetIntervalFraction", "the FMU has no clocks")
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetShiftDecimal(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _shifts: *mut fmi3Float64,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3GetShiftDecimal", mask::ALL, |_| {
            unsupported("fmi3GetShiftDecimal", "the FMU has no clocks")
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetShiftFraction(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _counters: *mut fmi3UInt64,
    _resolutions: *mut fmi3UInt64,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3GetShiftFraction", mask::ALL, |_| {
            unsupported("fmi3GetShiftFraction", "the FMU has no clocks")
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetIntervalDecimal(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _intervals: *const fmi3Float64,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3SetIntervalDecimal", mask::ALL, |_| {
            unsupported("fmi3SetIntervalDecimal", "the FMU has no clocks")
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetIntervalFraction(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _counters: *const fmi3UInt64,
    _resolutions: *const fmi3UInt64,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3SetIntervalFraction", mask::ALL, |_| {
            unsupported("fmi3SetIntervalFraction", "the FMU has no clocks")
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetShiftDecimal(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _shifts: *const fmi3Float64,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3SetShiftDecimal", mask::ALL, |_| {
            unsupported("fmi3SetShiftDecimal", "the FMU has no clocks")
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetShiftFraction(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _counters: *const fmi3UInt64,
    _resolutions: *const fmi3UInt64,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3SetShiftFraction", mask::ALL, |_| {
            unsupported("fmi3SetShiftFraction", "the FMU has no clocks")
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
    instance: fmi3Instance,
    _discreteStatesNeedUpdate: *mut fmi3Boolean,
    _terminateSimulation: *mut fmi3Boolean,
    _nominalsOfContinuousStatesChanged: *mut fmi3Boolean,
    _valuesOfContinuousStatesChanged: *mut fmi3Boolean,
    _nextEventTimeDefined: *mut fmi3Boolean,
    _nextEventTime: *mut fmi3Float64,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3UpdateDiscreteStates", mask::ALL, |_| {
            unsupported("fmi3UpdateDiscreteStates", "the FMU has no event mode")
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
    instance: fmi3Instance,
    _noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    _enterEventMode: *mut fmi3Boolean,
    _terminateSimulation: *mut fmi3Boolean,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3CompletedIntegratorStep", mask::ALL, |_| {
            unsupported("fmi3CompletedIntegratorStep", "model exchange only")
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetTime(instance: fmi3Instance, _time: fmi3Float64) -> fmi3Status {
    unsafe {
        call(instance, "fmi3SetTime", mask::ALL, |_| {
            unsupported("fmi3SetTime", "model exchange only")
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetContinuousStates(
    instance: fmi3Instance,
    _continuousStates: *const fmi3Float64,
    _nContinuousStates: usize,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3SetContinuousStates", mask::ALL, |_| {
            unsupported("fmi3SetContinuousStates", "model exchange only")
        })
    }
}

macro_rules! me_array_fn {
    ($name:ident) => {
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            instance: fmi3Instance,
            _values: *mut fmi3Float64,
            _n: usize,
        ) -> fmi3Status {
            unsafe {
                call(instance, stringify!($name), mask::ALL, |_| {
                    unsupported(stringify!($name), "model exchange only")
                })
            }
        }
    };
}

me_array_fn!(fmi3GetContinuousStateDerivatives);
me_array_fn!(fmi3GetEventIndicators);
me_array_fn!(fmi3GetContinuousStates);
me_array_fn!(fmi3GetNominalsOfContinuousStates);

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(
    instance: fmi3Instance,
    _nEventIndicators: *mut usize,
) -> fmi3Status {
    unsafe {
        call(
            instance,
            "fmi3GetNumberOfEventIndicators",
            mask::ALL,
            |_| unsupported("fmi3GetNumberOfEventIndicators", "model exchange only"),
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(
    instance: fmi3Instance,
    _nContinuousStates: *mut usize,
) -> fmi3Status {
    unsafe {
        call(
            instance,
            "fmi3GetNumberOfContinuousStates",
            mask::ALL,
            |_| unsupported("fmi3GetNumberOfContinuousStates", "model exchange only"),
        )
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetOutputDerivatives(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _orders: *const fmi3Int32,
    _values: *mut fmi3Float64,
    _nValues: usize,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3GetOutputDerivatives", mask::ALL, |_| {
            unsupported("fmi3GetOutputDerivatives", "maxOutputDerivativeOrder is 0")
        })
    }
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

#[no_mangle]
pub unsafe extern "C" fn fmi3ActivateModelPartition(
    instance: fmi3Instance,
    _clockReference: fmi3ValueReference,
    _activationTime: fmi3Float64,
) -> fmi3Status {
    unsafe {
        call(instance, "fmi3ActivateModelPartition", mask::ALL, |_| {
            unsupported("fmi3ActivateModelPartition", "scheduled execution only")
        })
    }
}

// The signatures above are those of the standard's header (fmi-sys's bindgen types).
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
