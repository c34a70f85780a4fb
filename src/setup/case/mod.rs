//! Case files (`cases/*.toml`): the material, the specimen, the mesh size and the loading.
//!
//! All quantities are SI (m, Pa, kg m-3, J m-2, s). A rectangle spans `x` in
//! `[-W/2, W/2]` and `y` in `[-H/2, H/2]`; a disc of radius `R` is centred at `(0, 0)`; a
//! polygon's vertices are where they are given. Holes, flaws and their paths are given in
//! the same frame.
//!
//! Load a case with [`Case::load`] or [`Case::from_toml_str`]. Both refuse, before any
//! work starts, a file that is not valid TOML, that does not match the schema (unknown
//! key, missing key, wrong type) or whose values make no sense ([`Case::validate`]).
//! Every refusal names the file, the line and the dotted key, e.g.
//!
//! ```text
//! cases/ucs.toml:14: material.youngs_modulus must be positive and finite, got -5
//! cases/ucs.toml:13: material.density: missing field `density`
//! ```
//!
//! Inside, from the bottom: `types` (the serde structs and their defaults), `validate`
//! (the checks, each naming its key), `spans` (a byte offset to a line and a key, a key
//! to its span) and `load` on top ([`CaseError`], [`Case::from_toml_str`], [`Case::load`]).

mod load;
mod spans;
mod types;
mod validate;

pub use load::CaseError;
pub use types::{
    isclose, Case, Circle, Flaw, Geometry, Hole, HoleShape, ImportedMesh, Interface, JointValues,
    Loading, Material, MeshSpec, Outline, OutputSpec, Plane, Region, ScheduleEntry, Shape,
    SolverSpec, StableStepMethod, StopRule, FIELD_NAMES,
};
pub use validate::{Invalid, FLAW_MARGIN_FRACTION};
