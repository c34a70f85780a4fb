//! The integration tests of the `fdem-fmu` crate, in one test binary (one link instead of
//! two). Each module is one former `tests/*.rs` file.

mod importer;
mod model_description;
