//! Constant-strain triangle with finite strain (compressible neo-Hookean + viscosity),
//! Munjiza's formulation. Pure functions over one triangle's data.

/// Elastic and viscous constants of the triangle law.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TriangleLaw {
    /// shear modulus mu = E / (2 (1 + nu)) [Pa]
    pub mu: f64,
    /// plane-stress Lame constant lambda = E nu / (1 - nu^2) [Pa]
    pub lambda: f64,
    /// viscosity eta [Pa s]
    pub eta: f64,
}

impl TriangleLaw {
    /// Plane-stress constants from E [Pa], nu [1] and viscosity eta [Pa s].
    pub fn plane_stress(e: f64, nu: f64, eta: f64) -> TriangleLaw {
        TriangleLaw {
            mu: e / (2.0 * (1.0 + nu)),
            lambda: e * nu / (1.0 - nu * nu),
            eta,
        }
    }
}

/// The follower load of a pressure `p` [Pa] on the edge from `a` to `b` of a
/// counter-clockwise triangle (the specimen's inside on its left, its outward normal
/// `(b - a)` turned clockwise): the force on each of the edge's two nodes, `-p L n / 2`
/// [N m-1], from the current positions. Over a closed boundary these forces do no work in
/// a rigid motion (the divergence of a rigid velocity field is 0).
#[inline]
pub fn edge_pressure_force(a: [f64; 2], b: [f64; 2], p: f64) -> [f64; 2] {
    [-0.5 * p * (b[1] - a[1]), 0.5 * p * (b[0] - a[0])]
}

/// Inverse of the reference edge matrix `[X1-X0 | X2-X0]` (row-major 2x2) and the
/// reference area, or `None` for a degenerate or clockwise triangle.
pub fn reference_inverse(x: [[f64; 2]; 3]) -> Option<([f64; 4], f64)> {
    let (a, b) = (x[1][0] - x[0][0], x[2][0] - x[0][0]);
    let (c, d) = (x[1][1] - x[0][1], x[2][1] - x[0][1]);
    let det = a * d - b * c;
    if det.is_nan() || det <= 0.0 {
        return None;
    }
    Some(([d / det, -b / det, -c / det, a / det], 0.5 * det))
}

/// The result of the triangle kernel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleResponse {
    /// Cauchy stress (xx, yy, xy) [Pa], elastic plus viscous
    pub stress: [f64; 3],
    /// nodal forces [N m-1]
    pub forces: [[f64; 2]; 3],
    /// viscous dissipation rate eta A D:D [W m-1]
    pub damping_power: f64,
    /// Jacobian det F [1]
    pub jacobian: f64,
}

/// Stress and nodal forces of one triangle at current positions `x` and velocities `v`.
/// `dm_inv` is the reference inverse from [`reference_inverse`] (row-major 2x2).
#[inline]
pub fn triangle_forces(
    law: &TriangleLaw,
    dm_inv: &[f64; 4],
    x: [[f64; 2]; 3],
    v: [[f64; 2]; 3],
) -> TriangleResponse {
    // current edge matrix Fx (columns x1-x0, x2-x0)
    let (a, b) = (x[1][0] - x[0][0], x[2][0] - x[0][0]);
    let (c, d) = (x[1][1] - x[0][1], x[2][1] - x[0][1]);
    let det_x = a * d - b * c;
    // F = Fx * Dm^-1
    let f11 = a * dm_inv[0] + b * dm_inv[2];
    let f12 = a * dm_inv[1] + b * dm_inv[3];
    let f21 = c * dm_inv[0] + d * dm_inv[2];
    let f22 = c * dm_inv[1] + d * dm_inv[3];
    let j = f11 * f22 - f12 * f21;
    // B = F F^T
    let b11 = f11 * f11 + f12 * f12;
    let b22 = f21 * f21 + f22 * f22;
    let b12 = f11 * f21 + f12 * f22;
    // Fx^-1: rows are the current shape-function gradients of nodes 1 and 2
    let inv = 1.0 / det_x;
    let (g1x, g1y) = (d * inv, -b * inv);
    let (g2x, g2y) = (-c * inv, a * inv);
    // velocity gradient L = [v1-v0 | v2-v0] Fx^-1
    let (du1, du2) = (v[1][0] - v[0][0], v[2][0] - v[0][0]);
    let (dv1, dv2) = (v[1][1] - v[0][1], v[2][1] - v[0][1]);
    let l11 = du1 * g1x + du2 * g2x;
    let l12 = du1 * g1y + du2 * g2y;
    let l21 = dv1 * g1x + dv2 * g2x;
    let l22 = dv1 * g1y + dv2 * g2y;
    let d11 = l11;
    let d22 = l22;
    let d12 = 0.5 * (l12 + l21);
    let mu_j = law.mu / j;
    let vol = 0.5 * law.lambda * (j - 1.0 / j);
    let s11 = mu_j * (b11 - 1.0) + vol + law.eta * d11;
    let s22 = mu_j * (b22 - 1.0) + vol + law.eta * d22;
    let s12 = mu_j * b12 + law.eta * d12;
    let area = 0.5 * det_x;
    // f_a = -A sigma grad N_a
    let f1 = [
        -area * (s11 * g1x + s12 * g1y),
        -area * (s12 * g1x + s22 * g1y),
    ];
    let f2 = [
        -area * (s11 * g2x + s12 * g2y),
        -area * (s12 * g2x + s22 * g2y),
    ];
    let f0 = [-(f1[0] + f2[0]), -(f1[1] + f2[1])];
    let dd = d11 * d11 + d22 * d22 + 2.0 * d12 * d12;
    TriangleResponse {
        stress: [s11, s22, s12],
        forces: [f0, f1, f2],
        damping_power: law.eta * area * dd,
        jacobian: j,
    }
}

/// Strain energy of one triangle [J m-1]: `A0 psi` with the neo-Hookean energy
/// `psi = mu/2 (tr B - 2) - mu ln J + lambda/4 (J^2 - 1 - 2 ln J)` whose Cauchy stress is
/// the elastic part of [`triangle_forces`].
pub fn triangle_energy(law: &TriangleLaw, dm_inv: &[f64; 4], area0: f64, x: [[f64; 2]; 3]) -> f64 {
    let (a, b) = (x[1][0] - x[0][0], x[2][0] - x[0][0]);
    let (c, d) = (x[1][1] - x[0][1], x[2][1] - x[0][1]);
    let f11 = a * dm_inv[0] + b * dm_inv[2];
    let f12 = a * dm_inv[1] + b * dm_inv[3];
    let f21 = c * dm_inv[0] + d * dm_inv[2];
    let f22 = c * dm_inv[1] + d * dm_inv[3];
    let j = f11 * f22 - f12 * f21;
    if j <= 0.0 {
        return f64::INFINITY;
    }
    let tr_b = f11 * f11 + f12 * f12 + f21 * f21 + f22 * f22;
    let ln_j = j.ln();
    area0
        * (0.5 * law.mu * (tr_b - 2.0) - law.mu * ln_j
            + 0.25 * law.lambda * (j * j - 1.0 - 2.0 * ln_j))
}

/// Gershgorin bound of the small-strain stiffness rows of one triangle [N m-1 per m]:
/// for each node, the largest absolute row sum of its two rows of `A0 B^T C B`.
pub fn stiffness_row_bounds(law: &TriangleLaw, dm_inv: &[f64; 4], area0: f64) -> [f64; 3] {
    // reference gradients of N0, N1, N2
    let g1 = [dm_inv[0], dm_inv[1]];
    let g2 = [dm_inv[2], dm_inv[3]];
    let g0 = [-(g1[0] + g2[0]), -(g1[1] + g2[1])];
    let g = [g0, g1, g2];
    let (lam, mu) = (law.lambda, law.mu);
    let c11 = lam + 2.0 * mu;
    let mut out = [0.0; 3];
    for a in 0..3 {
        let mut rows = [0.0f64; 2];
        for gb in g.iter() {
            let ga = g[a];
            // K_ab = A0 * [[c11 ga_x gb_x + mu ga_y gb_y, lam ga_x gb_y + mu ga_y gb_x],
            //              [lam ga_y gb_x + mu ga_x gb_y, c11 ga_y gb_y + mu ga_x gb_x]]
            let k11 = c11 * ga[0] * gb[0] + mu * ga[1] * gb[1];
            let k12 = lam * ga[0] * gb[1] + mu * ga[1] * gb[0];
            let k21 = lam * ga[1] * gb[0] + mu * ga[0] * gb[1];
            let k22 = c11 * ga[1] * gb[1] + mu * ga[0] * gb[0];
            rows[0] += area0 * (k11.abs() + k12.abs());
            rows[1] += area0 * (k21.abs() + k22.abs());
        }
        out[a] = rows[0].max(rows[1]);
    }
    out
}
