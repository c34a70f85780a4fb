//! Pieces shared by the FMI 2 and FMI 3 exports: the panic guard, C slices and strings,
//! resource locations.

use crate::instance::{Instance, Refusal, Res};
use crate::status::Status;
use std::ffi::{c_char, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

/// The message of a caught panic.
pub fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_string()
    }
}

/// Run `body` on the instance behind `ptr`: check the call is allowed in the current
/// state (`allowed`, see [`crate::instance::mask`]), catch panics, log a refusal once,
/// and give the status. A null instance gives Error (with nobody to log to).
///
/// # Safety
/// `ptr` is null or a pointer this library returned from an instantiate function and
/// not yet freed, used by one thread at a time (the standard's rule for masters).
pub unsafe fn with_instance(
    ptr: *mut std::ffi::c_void,
    function: &str,
    allowed: u32,
    body: impl FnOnce(&mut Instance) -> Res,
) -> Status {
    if ptr.is_null() {
        return Status::Error;
    }
    // SAFETY: see the function's contract
    let inst = unsafe { &mut *(ptr as *mut Instance) };
    let r = catch_unwind(AssertUnwindSafe(|| {
        inst.check(function, allowed)?;
        body(inst)
    }));
    match r {
        Ok(Ok(())) => Status::Ok,
        Ok(Err(e)) => inst.report(&e),
        Err(p) => inst.poison(function, &panic_message(p.as_ref())),
    }
}

/// A slice from a C array; null is fine only when `n` is 0.
///
/// # Safety
/// `p` points at `n` valid values (or `n` is 0).
pub unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Res<&'a [T]> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(Refusal::error(format!("{what} is NULL with {n} values")));
    }
    // SAFETY: see the function's contract
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// A mutable slice from a C array; null is fine only when `n` is 0.
///
/// # Safety
/// `p` points at `n` writable values (or `n` is 0).
pub unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Res<&'a mut [T]> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(Refusal::error(format!("{what} is NULL with {n} values")));
    }
    // SAFETY: see the function's contract
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// A Rust string from a C string (`None` for NULL); invalid UTF-8 is refused.
///
/// # Safety
/// `p` is NULL or a NUL-terminated string.
pub unsafe fn string(p: *const c_char, what: &str) -> Res<Option<String>> {
    if p.is_null() {
        return Ok(None);
    }
    // SAFETY: see the function's contract
    let s = unsafe { CStr::from_ptr(p) };
    s.to_str()
        .map(|s| Some(s.to_string()))
        .map_err(|_| Refusal::error(format!("{what} is not UTF-8")))
}

/// The C strings of an array of `n` pointers; a NULL entry is refused.
///
/// # Safety
/// `p` points at `n` pointers, each NULL or NUL-terminated.
pub unsafe fn strings(p: *const *const c_char, n: usize, what: &str) -> Res<Vec<String>> {
    // SAFETY: see the function's contract
    let ptrs = unsafe { slice(p, n, what)? };
    ptrs.iter()
        .enumerate()
        // SAFETY: each entry is NULL or NUL-terminated
        .map(|(i, &s)| match unsafe { string(s, what)? } {
            Some(s) => Ok(s),
            None => Err(Refusal::error(format!("{what}[{i}] is NULL"))),
        })
        .collect()
}

/// `fmuResourceLocation` of FMI 2: a `file:` URI (`file:///a/b`, `file:/a/b`,
/// `file://localhost/a/b`), percent-encoded. A plain path is accepted too.
pub fn resource_uri_to_path(uri: &str) -> Option<PathBuf> {
    let rest = if let Some(r) = uri.strip_prefix("file://localhost/") {
        format!("/{r}")
    } else if let Some(r) = uri.strip_prefix("file:///") {
        format!("/{r}")
    } else if let Some(r) = uri.strip_prefix("file:/") {
        format!("/{r}")
    } else if uri.contains("://") {
        return None;
    } else {
        uri.to_string()
    };
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[i + 1..i + 3]).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    let s = String::from_utf8(out).ok()?;
    Some(PathBuf::from(s))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uris() {
        assert_eq!(
            resource_uri_to_path("file:///tmp/a%20b/resources"),
            Some(PathBuf::from("/tmp/a b/resources"))
        );
        assert_eq!(
            resource_uri_to_path("file:/tmp/x/"),
            Some(PathBuf::from("/tmp/x/"))
        );
        assert_eq!(
            resource_uri_to_path("file://localhost/tmp/x"),
            Some(PathBuf::from("/tmp/x"))
        );
        assert_eq!(resource_uri_to_path("http://host/x"), None);
        assert_eq!(
            resource_uri_to_path("/plain/path"),
            Some(PathBuf::from("/plain/path"))
        );
        assert_eq!(
            resource_uri_to_path("file:///a%2"),
            Some(PathBuf::from("/a%2"))
        );
    }
}

#[cfg(test)]
mod guard_tests {
    use super::*;
    use crate::instance::{mask, Phase};
    use crate::log::{Callback, Logger};

    fn instance() -> Box<Instance> {
        Box::new(Instance::new(
            Logger::new(Callback::None, std::ptr::null_mut(), "t", false),
            None,
        ))
    }

    #[test]
    fn a_panic_becomes_error_and_the_error_state() {
        let mut i = instance();
        let p = &mut *i as *mut Instance as *mut std::ffi::c_void;
        // SAFETY: p is a live instance, used by this thread only
        let s = unsafe {
            with_instance(p, "fmi2DoStep", mask::ALL, |_| -> Res {
                panic!("deliberate")
            })
        };
        assert_eq!(s, Status::Error);
        assert_eq!(i.phase(), Phase::Error);
        // only Reset, FreeInstance and the state calls work now
        let p = &mut *i as *mut Instance as *mut std::ffi::c_void;
        // SAFETY: as above
        let s = unsafe {
            with_instance(p, "fmi2EnterInitializationMode", mask::ENTER_INIT, |_| {
                Ok(())
            })
        };
        assert_eq!(s, Status::Error);
        // SAFETY: as above
        let s = unsafe { with_instance(p, "fmi2Reset", mask::ALL, |i| i.reset()) };
        assert_eq!(s, Status::Ok);
        assert_eq!(i.phase(), Phase::Instantiated);
    }

    #[test]
    fn a_null_instance_is_an_error() {
        // SAFETY: null is allowed
        let s = unsafe { with_instance(std::ptr::null_mut(), "fmi2Reset", mask::ALL, |_| Ok(())) };
        assert_eq!(s, Status::Error);
    }

    #[test]
    fn illegal_call_sequence_names_the_function() {
        let i = instance();
        let e = i.check("fmi3DoStep", mask::DO_STEP).unwrap_err();
        assert!(
            e.message.starts_with("fmi3DoStep: illegal call sequence"),
            "{}",
            e.message
        );
        assert!(i
            .check("fmi3EnterInitializationMode", mask::ENTER_INIT)
            .is_ok());
    }

    #[test]
    fn unknown_case_lists_the_shipped_ones() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases");
        let e = crate::instance::resolve_case("nope", Some(&dir)).unwrap_err();
        assert!(
            e.message
                .contains("brazilian, double_flaw, single_flaw, ucs"),
            "{}",
            e.message
        );
        assert!(crate::instance::resolve_case("ucs", Some(&dir)).is_ok());
        let e = crate::instance::resolve_case("ucs", None).unwrap_err();
        assert!(e.message.contains("no resource location"), "{}", e.message);
        let e = crate::instance::resolve_case("/no/such/case.toml", Some(&dir)).unwrap_err();
        assert!(e.message.contains("/no/such/case.toml"), "{}", e.message);
    }
}

/// The FMU-state calls, shared by FMI 2 and FMI 3 (`fmi2FMUstate` and `fmi3FMUState` are
/// both `void*`, pointing at a boxed [`FmuState`]).
pub mod state {
    use super::slice;
    use crate::instance::{FmuState, Instance, Refusal, Res};
    use std::ffi::c_void;

    /// `GetFMUstate`: a new state into a NULL slot, else overwrite the one there.
    ///
    /// # Safety
    /// `slot` is NULL or points at NULL or at a state this library made.
    pub unsafe fn get(i: &mut Instance, function: &str, slot: *mut *mut c_void) -> Res {
        if slot.is_null() {
            return Err(Refusal::error(format!(
                "{function}: the FMU state pointer is NULL"
            )));
        }
        // SAFETY: see the function's contract
        unsafe {
            let existing = *slot as *mut FmuState;
            if existing.is_null() {
                *slot = Box::into_raw(Box::new(i.get_state()?)) as *mut c_void;
            } else {
                i.get_state_into(&mut *existing)?;
            }
        }
        Ok(())
    }

    /// `SetFMUstate`.
    ///
    /// # Safety
    /// `s` is NULL or a state this library made.
    pub unsafe fn set(i: &mut Instance, function: &str, s: *mut c_void) -> Res {
        let s = s as *const FmuState;
        if s.is_null() {
            return Err(Refusal::error(format!("{function}: the FMU state is NULL")));
        }
        // SAFETY: see the function's contract
        i.set_state(unsafe { &*s })
    }

    /// `FreeFMUstate`: frees the state in the slot and sets the slot to NULL.
    ///
    /// # Safety
    /// `slot` is NULL or points at NULL or at a state this library made.
    pub unsafe fn free(slot: *mut *mut c_void) -> Res {
        if slot.is_null() {
            return Ok(());
        }
        // SAFETY: see the function's contract
        unsafe {
            let s = *slot as *mut FmuState;
            if !s.is_null() {
                drop(Box::from_raw(s));
            }
            *slot = std::ptr::null_mut();
        }
        Ok(())
    }

    /// `SerializedFMUstateSize`.
    ///
    /// # Safety
    /// `s` is NULL or a state this library made; `size` is NULL or writable.
    pub unsafe fn size(function: &str, s: *mut c_void, size: *mut usize) -> Res {
        let s = s as *const FmuState;
        if s.is_null() || size.is_null() {
            return Err(Refusal::error(format!(
                "{function}: the FMU state or size is NULL"
            )));
        }
        // SAFETY: see the function's contract
        unsafe { *size = (*s).serialized_size()? };
        Ok(())
    }

    /// `SerializeFMUstate` into a buffer of `size` bytes.
    ///
    /// # Safety
    /// `s` is NULL or a state this library made; `buf` points at `size` writable bytes.
    pub unsafe fn serialize(function: &str, s: *mut c_void, buf: *mut u8, size: usize) -> Res {
        let s = s as *const FmuState;
        if s.is_null() {
            return Err(Refusal::error(format!("{function}: the FMU state is NULL")));
        }
        // SAFETY: see the function's contract
        let bytes = unsafe { (*s).serialize()? };
        if size < bytes.len() {
            return Err(Refusal::error(format!(
                "{function}: the buffer has {size} bytes, the state needs {}",
                bytes.len()
            )));
        }
        // SAFETY: see the function's contract
        let out = unsafe { super::slice_mut(buf, bytes.len(), "serializedState")? };
        out.copy_from_slice(&bytes);
        Ok(())
    }

    /// `DeSerializeFMUstate`: a new state into a NULL slot, else overwrite the one there.
    ///
    /// # Safety
    /// `buf` points at `size` bytes; `slot` as for [`get`].
    pub unsafe fn deserialize(
        function: &str,
        buf: *const u8,
        size: usize,
        slot: *mut *mut c_void,
    ) -> Res {
        if slot.is_null() {
            return Err(Refusal::error(format!(
                "{function}: the FMU state pointer is NULL"
            )));
        }
        // SAFETY: see the function's contract
        let st = FmuState::deserialize(unsafe { slice(buf, size, "serializedState")? })?;
        // SAFETY: see the function's contract
        unsafe {
            let existing = *slot as *mut FmuState;
            if existing.is_null() {
                *slot = Box::into_raw(Box::new(st)) as *mut c_void;
            } else {
                *existing = st;
            }
        }
        Ok(())
    }
}

/// The refusal of a function this FMU does not support.
pub fn unsupported(function: &str, why: &str) -> Res {
    Err(Refusal::error(format!(
        "{function} is not supported: {why}"
    )))
}
