//! Contact between free-edge triangles: a linear-time grid broad phase and Munjiza's
//! distributed-potential narrow phase with Coulomb friction.

use rayon::prelude::*;

/// Barycentric map of a triangle: lambda(x) = [1 - l1 - l2, l1, l2] with
/// (l1, l2) = M (x - x0).
#[derive(Debug, Clone, Copy)]
pub struct Barycentric {
    x0: [f64; 2],
    m: [f64; 4],
}

impl Barycentric {
    /// `None` for a degenerate triangle.
    #[inline]
    pub fn new(x: &[[f64; 2]; 3]) -> Option<Barycentric> {
        let (a, b) = (x[1][0] - x[0][0], x[2][0] - x[0][0]);
        let (c, d) = (x[1][1] - x[0][1], x[2][1] - x[0][1]);
        let det = a * d - b * c;
        if det.abs() <= f64::MIN_POSITIVE || !det.is_finite() {
            return None;
        }
        let inv = 1.0 / det;
        Some(Barycentric {
            x0: x[0],
            m: [d * inv, -b * inv, -c * inv, a * inv],
        })
    }
    #[inline]
    pub fn at(&self, p: [f64; 2]) -> [f64; 3] {
        let (dx, dy) = (p[0] - self.x0[0], p[1] - self.x0[1]);
        let l1 = self.m[0] * dx + self.m[1] * dy;
        let l2 = self.m[2] * dx + self.m[3] * dy;
        [1.0 - l1 - l2, l1, l2]
    }
}

/// Integral of the target potential phi = 3 min(lambda) along a contactor edge, in the edge
/// parameter s in [0, 1]: returns (I0 = int phi ds, I1 = int phi s ds).
#[inline]
pub fn edge_potential_integral(l0: [f64; 3], l1: [f64; 3]) -> (f64, f64) {
    let mut lo = 0.0f64;
    let mut hi = 1.0f64;
    for i in 0..3 {
        let d = l1[i] - l0[i];
        if d == 0.0 {
            if l0[i] < 0.0 {
                return (0.0, 0.0);
            }
        } else {
            let s = -l0[i] / d;
            if d > 0.0 {
                lo = lo.max(s);
            } else {
                hi = hi.min(s);
            }
        }
    }
    if hi <= lo {
        return (0.0, 0.0);
    }
    // breakpoints where two area coordinates cross
    let mut pts = [lo, hi, lo, lo, lo];
    let mut n = 2;
    for (i, j) in [(0usize, 1usize), (0, 2), (1, 2)] {
        let di = l1[i] - l0[i];
        let dj = l1[j] - l0[j];
        let den = di - dj;
        if den != 0.0 {
            let s = (l0[j] - l0[i]) / den;
            if s > lo && s < hi {
                pts[n] = s;
                n += 1;
            }
        }
    }
    let pts = &mut pts[..n];
    // at most five points: an inlined insertion sort (the same order as a library sort by
    // `total_cmp`, without its call)
    for a in 1..n {
        let mut b = a;
        while b > 0 && pts[b - 1].total_cmp(&pts[b]).is_gt() {
            pts.swap(b - 1, b);
            b -= 1;
        }
    }
    let phi = |s: f64| {
        let a = l0[0] + s * (l1[0] - l0[0]);
        let b = l0[1] + s * (l1[1] - l0[1]);
        let c = l0[2] + s * (l1[2] - l0[2]);
        3.0 * a.min(b).min(c).max(0.0)
    };
    let mut i0 = 0.0;
    let mut i1 = 0.0;
    let mut sa = pts[0];
    let mut fa = phi(sa);
    for &sb in pts[1..].iter() {
        let fb = phi(sb);
        let w = sb - sa;
        i0 += 0.5 * (fa + fb) * w;
        i1 += w / 6.0 * (fa * (2.0 * sa + sb) + fb * (sa + 2.0 * sb));
        sa = sb;
        fa = fb;
    }
    (i0, i1)
}

/// The part of the convex polygon `poly` on the left of the directed line `a -> b`
/// (Sutherland-Hodgman), into `out`.
fn clip_left(poly: &[[f64; 2]], a: [f64; 2], b: [f64; 2], out: &mut Vec<[f64; 2]>) {
    out.clear();
    let side = |p: [f64; 2]| (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
    for k in 0..poly.len() {
        let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
        let (sp, sq) = (side(p), side(q));
        if sp >= 0.0 {
            out.push(p);
        }
        if (sp >= 0.0) != (sq >= 0.0) {
            let w = sp / (sp - sq);
            out.push([p[0] + w * (q[0] - p[0]), p[1] + w * (q[1] - p[1])]);
        }
    }
}

/// Area and centroid of a polygon (counter-clockwise: positive area).
fn area_centroid(poly: &[[f64; 2]]) -> (f64, [f64; 2]) {
    let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for k in 0..poly.len() {
        let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
        let cr = p[0] * q[1] - q[0] * p[1];
        a += cr;
        cx += (p[0] + q[0]) * cr;
        cy += (p[1] + q[1]) * cr;
    }
    if a == 0.0 {
        return (0.0, [0.0; 2]);
    }
    (0.5 * a, [cx / (3.0 * a), cy / (3.0 * a)])
}

/// `int phi_t dA` over the overlap of the contactor triangle `xc` with the target
/// triangle `xt` [m2], `phi_t = 3 min(lambda)` the target's potential (1 at its centroid,
/// 0 on its edges). The stored energy of one side of a contact is `p_c` times this: its
/// force ([`contact_side`], `p_c` times the integral of `phi_t n` over the contactor's
/// boundary inside the target) is minus its gradient for a rigid motion of the contactor.
/// The target splits into the three triangles (centroid, edge), on each of which
/// `phi_t = 3 lambda_k` (k the vertex opposite the edge) is linear, so the integral is
/// exact: the area of the clipped overlap times `phi_t` at its centroid.
pub fn overlap_potential(xc: &[[f64; 2]; 3], xt: &[[f64; 2]; 3]) -> f64 {
    let Some(bt) = Barycentric::new(xt) else {
        return 0.0;
    };
    let orient = |x: &[[f64; 2]; 3]| {
        (x[1][0] - x[0][0]) * (x[2][1] - x[0][1]) - (x[2][0] - x[0][0]) * (x[1][1] - x[0][1])
    };
    // both counter-clockwise
    let c = if orient(xc) >= 0.0 {
        *xc
    } else {
        [xc[0], xc[2], xc[1]]
    };
    let t = if orient(xt) >= 0.0 {
        *xt
    } else {
        [xt[0], xt[2], xt[1]]
    };
    let g = [
        (t[0][0] + t[1][0] + t[2][0]) / 3.0,
        (t[0][1] + t[1][1] + t[2][1]) / 3.0,
    ];
    let (mut a, mut b) = (Vec::with_capacity(9), Vec::with_capacity(9));
    let mut total = 0.0;
    for k in 0..3 {
        // the sub-triangle (g, t[k+1], t[k+2]), counter-clockwise as t
        let (p, q) = (t[(k + 1) % 3], t[(k + 2) % 3]);
        a.clear();
        a.extend_from_slice(&c);
        clip_left(&a, g, p, &mut b);
        clip_left(&b, p, q, &mut a);
        clip_left(&a, q, g, &mut b);
        if b.len() < 3 {
            continue;
        }
        let (area, cen) = area_centroid(&b);
        if area <= 0.0 {
            continue;
        }
        let lam = bt.at(cen);
        // lambda of the vertex t[k] of the ordered t, which is xt's vertex of the same
        // position unless the order was flipped
        let lk = if orient(xt) >= 0.0 {
            lam[k]
        } else {
            lam[[0, 2, 1][k]]
        };
        total += area * 3.0 * lk.max(0.0);
    }
    total
}

/// Parameters of the contact law.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactLaw {
    /// normal penalty p_c [Pa]
    pub penalty: f64,
    /// tangential stiffness per unit edge length and unit slip, k_t = ratio p_c / h [Pa m-1]
    pub tangential_stiffness: f64,
    /// Coulomb friction coefficient [1]
    pub friction: f64,
}

/// Forces of one ordered pair: the contactor's edges against the target's potential.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PairSide {
    /// forces on the contactor's 3 nodes then the target's 3 nodes [N m-1]
    pub forces: [[f64; 2]; 6],
    /// power dissipated (absorbed) by friction [W m-1]
    pub friction_power: f64,
}

/// One triangle (contactor, nodes `xc`, velocities `vc`) against another (target with
/// barycentric map `bt` and node velocities `vt`), with the stored tangential forces of the contactor's three edges, updated in place.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn contact_side(
    law: &ContactLaw,
    dt: f64,
    xc: &[[f64; 2]; 3],
    vc: &[[f64; 2]; 3],
    vt: &[[f64; 2]; 3],
    bt: &Barycentric,
    tangential: &mut [f64; 3],
) -> PairSide {
    let mut out = PairSide::default();
    let lam: [[f64; 3]; 3] = [bt.at(xc[0]), bt.at(xc[1]), bt.at(xc[2])];
    // separated by the line of one target edge (all three contactor nodes on its outer
    // side): every edge integral below is exactly zero (each edge's clip interval is
    // empty), so skip them; the result is the same bits
    if (0..3).any(|i| lam[0][i] < 0.0 && lam[1][i] < 0.0 && lam[2][i] < 0.0) {
        *tangential = [0.0; 3];
        return out;
    }
    for k in 0..3 {
        let k1 = (k + 1) % 3;
        let (i0, i1) = edge_potential_integral(lam[k], lam[k1]);
        if i0 <= 0.0 {
            tangential[k] = 0.0;
            continue;
        }
        let p0 = xc[k];
        let p1 = xc[k1];
        let e = [p1[0] - p0[0], p1[1] - p0[1]];
        let len = (e[0] * e[0] + e[1] * e[1]).sqrt();
        if len <= 0.0 {
            tangential[k] = 0.0;
            continue;
        }
        let t = [e[0] / len, e[1] / len];
        // outward normal of a counter-clockwise triangle's edge
        let n_out = [t[1], -t[0]];
        let fnorm = law.penalty * len * i0;
        let s = (i1 / i0).clamp(0.0, 1.0);
        let xs = [p0[0] + s * e[0], p0[1] + s * e[1]];
        let lt = bt.at(xs);
        // relative velocity of the contactor point against the target material point
        let vcp = [
            (1.0 - s) * vc[k][0] + s * vc[k1][0],
            (1.0 - s) * vc[k][1] + s * vc[k1][1],
        ];
        let vtp = [
            lt[0] * vt[0][0] + lt[1] * vt[1][0] + lt[2] * vt[2][0],
            lt[0] * vt[0][1] + lt[1] * vt[1][1] + lt[2] * vt[2][1],
        ];
        let vrel = [vcp[0] - vtp[0], vcp[1] - vtp[1]];
        let vt_rel = vrel[0] * t[0] + vrel[1] * t[1];
        let kt = law.tangential_stiffness * len;
        let mut ft = tangential[k] - kt * vt_rel * dt;
        let cap = law.friction * fnorm;
        if ft.abs() > cap {
            ft = cap.copysign(ft);
        }
        tangential[k] = ft;
        // force on the contactor: pushed back along -n_out, friction along t
        let f = [-fnorm * n_out[0] + ft * t[0], -fnorm * n_out[1] + ft * t[1]];
        out.forces[k][0] += (1.0 - s) * f[0];
        out.forces[k][1] += (1.0 - s) * f[1];
        out.forces[k1][0] += s * f[0];
        out.forces[k1][1] += s * f[1];
        for (i, &l) in lt.iter().enumerate() {
            out.forces[3 + i][0] -= l * f[0];
            out.forces[3 + i][1] -= l * f[1];
        }
        out.friction_power -= ft * vt_rel;
    }
    out
}

/// Uniform-grid broad phase over axis-aligned boxes: every pair of boxes that overlap,
/// as (i, j) with i < j, sorted. Linear time in the number of boxes for bounded density.
/// `cell` must be at least the largest box extent. Buffers are reused.
pub struct Grid {
    counts: Vec<u32>,
    fill: Vec<u32>,
    order: Vec<u32>,
    cell_of: Vec<u32>,
    lo: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
}

impl Default for Grid {
    fn default() -> Self {
        Self::new()
    }
}

impl Grid {
    pub fn new() -> Grid {
        Grid {
            counts: Vec::new(),
            fill: Vec::new(),
            order: Vec::new(),
            cell_of: Vec::new(),
            lo: [0.0; 2],
            cell: 1.0,
            nx: 0,
            ny: 0,
        }
    }

    /// Bin `boxes` (`[xmin, ymin, xmax, ymax]`, not empty) by the cell of their lower
    /// corner, cells of at least `cell` (grown while the grid would exceed about four cells
    /// per box: fragments flying apart).
    fn build(&mut self, boxes: &[[f64; 4]], mut cell: f64) {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for b in boxes {
            lo[0] = lo[0].min(b[0]);
            lo[1] = lo[1].min(b[1]);
            hi[0] = hi[0].max(b[2]);
            hi[1] = hi[1].max(b[3]);
        }
        let max_cells = (4 * boxes.len()).max(16) as f64;
        loop {
            let nx = ((hi[0] - lo[0]) / cell).floor() + 1.0;
            let ny = ((hi[1] - lo[1]) / cell).floor() + 1.0;
            if nx * ny <= max_cells {
                break;
            }
            cell *= 2.0;
        }
        let nx = (((hi[0] - lo[0]) / cell).floor() as usize) + 1;
        let ny = (((hi[1] - lo[1]) / cell).floor() as usize) + 1;
        let ncell = nx * ny;
        self.counts.clear();
        self.counts.resize(ncell + 1, 0);
        self.cell_of.clear();
        for b in boxes {
            let cx = (((b[0] - lo[0]) / cell) as usize).min(nx - 1);
            let cy = (((b[1] - lo[1]) / cell) as usize).min(ny - 1);
            let c = (cy * nx + cx) as u32;
            self.cell_of.push(c);
            self.counts[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.counts[c + 1] += self.counts[c];
        }
        self.order.clear();
        self.order.resize(boxes.len(), 0);
        self.fill.clear();
        self.fill.extend_from_slice(&self.counts);
        for (k, &c) in self.cell_of.iter().enumerate() {
            let slot = &mut self.fill[c as usize];
            self.order[*slot as usize] = k as u32;
            *slot += 1;
        }
        (self.lo, self.cell, self.nx, self.ny) = (lo, cell, nx, ny);
    }

    /// Boxes are `[xmin, ymin, xmax, ymax]`; `ids[k]` names box k in the output pairs.
    /// `accept(i, j)` filters candidate pairs (called with i < j).
    pub fn pairs(
        &mut self,
        boxes: &[[f64; 4]],
        ids: &[u32],
        cell: f64,
        accept: impl Fn(u32, u32) -> bool + Sync,
        out: &mut Vec<[u32; 2]>,
    ) {
        out.clear();
        if boxes.is_empty() {
            return;
        }
        self.build(boxes, cell);
        // the candidates of each box against its own cell and the half stencil of cells
        // after it, in parallel blocks of boxes; the pairs are sorted at the end, so the
        // list is the same for any thread count
        let grid = GridView {
            counts: &self.counts,
            order: &self.order,
            cell_of: &self.cell_of,
            nx: self.nx,
            ny: self.ny,
        };
        let blocks: Vec<Vec<[u32; 2]>> = (0..boxes.len().div_ceil(PAIR_BLOCK))
            .into_par_iter()
            .map(|blk| {
                let mut local = Vec::new();
                let end = ((blk + 1) * PAIR_BLOCK).min(boxes.len());
                for k in blk * PAIR_BLOCK..end {
                    grid.candidates(k, boxes, ids, &accept, &mut local);
                }
                local
            })
            .collect();
        out.reserve(blocks.iter().map(Vec::len).sum());
        for b in blocks {
            out.extend_from_slice(&b);
        }
        out.par_sort_unstable();
        out.dedup();
    }

    /// The pairs of the boxes `queries` (indices into `boxes`) with every other box of
    /// `boxes` that overlaps them, binned anew (`cell` as in [`Grid::pairs`]), accepted by
    /// `accept`, as (i, j) with i < j of `ids`, sorted, without repeats.
    pub fn pairs_of(
        &mut self,
        boxes: &[[f64; 4]],
        ids: &[u32],
        cell: f64,
        queries: &[usize],
        accept: impl Fn(u32, u32) -> bool,
        out: &mut Vec<[u32; 2]>,
    ) {
        out.clear();
        if boxes.is_empty() || queries.is_empty() {
            return;
        }
        self.build(boxes, cell);
        let (lo, cell, nx, ny) = (self.lo, self.cell, self.nx, self.ny);
        // a box whose lower corner is in cell (cx, cy) reaches at most one cell up and
        // right (cells are at least as large as any box)
        let cell_range = |v0: f64, v1: f64, d: usize, n: usize| {
            let a = ((v0 - lo[d]) / cell).floor() - 1.0;
            let b = ((v1 - lo[d]) / cell).floor();
            (a.max(0.0) as usize, (b.max(0.0) as usize).min(n - 1))
        };
        for &k in queries {
            let b = &boxes[k];
            let (x0, x1) = cell_range(b[0], b[2], 0, nx);
            let (y0, y1) = cell_range(b[1], b[3], 1, ny);
            for cy in y0..=y1 {
                for cx in x0..=x1 {
                    let cc = cy * nx + cx;
                    let (s, e) = (self.counts[cc] as usize, self.counts[cc + 1] as usize);
                    for &m in &self.order[s..e] {
                        let m = m as usize;
                        if m == k || !boxes_overlap(b, &boxes[m]) {
                            continue;
                        }
                        let [i, j] = ordered(ids[k], ids[m]);
                        if accept(i, j) {
                            out.push([i, j]);
                        }
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
    }
}

/// The box `[xmin, ymin, xmax, ymax]` of a triangle's nodes, grown by `pad` on every side.
#[inline]
pub fn triangle_box(x: &[[f64; 2]; 3], pad: f64) -> [f64; 4] {
    [
        x[0][0].min(x[1][0]).min(x[2][0]) - pad,
        x[0][1].min(x[1][1]).min(x[2][1]) - pad,
        x[0][0].max(x[1][0]).max(x[2][0]) + pad,
        x[0][1].max(x[1][1]).max(x[2][1]) + pad,
    ]
}

/// Whether two boxes `[xmin, ymin, xmax, ymax]` overlap (touching counts).
#[inline]
pub fn boxes_overlap(a: &[f64; 4], b: &[f64; 4]) -> bool {
    a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3]
}

/// The pair of two ids, the smaller first.
fn ordered(a: u32, b: u32) -> [u32; 2] {
    if a < b {
        [a, b]
    } else {
        [b, a]
    }
}

/// Boxes per parallel block of the candidate search.
const PAIR_BLOCK: usize = 1024;

/// The grid's cells as the candidate search reads them.
struct GridView<'a> {
    counts: &'a [u32],
    order: &'a [u32],
    cell_of: &'a [u32],
    nx: usize,
    ny: usize,
}

impl GridView<'_> {
    /// The accepted pairs of box `k` with the boxes of its own cell after it and of the
    /// four cells of the half stencil (right; below-left, below, below-right), into `out`.
    fn candidates(
        &self,
        k: usize,
        boxes: &[[f64; 4]],
        ids: &[u32],
        accept: &impl Fn(u32, u32) -> bool,
        out: &mut Vec<[u32; 2]>,
    ) {
        let (nx, ny) = (self.nx, self.ny);
        let b = &boxes[k];
        let c = self.cell_of[k] as usize;
        let (cx, cy) = (c % nx, c / nx);
        for dy in 0..=1usize {
            let yy = cy + dy;
            if yy >= ny {
                continue;
            }
            let xr: &[isize] = if dy == 0 { &[0, 1] } else { &[-1, 0, 1] };
            for &dx in xr {
                let xx = cx as isize + dx;
                if xx < 0 || xx as usize >= nx {
                    continue;
                }
                let cc = yy * nx + xx as usize;
                let (s, e) = (self.counts[cc] as usize, self.counts[cc + 1] as usize);
                for &m in &self.order[s..e] {
                    let m = m as usize;
                    if cc == c && m <= k {
                        continue;
                    }
                    if boxes_overlap(b, &boxes[m]) {
                        let [i, j] = ordered(ids[k], ids[m]);
                        if accept(i, j) {
                            out.push([i, j]);
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests;
