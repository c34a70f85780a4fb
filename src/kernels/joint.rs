//! The 4-node joint (cohesive) element: Munjiza's softening with mixed-mode damage,
//! Mohr-Coulomb shear strength and irreversible damage. Pure functions over one joint.

/// Constants of the softening curve z(D) (Munjiza, Evans-Marathe type).
const ZA: f64 = 0.63;
const ZB: f64 = 1.8;
const ZC: f64 = 6.0;

/// Softening function z(D), z(0) = 1, z(1) = 0.
#[inline]
pub fn softening(d: f64) -> f64 {
    if d <= 0.0 {
        return 1.0;
    }
    let d = d.min(1.0);
    let ab = ZA + ZB;
    let e = (d * (ZA + ZC * ZB) / (ab * (1.0 - ab))).exp();
    let om = 1.0 - d;
    (1.0 - (ab - 1.0) / ab * e) * (ZA * om + ZB * om.powi(ZC as i32))
}

/// Integral of z over [0, 1] (about 0.3863), by composite Simpson with 20,000 panels.
pub fn softening_integral() -> f64 {
    let n = 20_000usize;
    let hstep = 1.0 / n as f64;
    let mut s = softening(0.0) + softening(1.0);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        s += w * softening(i as f64 * hstep);
    }
    s * hstep / 3.0
}

/// Per-joint strength parameters.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JointLaw {
    /// tensile strength f_t [Pa]
    pub ft: f64,
    /// cohesion c [Pa]
    pub cohesion: f64,
    /// tan(phi) [1]
    pub tan_phi: f64,
    /// joint penalty p [Pa]
    pub penalty: f64,
}

/// Per-joint geometry-dependent ranges.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JointRanges {
    /// reference length l0 [m]
    pub length: f64,
    /// elastic opening limit o_p = 2 l0 f_t / p [m]
    pub op: f64,
    /// normal softening range o_t [m]
    pub ot: f64,
    /// shear softening range s_t [m]
    pub st: f64,
    /// precomputed: 1/o_p, 1/o_t, 1/s_t [m-1], 2 l0 / p [m Pa-1], p / l0 [Pa m-1]
    pub inv_op: f64,
    pub inv_ot: f64,
    pub inv_st: f64,
    pub sp_per_fs: f64,
    pub stiffness: f64,
}

impl JointRanges {
    /// Energy-consistent ranges: pure mode I dissipates `gi`, pure mode II (no normal
    /// stress) dissipates `gii` [J m-2]: `G = (2/3) f delta_p + I_z f delta_t`.
    /// `None` if a fracture energy is too small for the pre-peak part.
    pub fn new(law: &JointLaw, length: f64, gi: f64, gii: f64, z_int: f64) -> Option<JointRanges> {
        let op = 2.0 * length * law.ft / law.penalty;
        let sp = 2.0 * length * law.cohesion / law.penalty;
        let ot = (gi - 2.0 / 3.0 * law.ft * op) / (z_int * law.ft);
        let st = (gii - 2.0 / 3.0 * law.cohesion * sp) / (z_int * law.cohesion);
        (ot > 0.0 && st > 0.0 && ot.is_finite() && st.is_finite()).then_some(JointRanges {
            length,
            op,
            ot,
            st,
            inv_op: 1.0 / op,
            inv_ot: 1.0 / ot,
            inv_st: 1.0 / st,
            sp_per_fs: 2.0 * length / law.penalty,
            stiffness: law.penalty / length,
        })
    }
}

/// Traction and damage at one integration point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointResponse {
    /// normal stress, tension positive [Pa]
    pub sigma: f64,
    /// shear stress [Pa]
    pub tau: f64,
    /// damage after this evaluation (never below the history value) [1]
    pub damage: f64,
    /// normalised normal and shear softening displacements at this evaluation [1]
    pub dn: f64,
    pub ds: f64,
    /// shear strength in use [Pa]
    pub fs: f64,
}

/// The cohesive law at one point: opening `o` and slip `s` [m], damage history `d_hist`.
#[inline]
pub fn point_law(law: &JointLaw, r: &JointRanges, o: f64, s: f64, d_hist: f64) -> PointResponse {
    // compressive normal stress raises the shear strength (Mohr-Coulomb, tension positive)
    let sigma_c = if o < 0.0 { r.stiffness * o } else { 0.0 };
    let fs = law.cohesion - sigma_c * law.tan_phi;
    let sp = fs * r.sp_per_fs;
    let sa = s.abs();
    let (ex_n, ex_s) = (o - r.op, sa - sp);
    let (dn, ds, d_now) = if ex_n > 0.0 || ex_s > 0.0 {
        let dn = ex_n.max(0.0) * r.inv_ot;
        let ds = ex_s.max(0.0) * r.inv_st;
        (dn, ds, (dn * dn + ds * ds).sqrt().min(1.0))
    } else {
        (0.0, 0.0, 0.0)
    };
    let damage = d_hist.max(d_now);
    let z = softening(damage);
    let sigma = if o < 0.0 {
        sigma_c
    } else if ex_n <= 0.0 {
        let xi = o * r.inv_op;
        (2.0 * xi - xi * xi) * z * law.ft
    } else {
        z * law.ft
    };
    let tau_abs = if ex_s <= 0.0 {
        let eta = sa / sp;
        (2.0 * eta - eta * eta) * z * fs
    } else {
        z * fs
    };
    PointResponse {
        sigma,
        tau: tau_abs.copysign(s),
        damage,
        dn,
        ds,
        fs,
    }
}

/// Recoverable energy per unit length stored at a point with damage `d` [J m-2]: the area
/// under the fixed-damage curves up to `o` and `s` (shear with the strength `fs`).
#[inline]
pub fn point_energy(law: &JointLaw, r: &JointRanges, o: f64, s: f64, d: f64, fs: f64) -> f64 {
    let z = softening(d);
    let en = if o < 0.0 {
        0.5 * law.penalty / r.length * o * o
    } else if o <= r.op {
        let xi = o / r.op;
        z * law.ft * r.op * (xi * xi - xi * xi * xi / 3.0)
    } else {
        z * law.ft * (2.0 / 3.0 * r.op + (o - r.op))
    };
    let sp = 2.0 * r.length * fs / law.penalty;
    let sa = s.abs();
    let es = if sa <= sp {
        let eta = sa / sp;
        z * fs * sp * (eta * eta - eta * eta * eta / 3.0)
    } else {
        z * fs * (2.0 / 3.0 * sp + (sa - sp))
    };
    en + es
}

/// Midline frame of a joint from its four node positions (a0, a1 on side A in A's
/// counter-clockwise order; b0, b1 coincident with a0, a1 on side B):
/// (tangent, normal from A into B, midline length).
#[inline]
pub fn frame(
    xa0: [f64; 2],
    xa1: [f64; 2],
    xb0: [f64; 2],
    xb1: [f64; 2],
) -> ([f64; 2], [f64; 2], f64) {
    let dx = 0.5 * ((xa1[0] + xb1[0]) - (xa0[0] + xb0[0]));
    let dy = 0.5 * ((xa1[1] + xb1[1]) - (xa0[1] + xb0[1]));
    let l = (dx * dx + dy * dy).sqrt();
    let t = [dx / l, dy / l];
    (t, [t[1], -t[0]], l)
}

/// Result of one joint evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointResponse {
    /// forces on a0, a1, b0, b1 [N m-1]
    pub forces: [[f64; 2]; 4],
    /// damage at end 0, midpoint, end 1 (irreversible) [1]
    pub damage: [f64; 3],
    /// (dn, ds) at the midpoint, for the damage type [1]
    pub mid_dn_ds: [f64; 2],
    /// power absorbed by the joint, traction . opening rate [W m-1]
    pub power: f64,
    /// the joint breaks: damage 1 at the midpoint or at two of the three points
    pub broken: bool,
}

/// Openings and slips at end 0, midpoint, end 1 [m].
#[inline]
pub fn separations(x: &[[f64; 2]; 4], t: [f64; 2], n: [f64; 2]) -> ([f64; 3], [f64; 3]) {
    let d0 = [x[2][0] - x[0][0], x[2][1] - x[0][1]];
    let d1 = [x[3][0] - x[1][0], x[3][1] - x[1][1]];
    let o0 = d0[0] * n[0] + d0[1] * n[1];
    let o1 = d1[0] * n[0] + d1[1] * n[1];
    let s0 = d0[0] * t[0] + d0[1] * t[1];
    let s1 = d1[0] * t[0] + d1[1] * t[1];
    ([o0, 0.5 * (o0 + o1), o1], [s0, 0.5 * (s0 + s1), s1])
}

/// Forces, damage and power of one intact joint. `x`, `v`: a0, a1, b0, b1.
#[inline(always)]
pub fn joint_forces(
    law: &JointLaw,
    r: &JointRanges,
    x: &[[f64; 2]; 4],
    v: &[[f64; 2]; 4],
    d_hist: [f64; 3],
) -> JointResponse {
    let (t, n, _) = frame(x[0], x[1], x[2], x[3]);
    let (o, s) = separations(x, t, n);
    let mut tr = [[0.0; 2]; 3];
    let mut damage = [0.0; 3];
    let mut mid = [0.0; 2];
    for k in 0..3 {
        let p = point_law(law, r, o[k], s[k], d_hist[k]);
        tr[k] = [p.sigma * n[0] + p.tau * t[0], p.sigma * n[1] + p.tau * t[1]];
        damage[k] = p.damage;
        if k == 1 {
            mid = [p.dn, p.ds];
        }
    }
    // Simpson: end pair k gets l/6 tr(end k) + l/3 tr(mid)
    // tractions act over the reference length l0 (total-Lagrangian form of Munjiza's
    // current-length rule, identical at small strain): the forces are then exactly the
    // gradient of the stored energy of `joint_energy` for a fixed frame
    let w_end = r.length / 6.0;
    let w_mid = r.length / 3.0;
    let fe0 = [
        w_end * tr[0][0] + w_mid * tr[1][0],
        w_end * tr[0][1] + w_mid * tr[1][1],
    ];
    let fe1 = [
        w_end * tr[2][0] + w_mid * tr[1][0],
        w_end * tr[2][1] + w_mid * tr[1][1],
    ];
    let forces = [fe0, fe1, [-fe0[0], -fe0[1]], [-fe1[0], -fe1[1]]];
    // absorbed power: F_k . (v_bk - v_ak)
    let power = fe0[0] * (v[2][0] - v[0][0])
        + fe0[1] * (v[2][1] - v[0][1])
        + fe1[0] * (v[3][0] - v[1][0])
        + fe1[1] * (v[3][1] - v[1][1]);
    let full = damage.iter().filter(|&&d| d >= 1.0).count();
    JointResponse {
        forces,
        damage,
        mid_dn_ds: mid,
        power,
        broken: damage[1] >= 1.0 || full >= 2,
    }
}

/// Joints per lane group of [`joint_forces_elastic_x4`].
pub const LANES: usize = 4;

/// Forces on a0, a1, b0, b1 [N m-1] and absorbed power [W m-1] of each lane's joint.
pub type ElasticLanes = ([[[f64; 2]; 4]; LANES], [f64; LANES]);

#[inline(always)]
fn lanes<F: Fn(usize) -> f64>(f: F) -> [f64; LANES] {
    std::array::from_fn(f)
}

/// Forces and power of four intact, undamaged joints at once, when all twelve points
/// stay inside their elastic range (no softening): `None` as soon as one point of one
/// joint is past its elastic limit (or a number is not finite), for the caller to take
/// [`joint_forces`] instead. Where it answers, it gives exactly the bits of
/// [`joint_forces`] with zero damage history: the same operations in the same order, with
/// the branches of [`point_law`] as selects, written over lanes so that the compiler can
/// use the vector units. `x[l]`, `v[l]`: a0, a1, b0, b1 of joint `l`.
#[inline(always)]
pub fn joint_forces_elastic_x4(
    law: &JointLaw,
    r: [&JointRanges; LANES],
    x: &[[[f64; 2]; 4]; LANES],
    v: &[[[f64; 2]; 4]; LANES],
) -> Option<ElasticLanes> {
    const L: usize = LANES;
    // frame
    let dx = lanes(|l| 0.5 * ((x[l][1][0] + x[l][3][0]) - (x[l][0][0] + x[l][2][0])));
    let dy = lanes(|l| 0.5 * ((x[l][1][1] + x[l][3][1]) - (x[l][0][1] + x[l][2][1])));
    let len = lanes(|l| (dx[l] * dx[l] + dy[l] * dy[l]).sqrt());
    let t0 = lanes(|l| dx[l] / len[l]);
    let t1 = lanes(|l| dy[l] / len[l]);
    let (n0, n1) = (t1, lanes(|l| -t0[l]));
    // separations at end 0, end 1 and the midpoint
    let d0x = lanes(|l| x[l][2][0] - x[l][0][0]);
    let d0y = lanes(|l| x[l][2][1] - x[l][0][1]);
    let d1x = lanes(|l| x[l][3][0] - x[l][1][0]);
    let d1y = lanes(|l| x[l][3][1] - x[l][1][1]);
    let oe0 = lanes(|l| d0x[l] * n0[l] + d0y[l] * n1[l]);
    let oe1 = lanes(|l| d1x[l] * n0[l] + d1y[l] * n1[l]);
    let se0 = lanes(|l| d0x[l] * t0[l] + d0y[l] * t1[l]);
    let se1 = lanes(|l| d1x[l] * t0[l] + d1y[l] * t1[l]);
    let om = lanes(|l| 0.5 * (oe0[l] + oe1[l]));
    let sm = lanes(|l| 0.5 * (se0[l] + se1[l]));
    let p = LaneRanges {
        stiffness: lanes(|l| r[l].stiffness),
        sp_per_fs: lanes(|l| r[l].sp_per_fs),
        op: lanes(|l| r[l].op),
        inv_op: lanes(|l| r[l].inv_op),
    };
    let mut elastic = true;
    let (sg0, ta0) = elastic_points(law, &p, &oe0, &se0, &mut elastic);
    let (sgm, tam) = elastic_points(law, &p, &om, &sm, &mut elastic);
    let (sg1, ta1) = elastic_points(law, &p, &oe1, &se1, &mut elastic);
    if !elastic {
        return None;
    }
    let mut forces = [[[0.0; 2]; 4]; L];
    let mut power = [0.0; L];
    for l in 0..L {
        let tr0 = [
            sg0[l] * n0[l] + ta0[l] * t0[l],
            sg0[l] * n1[l] + ta0[l] * t1[l],
        ];
        let trm = [
            sgm[l] * n0[l] + tam[l] * t0[l],
            sgm[l] * n1[l] + tam[l] * t1[l],
        ];
        let tr1 = [
            sg1[l] * n0[l] + ta1[l] * t0[l],
            sg1[l] * n1[l] + ta1[l] * t1[l],
        ];
        let w_end = r[l].length / 6.0;
        let w_mid = r[l].length / 3.0;
        let fe0 = [
            w_end * tr0[0] + w_mid * trm[0],
            w_end * tr0[1] + w_mid * trm[1],
        ];
        let fe1 = [
            w_end * tr1[0] + w_mid * trm[0],
            w_end * tr1[1] + w_mid * trm[1],
        ];
        forces[l] = [fe0, fe1, [-fe0[0], -fe0[1]], [-fe1[0], -fe1[1]]];
        let vl = &v[l];
        power[l] = fe0[0] * (vl[2][0] - vl[0][0])
            + fe0[1] * (vl[2][1] - vl[0][1])
            + fe1[0] * (vl[3][0] - vl[1][0])
            + fe1[1] * (vl[3][1] - vl[1][1]);
    }
    Some((forces, power))
}

/// The per-lane numbers of [`elastic_points`].
struct LaneRanges {
    stiffness: [f64; LANES],
    sp_per_fs: [f64; LANES],
    op: [f64; LANES],
    inv_op: [f64; LANES],
}

/// The elastic branch of [`point_law`] (z = softening(0) = 1) at one point of each lane:
/// (normal, shear) stress; clears `elastic` where a point is past its elastic limit.
#[inline(always)]
fn elastic_points(
    law: &JointLaw,
    r: &LaneRanges,
    o: &[f64; LANES],
    s: &[f64; LANES],
    elastic: &mut bool,
) -> ([f64; LANES], [f64; LANES]) {
    let z = 1.0;
    let mut sigma = [0.0; LANES];
    let mut tau = [0.0; LANES];
    for l in 0..LANES {
        let sigma_c = if o[l] < 0.0 {
            r.stiffness[l] * o[l]
        } else {
            0.0
        };
        let fs = law.cohesion - sigma_c * law.tan_phi;
        let sp = fs * r.sp_per_fs[l];
        let sa = s[l].abs();
        let (ex_n, ex_s) = (o[l] - r.op[l], sa - sp);
        *elastic &= ex_n <= 0.0 && ex_s <= 0.0;
        let xi = o[l] * r.inv_op[l];
        sigma[l] = if o[l] < 0.0 {
            sigma_c
        } else {
            (2.0 * xi - xi * xi) * z * law.ft
        };
        let eta = sa / sp;
        tau[l] = ((2.0 * eta - eta * eta) * z * fs).copysign(s[l]);
    }
    (sigma, tau)
}

/// Recoverable energy of an intact joint [J m-1] (Simpson over the three points).
pub fn joint_energy(law: &JointLaw, r: &JointRanges, x: &[[f64; 2]; 4], d: [f64; 3]) -> f64 {
    let (t, n, _) = frame(x[0], x[1], x[2], x[3]);
    let (o, s) = separations(x, t, n);
    let mut e = 0.0;
    for k in 0..3 {
        let k_pen = law.penalty / r.length;
        let sigma_c = if o[k] < 0.0 { k_pen * o[k] } else { 0.0 };
        let fs = law.cohesion - sigma_c * law.tan_phi;
        let w = if k == 1 { 4.0 } else { 1.0 };
        e += w * point_energy(law, r, o[k], s[k], d[k], fs);
    }
    e * r.length / 6.0
}

/// Damage type from normalised softening displacements: 0 pure shear, 1 pure tension.
#[inline]
pub fn damage_type(dn: f64, ds: f64) -> f64 {
    let sum = dn + ds;
    if sum > 0.0 {
        dn / sum
    } else {
        0.5
    }
}

/// Damage types at or above this are tensile [1].
pub const TENSILE_TYPE: f64 = 0.75;
/// Damage types at or below this are shear [1].
pub const SHEAR_TYPE: f64 = 0.25;

/// What a joint's damage type says it broke by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DamageClass {
    Tensile,
    Shear,
    Mixed,
}

/// The class of damage type `ty` ([`damage_type`]): tensile at or above [`TENSILE_TYPE`],
/// shear at or below [`SHEAR_TYPE`], mixed between (and for a NaN).
#[inline]
pub fn damage_class(ty: f64) -> DamageClass {
    if ty >= TENSILE_TYPE {
        DamageClass::Tensile
    } else if ty <= SHEAR_TYPE {
        DamageClass::Shear
    } else {
        DamageClass::Mixed
    }
}

#[cfg(test)]
mod tests;
