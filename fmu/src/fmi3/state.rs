//! FMI 3 FMU states: get, set and free one, and its serialisation (the shared
//! `ffi::state` calls over the instance's `FmuState`).

use super::call;
use crate::ffi::state;
use crate::instance::mask;
use fmi_sys::fmi3::*;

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
