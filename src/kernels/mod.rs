//! The kernels: the pure laws of one element (a constant-strain triangle, a 4-node
//! joint, a contact pair and its broad phase). Functions over one element's numbers,
//! with no mesh, state or step; they use nothing else of the crate.

pub mod contact;
pub mod joint;
pub mod triangle;
