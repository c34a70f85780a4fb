//! The integration tests of the `fdem` crate, in one test binary (one link instead of
//! seven: the release profile's link-time optimisation makes each binary cost tens of
//! seconds to build). Each module is one former `tests/*.rs` file.

mod case_files;
mod case_mutations;
mod cli;
#[allow(dead_code)]
mod common;
mod confinement;
mod flawed_meshes;
mod gmsh;
mod golden;
mod integration;
mod layers;
mod lifecycle;
mod meshutil;
mod netcdf;
mod plane_strain;
mod realisations;
mod resume;
mod specimens;
mod verification;
