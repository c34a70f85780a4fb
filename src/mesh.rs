//! Unstructured triangle mesher for the case geometries (rectangles and discs with flaws).
//!
//! INTERFACE FIXED BY THE SOLVER; implementation to be written (see `mesh_geometry`).

use crate::case::Geometry;

/// What lies across one edge of a triangle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum EdgeKind {
    /// an interior edge shared with `neighbour` (its local edge `neighbour_edge`): gets a joint
    Interior { neighbour: u32, neighbour_edge: u8 },
    /// an edge on a closed flaw (aperture 0): shared with a neighbour but no joint across it
    Flaw {
        flaw: u32,
        neighbour: u32,
        neighbour_edge: u8,
    },
    /// on the outer boundary or on a slot's boundary: a free face
    Boundary,
}

/// Mesh quality and size figures.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MeshStats {
    pub triangles: usize,
    pub vertices: usize,
    /// interior edges (each becomes a joint)
    pub interior_edges: usize,
    /// edge pairs on closed flaws
    pub flaw_edges: usize,
    /// edges on the outer boundary and slot boundaries
    pub boundary_edges: usize,
    /// smallest interior angle of any triangle [degrees]
    pub min_angle_deg: f64,
    /// shortest / mean / longest edge [m]
    pub min_edge: f64,
    pub mean_edge: f64,
    pub max_edge: f64,
}

/// A conforming triangle mesh with shared vertices.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Mesh {
    /// vertex coordinates [m]
    pub vertices: Vec<[f64; 2]>,
    /// counter-clockwise vertex indices of each triangle
    pub triangles: Vec<[u32; 3]>,
    /// `edges[t][k]` describes local edge k of triangle t: from vertex `triangles[t][k]`
    /// to vertex `triangles[t][(k + 1) % 3]`
    pub edges: Vec<[EdgeKind; 3]>,
    pub stats: MeshStats,
}

/// Errors of the mesher.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("mesher: {0}")]
    Failed(String),
}

/// TEMPORARY until the real mesher lands (replaced by the mesh branch).
pub fn mesh_geometry(geom: &Geometry, h: f64) -> Result<Mesh, MeshError> {
    let _ = (geom, h);
    Err(MeshError::Failed("mesher not yet merged".into()))
}
