//! `FdemSpecimen`: the fdem solver as an FMI 2.0 and FMI 3.0 co-simulation FMU.
//!
//! One shared library exports both APIs ([`fmi2`]: 34 functions, [`fmi3`]: 75); the two
//! FMUs differ only in their `modelDescription.xml` and the folder of the library.
//!
//! - [`vars`]: the value-reference table (names, units, causality, start values);
//! - [`instance`]: one instance, version independent: the FMI state machine
//!   ([`instance::lifecycle`]) apart from the model's values ([`instance::values`]), the
//!   solver ([`instance::specimen`]), the FMU state, the NetCDF output;
//! - [`log`]: the master's logger and the declared categories;
//! - [`status`]: the status of a call (below all of these);
//! - [`ffi`]: the panic guard and C helpers shared by both exports;
//! - [`describe`]: the model descriptions and `documentation/index.html` generated from
//!   the table.
//!
//! See ARCHITECTURE.md for the call chain down to `fdem::Solver`.

pub mod describe;
pub mod ffi;
pub mod fmi2;
pub mod fmi3;
pub mod instance;
pub mod log;
pub mod status;
pub mod vars;

/// The model identifier: the FMUs' `binaries/<platform>/FdemSpecimen.so`.
pub const MODEL_IDENTIFIER: &str = "FdemSpecimen";

/// FMI 2 `guid` and FMI 3 `instantiationToken`. Change it whenever the variables change.
pub const GUID: &str = "{6f1d7e0c-2b9a-4c55-9e3d-fd3e5a11c0a1}";

/// The solver's version, written into the model descriptions.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
