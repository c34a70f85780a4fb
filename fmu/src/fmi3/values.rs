//! FMI 3 Get/Set of every type: Float64, Int32, Boolean and String through the
//! instance's values; the types this FMU has no variable of (Float32, the other
//! integers, Binary, Clock) OK for no value references and Error otherwise.

use super::call;
use crate::ffi::{slice, slice_mut, strings};
use crate::instance::{mask, Refusal};
use fmi_sys::fmi3::*;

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
