//! The FMU's log: the master's callback (FMI 2 printf-style or FMI 3), the declared
//! categories and `SetDebugLogging`.
//!
//! FMI 2: messages of the status categories (warning, discard, error, fatal) always reach
//! the logger (they explain a non-OK return); `logEvents` only with debug logging on.
//! The FMI 2 logger is printf-style, so it gets the format `"%s"` and the text: a `%` in
//! a path never reaches a format string. FMI 3: nothing is logged while logging is off
//! (the standard's rule), and with it on only the enabled categories.

use crate::status::Status;
use std::ffi::{c_char, c_void, CString};

/// The declared log categories (`<LogCategories>`), in declaration order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    Events = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
}

/// (name, description) of every category, in the order of [`Category`].
pub const CATEGORIES: [(&str, &str); 5] = [
    (
        "logEvents",
        "model built, output opened and closed, failure of the specimen, state restored",
    ),
    (
        "logStatusWarning",
        "calls that returned Warning, e.g. the NetCDF output stopped",
    ),
    (
        "logStatusDiscard",
        "steps that returned Discard: the solver found a non-finite state",
    ),
    (
        "logStatusError",
        "calls that returned Error: refused inputs, illegal call sequence, bad parameters",
    ),
    ("logStatusFatal", "calls that returned Fatal"),
];

pub type Fmi2Logger = unsafe extern "C" fn(
    env: *mut c_void,
    instance_name: *const c_char,
    status: u32,
    category: *const c_char,
    message: *const c_char,
    ...
);

pub type Fmi3Logger = unsafe extern "C" fn(
    env: *mut c_void,
    status: u32,
    category: *const c_char,
    message: *const c_char,
);

#[derive(Clone, Copy)]
pub enum Callback {
    None,
    Fmi2(Fmi2Logger),
    Fmi3(Fmi3Logger),
}

pub struct Logger {
    callback: Callback,
    env: *mut c_void,
    name: CString,
    logging_on: bool,
    enabled: [bool; 5],
}

// The master's environment pointer is only handed back to the master's own callback;
// the standard lets an instance be used from another thread than the one that made it.
unsafe impl Send for Logger {}

fn status_code(s: Status) -> u32 {
    match s {
        Status::Ok => 0,
        Status::Warning => 1,
        Status::Discard => 2,
        Status::Error => 3,
        Status::Fatal => 4,
    }
}

impl Logger {
    pub fn new(callback: Callback, env: *mut c_void, name: &str, logging_on: bool) -> Logger {
        Logger {
            callback,
            env,
            name: CString::new(name.replace('\0', "")).unwrap_or_default(),
            logging_on,
            enabled: [true; 5],
        }
    }

    pub fn name(&self) -> &str {
        self.name.to_str().unwrap_or("")
    }

    /// `SetDebugLogging`: no categories = all of them.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Result<(), String> {
        let mut idx = Vec::with_capacity(categories.len());
        for c in categories {
            match CATEGORIES.iter().position(|(n, _)| n == c) {
                Some(i) => idx.push(i),
                None => {
                    return Err(format!(
                        "unknown log category {c:?} (declared: {})",
                        CATEGORIES.map(|c| c.0).join(", ")
                    ))
                }
            }
        }
        self.logging_on = on;
        if idx.is_empty() {
            self.enabled = [on; 5];
        } else {
            for i in idx {
                self.enabled[i] = on;
            }
            // logging stays "on" for FMI 3 while any category is enabled
            self.logging_on = self.enabled.iter().any(|&e| e);
        }
        Ok(())
    }

    /// Would a message of this category be delivered?
    pub fn wants(&self, cat: Category) -> bool {
        match self.callback {
            Callback::None => false,
            Callback::Fmi2(_) => {
                if cat == Category::Events {
                    self.logging_on && self.enabled[0]
                } else {
                    self.enabled[cat as usize] || !self.logging_on
                }
            }
            Callback::Fmi3(_) => self.logging_on && self.enabled[cat as usize],
        }
    }

    pub fn log(&self, status: Status, cat: Category, message: &str) {
        if !self.wants(cat) {
            return;
        }
        let msg = CString::new(message.replace('\0', " ")).unwrap_or_default();
        let cat_name = CString::new(CATEGORIES[cat as usize].0).unwrap_or_default();
        // SAFETY: the callbacks are the master's, called with valid NUL-terminated strings
        // that outlive the call, as the standard specifies.
        unsafe {
            match self.callback {
                Callback::None => {}
                Callback::Fmi2(f) => f(
                    self.env,
                    self.name.as_ptr(),
                    status_code(status),
                    cat_name.as_ptr(),
                    c"%s".as_ptr(),
                    msg.as_ptr(),
                ),
                Callback::Fmi3(f) => f(
                    self.env,
                    status_code(status),
                    cat_name.as_ptr(),
                    msg.as_ptr(),
                ),
            }
        }
    }
}
