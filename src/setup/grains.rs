//! Grain tessellations of a specimen: the grain-based model's crystal aggregate.
//!
//! [`tessellate`] fills a convex outline (a rectangle, a disc's polygon, a convex
//! polygon) with Voronoi cells of random seeds, relaxed toward a centroidal Voronoi
//! tessellation by Lloyd's iterations (each seed moved to its cell's centroid), and
//! assigns each grain a mineral so that the minerals' area fractions meet their targets.
//!
//! * **Cells.** The Voronoi cell of seed `s_i` inside a convex outline is the outline cut
//!   by the half-planes `|x - s_i| <= |x - s_j|` of its Delaunay neighbours `s_j` (spade's
//!   Delaunay triangulation of the seeds): exact, and every cell convex, so every grain is
//!   one connected piece and the cells tile the outline.
//! * **Size.** The grain size is the equivalent-circle diameter `d = sqrt(4 A / pi)`; the
//!   number of seeds starts at `A_outline / (pi d^2 / 4)` for the requested mean `d`, and
//!   is corrected once by the square of the mean's ratio to the request (the spread makes
//!   the mean diameter smaller than that of the mean area).
//! * **Spread.** Lloyd's iterations narrow it: a Poisson-Voronoi tessellation (0
//!   iterations) has a coefficient of variation of the grain size of about 0.3, a few
//!   iterations about 0.15 ([`Tessellation::size_spread`] reports it).
//! * **Minerals.** The grains in a random order (the seed's), each given the mineral
//!   whose area is furthest below its target: every mineral's area fraction ends within
//!   one grain's share of the outline of its target.
//!
//! Deterministic: the same outline, size, iterations, seed and targets give the same
//! grains bit for bit, on any machine and any number of threads.

use crate::setup::plane::{self, add, cross, dot, scale, sub, P};
use crate::setup::random::SplitMix;
use rayon::prelude::*;
use spade::{DelaunayTriangulation, Point2, Triangulation};

/// The most grains a tessellation may have.
pub const MAX_GRAINS: usize = 1_000_000;

/// What [`tessellate`] is asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct GrainSpec {
    /// the mean grain size: the mean equivalent-circle diameter [m]
    pub grain_size: f64,
    /// Lloyd's iterations toward a centroidal tessellation
    pub relaxation: u32,
    /// the realisation: another seed, other grains
    pub seed: u64,
    /// (mineral, target area fraction), the fractions summing to 1; a mineral is any
    /// index the caller gives (a material's)
    pub minerals: Vec<(usize, f64)>,
}

/// The grains of a specimen.
#[derive(Debug, Clone, PartialEq)]
pub struct Tessellation {
    /// each grain's Voronoi seed [m]
    pub seeds: Vec<P>,
    /// each grain's outline: a convex counter-clockwise polygon [m]
    pub cells: Vec<Vec<P>>,
    /// each grain's mineral (the index given in [`GrainSpec::minerals`])
    pub mineral: Vec<usize>,
}

/// A tessellation that cannot be made, with the reason.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("grains: {0}")]
pub struct GrainError(pub String);

impl Tessellation {
    /// Each grain's area [m2].
    pub fn areas(&self) -> Vec<f64> {
        self.cells.iter().map(|c| plane::signed_area(c)).collect()
    }

    /// Each grain's equivalent-circle diameter `sqrt(4 A / pi)` [m].
    pub fn sizes(&self) -> Vec<f64> {
        self.areas()
            .iter()
            .map(|a| (4.0 * a / std::f64::consts::PI).sqrt())
            .collect()
    }

    /// The mean grain size (equivalent-circle diameter) [m].
    pub fn mean_size(&self) -> f64 {
        let s = self.sizes();
        s.iter().sum::<f64>() / s.len() as f64
    }

    /// The coefficient of variation of the grain size (standard deviation over mean).
    pub fn size_spread(&self) -> f64 {
        let s = self.sizes();
        let n = s.len() as f64;
        let m = s.iter().sum::<f64>() / n;
        let var = s.iter().map(|d| (d - m) * (d - m)).sum::<f64>() / (n - 1.0).max(1.0);
        var.sqrt() / m
    }

    /// The area fraction of each mineral `0..n`.
    pub fn mineral_fractions(&self, n: usize) -> Vec<f64> {
        let areas = self.areas();
        let total: f64 = areas.iter().sum();
        let mut out = vec![0.0; n];
        for (&m, a) in self.mineral.iter().zip(&areas) {
            if m < n {
                out[m] += a / total;
            }
        }
        out
    }
}

/// The grains of the convex outline `outline` (counter-clockwise or clockwise) as `spec`
/// asks (see the module's documentation).
pub fn tessellate(outline: &[P], spec: &GrainSpec) -> Result<Tessellation, GrainError> {
    let bad = |m: String| Err(GrainError(m));
    if !(spec.grain_size.is_finite() && spec.grain_size > 0.0) {
        return bad(format!(
            "grain_size = {:e} m: must be a finite number > 0",
            spec.grain_size
        ));
    }
    if spec.minerals.is_empty() {
        return bad("no minerals: give each its area fraction".into());
    }
    let sum: f64 = spec.minerals.iter().map(|&(_, f)| f).sum();
    if let Some(&(m, f)) = spec
        .minerals
        .iter()
        .find(|&&(_, f)| !(f.is_finite() && f > 0.0))
    {
        return bad(format!(
            "mineral {m}'s area fraction = {f}: must be a finite number > 0"
        ));
    }
    if (sum - 1.0).abs() > 1e-6 {
        return bad(format!("the minerals' area fractions sum to {sum}, not 1"));
    }
    let outline = plane::counter_clockwise(outline);
    if outline.len() < 3 || !plane::is_convex(&outline) {
        return bad(
            "the outline is not convex: grains are made in a rectangle, a disc or a convex \
             polygon"
                .into(),
        );
    }
    let area = plane::signed_area(&outline);
    let grain_area = std::f64::consts::PI / 4.0 * spec.grain_size * spec.grain_size;
    let first = (area / grain_area).round().max(1.0);
    if first.is_nan() || first > MAX_GRAINS as f64 {
        return bad(format!(
            "grain_size = {:e} m makes about {first:e} grains of the specimen: at most \
             {MAX_GRAINS}",
            spec.grain_size
        ));
    }
    let mut t = cells_of(&outline, first as usize, spec)?;
    let ratio = t.mean_size() / spec.grain_size;
    if (ratio - 1.0).abs() > 0.01 {
        let n = (first * ratio * ratio)
            .round()
            .clamp(1.0, MAX_GRAINS as f64);
        t = cells_of(&outline, n as usize, spec)?;
    }
    t.mineral = minerals_of(&t.areas(), spec);
    Ok(t)
}

/// `n` random seeds in the outline, relaxed, and their cells (no minerals yet).
fn cells_of(outline: &[P], n: usize, spec: &GrainSpec) -> Result<Tessellation, GrainError> {
    let mut rng = SplitMix(spec.seed ^ 0x3c6e_f372_fe94_f82b);
    let (lo, hi) = plane::bounds(outline);
    let mut seeds = Vec::with_capacity(n);
    let mut tries = 0usize;
    while seeds.len() < n {
        let p = [
            lo[0] + (hi[0] - lo[0]) * rng.uniform(),
            lo[1] + (hi[1] - lo[1]) * rng.uniform(),
        ];
        tries += 1;
        if tries > 100 * n + 1000 {
            return Err(GrainError(
                "the outline is too thin to hold the seeds".into(),
            ));
        }
        if plane::point_in_polygon(p, outline) {
            seeds.push(p);
        }
    }
    let mut cells = voronoi(outline, &seeds)?;
    for _ in 0..spec.relaxation {
        seeds = cells.iter().map(|c| centroid(c)).collect();
        cells = voronoi(outline, &seeds)?;
    }
    Ok(Tessellation {
        seeds,
        cells,
        mineral: Vec::new(),
    })
}

/// The Voronoi cells of `seeds` inside the convex counter-clockwise `outline`: each the
/// outline cut by the bisectors with its Delaunay neighbours.
fn voronoi(outline: &[P], seeds: &[P]) -> Result<Vec<Vec<P>>, GrainError> {
    let mut tri: DelaunayTriangulation<Point2<f64>> = DelaunayTriangulation::new();
    let mut seed_of_vertex: Vec<usize> = Vec::with_capacity(seeds.len());
    for (i, p) in seeds.iter().enumerate() {
        let h = tri
            .insert(Point2::new(p[0], p[1]))
            .map_err(|e| GrainError(format!("seed {i} at ({}, {}): {e:?}", p[0], p[1])))?;
        if h.index() < seed_of_vertex.len() {
            return Err(GrainError(format!(
                "seeds {} and {i} coincide at ({}, {}) m",
                seed_of_vertex[h.index()],
                p[0],
                p[1]
            )));
        }
        seed_of_vertex.push(i);
    }
    let mut neighbours: Vec<Vec<usize>> = vec![Vec::new(); seeds.len()];
    for v in tri.vertices() {
        let i = seed_of_vertex[v.index()];
        neighbours[i] = v
            .out_edges()
            .map(|e| seed_of_vertex[e.to().index()])
            .collect();
    }
    Ok((0..seeds.len())
        .into_par_iter()
        .map(|i| {
            let mut cell = outline.to_vec();
            for &j in &neighbours[i] {
                let n = sub(seeds[j], seeds[i]);
                let m = scale(add(seeds[i], seeds[j]), 0.5);
                cell = clip_half_plane(&cell, m, n);
            }
            cell
        })
        .collect())
}

/// The part of the convex polygon `poly` where `(x - m) . n <= 0`.
fn clip_half_plane(poly: &[P], m: P, n: P) -> Vec<P> {
    let side = |p: P| dot(sub(p, m), n);
    let k = poly.len();
    let mut out = Vec::with_capacity(k + 1);
    for i in 0..k {
        let (p, q) = (poly[i], poly[(i + 1) % k]);
        let (sp, sq) = (side(p), side(q));
        if sp <= 0.0 {
            out.push(p);
        }
        if (sp <= 0.0) != (sq <= 0.0) {
            let t = sp / (sp - sq);
            out.push(add(p, scale(sub(q, p), t)));
        }
    }
    out
}

/// The centroid of a simple polygon.
fn centroid(poly: &[P]) -> P {
    let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
    let k = poly.len();
    for i in 0..k {
        let (p, q) = (poly[i], poly[(i + 1) % k]);
        let w = cross(p, q);
        a += w;
        cx += (p[0] + q[0]) * w;
        cy += (p[1] + q[1]) * w;
    }
    if a == 0.0 {
        return poly[0];
    }
    [cx / (3.0 * a), cy / (3.0 * a)]
}

/// Each grain's mineral: the grains in the seed's random order, each given the mineral
/// whose assigned area is furthest below its target (the first of equals).
fn minerals_of(areas: &[f64], spec: &GrainSpec) -> Vec<usize> {
    let total: f64 = areas.iter().sum();
    let mut order: Vec<usize> = (0..areas.len()).collect();
    let mut rng = SplitMix(spec.seed ^ 0xa54f_f53a_5f1d_36f1);
    for i in (1..order.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        order.swap(i, j);
    }
    let mut assigned = vec![0.0; spec.minerals.len()];
    let mut out = vec![0usize; areas.len()];
    for g in order {
        let mut best = 0;
        let mut deficit = f64::NEG_INFINITY;
        for (k, &(_, f)) in spec.minerals.iter().enumerate() {
            let d = f * total - assigned[k];
            if d > deficit {
                best = k;
                deficit = d;
            }
        }
        assigned[best] += areas[g];
        out[g] = spec.minerals[best].0;
    }
    out
}

/// The grains' boundaries as the mesher takes them: a planar straight-line graph whose
/// vertices are the cells' corners welded (the same corner computed in two cells differs
/// in its last bits) and merged where closer than a shortest edge (so that no boundary
/// edge is shorter than the mesh can follow), the grains as polygons over those vertices,
/// and the boundary edges inside the specimen.
#[derive(Debug, Clone, PartialEq)]
pub struct GrainBoundaries {
    /// the vertices [m]; those on the outline lie exactly on its sides (or at its corners)
    pub vertices: Vec<P>,
    /// whether each vertex lies on the outline
    pub on_outline: Vec<bool>,
    /// each grain's polygon over `vertices` (counter-clockwise); a grain merged away (all
    /// its corners within one shortest edge) has none
    pub polygons: Vec<Vec<usize>>,
    /// the boundary edges between two grains, each once (`a < b`), none along the outline
    pub edges: Vec<[usize; 2]>,
}

impl GrainBoundaries {
    /// The boundaries of `t` in the convex `outline`, with the corners closer than
    /// `min_edge` [m] merged: a corner on the outline keeps its place (an outline corner
    /// first, then a point on a side), others move to the mean of those merged.
    pub fn of(t: &Tessellation, outline: &[P], min_edge: f64) -> GrainBoundaries {
        let outline = plane::counter_clockwise(outline);
        let scale_len = plane::polyline_length(&outline);
        let tol = 1e-9 * scale_len;
        let mut pts: Vec<P> = Vec::new();
        let mut cell_ids: Vec<Vec<usize>> = Vec::with_capacity(t.cells.len());
        for c in &t.cells {
            cell_ids.push((pts.len()..pts.len() + c.len()).collect());
            pts.extend_from_slice(c);
        }
        // union of every two corners within min_edge (a grid of cells min_edge wide)
        let mut parent: Vec<usize> = (0..pts.len()).collect();
        fn find(parent: &mut [usize], mut a: usize) -> usize {
            while parent[a] != a {
                parent[a] = parent[parent[a]];
                a = parent[a];
            }
            a
        }
        let cell = min_edge.max(tol);
        let key = |p: P| ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64);
        let mut grid: std::collections::BTreeMap<(i64, i64), Vec<usize>> = Default::default();
        for (i, &p) in pts.iter().enumerate() {
            grid.entry(key(p)).or_default().push(i);
        }
        for (i, &p) in pts.iter().enumerate() {
            let (kx, ky) = key(p);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    if let Some(others) = grid.get(&(kx + dx, ky + dy)) {
                        for &j in others {
                            if j > i && plane::norm(sub(p, pts[j])) < min_edge.max(tol) {
                                let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                                if a != b {
                                    parent[a.max(b)] = a.min(b);
                                }
                            }
                        }
                    }
                }
            }
        }
        // each class's place: an outline corner, else a point on a side (put exactly on
        // it), else the mean
        let n = outline.len();
        let corner_of = |p: P| {
            outline
                .iter()
                .copied()
                .find(|&c| plane::norm(sub(p, c)) <= tol)
        };
        let on_side = |p: P| {
            (0..n).find_map(|i| {
                let (a, b) = (outline[i], outline[(i + 1) % n]);
                (plane::point_segment_distance(p, a, b) <= tol).then(|| {
                    let d = sub(b, a);
                    let s = (dot(sub(p, a), d) / dot(d, d)).clamp(0.0, 1.0);
                    add(a, scale(d, s))
                })
            })
        };
        let mut class_of = vec![usize::MAX; pts.len()];
        let mut members: Vec<Vec<usize>> = Vec::new();
        for i in 0..pts.len() {
            let r = find(&mut parent, i);
            if class_of[r] == usize::MAX {
                class_of[r] = members.len();
                members.push(Vec::new());
            }
            let c = class_of[r];
            class_of[i] = c;
            members[c].push(i);
        }
        let mut vertices = Vec::with_capacity(members.len());
        let mut on_outline = Vec::with_capacity(members.len());
        for m in &members {
            let corner = m.iter().find_map(|&i| corner_of(pts[i]));
            let side = || m.iter().find_map(|&i| on_side(pts[i]));
            match corner.or_else(side) {
                Some(p) => {
                    vertices.push(p);
                    on_outline.push(true);
                }
                None => {
                    let s = m.iter().fold([0.0, 0.0], |s, &i| add(s, pts[i]));
                    vertices.push(scale(s, 1.0 / m.len() as f64));
                    on_outline.push(false);
                }
            }
        }
        // the grains over the classes, repeated corners dropped
        let mut polygons = Vec::with_capacity(cell_ids.len());
        for ids in &cell_ids {
            let mut poly: Vec<usize> = Vec::with_capacity(ids.len());
            for &i in ids {
                let c = class_of[i];
                if poly.last() != Some(&c) {
                    poly.push(c);
                }
            }
            while poly.len() > 1 && poly.first() == poly.last() {
                poly.pop();
            }
            let pos: Vec<P> = poly.iter().map(|&c| vertices[c]).collect();
            if poly.len() < 3 || plane::signed_area(&pos) <= 0.0 {
                poly.clear();
            }
            polygons.push(poly);
        }
        // the edges inside the specimen, each once
        let mut edges: std::collections::BTreeSet<[usize; 2]> = Default::default();
        for poly in polygons.iter().filter(|p| !p.is_empty()) {
            for k in 0..poly.len() {
                let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
                let mid = scale(add(vertices[a], vertices[b]), 0.5);
                if on_outline[a] && on_outline[b] && on_side(mid).is_some() {
                    continue;
                }
                edges.insert([a.min(b), a.max(b)]);
            }
        }
        GrainBoundaries {
            vertices,
            on_outline,
            polygons,
            edges: edges.into_iter().collect(),
        }
    }

    /// The shortest boundary edge [m] (infinite without edges).
    pub fn shortest_edge(&self) -> f64 {
        self.edges
            .iter()
            .map(|&[a, b]| plane::norm(sub(self.vertices[a], self.vertices[b])))
            .fold(f64::INFINITY, f64::min)
    }
}

#[cfg(test)]
mod tests;
