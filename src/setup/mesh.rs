//! Unstructured triangle mesher for the case geometries (rectangles, discs and polygons,
//! with holes and flaws).
//!
//! [`mesh_geometry`] builds a conforming constrained Delaunay triangulation with spade and
//! refines it (Ruppert/Chew refinement with a minimum angle and a maximum area), then
//! renumbers vertices and triangles for memory locality and classifies every triangle
//! edge as [`EdgeKind::Interior`], [`EdgeKind::Flaw`] or [`EdgeKind::Boundary`].
//!
//! * The outline (rectangle, or a disc approximated by a polygon with about `2 pi R / h`
//!   sides whose vertices lie on the circle) is split into segments no longer than `h`.
//!   A polygon outline is its own sides, split the same way.
//! * A hole (a polygon, or a circle as a polygon of about `2 pi r / h` sides on the
//!   circle) is a closed constraint loop; the triangles inside it are removed and its edges
//!   are [`EdgeKind::Boundary`].
//! * A closed flaw (aperture 0) is a constraint polyline (a straight flaw's segment or a
//!   path), split into pieces no longer than `h`; the mesh edges on it are
//!   [`EdgeKind::Flaw`] on both sides.
//! * A slot (aperture > 0) is a hole around the flaw line: the rectangle `length x
//!   aperture` of a straight flaw, the path offset by half the aperture to either side for
//!   a path; its edges are [`EdgeKind::Boundary`].
//!
//! The result is deterministic: the same geometry and `h` always give the same mesh.

use crate::setup::case::{Geometry, Outline};
use crate::setup::grains::GrainBoundaries;
use crate::setup::plane;
use crate::setup::random::SplitMix;
use spade::{
    AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation,
};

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
    /// each triangle's region: 0 outside every region, `r + 1` in
    /// `geometry.regions[r]`; empty for a mesh without regions (all 0). For a mesh read
    /// from a file ([`gmsh`](crate::setup::gmsh)): each triangle's material index
    #[serde(default)]
    pub face_region: Vec<u8>,
    /// each triangle's grain (an index of the tessellation's cells) for a mesh of grains
    /// ([`mesh_grains`]); empty otherwise
    #[serde(default)]
    pub face_grain: Vec<u32>,
}

impl Mesh {
    /// Triangle `t`'s region: 0 outside every region, `r + 1` in region `r`.
    pub fn region_of(&self, t: usize) -> u8 {
        self.face_region.get(t).copied().unwrap_or(0)
    }
}

/// Errors of the mesher.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("mesher: {0}")]
    Failed(String),
    #[error("mesher: invalid element size h = {0} (must be finite and > 0)")]
    InvalidElementSize(f64),
    #[error("mesher: invalid geometry: {0}")]
    InvalidGeometry(String),
    #[error("mesher: flaw {flaw}: {reason}")]
    InvalidFlaw { flaw: usize, reason: String },
    #[error("mesher: flaws {first} and {second} intersect or touch (not supported)")]
    FlawsIntersect { first: usize, second: usize },
    #[error("mesher: hole {hole}: {reason}")]
    InvalidHole { hole: usize, reason: String },
    #[error("mesher: region {region}: {reason}")]
    InvalidRegion { region: usize, reason: String },
    #[error(
        "mesher: element size too fine: about {estimated} triangles (limit {limit}); use a larger h"
    )]
    TooFine { estimated: usize, limit: usize },
    #[error(
        "mesher: the outline ({width:e} x {height:e} m) spans about {cells:.3e} cells of the \
         element size h = {h:e} m (limit {limit:.0e}): too large a specimen, or too thin a \
         one for this h"
    )]
    TooManyCells {
        width: f64,
        height: f64,
        h: f64,
        cells: f64,
        limit: f64,
    },
}

/// Largest mesh the mesher accepts.
pub const MAX_TRIANGLES: usize = 20_000_000;

/// Minimum angle asked of the Delaunay refinement [degrees].
const ANGLE_LIMIT_DEG: f64 = 28.0;

/// Largest allowed triangle area as a multiple of `h^2`. Refinement splits triangles above
/// this area, leaving triangles between about a quarter and all of it; the factor is chosen
/// so that the mean edge length comes out close to `h`.
const MAX_AREA_FACTOR: f64 = 0.62;

/// Area of an equilateral triangle of unit side.
const EQUILATERAL_AREA: f64 = 0.433_012_701_892_219_3;

use plane::{add, cross, dot, norm, scale, sub, P};

fn lerp(a: P, b: P, t: f64) -> P {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]
}

/// The outline as the mesher uses it.
#[derive(Debug, Clone)]
enum Domain {
    /// half width, half height
    Rectangle { hw: f64, hh: f64 },
    /// radius, number of polygon sides of the full circle, half loading angle of the
    /// flats (0: none) [rad]
    Disc { r: f64, n: usize, alpha: f64 },
    /// a simple polygon, counter-clockwise, its bounding box, whether it is convex
    Polygon {
        pts: Vec<P>,
        lo: P,
        hi: P,
        convex: bool,
    },
}

impl Domain {
    fn new(geom: &Geometry, h: f64) -> Result<Domain, MeshError> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        match geom.shape {
            crate::setup::case::Shape::Rectangle => {
                let (w, hgt) = match (geom.width, geom.height) {
                    (Some(w), Some(hgt)) => (w, hgt),
                    _ => {
                        return Err(MeshError::InvalidGeometry(
                            "a rectangle needs both width and height".into(),
                        ))
                    }
                };
                if !ok(w) || !ok(hgt) {
                    return Err(MeshError::InvalidGeometry(format!(
                        "rectangle width {w} and height {hgt} must be finite and > 0"
                    )));
                }
                debug_assert!(matches!(geom.outline(), Outline::Rectangle { .. }));
                Ok(Domain::Rectangle {
                    hw: 0.5 * w,
                    hh: 0.5 * hgt,
                })
            }
            crate::setup::case::Shape::Disc => {
                let r = geom
                    .radius
                    .ok_or_else(|| MeshError::InvalidGeometry("a disc needs a radius".into()))?;
                if !ok(r) {
                    return Err(MeshError::InvalidGeometry(format!(
                        "disc radius {r} must be finite and > 0"
                    )));
                }
                let sides = (2.0 * std::f64::consts::PI * r / h).ceil();
                if sides.is_nan() || sides >= 1e9 {
                    return Err(too_fine(sides * sides));
                }
                Ok(Domain::Disc {
                    r,
                    n: (sides as usize).max(12),
                    alpha: geom.flat_half_angle(),
                })
            }
            crate::setup::case::Shape::Mesh => Err(MeshError::InvalidGeometry(
                "the geometry of an imported mesh (mesh.file) is not meshed again: read the \
                 file (setup::gmsh)"
                    .into(),
            )),
            crate::setup::case::Shape::Polygon => {
                let raw = geom.outline_vertices.as_deref().ok_or_else(|| {
                    MeshError::InvalidGeometry("a polygon needs its outline".into())
                })?;
                if let Some(problem) = plane::polyline_problem(raw, true) {
                    return Err(MeshError::InvalidGeometry(format!(
                        "the outline is not a simple polygon: {problem}"
                    )));
                }
                let pts = plane::counter_clockwise(raw);
                let (lo, hi) = plane::bounds(&pts);
                let convex = plane::is_convex(&pts);
                Ok(Domain::Polygon {
                    pts,
                    lo,
                    hi,
                    convex,
                })
            }
        }
    }

    /// Width and height of the outline's bounding box [m].
    fn extent(&self) -> [f64; 2] {
        match *self {
            Domain::Rectangle { hw, hh } => [2.0 * hw, 2.0 * hh],
            Domain::Disc { r, .. } => [2.0 * r, 2.0 * r],
            Domain::Polygon { lo, hi, .. } => [hi[0] - lo[0], hi[1] - lo[1]],
        }
    }

    /// The lower-left corner of the outline's bounding box [m].
    fn lower_left(&self) -> P {
        match *self {
            Domain::Polygon { lo, .. } => lo,
            _ => {
                let [w, h] = self.extent();
                [-0.5 * w, -0.5 * h]
            }
        }
    }

    /// Whether the outline is convex (the rectangle, the disc, a convex polygon).
    fn convex(&self) -> bool {
        match self {
            Domain::Polygon { convex, .. } => *convex,
            _ => true,
        }
    }

    /// Outline corners, counter-clockwise.
    fn corners(&self) -> Vec<P> {
        match *self {
            Domain::Polygon { ref pts, .. } => pts.clone(),
            Domain::Rectangle { hw, hh } => vec![[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]],
            Domain::Disc { r, n, alpha } if alpha > 0.0 => {
                // two arcs of pi - 2 alpha joined by the flats (the straight sides from
                // pi/2 - alpha to pi/2 + alpha and from 3 pi/2 - alpha to 3 pi/2 + alpha)
                let pi = std::f64::consts::PI;
                let arc = pi - 2.0 * alpha;
                let m = ((arc / (2.0 * pi / n as f64)).ceil() as usize).max(2);
                // the flats' end points exactly at (+-R sin(alpha), +-R cos(alpha)), so that
                // the points that split a flat are exactly collinear (a point one ulp off
                // the line leaves a sliver between the hull and the outline that the
                // refinement never finishes: h = 0.7 and 0.6 mm did not mesh)
                let (sx, cy) = (r * alpha.sin(), r * alpha.cos());
                let mut out = Vec::with_capacity(2 * m + 2);
                for (start, ends) in [
                    (-(0.5 * pi - alpha), [[sx, -cy], [sx, cy]]),
                    (0.5 * pi + alpha, [[-sx, cy], [-sx, -cy]]),
                ] {
                    out.push(ends[0]);
                    for i in 1..m {
                        let a = start + arc * i as f64 / m as f64;
                        out.push([r * a.cos(), r * a.sin()]);
                    }
                    out.push(ends[1]);
                }
                out
            }
            Domain::Disc { r, n, .. } => (0..n)
                .map(|i| {
                    let a = 2.0 * std::f64::consts::PI * (i as f64) / (n as f64);
                    [r * a.cos(), r * a.sin()]
                })
                .collect(),
        }
    }

    /// Area of the meshed outline (the polygon for a disc).
    fn area(&self) -> f64 {
        match *self {
            Domain::Rectangle { hw, hh } => 4.0 * hw * hh,
            Domain::Polygon { ref pts, .. } => plane::signed_area(pts),
            Domain::Disc { alpha, .. } if alpha > 0.0 => {
                // shoelace over the outline polygon
                let c = self.corners();
                0.5 * (0..c.len())
                    .map(|i| {
                        let (a, b) = (c[i], c[(i + 1) % c.len()]);
                        a[0] * b[1] - b[0] * a[1]
                    })
                    .sum::<f64>()
            }
            Domain::Disc { r, n, .. } => {
                0.5 * (n as f64) * r * r * (2.0 * std::f64::consts::PI / n as f64).sin()
            }
        }
    }

    /// Distance of `p` inside the outline (negative outside); for a disc, a conservative
    /// value (the inscribed circle of the polygon).
    fn clearance(&self, p: P) -> f64 {
        match *self {
            Domain::Rectangle { hw, hh } => (hw - p[0].abs()).min(hh - p[1].abs()),
            Domain::Polygon { ref pts, .. } => {
                let d = plane::polyline_distance(p, pts, true);
                if plane::point_in_polygon(p, pts) {
                    d
                } else {
                    -d
                }
            }
            Domain::Disc { r, n, alpha } => {
                let round = r * (std::f64::consts::PI / n as f64).cos() - norm(p);
                if alpha > 0.0 {
                    round.min(r * alpha.cos() - p[1].abs())
                } else {
                    round
                }
            }
        }
    }

    /// The first point of the polyline `pts` (`closed` or open) that is not `tol` inside
    /// the outline, or of a side that comes within `tol` of a polygon outline.
    fn escapes(&self, pts: &[P], closed: bool, tol: f64) -> Option<P> {
        if let Some(&p) = pts.iter().find(|&&p| {
            let c = self.clearance(p);
            c.is_nan() || c <= tol
        }) {
            return Some(p);
        }
        if self.convex() {
            return None;
        }
        let outline = self.corners();
        plane::sides(pts, closed)
            .into_iter()
            .find(|&(a, b)| plane::polylines_distance(&[a, b], false, &outline, true) <= tol)
            .map(|(a, _)| a)
    }
}

fn too_fine(estimated: f64) -> MeshError {
    MeshError::TooFine {
        estimated: if estimated.is_finite() && estimated < usize::MAX as f64 {
            estimated as usize
        } else {
            usize::MAX
        },
        limit: MAX_TRIANGLES,
    }
}

/// A flaw resolved into the mesher's terms.
#[derive(Debug, Clone)]
struct PreparedFlaw {
    index: usize,
    a: P,
    b: P,
    /// unit direction from a to b
    dir: P,
    /// unit normal (dir rotated by +90 degrees)
    normal: P,
    length: f64,
    aperture: f64,
    /// a flaw along a path: its points (a straight flaw is `a`, `b` above)
    path: Option<Vec<P>>,
}

impl PreparedFlaw {
    fn is_slot(&self) -> bool {
        self.aperture > 0.0
    }

    /// Length of the centre line [m].
    fn line_length(&self) -> f64 {
        match &self.path {
            Some(p) => plane::polyline_length(p),
            None => self.length,
        }
    }

    /// The flaw's shape: the centre line for a crack, the slot's outline (CCW) for a slot.
    fn shape(&self) -> Vec<P> {
        if let Some(path) = &self.path {
            return if self.is_slot() {
                plane::slot_outline(path, self.aperture)
            } else {
                path.clone()
            };
        }
        if self.is_slot() {
            let o = scale(self.normal, 0.5 * self.aperture);
            vec![
                sub(self.a, o),
                sub(self.b, o),
                add(self.b, o),
                add(self.a, o),
            ]
        } else {
            vec![self.a, self.b]
        }
    }

    /// Whether `p` lies on the crack segment within `tol`.
    fn on_segment(&self, p: P, tol: f64) -> bool {
        let d = sub(p, self.a);
        let s = dot(d, self.dir);
        cross(self.dir, d).abs() <= tol && s >= -tol && s <= self.length + tol
    }

    /// Whether the edge p-q lies along the crack: both its ends on one side of the path
    /// (so that an edge cutting a bend's corner is not taken for the crack).
    fn holds_edge(&self, p: P, q: P, tol: f64) -> bool {
        match &self.path {
            None => self.on_segment(p, tol) && self.on_segment(q, tol),
            Some(path) => plane::sides(path, false).into_iter().any(|(a, b)| {
                plane::point_segment_distance(p, a, b) <= tol
                    && plane::point_segment_distance(q, a, b) <= tol
            }),
        }
    }

    /// Distance from `p` to the flaw's material surface (its line less half the
    /// aperture) [m].
    fn distance(&self, p: P) -> f64 {
        let to_line = match &self.path {
            Some(path) => plane::polyline_distance(p, path, false),
            None => {
                let d = sub(p, self.a);
                let t = dot(d, self.dir).clamp(0.0, self.length);
                norm(sub(d, scale(self.dir, t)))
            }
        };
        to_line - 0.5 * self.aperture
    }

    /// Whether `p` lies strictly inside the slot.
    fn slot_contains(&self, p: P) -> bool {
        if self.path.is_some() {
            return plane::point_in_polygon(p, &self.shape());
        }
        let d = sub(p, self.a);
        let s = dot(d, self.dir);
        let t = dot(d, self.normal);
        s > 0.0 && s < self.length && t.abs() < 0.5 * self.aperture
    }
}

fn prepare_flaws(
    geom: &Geometry,
    domain: &Domain,
    holes: &[Vec<P>],
    h: f64,
) -> Result<Vec<PreparedFlaw>, MeshError> {
    let mut out = Vec::with_capacity(geom.flaws.len());
    for (index, f) in geom.flaws.iter().enumerate() {
        let bad = |reason: String| MeshError::InvalidFlaw {
            flaw: index,
            reason,
        };
        if !(f.aperture.is_finite() && f.aperture >= 0.0) {
            return Err(bad(format!(
                "aperture {} must be finite and >= 0",
                f.aperture
            )));
        }
        let pf = match &f.path {
            Some(path) => {
                if let Some(problem) = plane::polyline_problem(path, false) {
                    return Err(bad(format!("the path is not usable: {problem}")));
                }
                let (a, b) = (path[0], path[1]);
                let d = sub(b, a);
                let len = norm(d);
                let dir = scale(d, 1.0 / len);
                let pf = PreparedFlaw {
                    index,
                    a,
                    b,
                    dir,
                    normal: [-dir[1], dir[0]],
                    length: len,
                    aperture: f.aperture,
                    path: Some(path.clone()),
                };
                if pf.is_slot() {
                    if let Some(problem) = plane::polyline_problem(&pf.shape(), true) {
                        return Err(bad(format!(
                            "the slot around the path crosses itself: {problem}"
                        )));
                    }
                }
                pf
            }
            None => {
                let (Some(centre), Some(length), Some(angle)) = (f.centre, f.length, f.angle_deg)
                else {
                    return Err(bad(
                        "needs centre, length and angle_deg, or a path".to_string()
                    ));
                };
                if !(centre[0].is_finite() && centre[1].is_finite()) {
                    return Err(bad(format!("centre {centre:?} is not finite")));
                }
                if !(length.is_finite() && length > 0.0) {
                    return Err(bad(format!("length {length} must be finite and > 0")));
                }
                if !angle.is_finite() {
                    return Err(bad(format!("angle {angle} is not finite")));
                }
                let (a, b) = f.endpoints();
                let d = sub(b, a);
                let len = norm(d);
                if len.is_nan() || len <= 0.0 {
                    return Err(bad("zero length".into()));
                }
                let dir = scale(d, 1.0 / len);
                PreparedFlaw {
                    index,
                    a,
                    b,
                    dir,
                    normal: [-dir[1], dir[0]],
                    length: len,
                    aperture: f.aperture,
                    path: None,
                }
            }
        };
        let tol = 1e-9 * h;
        if let Some(p) = domain.escapes(&pf.shape(), pf.is_slot(), tol) {
            return Err(bad(format!(
                "not strictly inside the specimen (point ({:.6e}, {:.6e}) m lies on or \
                 outside the outline)",
                p[0], p[1]
            )));
        }
        for (k, hole) in holes.iter().enumerate() {
            let shape = pf.shape();
            if plane::polylines_distance(&shape, pf.is_slot(), hole, true) <= tol
                || plane::point_in_polygon(shape[0], hole)
            {
                return Err(bad(format!("meets hole {k}")));
            }
        }
        out.push(pf);
    }
    // pairwise: the flaws must be disjoint (separating axis test on the convex shapes of
    // straight flaws; distance and containment for paths)
    let tol = 1e-9 * h;
    for i in 0..out.len() {
        for j in i + 1..out.len() {
            if !separated(&out[i], &out[j], tol) {
                return Err(MeshError::FlawsIntersect {
                    first: out[i].index,
                    second: out[j].index,
                });
            }
        }
    }
    Ok(out)
}

/// The holes as counter-clockwise polygons (a circle of [`plane::circle_sides`] sides),
/// each strictly inside the outline and apart from the others.
fn prepare_holes(geom: &Geometry, domain: &Domain, h: f64) -> Result<Vec<Vec<P>>, MeshError> {
    let tol = 1e-9 * h;
    let mut out: Vec<Vec<P>> = Vec::with_capacity(geom.holes.len());
    for (hole, spec) in geom.holes.iter().enumerate() {
        let bad = |reason: String| MeshError::InvalidHole { hole, reason };
        let poly = match (&spec.polygon, spec.circle) {
            (Some(p), None) => {
                if let Some(problem) = plane::polyline_problem(p, true) {
                    return Err(bad(format!("not a simple polygon: {problem}")));
                }
                plane::counter_clockwise(p)
            }
            (None, Some(c)) => {
                if !(c.centre[0].is_finite()
                    && c.centre[1].is_finite()
                    && c.radius.is_finite()
                    && c.radius > 0.0)
                {
                    return Err(bad(format!(
                        "circle centre {:?} and radius {} must be finite, the radius > 0",
                        c.centre, c.radius
                    )));
                }
                let sides = plane::circle_sides(c.radius, h);
                if sides > MAX_TRIANGLES {
                    return Err(too_fine(sides as f64 * sides as f64));
                }
                plane::circle_polygon(c.centre, c.radius, sides)
            }
            _ => return Err(bad("needs exactly one of polygon and circle".into())),
        };
        if let Some(p) = domain.escapes(&poly, true, tol) {
            return Err(bad(format!(
                "not strictly inside the specimen (point ({:.6e}, {:.6e}) m lies on or \
                 outside the outline)",
                p[0], p[1]
            )));
        }
        for (k, other) in out.iter().enumerate() {
            if !plane::polygons_apart(&poly, other, tol) {
                return Err(bad(format!("meets or contains hole {k}")));
            }
        }
        out.push(poly);
    }
    Ok(out)
}

/// Whether the two flaw shapes are separated by a gap larger than `tol`.
fn separated(f: &PreparedFlaw, g: &PreparedFlaw, tol: f64) -> bool {
    let (sf, sg) = (f.shape(), g.shape());
    if f.path.is_some() || g.path.is_some() {
        let inside =
            |p: P, s: &PreparedFlaw, shape: &[P]| s.is_slot() && plane::point_in_polygon(p, shape);
        return plane::polylines_distance(&sf, f.is_slot(), &sg, g.is_slot()) > tol
            && !inside(sg[0], f, &sf)
            && !inside(sf[0], g, &sg);
    }
    [f.dir, f.normal, g.dir, g.normal].iter().any(|&axis| {
        let range = |s: &[P]| {
            s.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &p| {
                    let v = dot(p, axis);
                    (lo.min(v), hi.max(v))
                })
        };
        let (flo, fhi) = range(&sf);
        let (glo, ghi) = range(&sg);
        glo - fhi > tol || flo - ghi > tol
    })
}

/// Spacing of the interior points that seed a mesh realisation's refinement, in element
/// sizes, and their clearance from the outline and the flaws.
pub const SEED_SPACING: f64 = 6.0;
const SEED_CLEARANCE: f64 = 1.5;

/// The interior points of mesh realisation `seed` (none for seed 0): a square lattice of
/// spacing [`SEED_SPACING`] h with a random offset, each point moved by up to a quarter
/// spacing, kept [`SEED_CLEARANCE`] h away from the outline and the flaws. They change
/// the triangulation the refinement starts from, and so the whole arrangement it grows,
/// without touching the outline's and the flaws' points.
fn seed_points(
    domain: &Domain,
    holes: &[Vec<P>],
    regions: &[Vec<P>],
    flaws: &[PreparedFlaw],
    h: f64,
    seed: u64,
) -> Vec<P> {
    if seed == 0 {
        return Vec::new();
    }
    let mut rng = SplitMix(seed ^ 0x6a09_e667_f3bc_c909);
    let s = SEED_SPACING * h;
    let clear = SEED_CLEARANCE * h;
    // `clear` inside the outline and away from every hole and flaw (a slot as its centre
    // line widened by half its aperture)
    let is_clear = |p: P| {
        domain.clearance(p) > clear
            && holes.iter().all(|hole| {
                !plane::point_in_polygon(p, hole)
                    && plane::polyline_distance(p, hole, true) >= clear
            })
            && regions
                .iter()
                .all(|r| plane::polyline_distance(p, r, true) >= clear)
            && flaws.iter().all(|f| f.distance(p) >= clear)
    };
    let [w, hgt] = domain.extent();
    let lo = domain.lower_left();
    let (ox, oy) = (rng.uniform() * s, rng.uniform() * s);
    let (nx, ny) = ((w / s).ceil() as usize + 1, (hgt / s).ceil() as usize + 1);
    let mut out = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let p = [
                lo[0] + ox + i as f64 * s + 0.5 * s * (rng.uniform() - 0.5),
                lo[1] + oy + j as f64 * s + 0.5 * s * (rng.uniform() - 0.5),
            ];
            if is_clear(p) {
                out.push(p);
            }
        }
    }
    if out.is_empty() {
        // a specimen a few spacings across: one point drawn anywhere it is clear
        for _ in 0..1000 {
            let (u, v) = (rng.uniform(), rng.uniform());
            let p = if !matches!(domain, Domain::Polygon { .. }) {
                [(u - 0.5) * w, (v - 0.5) * hgt]
            } else {
                [lo[0] + u * w, lo[1] + v * hgt]
            };
            if is_clear(p) {
                out.push(p);
                break;
            }
        }
    }
    out
}

/// Append a closed (`closed`) or open polyline through `corners`, every side split into
/// pieces no longer than `h`, as vertices and constraint edges.
fn push_polyline(
    pts: &mut Vec<P>,
    edges: &mut Vec<[usize; 2]>,
    corners: &[P],
    h: f64,
    closed: bool,
) {
    let first = pts.len();
    let sides = if closed {
        corners.len()
    } else {
        corners.len() - 1
    };
    for i in 0..sides {
        let (a, b) = (corners[i], corners[(i + 1) % corners.len()]);
        let n = ((norm(sub(b, a)) / h).ceil() as usize).max(1);
        for j in 0..n {
            pts.push(if j == 0 {
                a
            } else {
                lerp(a, b, j as f64 / n as f64)
            });
        }
    }
    if !closed {
        pts.push(corners[corners.len() - 1]);
    }
    let last = pts.len() - 1;
    for k in first..last {
        edges.push([k, k + 1]);
    }
    if closed {
        edges.push([last, first]);
    }
}

/// Interleave the bits of two 16-bit values (Morton / Z-order key).
fn morton(x: u32, y: u32) -> u32 {
    fn spread(mut v: u32) -> u32 {
        v &= 0xffff;
        v = (v | (v << 8)) & 0x00ff_00ff;
        v = (v | (v << 4)) & 0x0f0f_0f0f;
        v = (v | (v << 2)) & 0x3333_3333;
        v = (v | (v << 1)) & 0x5555_5555;
        v
    }
    spread(x) | (spread(y) << 1)
}

/// Mesh `geom` with unstructured triangles of target edge length `h` [m].
///
/// See the module documentation for what the mesh contains. Errors (never panics) on an
/// invalid `h`, missing or invalid dimensions, flaws that are invalid, not strictly inside
/// the outline or intersecting each other, and meshes over [`MAX_TRIANGLES`].
pub fn mesh_geometry(geom: &Geometry, h: f64) -> Result<Mesh, MeshError> {
    mesh_realisation(geom, h, 0)
}

/// [`mesh_geometry`]'s mesh realisation `seed` (the case key `mesh.seed`): seed 0 is
/// that mesh; any other seed adds interior points ([`seed_points`]: a randomly offset and
/// jittered lattice of spacing [`SEED_SPACING`] h) to the triangulation of the outline
/// and the flaws before the same Delaunay refinement to the same angle and area bounds.
/// The outline and the flaws are split as for seed 0; the interior arrangement differs
/// everywhere, with the same quality and sizes (`docs/convergence/`). Deterministic: a
/// seed gives the same mesh on any machine and thread count.
pub fn mesh_realisation(geom: &Geometry, h: f64, seed: u64) -> Result<Mesh, MeshError> {
    mesh_with(geom, h, seed, None)
}

/// The specimen's outline as the mesher takes it at element size `h` (a rectangle's four
/// corners, a disc's polygon of about `2 pi R / h` sides, a polygon's own corners): what
/// a grain tessellation fills ([`crate::setup::grains::tessellate`]).
pub fn specimen_outline(geom: &Geometry, h: f64) -> Result<Vec<P>, MeshError> {
    if !(h.is_finite() && h > 0.0) {
        return Err(MeshError::InvalidElementSize(h));
    }
    Ok(Domain::new(geom, h)?.corners())
}

/// The fewest triangles a grain may hold on average ([`mesh_grains`]).
pub const MIN_TRIANGLES_PER_GRAIN: f64 = 10.0;

/// The shortest grain boundary edge the mesher follows, in element sizes: corners of the
/// tessellation closer than this are merged ([`GrainBoundaries::of`]).
pub const GRAIN_MIN_EDGE: f64 = 0.5;

/// [`mesh_realisation`] conforming to the grain boundaries `grains` (made with a shortest
/// edge of [`GRAIN_MIN_EDGE`] h): every boundary edge is split at `h` into constraint
/// segments, so it is a chain of mesh edges, and each triangle's grain is the polygon
/// holding its centroid (`face_grain`). Refused, by name, where a grain would hold fewer
/// than [`MIN_TRIANGLES_PER_GRAIN`] triangles on average or none at all, and (for now) in
/// a specimen with holes, flaws or regions.
pub fn mesh_grains(
    geom: &Geometry,
    h: f64,
    seed: u64,
    grains: &GrainBoundaries,
) -> Result<Mesh, MeshError> {
    if !geom.holes.is_empty() || !geom.flaws.is_empty() || !geom.regions.is_empty() {
        return Err(MeshError::InvalidGeometry(
            "grains in a specimen with holes, flaws or regions are not meshed yet".into(),
        ));
    }
    let mesh = mesh_with(geom, h, seed, Some(grains))?;
    let held = mesh.face_grain.len() as f64;
    let grain_count = grains.polygons.iter().filter(|p| !p.is_empty()).count();
    let mean = held / grain_count.max(1) as f64;
    if mean < MIN_TRIANGLES_PER_GRAIN {
        return Err(MeshError::InvalidGeometry(format!(
            "the grains hold {mean:.1} triangles each on average at element size {h:e} m: \
             at least {MIN_TRIANGLES_PER_GRAIN} (larger grains or a finer mesh)"
        )));
    }
    let mut count = vec![0usize; grains.polygons.len()];
    for &g in &mesh.face_grain {
        if let Some(c) = count.get_mut(g as usize) {
            *c += 1;
        }
    }
    if let Some(g) = (0..count.len()).find(|&g| count[g] == 0 && !grains.polygons[g].is_empty()) {
        return Err(MeshError::InvalidGeometry(format!(
            "grain {g} holds no triangle at element size {h:e} m (larger grains or a finer \
             mesh)"
        )));
    }
    Ok(mesh)
}

fn mesh_with(
    geom: &Geometry,
    h: f64,
    seed: u64,
    grains: Option<&GrainBoundaries>,
) -> Result<Mesh, MeshError> {
    if !(h.is_finite() && h > 0.0) {
        return Err(MeshError::InvalidElementSize(h));
    }
    let domain = Domain::new(geom, h)?;
    let holes = prepare_holes(geom, &domain, h)?;
    let flaws = prepare_flaws(geom, &domain, &holes, h)?;
    let regions = prepare_regions(geom, &domain, h)?;
    let estimated = estimated_triangles(&domain, &holes, &flaws, h)?;

    // constraint geometry: outline (through the points where regions meet it), holes,
    // region boundaries, slots and cracks, split at h
    let mut pts: Vec<P> = Vec::new();
    let mut cons: Vec<[usize; 2]> = Vec::new();
    let mut on_outline: Vec<P> = regions.iter().flatten().copied().collect();
    if let Some(g) = grains {
        on_outline.extend(
            g.vertices
                .iter()
                .zip(&g.on_outline)
                .filter(|(_, &o)| o)
                .map(|(&p, _)| p),
        );
    }
    push_polyline(
        &mut pts,
        &mut cons,
        &corners_through(&domain.corners(), &on_outline, 1e-9 * h),
        h,
        true,
    );
    // the points and segments the bulk load takes: a convex outline and straight slots
    // (the deterministic path); the rest go in one by one after it (below)
    if domain.convex() {
        for f in flaws.iter().filter(|f| f.is_slot() && f.path.is_none()) {
            push_polyline(&mut pts, &mut cons, &f.shape(), h, true);
        }
    }
    let bulk = if domain.convex() { pts.len() } else { 0 };
    push_region_sides(&mut pts, &mut cons, &regions, &domain, h);
    if let Some(g) = grains {
        let sides: Vec<(P, P)> = g
            .edges
            .iter()
            .map(|&[a, b]| (g.vertices[a], g.vertices[b]))
            .collect();
        push_split_segments(&mut pts, &mut cons, &sides, h);
    }
    for hole in &holes {
        push_polyline(&mut pts, &mut cons, hole, h, true);
    }
    for f in &flaws {
        if !(domain.convex() && f.is_slot() && f.path.is_none()) {
            push_polyline(&mut pts, &mut cons, &f.shape(), h, f.is_slot());
        }
    }
    let has_cutouts =
        flaws.iter().any(PreparedFlaw::is_slot) || !holes.is_empty() || !domain.convex();
    let has_cracks = flaws.iter().any(|f| !f.is_slot());
    let interior = seed_points(&domain, &holes, &regions, &flaws, h, seed);
    if seed != 0 && interior.is_empty() {
        return Err(MeshError::InvalidGeometry(format!(
            "mesh.seed = {seed} has nothing to change at element size {h:e} m: no point of \
             the specimen is {SEED_CLEARANCE} h from the outline and the flaws (use seed 0, \
             or a finer mesh)"
        )));
    }
    // region boundaries are loops inside the material: the parity of the outer-face
    // exclusion would take a region for a hole
    let exclude = has_cutouts && !has_cracks && regions.is_empty() && grains.is_none();
    let cdt = refined_triangulation(pts, cons, bulk, &interior, estimated, h, exclude)?;
    let outline = (!domain.convex()).then(|| domain.corners());
    let (raw_pos, raw_tris) = raw_triangles(&cdt, outline.as_deref(), &holes, &flaws)?;
    drop(cdt);
    let Renumbered {
        vertices,
        triangles,
        ..
    } = renumbered(&raw_pos, &raw_tris);
    let tol = 1e-9 * h;
    let cracks: Vec<&PreparedFlaw> = flaws.iter().filter(|f| !f.is_slot()).collect();
    let (edges, e) = classified_edges(&vertices, &triangles, |_, _, pa, pb| {
        cracks
            .iter()
            .find(|f| f.holds_edge(pa, pb, tol))
            .map(|f| f.index as u32)
    })?;
    let face_region = if regions.is_empty() {
        Vec::new()
    } else {
        triangles
            .iter()
            .map(|t| {
                let c = t.iter().fold([0.0; 2], |c, &v| {
                    add(c, scale(vertices[v as usize], 1.0 / 3.0))
                });
                regions
                    .iter()
                    .position(|r| plane::point_in_polygon(c, r))
                    .map_or(0, |r| (r + 1) as u8)
            })
            .collect()
    };
    let face_grain = match grains {
        Some(g) => grain_of_triangles(g, &vertices, &triangles)?,
        None => Vec::new(),
    };
    let stats = e.stats(&vertices, &triangles);
    Ok(Mesh {
        vertices,
        triangles,
        edges,
        stats,
        face_region,
        face_grain,
    })
}

/// The regions as counter-clockwise polygons, cut by a rectangle's or a disc's outline
/// (a layer may reach past it) or inside a polygon outline, apart from each other.
fn prepare_regions(geom: &Geometry, domain: &Domain, h: f64) -> Result<Vec<Vec<P>>, MeshError> {
    let tol = 1e-9 * h;
    let mut out: Vec<Vec<P>> = Vec::with_capacity(geom.regions.len());
    if geom.regions.len() > 254 {
        return Err(MeshError::InvalidGeometry(format!(
            "{} regions: at most 254",
            geom.regions.len()
        )));
    }
    for (region, spec) in geom.regions.iter().enumerate() {
        let bad = |reason: String| MeshError::InvalidRegion { region, reason };
        if let Some(problem) = plane::polyline_problem(&spec.polygon, true) {
            return Err(bad(format!("not a simple polygon: {problem}")));
        }
        let poly = plane::counter_clockwise(&spec.polygon);
        let cut = if domain.convex() {
            // the points where the region meets the outline put exactly on its sides (as
            // `push_polyline` splits them), so that the outline stays straight through
            // them: a point an ulp outside leaves a sliver the refinement never finishes
            let corners = domain.corners();
            let n = corners.len();
            plane::clip_convex(&poly, &corners)
                .into_iter()
                .map(|p| {
                    (0..n)
                        .map(|i| (corners[i], corners[(i + 1) % n]))
                        .find(|&(a, b)| plane::point_segment_distance(p, a, b) <= tol)
                        .map_or(p, |(a, b)| {
                            let d = sub(b, a);
                            let t = (dot(sub(p, a), d) / dot(d, d)).clamp(0.0, 1.0);
                            if t == 0.0 {
                                a
                            } else if t == 1.0 {
                                b
                            } else {
                                lerp(a, b, t)
                            }
                        })
                })
                .collect()
        } else {
            if let Some(p) = domain.escapes(&poly, true, tol) {
                return Err(bad(format!(
                    "not strictly inside the polygon outline (point ({:.6e}, {:.6e}) m)",
                    p[0], p[1]
                )));
            }
            poly
        };
        // the cut may repeat a point where a side ends on the outline
        let mut cut: Vec<P> = cut.into_iter().fold(Vec::new(), |mut v, p| {
            if v.last().is_none_or(|&q: &P| norm(sub(p, q)) > tol) {
                v.push(p);
            }
            v
        });
        while cut.len() > 1 && norm(sub(cut[0], cut[cut.len() - 1])) <= tol {
            cut.pop();
        }
        if cut.len() < 3 || plane::signed_area(&cut) <= tol * h {
            return Err(bad("lies outside the specimen".into()));
        }
        for (k, other) in out.iter().enumerate() {
            if !plane::polygons_apart(&cut, other, tol) {
                return Err(bad(format!("meets or contains region {k}")));
            }
        }
        out.push(cut);
    }
    Ok(out)
}

/// The outline's corners with the `extra` points that lie on its sides (within `tol`)
/// inserted in order along each side.
fn corners_through(corners: &[P], extra: &[P], tol: f64) -> Vec<P> {
    if extra.is_empty() {
        return corners.to_vec();
    }
    let n = corners.len();
    let mut out = Vec::with_capacity(n + extra.len());
    for i in 0..n {
        let (a, b) = (corners[i], corners[(i + 1) % n]);
        out.push(a);
        let d = sub(b, a);
        let l2 = dot(d, d);
        let mut on: Vec<(f64, P)> = extra
            .iter()
            .filter(|&&p| plane::point_segment_distance(p, a, b) <= tol)
            .map(|&p| (dot(sub(p, a), d) / l2, p))
            .filter(|&(t, p)| t > 0.0 && t < 1.0 && norm(sub(p, a)) > tol && norm(sub(p, b)) > tol)
            .collect();
        on.sort_by(|x, y| x.0.total_cmp(&y.0));
        on.dedup_by(|x, y| norm(sub(x.1, y.1)) <= tol);
        out.extend(on.into_iter().map(|(_, p)| p));
    }
    out
}

/// The regions' sides inside the specimen as constraints split at `h`, joined to the
/// points already there (the outline's, where a region meets it) and to each other.
fn push_region_sides(
    pts: &mut Vec<P>,
    edges: &mut Vec<[usize; 2]>,
    regions: &[Vec<P>],
    domain: &Domain,
    h: f64,
) {
    if regions.is_empty() {
        return;
    }
    let tol = 1e-9 * h;
    let sides: Vec<(P, P)> = regions
        .iter()
        .flat_map(|poly| plane::sides(poly, true))
        // a side along the outline is the outline's own
        .filter(|&(a, b)| domain.clearance(scale(add(a, b), 0.5)) > tol)
        .collect();
    push_split_segments(pts, edges, &sides, h);
}

/// The segments `sides` as constraints split at `h`, joined to the points already there
/// (bit for bit) and to each other.
fn push_split_segments(pts: &mut Vec<P>, edges: &mut Vec<[usize; 2]>, sides: &[(P, P)], h: f64) {
    let mut index: std::collections::HashMap<[u64; 2], usize> = pts
        .iter()
        .enumerate()
        .map(|(i, p)| ([p[0].to_bits(), p[1].to_bits()], i))
        .collect();
    let mut id = |pts: &mut Vec<P>, p: P| -> usize {
        *index
            .entry([p[0].to_bits(), p[1].to_bits()])
            .or_insert_with(|| {
                pts.push(p);
                pts.len() - 1
            })
    };
    for &(a, b) in sides {
        let n = ((norm(sub(b, a)) / h).ceil() as usize).max(1);
        let mut prev = id(pts, a);
        for j in 1..=n {
            let p = if j == n {
                b
            } else {
                lerp(a, b, j as f64 / n as f64)
            };
            let next = id(pts, p);
            edges.push([prev, next]);
            prev = next;
        }
    }
}

/// Each triangle's grain: the grain polygon holding its centroid (a grid of the
/// polygons' bounding boxes finds the candidates).
fn grain_of_triangles(
    g: &GrainBoundaries,
    vertices: &[P],
    triangles: &[[u32; 3]],
) -> Result<Vec<u32>, MeshError> {
    let polys: Vec<Vec<P>> = g
        .polygons
        .iter()
        .map(|p| p.iter().map(|&i| g.vertices[i]).collect())
        .collect();
    let live: Vec<usize> = (0..polys.len()).filter(|&i| polys[i].len() >= 3).collect();
    let (lo, hi) = plane::bounds(&g.vertices);
    let cell = ((hi[0] - lo[0]) * (hi[1] - lo[1]) / live.len().max(1) as f64).sqrt();
    let key = |p: P| {
        (
            ((p[0] - lo[0]) / cell).floor() as i64,
            ((p[1] - lo[1]) / cell).floor() as i64,
        )
    };
    let mut grid: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
    for &i in &live {
        let (a, b) = plane::bounds(&polys[i]);
        let ((x0, y0), (x1, y1)) = (key(a), key(b));
        for x in x0..=x1 {
            for y in y0..=y1 {
                grid.entry((x, y)).or_default().push(i);
            }
        }
    }
    triangles
        .iter()
        .map(|t| {
            let c = t.iter().fold([0.0; 2], |c, &v| {
                add(c, scale(vertices[v as usize], 1.0 / 3.0))
            });
            grid.get(&key(c))
                .and_then(|cands| {
                    cands
                        .iter()
                        .copied()
                        .find(|&i| plane::point_in_polygon(c, &polys[i]))
                })
                .map(|i| i as u32)
                .ok_or_else(|| {
                    MeshError::Failed(format!(
                        "the triangle at ({:e}, {:e}) m lies in no grain",
                        c[0], c[1]
                    ))
                })
        })
        .collect()
}

/// The triangles to expect (area / equilateral triangle of side h), refused before any
/// work when the mesh would be too fine for the area or the outline's extent.
fn estimated_triangles(
    domain: &Domain,
    holes: &[Vec<P>],
    flaws: &[PreparedFlaw],
    h: f64,
) -> Result<f64, MeshError> {
    // size estimate before any work
    let slot_area: f64 = flaws.iter().map(|f| f.line_length() * f.aperture).sum();
    let hole_area: f64 = holes.iter().map(|p| plane::signed_area(p).abs()).sum();
    let area = domain.area() - slot_area - hole_area;
    if area.is_nan() || area <= 0.0 {
        return Err(MeshError::InvalidGeometry(
            "the slots and holes leave no material".into(),
        ));
    }
    let estimated = area / (EQUILATERAL_AREA * h * h);
    if estimated.is_nan() || estimated > MAX_TRIANGLES as f64 {
        return Err(too_fine(estimated));
    }
    // the outline's extent in cells of h: the boundary points and the search structures
    // scale with it, which the area misses for a thin specimen meshed coarser than it is
    // thick (found by the case-mutation test: a 1e12 x 0.12 m rectangle at h = 8e3 m
    // asked for 26 GB)
    let [width, height] = domain.extent();
    let cells = (width / h + 1.0) * (height / h + 1.0);
    let limit = 4.0 * MAX_TRIANGLES as f64;
    if cells.is_nan() || cells > limit {
        return Err(MeshError::TooManyCells {
            width,
            height,
            h,
            cells,
            limit,
        });
    }

    Ok(estimated)
}

type Cdt = ConstrainedDelaunayTriangulation<Point2<f64>>;

/// The constrained Delaunay triangulation of the constraint points and segments, refined
/// to the minimum angle and the maximum area of element size `h`.
fn refined_triangulation(
    pts: Vec<P>,
    cons: Vec<[usize; 2]>,
    bulk: usize,
    interior: &[P],
    estimated: f64,
    h: f64,
    exclude_outer: bool,
) -> Result<Cdt, MeshError> {
    let input_vertices = pts.len();
    let mut conflicts = 0usize;
    // the bulk load: the first `bulk` points (a convex outline and straight slots) with
    // their segments. The rest (closed cracks, holes, regions, paths, a polygon outline)
    // one by one in their order: the bulk load inserts the vertices it skips to keep its
    // hull convex in the order of a `HashSet` (seeded at random in every process), which
    // points inside the hull that are not a slot's can take (a closed crack at 30 degrees
    // in the UCS rectangle at h = 2 mm gave 4444 or 4522 triangles from run to run)
    let (bulk_cons, rest_cons): (Vec<[usize; 2]>, Vec<[usize; 2]>) =
        cons.into_iter().partition(|e| e[0] < bulk && e[1] < bulk);
    let mut cdt = if bulk > 0 {
        ConstrainedDelaunayTriangulation::<Point2<f64>>::try_bulk_load_cdt(
            pts[..bulk]
                .iter()
                .map(|p| Point2::new(p[0], p[1]))
                .collect(),
            bulk_cons,
            |_| conflicts += 1,
        )
        .map_err(|e| MeshError::Failed(format!("triangulating the outline: {e:?}")))?
    } else {
        ConstrainedDelaunayTriangulation::<Point2<f64>>::new()
    };
    let mut handle: Vec<spade::handles::FixedVertexHandle> = (0..bulk)
        .map(spade::handles::FixedVertexHandle::from_index)
        .collect();
    for p in &pts[bulk..] {
        handle.push(
            cdt.insert(Point2::new(p[0], p[1]))
                .map_err(|e| MeshError::Failed(format!("inserting a constraint point: {e:?}")))?,
        );
    }
    for [a, b] in rest_cons {
        if cdt.try_add_constraint(handle[a], handle[b]).is_empty() {
            conflicts += 1;
        }
    }
    if conflicts > 0 {
        return Err(MeshError::Failed(format!(
            "{conflicts} constraint segments intersect (flaws too close to each other or to \
             the outline?)"
        )));
    }
    if cdt.num_vertices() != input_vertices {
        return Err(MeshError::Failed(
            "duplicate boundary vertices (flaws too close to each other or to the outline?)".into(),
        ));
    }
    // a realisation's interior points one by one, in their order: spade's bulk load
    // inserts the vertices it skips while it keeps its hull convex in the order of a
    // `HashSet` (seeded at random in every process), which made the mesh of a seed differ
    // from call to call; the constraint points alone never take that path
    for p in interior {
        cdt.insert(Point2::new(p[0], p[1]))
            .map_err(|e| MeshError::Failed(format!("inserting a realisation's point: {e:?}")))?;
    }

    // Outer-face exclusion uses the winding parity of the constraints, which a dangling
    // crack segment breaks; so with cracks the holes, the slots and the parts of the
    // convex hull outside a polygon outline are refined too and removed below.
    let max_extra = ((4.0 * estimated) as usize).saturating_add(10_000);
    let params = RefinementParameters::<f64>::new()
        .with_angle_limit(AngleLimit::from_deg(ANGLE_LIMIT_DEG))
        .with_max_allowed_area(MAX_AREA_FACTOR * h * h)
        .with_max_additional_vertices(max_extra)
        .exclude_outer_faces(exclude_outer);
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| cdt.refine(params)))
        .map_err(|_| MeshError::Failed("Delaunay refinement failed (numerical trouble)".into()))?;
    if !result.refinement_complete {
        return Err(MeshError::Failed(
            "Delaunay refinement did not complete within its vertex budget".into(),
        ));
    }

    Ok(cdt)
}

/// The triangulation's vertices and anticlockwise triangles (spade's numbering,
/// deterministic), without the triangles inside slots and holes and outside a polygon
/// `outline`.
type RawMesh = (Vec<P>, Vec<[usize; 3]>);

fn raw_triangles(
    cdt: &Cdt,
    outline: Option<&[P]>,
    holes: &[Vec<P>],
    flaws: &[PreparedFlaw],
) -> Result<RawMesh, MeshError> {
    let mut raw_pos = vec![[0.0; 2]; cdt.num_vertices()];
    for v in cdt.vertices() {
        let p = v.position();
        raw_pos[v.fix().index()] = [p.x, p.y];
    }
    let slots: Vec<&PreparedFlaw> = flaws.iter().filter(|f| f.is_slot()).collect();
    let mut raw_tris: Vec<[usize; 3]> = Vec::with_capacity(cdt.num_inner_faces());
    for face in cdt.inner_faces() {
        let [a, b, c] = face.vertices().map(|v| v.fix().index());
        let (pa, pb, pc) = (raw_pos[a], raw_pos[b], raw_pos[c]);
        let centroid = scale(add(add(pa, pb), pc), 1.0 / 3.0);
        if slots.iter().any(|s| s.slot_contains(centroid))
            || holes.iter().any(|p| plane::point_in_polygon(centroid, p))
            || outline.is_some_and(|p| !plane::point_in_polygon(centroid, p))
        {
            continue;
        }
        let area2 = cross(sub(pb, pa), sub(pc, pa));
        if area2 > 0.0 {
            raw_tris.push([a, b, c]);
        } else if area2 < 0.0 {
            raw_tris.push([a, c, b]);
        } else {
            return Err(MeshError::Failed("degenerate (zero-area) triangle".into()));
        }
    }
    if raw_tris.len() > MAX_TRIANGLES {
        return Err(too_fine(raw_tris.len() as f64));
    }
    if raw_tris.is_empty() {
        return Err(MeshError::Failed("no triangles".into()));
    }
    Ok((raw_pos, raw_tris))
}

/// Renumbered for memory locality: triangles along a Morton curve of their centroids,
/// vertices by first use, each triangle from its smallest vertex. Also returns each new
/// triangle's index in `raw_tris`.
pub(crate) fn renumbered(raw_pos: &[P], raw_tris: &[[usize; 3]]) -> Renumbered {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in raw_pos {
        for d in 0..2 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(f64::MIN_POSITIVE);
    let q = |v: f64, d: usize| (((v - lo[d]) / span * 65535.0).round()).clamp(0.0, 65535.0) as u32;
    let mut order: Vec<(u32, usize)> = raw_tris
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let c = scale(
                add(add(raw_pos[t[0]], raw_pos[t[1]]), raw_pos[t[2]]),
                1.0 / 3.0,
            );
            (morton(q(c[0], 0), q(c[1], 1)), i)
        })
        .collect();
    order.sort_unstable();
    let mut new_index = vec![u32::MAX; raw_pos.len()];
    let mut vertices: Vec<P> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::with_capacity(raw_tris.len());
    for &(_, i) in &order {
        let mut t = [0u32; 3];
        for (k, &v) in raw_tris[i].iter().enumerate() {
            if new_index[v] == u32::MAX {
                new_index[v] = vertices.len() as u32;
                vertices.push(raw_pos[v]);
            }
            t[k] = new_index[v];
        }
        // canonical rotation: smallest vertex first (keeps the orientation)
        let r = (0..3).min_by_key(|&k| t[k]).unwrap_or(0);
        triangles.push([t[r], t[(r + 1) % 3], t[(r + 2) % 3]]);
    }
    Renumbered {
        vertices,
        triangles,
        order: order.into_iter().map(|(_, i)| i).collect(),
        new_index,
    }
}

/// A mesh renumbered for locality ([`renumbered`]).
pub(crate) struct Renumbered {
    pub(crate) vertices: Vec<P>,
    pub(crate) triangles: Vec<[u32; 3]>,
    /// each new triangle's index among the raw ones
    pub(crate) order: Vec<usize>,
    /// each raw vertex's new index (`u32::MAX`: in no triangle)
    pub(crate) new_index: Vec<u32>,
}

/// Counts and lengths of the edges by kind.
pub(crate) struct EdgeCounts {
    pub(crate) interior: usize,
    pub(crate) flaw: usize,
    pub(crate) boundary: usize,
    min_edge: f64,
    max_edge: f64,
    sum_edge: f64,
}

impl EdgeCounts {
    /// The mesh's statistics: these counts with the triangles' smallest angle.
    pub(crate) fn stats(&self, vertices: &[P], triangles: &[[u32; 3]]) -> MeshStats {
        let n_edges = self.interior + self.flaw + self.boundary;
        MeshStats {
            triangles: triangles.len(),
            vertices: vertices.len(),
            interior_edges: self.interior,
            flaw_edges: self.flaw,
            boundary_edges: self.boundary,
            min_angle_deg: min_angle(vertices, triangles).to_degrees(),
            min_edge: self.min_edge,
            mean_edge: self.sum_edge / n_edges as f64,
            max_edge: self.max_edge,
        }
    }
}

/// Each triangle edge's kind: interior (a joint), a face of a closed flaw (`crack_of` the
/// edge's two vertices and their points gives the flaw's index), or boundary; from the
/// directed edges sorted by their undirected key.
pub(crate) fn classified_edges(
    vertices: &[P],
    triangles: &[[u32; 3]],
    crack_of: impl Fn(u32, u32, P, P) -> Option<u32>,
) -> Result<(Vec<[EdgeKind; 3]>, EdgeCounts), MeshError> {
    let mut half: Vec<(u32, u32, u32, u8)> = Vec::with_capacity(3 * triangles.len());
    for (ti, t) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            half.push((a.min(b), a.max(b), ti as u32, k as u8));
        }
    }
    half.sort_unstable();
    let mut edges = vec![[EdgeKind::Boundary; 3]; triangles.len()];
    let (mut n_int, mut n_flaw, mut n_bnd) = (0usize, 0usize, 0usize);
    let (mut min_edge, mut max_edge, mut sum_edge) = (f64::INFINITY, 0.0f64, 0.0f64);
    let mut i = 0;
    while i < half.len() {
        let (a, b, t0, k0) = half[i];
        let mut j = i + 1;
        while j < half.len() && half[j].0 == a && half[j].1 == b {
            j += 1;
        }
        let (pa, pb) = (vertices[a as usize], vertices[b as usize]);
        let len = norm(sub(pb, pa));
        min_edge = min_edge.min(len);
        max_edge = max_edge.max(len);
        sum_edge += len;
        match j - i {
            1 => n_bnd += 1,
            2 => {
                let (_, _, t1, k1) = half[i + 1];
                match crack_of(a, b, pa, pb) {
                    Some(flaw) => {
                        n_flaw += 1;
                        edges[t0 as usize][k0 as usize] = EdgeKind::Flaw {
                            flaw,
                            neighbour: t1,
                            neighbour_edge: k1,
                        };
                        edges[t1 as usize][k1 as usize] = EdgeKind::Flaw {
                            flaw,
                            neighbour: t0,
                            neighbour_edge: k0,
                        };
                    }
                    None => {
                        n_int += 1;
                        edges[t0 as usize][k0 as usize] = EdgeKind::Interior {
                            neighbour: t1,
                            neighbour_edge: k1,
                        };
                        edges[t1 as usize][k1 as usize] = EdgeKind::Interior {
                            neighbour: t0,
                            neighbour_edge: k0,
                        };
                    }
                }
            }
            _ => {
                return Err(MeshError::Failed(format!(
                    "non-manifold edge shared by {} triangles",
                    j - i
                )))
            }
        }
        i = j;
    }
    let counts = EdgeCounts {
        interior: n_int,
        flaw: n_flaw,
        boundary: n_bnd,
        min_edge,
        max_edge,
        sum_edge,
    };
    Ok((edges, counts))
}

/// The smallest angle of the mesh's triangles [rad].
fn min_angle(vertices: &[P], triangles: &[[u32; 3]]) -> f64 {
    let mut min_angle = f64::INFINITY;
    for t in triangles {
        let p = t.map(|v| vertices[v as usize]);
        for k in 0..3 {
            let u = sub(p[(k + 1) % 3], p[k]);
            let w = sub(p[(k + 2) % 3], p[k]);
            min_angle = min_angle.min(cross(u, w).abs().atan2(dot(u, w)));
        }
    }

    min_angle
}

#[cfg(test)]
mod tests;
