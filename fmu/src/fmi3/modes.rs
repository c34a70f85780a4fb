//! The FMI 3 functions of the interfaces this co-simulation FMU does not support: event
//! mode, variable dependencies, derivatives, configuration mode, clocks, model exchange,
//! output derivatives and scheduled execution. Each logs why and returns Error.

use super::call;
use crate::ffi::unsupported;
use crate::instance::mask;
use fmi_sys::fmi3::*;

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterEventMode(instance: fmi3Instance) -> fmi3Status {
    unsafe {
        call(instance, "fmi3EnterEventMode", mask::ALL, |_| {
            unsupported("fmi3EnterEventMode", "this FMU has no event mode")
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
