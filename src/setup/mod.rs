//! Set-up: from a case file to the immutable model. The case and its validation, the
//! mesher, the model (split mesh, laws, derived parameters) and its stable time step.
//! Built once per run; uses the kernels only.
//!
//! Inside, from the bottom: `plane` (the plane geometry of outlines and paths), `case`,
//! `random` (the setup's pseudo-random numbers), `grains` (grain tessellations), `mesh`,
//! `gmsh` (meshes read from Gmsh files), `stability`, then `model` on top of them.

pub mod case;
pub mod gmsh;
pub mod grains;
pub mod mesh;
pub mod model;
pub mod plane;
pub mod random;
pub mod stability;
