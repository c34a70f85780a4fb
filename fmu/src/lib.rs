//! The FMI co-simulation FMU around the `fdem` solver.
//!
//! Empty for now: the FMI 2.0 / 3.0 exports arrive with the "co-simulation FMU" issue.
//! The solver API it will wrap is [`fdem::Solver`]: `set_inputs`, `advance_to`,
//! `observables`, and a cloneable, serialisable [`fdem::State`].

pub use fdem::Solver;
