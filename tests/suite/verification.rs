//! Physics verification tests: each against an analytic or hand-computed number.
//!
//! Material (tests/suite/common.rs, granite_case): E = 55 GPa, nu = 0.15, rho = 2650 kg/m3,
//! f_t = 9.2 MPa, c = 55.4 MPa, phi = 35 deg, G_I = 30, G_II = 300 J/m2, p = p_c = 10 E.
//! Formulas: /work/shared/design/fdem.md sections 2, 3, 4, 6.

use crate::common::granite_case;
use crate::meshutil::{mesh_from_triangles, structured_rectangle};
use fdem::kernels::joint::{joint_forces, softening};
use fdem::setup::case::Case;
use fdem::setup::mesh::Mesh;
use fdem::solver::state::BROKEN;
use fdem::{NodeConstraint, Solver};

const E: f64 = 55e9;
const NU: f64 = 0.15;
const RHO: f64 = 2650.0;
const FT: f64 = 9.2e6;
const COH: f64 = 55.4e6;
const PHI_DEG: f64 = 35.0;
const GI: f64 = 30.0;
const GII: f64 = 300.0;
const MU_ROCK: f64 = 0.6;

// ---------------------------------------------------------------- helpers

/// granite_case with a rectangle `w x h` at element size `el`, then `edit` applied.
fn case_with(w: f64, h: f64, el: f64, edit: impl FnOnce(&mut Case)) -> Case {
    let mut c = granite_case(w, h, el);
    edit(&mut c);
    c
}

/// All nodes whose reference position satisfies `pred`.
fn nodes_where(s: &Solver, pred: impl Fn([f64; 2]) -> bool) -> Vec<usize> {
    (0..s.n_nodes())
        .filter(|&n| pred(s.model().x0[n]))
        .collect()
}

/// Prescribe (vx, vy) on `nodes` (replacing any earlier constraint of those nodes) and
/// set their current velocity to it.
fn constrain(s: &mut Solver, nodes: &[usize], vx: Option<f64>, vy: Option<f64>) {
    let st = s.state_mut();
    st.constraints
        .retain(|c| !nodes.contains(&(c.node as usize)));
    for &n in nodes {
        st.constraints.push(NodeConstraint {
            node: n as u32,
            vx,
            vy,
        });
        if let Some(v) = vx {
            st.v[n][0] = v;
        }
        if let Some(v) = vy {
            st.v[n][1] = v;
        }
    }
}

/// Sum of the total nodal forces of the last step over `nodes` (minus the reaction).
fn sum_force(s: &Solver, nodes: &[usize]) -> [f64; 2] {
    nodes.iter().fold([0.0, 0.0], |a, &n| {
        let f = s.node_force(n);
        [a[0] + f[0], a[1] + f[1]]
    })
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    s / n as f64
}

/// Merge several meshes into one without sharing vertices (separate bodies).
fn merge_meshes(parts: &[Mesh]) -> Mesh {
    let mut v = Vec::new();
    let mut t = Vec::new();
    for m in parts {
        let off = v.len() as u32;
        v.extend_from_slice(&m.vertices);
        t.extend(m.triangles.iter().map(|tr| tr.map(|i| i + off)));
    }
    mesh_from_triangles(v, t, &[]).unwrap()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

// ---------------------------------------------------------------- 1. patch test

/// sigma = (mu/J)(B - I) + (lambda/2)(J - 1/J) I, plane-stress mu = E/(2(1+nu)),
/// lambda = E nu/(1 - nu^2), B = F F^T, J = det F.
fn neo_hooke(f: [[f64; 2]; 2]) -> [f64; 3] {
    let mu = E / (2.0 * (1.0 + NU));
    let lam = E * NU / (1.0 - NU * NU);
    let j = f[0][0] * f[1][1] - f[0][1] * f[1][0];
    let b11 = f[0][0] * f[0][0] + f[0][1] * f[0][1];
    let b22 = f[1][0] * f[1][0] + f[1][1] * f[1][1];
    let b12 = f[0][0] * f[1][0] + f[0][1] * f[1][1];
    let vol = 0.5 * lam * (j - 1.0 / j);
    [
        mu / j * (b11 - 1.0) + vol,
        mu / j * (b22 - 1.0) + vol,
        mu / j * b12,
    ]
}

/// Plane-stress Hooke: sxx = E/(1-nu^2)(exx + nu eyy), syy likewise, sxy = E/(1+nu) exy,
/// with eps = sym(F) - I.
fn hooke(f: [[f64; 2]; 2]) -> [f64; 3] {
    let (exx, eyy, exy) = (f[0][0] - 1.0, f[1][1] - 1.0, 0.5 * (f[0][1] + f[1][0]));
    let k = E / (1.0 - NU * NU);
    [
        k * (exx + NU * eyy),
        k * (eyy + NU * exx),
        E / (1.0 + NU) * exy,
    ]
}

fn set_deformation(s: &mut Solver, f: [[f64; 2]; 2]) {
    let x0 = s.model().x0.clone();
    let st = s.state_mut();
    for (x, p) in st.x.iter_mut().zip(&x0) {
        *x = [
            f[0][0] * p[0] + f[0][1] * p[1],
            f[1][0] * p[0] + f[1][1] * p[1],
        ];
    }
    for v in st.v.iter_mut() {
        *v = [0.0; 2];
    }
}

fn max_rel_err(got: &[[f64; 3]], want: [f64; 3]) -> f64 {
    let scale = want.iter().fold(0.0f64, |m, w| m.max(w.abs()));
    got.iter()
        .flat_map(|g| (0..3).map(move |k| (g[k] - want[k]).abs()))
        .fold(0.0f64, f64::max)
        / scale
}

#[test]
fn patch_test_uniform_deformation() {
    let el = 2e-3;
    // the triangles' own law at the material's E and nu (no joint compliance compensation)
    let case = case_with(0.02, 0.01, el, |c| {
        c.solver.compensate_joint_compliance = false
    });
    let meshes = [
        (
            "unstructured",
            fdem::setup::mesh::mesh_geometry(&case.geometry, el).unwrap(),
        ),
        (
            "perturbed",
            structured_rectangle(-0.01, -0.005, 0.02, 0.01, 10, 5, 0.3).unwrap(),
        ),
    ];
    for (name, mesh) in meshes {
        let mut s = Solver::from_mesh(&case, mesh).unwrap();
        s.state_mut().platens_enabled = false;
        // small mixed strain (with a small rotation) and a finite deformation
        let small = [[1.0 + 1e-4, 0.6e-4], [-0.2e-4, 1.0 - 0.7e-4]];
        let finite = [[1.12, 0.07], [-0.05, 0.91]];
        for (label, f) in [("small", small), ("finite", finite)] {
            set_deformation(&mut s, f);
            let sig = s.triangle_stresses();
            let err = max_rel_err(&sig, neo_hooke(f));
            eprintln!("patch {name} {label}: max rel err vs neo-Hooke law {err:.2e}");
            assert!(err < 1e-10, "{name} {label}: {err:e}");
        }
        set_deformation(&mut s, small);
        let err_h = max_rel_err(&s.triangle_stresses(), hooke(small));
        eprintln!("patch {name}: small strain vs plane-stress Hooke {err_h:.2e}");
        assert!(err_h < 1e-3, "{name}: Hooke {err_h:e}");

        // 90-degree rigid rotation: zero stress, zero joint forces
        let rot = [[0.0, -1.0], [1.0, 0.0]];
        set_deformation(&mut s, rot);
        let smax = s
            .triangle_stresses()
            .iter()
            .flat_map(|g| g.iter().map(|x| x.abs()))
            .fold(0.0f64, f64::max);
        eprintln!("patch {name}: rotation max |sigma| = {smax:.2e} Pa");
        assert!(smax < 1e-6 * E, "rotation stress {smax:e}");
        let m = s.model();
        let mut jmax = 0.0f64;
        for (j, jt) in m.joints.iter().enumerate() {
            let x = jt.nodes.map(|n| s.state().x[n as usize]);
            let r = joint_forces(&m.joint_law, &m.ranges[j], &x, &[[0.0; 2]; 4], [0.0; 3]);
            for f in r.forces {
                jmax = jmax.max(f[0].abs()).max(f[1].abs());
            }
        }
        assert!(jmax < 1e-6 * E * el, "joint force under rotation {jmax:e}");
        // one tiny step: every nodal force (triangles + joints) vanishes
        s.advance_to(1e-15).unwrap();
        let fmax = (0..s.n_nodes())
            .map(|n| {
                let f = s.node_force(n);
                f[0].abs().max(f[1].abs())
            })
            .fold(0.0f64, f64::max);
        eprintln!("patch {name}: rotation max joint force {jmax:.2e}, node force {fmax:.2e} N/m");
        assert!(fmax < 1e-6 * E * el, "node force under rotation {fmax:e}");
    }
}

// ---------------------------------------------------------------- 2. bar in tension

/// Quasi-static plane-stress bar 40 x 10 mm, h = 2 mm, pulled at the right end to strain
/// 5e-5 and held until at rest, with or without the joint compliance compensation.
/// Returns (E_app, nu_app, the mesh's joint compliance c).
fn bar_tension(p_over_e: f64, compensate: bool) -> (f64, f64, f64) {
    bar_tension_on(p_over_e, compensate, false)
}

/// [`bar_tension`] on the structured mesh or (`unstructured`) the mesher's own.
fn bar_tension_on(p_over_e: f64, compensate: bool, unstructured: bool) -> (f64, f64, f64) {
    let (l, w, el) = (0.04, 0.01, 2e-3);
    // mass damping alpha ~ omega_1 = pi c / (2 L) (fixed-free bar) damps the low modes,
    // the element viscosity the high ones; both vanish at rest, where we measure.
    let case = case_with(l, w, el, |c| {
        c.material.joint_penalty = p_over_e * E;
        c.material.damping_ratio = 0.3;
        c.material.mass_damping = std::f64::consts::PI * (E / RHO).sqrt() / (2.0 * l);
        c.solver.compensate_joint_compliance = compensate;
    });
    let mesh = if unstructured {
        let mut g = case.geometry.clone();
        g.width = Some(l);
        g.height = Some(w);
        let mut m = fdem::setup::mesh::mesh_geometry(&g, el).unwrap();
        // the mesher centres the rectangle; shift it to [0, l] x [0, w]
        for v in m.vertices.iter_mut() {
            v[0] += 0.5 * l;
            v[1] += 0.5 * w;
        }
        m
    } else {
        structured_rectangle(0.0, 0.0, l, w, 20, 5, 0.0).unwrap()
    };
    let mut s = Solver::from_mesh(&case, mesh).unwrap();
    s.state_mut().platens_enabled = false;
    let tol = 1e-9;
    let left = nodes_where(&s, |p| p[0].abs() < tol);
    let right = nodes_where(&s, |p| (p[0] - l).abs() < tol);
    let corner = nodes_where(&s, |p| p[0].abs() < tol && p[1].abs() < tol);
    let top = nodes_where(&s, |p| (p[1] - w).abs() < tol);
    let bottom = nodes_where(&s, |p| p[1].abs() < tol);
    constrain(&mut s, &left, Some(0.0), None);
    constrain(&mut s, &corner, Some(0.0), Some(0.0));
    let strain = 5e-5;
    let t_ramp = 5e-5;
    let v = strain * l / t_ramp;
    constrain(&mut s, &right, Some(v), None);
    s.advance_to(t_ramp).unwrap();
    constrain(&mut s, &right, Some(0.0), None);
    s.advance_to(t_ramp + 2.5e-4).unwrap();
    let x = &s.state().x;
    let x0 = &s.model().x0;
    let u = mean(right.iter().map(|&n| x[n][0] - x0[n][0]));
    let force = -sum_force(&s, &right)[0];
    let dw = mean(top.iter().map(|&n| x[n][1] - x0[n][1]))
        - mean(bottom.iter().map(|&n| x[n][1] - x0[n][1]));
    let kinetic = s.energies().kinetic;
    // E_app = (F / W) / (u / L), nu_app = -(dW / W) / (u / L)
    let e_app = force / w / (u / l);
    let nu_app = -(dw / w) / (u / l);
    eprintln!(
        "bar p = {p_over_e}E, compensated {compensate}: E_app = {:.4} GPa, compliance E/E_app - 1 = {:.4}, nu_app = {:.4}, \
         strain {:.2e}, KE {kinetic:.1e}",
        e_app / 1e9,
        E / e_app - 1.0,
        nu_app,
        u / l
    );
    (e_app, nu_app, s.model().joint_compliance)
}

/// Least-squares line y = a + b x: returns (a, b).
fn fit_line(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let b = sxy / sxx;
    (my - b * mx, b)
}

#[test]
fn bar_tension_apparent_modulus_and_poisson() {
    // uncompensated: the joints' compliance is in series, 1/E_app = 1/E + C/p
    let ps = [10.0, 50.0, 100.0];
    let res: Vec<(f64, f64, f64)> = ps.iter().map(|&p| bar_tension(p, false)).collect();
    // fit against 1/p
    let inv_p: Vec<f64> = ps.iter().map(|p| 1.0 / (p * E)).collect();
    let inv_e: Vec<f64> = res.iter().map(|r| 1.0 / r.0).collect();
    let (a, c) = fit_line(&inv_p, &inv_e);
    let e_fit = 1.0 / a;
    let nus: Vec<f64> = res.iter().map(|r| r.1).collect();
    let (nu0, _) = fit_line(&inv_p, &nus);
    // hand count of c = sum l^2 / (2 A) on the 20 x 5 cells of 2 mm: interior edges
    // 80 horizontal and 95 vertical of 4 mm^2, 100 diagonals of 8 mm^2, over 2 x 400 mm^2
    let c_mesh = res[0].2;
    assert!((c_mesh - 1500.0 / 800.0).abs() < 1e-9, "c = {c_mesh}");
    eprintln!(
        "bar fit: E = {:.4} GPa (err {:.2e}), C = {c:.3} (mesh c = {c_mesh:.3}), \
         nu extrapolated = {nu0:.4} (err {:.2e}), nu at 100E = {:.4}",
        e_fit / 1e9,
        e_fit / E - 1.0,
        nu0 / NU - 1.0,
        nus[2]
    );
    assert!((e_fit / E - 1.0).abs() < 0.02, "E from the fit {e_fit:e}");
    // the fitted compliance is the mesh's c within 10 % (c assumes a uniform stress and
    // joints of every orientation; this mesh's x-direction count is 780 / 400 = 1.95)
    assert!(
        (c / c_mesh - 1.0).abs() < 0.1,
        "C = {c} against c = {c_mesh}"
    );
    // nu is checked extrapolated to 1/p = 0 (at 100E the joints still lower it by ~2 %)
    assert!((nu0 / NU - 1.0).abs() < 0.02, "nu extrapolated {nu0}");
    assert!((nus[2] / NU - 1.0).abs() < 0.05, "nu at 100E {}", nus[2]);
    // the compliance falls with p
    assert!(res[0].0 < res[1].0 && res[1].0 < res[2].0);
}

#[test]
fn bar_tension_compensated_has_the_material_modulus() {
    // the shipped default: triangles stiffened by 1 / (1 - c E / p), so that the bar's
    // apparent E and nu are the material's at the shipped penalty p = 10 E, on the
    // structured mesh and on the mesher's own (where c = 1.73). What remains (-1.5 % and
    // -1.7 % measured) is the joints' pre-peak curvature: at 2.75 MPa, 0.3 f_t, the
    // tension branch's secant is 8 % below its initial slope p / l.
    for unstructured in [false, true] {
        let (e_app, nu_app, c) = bar_tension_on(10.0, true, unstructured);
        let label = if unstructured {
            "unstructured"
        } else {
            "structured"
        };
        assert!(
            (e_app / E - 1.0).abs() < 0.02,
            "{label} (c = {c}): E_app {e_app:e}"
        );
        assert!((nu_app / NU - 1.0).abs() < 0.05, "{label}: nu_app {nu_app}");
    }
    // and without it the unstructured bar is the 2 E / p softer one
    let (e_raw, _, _) = bar_tension_on(10.0, false, true);
    assert!(e_raw < 0.87 * E, "uncompensated E_app {e_raw:e}");
}

// ---------------------------------------------------------------- 3. P wave

#[test]
fn p_wave_arrival_speed() {
    let (l, w, el) = (0.2, 0.004, 1e-3);
    let case = case_with(l, w, el, |c| c.material.joint_penalty = 100.0 * E);
    let mesh = structured_rectangle(0.0, 0.0, l, w, 200, 4, 0.0).unwrap();
    let mut s = Solver::from_mesh(&case, mesh).unwrap();
    s.state_mut().platens_enabled = false;
    let tol = 1e-9;
    let v0 = 0.01;
    let left = nodes_where(&s, |p| p[0].abs() < tol);
    constrain(&mut s, &left, Some(v0), None);
    let xs = [0.08, 0.16];
    let stations: Vec<Vec<usize>> = xs
        .iter()
        .map(|&xs| nodes_where(&s, |p| (p[0] - xs).abs() < tol))
        .collect();
    let c0 = (E / RHO).sqrt();
    let t_end = 0.18 / c0;
    let mut arrival = [f64::NAN; 2];
    let mut prev = [0.0; 2];
    let mut t_prev = 0.0;
    while s.time() < t_end {
        s.step().unwrap();
        let t = s.time();
        for k in 0..2 {
            let vm = mean(stations[k].iter().map(|&n| s.state().v[n][0]));
            // first crossing of half the particle velocity v0/2, interpolated in time
            if arrival[k].is_nan() && vm >= 0.5 * v0 {
                arrival[k] = t_prev + (0.5 * v0 - prev[k]) / (vm - prev[k]) * (t - t_prev);
            }
            prev[k] = vm;
        }
        t_prev = t;
    }
    // c = (x2 - x1) / (t2 - t1) removes the rise-time offset; plane-stress bar speed sqrt(E/rho)
    let c = (xs[1] - xs[0]) / (arrival[1] - arrival[0]);
    let err = c / c0 - 1.0;
    eprintln!(
        "p-wave: arrivals {:.3e} {:.3e} s, c = {c:.1} m/s, sqrt(E/rho) = {c0:.1}, error {err:.2e}",
        arrival[0], arrival[1]
    );
    assert!(err.abs() < 0.03, "wave speed error {err}");
}

// ---------------------------------------------------------------- 4. one joint

/// Two triangles sharing the vertical edge (0,0)-(0,l): A on the left, B on the right.
/// The joint normal is +x (from A into B), the tangent +y.
fn one_joint(l: f64) -> (Solver, Vec<usize>, Vec<usize>) {
    let a = 0.8 * l;
    let v = vec![[0.0, 0.0], [0.0, l], [-a, 0.5 * l], [a, 0.5 * l]];
    let t = vec![[2, 0, 1], [0, 3, 1]];
    let mesh = mesh_from_triangles(v, t, &[]).unwrap();
    let case = granite_case(2.0 * a, l, l);
    let mut s = Solver::from_mesh(&case, mesh).unwrap();
    s.state_mut().platens_enabled = false;
    assert_eq!(s.n_joints(), 1);
    let jt = s.model().joints[0];
    assert_eq!(jt.tris, [0, 1]);
    (s, vec![0, 1, 2], vec![3, 4, 5])
}

/// Normal and shear traction on the joint read from B's nodal forces: F_B = -l tr.
fn tractions(s: &Solver, b: &[usize]) -> (f64, f64) {
    let l = s.model().ranges[0].length;
    let f = sum_force(s, b);
    (-f[0] / l, -f[1] / l)
}

/// Drive B rigidly at (vx, vy) with A fixed until the joint breaks; returns work / l and
/// the break event's energy / l, after checking that the energy account's `fracture`
/// (released by damage) is the work and is zero until the joint softens.
fn break_joint(vx: f64, vy: f64, n_steps_hint: usize) -> (f64, f64) {
    let (mut s, a, b) = one_joint(1e-3);
    constrain(&mut s, &a, Some(0.0), Some(0.0));
    let r = s.model().ranges[0];
    let travel = if vx != 0.0 {
        r.op + r.ot
    } else {
        2.0 * r.length * COH / s.model().joint_law.penalty + r.st
    };
    let speed = travel / (n_steps_hint as f64 * s.dt());
    constrain(&mut s, &b, Some(vx * speed), Some(vy * speed));
    let mut steps = 0;
    let mut last_fracture = 0.0;
    while s.state().joint_status[0] != BROKEN {
        s.step().unwrap();
        steps += 1;
        assert!(steps < 3 * n_steps_hint, "joint did not break");
        let fracture = s.energies().fracture;
        let softening = s.state().joint_damage[0].iter().any(|&d| d > 0.0);
        assert!(
            softening || fracture == 0.0,
            "fracture energy {fracture:e} before any damage"
        );
        assert!(fracture >= last_fracture, "fracture energy fell");
        last_fracture = fracture;
    }
    let ev = s.break_events()[0];
    // single-mode paths on a potential law: all the work is released by damage
    let en = s.energies();
    let work = s.state().joint_work[0];
    assert!(
        (en.fracture / work - 1.0).abs() < 1e-3,
        "fracture {:e} against the joint's work {work:e}",
        en.fracture
    );
    // (the coupling term is not checked here: it comes from the total joint power of the
    // integration stage, which sees the velocities before the constraints that drive
    // every node of this test)
    eprintln!(
        "joint broke after {steps} steps, type {:.3}, work {:.4e} J/m, event energy {:.4e}",
        ev.damage_type,
        s.state().joint_work[0],
        ev.energy
    );
    (s.state().joint_work[0] / r.length, ev.energy / r.length)
}

#[test]
fn joint_mode_i_fracture_energy() {
    // G_I = (2/3) f_t o_p + I_z f_t o_t (design section 3)
    let (g, g_ev) = break_joint(1.0, 0.0, 5000);
    let err = g / GI - 1.0;
    eprintln!("mode I: work/l = {g:.4} J/m2 (G_I = {GI}), error {err:.2e}");
    assert!(err.abs() < 0.01, "G_I error {err}");
    assert!((g_ev / GI - 1.0).abs() < 0.01);
}

#[test]
fn joint_mode_ii_fracture_energy() {
    // G_II = (2/3) c s_p + I_z c s_t, no normal stress
    let (g, g_ev) = break_joint(0.0, 1.0, 5000);
    let err = g / GII - 1.0;
    eprintln!("mode II: work/l = {g:.4} J/m2 (G_II = {GII}), error {err:.2e}");
    assert!(err.abs() < 0.01, "G_II error {err}");
    assert!((g_ev / GII - 1.0).abs() < 0.01);
}

#[test]
fn joint_mohr_coulomb_peak_under_compression() {
    let (mut s, a, b) = one_joint(1e-3);
    let r = s.model().ranges[0];
    let p = s.model().joint_law.penalty;
    let sigma_n = -20e6;
    // close to sigma_n: opening o = sigma_n l / p (normal stiffness p / l)
    let o = sigma_n * r.length / p;
    for &n in &b {
        s.state_mut().x[n][0] += o;
    }
    constrain(&mut s, &a, Some(0.0), Some(0.0));
    // peak shear f_s = c - sigma_n tan(phi), reached at s_p = 2 l f_s / p
    let fs = COH - sigma_n * PHI_DEG.to_radians().tan();
    let sp = 2.0 * r.length * fs / p;
    let speed = sp / (200.0 * s.dt());
    constrain(&mut s, &b, Some(0.0), Some(speed));
    let mut peak = 0.0f64;
    let mut sig_seen = (f64::INFINITY, f64::NEG_INFINITY);
    for _ in 0..600 {
        s.step().unwrap();
        let (sig, tau) = tractions(&s, &b);
        peak = peak.max(tau);
        sig_seen = (sig_seen.0.min(sig), sig_seen.1.max(sig));
    }
    let err = peak / fs - 1.0;
    eprintln!(
        "MC: sigma_n in [{:.4e}, {:.4e}] Pa, peak tau = {peak:.5e} Pa, c - sigma_n tan(phi) = {fs:.5e}, \
         error {err:.2e}",
        sig_seen.0, sig_seen.1
    );
    assert!(close(sig_seen.0, sigma_n, 1e-6 * sigma_n.abs()));
    assert!(close(sig_seen.1, sigma_n, 1e-6 * sigma_n.abs()));
    assert!(err.abs() < 0.01, "MC peak error {err}");
}

#[test]
fn joint_damage_is_irreversible() {
    let (mut s, a, b) = one_joint(1e-3);
    let r = s.model().ranges[0];
    constrain(&mut s, &a, Some(0.0), Some(0.0));
    let n_open = 2000usize;
    // open to o_p + 0.5 o_t: D = 0.5 at all three points
    let speed = (r.op + 0.5 * r.ot) / (n_open as f64 * s.dt());
    let mut last = [0.0f64; 3];
    let mut check_monotone = |s: &Solver| {
        let d = s.state().joint_damage[0];
        for k in 0..3 {
            assert!(
                d[k] >= last[k],
                "damage decreased at point {k}: {} -> {}",
                last[k],
                d[k]
            );
        }
        last = d;
    };
    constrain(&mut s, &b, Some(speed), Some(0.0));
    for _ in 0..n_open {
        s.step().unwrap();
        check_monotone(&s);
    }
    // close back to zero opening (the force evaluation lags the positions by one step, so
    // D_max is read after the first closing step)
    constrain(&mut s, &b, Some(-speed), Some(0.0));
    for _ in 0..n_open {
        s.step().unwrap();
        check_monotone(&s);
    }
    let dmax = s.state().joint_damage[0][1];
    eprintln!(
        "irreversibility: D_max = {dmax:.4}, z(D_max) = {:.4}",
        softening(dmax)
    );
    assert!((dmax - 0.5).abs() < 0.01);
    assert!(
        s.state().joint_damage[0].iter().all(|&x| x == dmax),
        "healed on closing"
    );
    let o_now = s.state().x[b[0]][0] - s.state().x[a[1]][0];
    assert!(o_now.abs() < 1e-6 * r.op, "opening after closing {o_now:e}");
    // reopen to 0.9 of the earlier opening: the traction stays below z(D_max) f_t
    let cap = softening(dmax) * FT;
    constrain(&mut s, &b, Some(speed), Some(0.0));
    let mut smax = 0.0f64;
    for _ in 0..(0.9 * n_open as f64) as usize {
        s.step().unwrap();
        check_monotone(&s);
        let (sig, _) = tractions(&s, &b);
        smax = smax.max(sig);
        assert!(
            sig <= cap * (1.0 + 1e-9),
            "reload traction {sig:e} > z(D_max) f_t {cap:e}"
        );
    }
    let d = s.state().joint_damage[0];
    eprintln!("irreversibility: reload max traction {smax:.4e} Pa <= z(D_max) f_t = {cap:.4e}, damage {d:?}");
    assert!(d.iter().all(|&x| x == dmax));
    assert_eq!(s.state().joint_status[0], 0);
    // the reload reached the (reduced) strength plateau
    assert!(smax > 0.999 * cap);
}

// ---------------------------------------------------------------- 5. friction

#[test]
fn block_on_block_friction() {
    let el = 2.5e-3;
    let lower = structured_rectangle(0.0, 0.0, 0.03, 0.01, 12, 4, 0.0).unwrap();
    let upper = structured_rectangle(0.01, 0.01, 0.01, 0.005, 4, 2, 0.0).unwrap();
    let n_lower_tris = lower.triangles.len();
    let mesh = merge_meshes(&[lower, upper]);
    let case = case_with(0.03, 0.015, el, |c| c.material.damping_ratio = 0.3);
    let mut s = Solver::from_mesh(&case, mesh).unwrap();
    s.state_mut().platens_enabled = false;
    let tol = 1e-9;
    let n_split = 3 * n_lower_tris;
    let bottom: Vec<usize> = nodes_where(&s, |p| p[1].abs() < tol);
    let top: Vec<usize> = nodes_where(&s, |p| (p[1] - 0.015).abs() < tol);
    assert!(top.iter().all(|&n| n >= n_split) && bottom.iter().all(|&n| n < n_split));
    constrain(&mut s, &bottom, Some(0.0), Some(0.0));
    // press down by 2e-7 m, hold, then slide at v_t
    let vn = 0.01;
    let t1 = 2e-7 / vn;
    constrain(&mut s, &top, Some(0.0), Some(-vn));
    s.advance_to(t1).unwrap();
    constrain(&mut s, &top, Some(0.0), Some(0.0));
    s.advance_to(2.0 * t1).unwrap();
    let f = sum_force(&s, &top);
    eprintln!("friction: normal load after pressing {:.4e} N/m", f[1]);
    assert!(f[1] > 1e3);
    let vt = 0.01;
    constrain(&mut s, &top, Some(vt), Some(0.0));
    let t_slide = 3e-6 / vt;
    let t0 = s.time();
    let mut ratios = Vec::new();
    let mut k = 0u64;
    while s.time() < t0 + t_slide {
        s.step().unwrap();
        k += 1;
        // sample over the second half of the slide (well past the elastic stick phase)
        if s.time() > t0 + 0.5 * t_slide && k % 50 == 0 {
            let f = sum_force(&s, &top);
            // Coulomb: |H| / V = mu once sliding
            ratios.push(-f[0] / f[1]);
        }
    }
    let m = mean(ratios.iter().copied());
    let dev = ratios
        .iter()
        .map(|r| (r / MU_ROCK - 1.0).abs())
        .fold(0.0f64, f64::max);
    let f = sum_force(&s, &top);
    eprintln!(
        "friction: H/V mean {m:.5} (mu = {MU_ROCK}), error {:.2e}, max sample deviation {dev:.2e}, \
         final V {:.4e} N/m",
        m / MU_ROCK - 1.0,
        f[1]
    );
    assert!((m / MU_ROCK - 1.0).abs() < 0.02, "friction ratio {m}");
    assert!(dev < 0.02, "friction ratio sample deviation {dev}");
}

// ---------------------------------------------------------------- 6. collision

#[test]
fn collision_momentum_and_penetration() {
    let (bw, el, gap) = (0.01, 2e-3, 1e-5);
    let a = structured_rectangle(-bw - 0.5 * gap, 0.0, bw, bw, 5, 5, 0.0).unwrap();
    let b = structured_rectangle(0.5 * gap, 0.0, bw, bw, 5, 5, 0.0).unwrap();
    let n_a = 3 * a.triangles.len();
    let mesh = merge_meshes(&[a, b]);
    let case = granite_case(2.0 * bw, bw, el);
    let mut s = Solver::from_mesh(&case, mesh).unwrap();
    s.state_mut().platens_enabled = false;
    let (va, vb) = ([0.6, 0.05], [-0.4, 0.0]);
    for n in 0..s.n_nodes() {
        s.state_mut().v[n] = if n < n_a { va } else { vb };
    }
    let mass = s.model().mass.clone();
    let momentum = |s: &Solver| {
        s.state()
            .v
            .iter()
            .zip(&mass)
            .fold([0.0, 0.0], |p, (v, m)| [p[0] + m * v[0], p[1] + m * v[1]])
    };
    let p0 = momentum(&s);
    let scale: f64 = s
        .state()
        .v
        .iter()
        .zip(&mass)
        .map(|(v, m)| m * v[0].hypot(v[1]))
        .sum();
    // face nodes, by vertex row
    let tol = 1e-9;
    let rows: Vec<(Vec<usize>, Vec<usize>)> = (0..=5)
        .map(|k| {
            let y = k as f64 * el;
            (
                nodes_where(&s, |p| {
                    (p[0] + 0.5 * gap).abs() < tol && (p[1] - y).abs() < tol
                }),
                nodes_where(&s, |p| {
                    (p[0] - 0.5 * gap).abs() < tol && (p[1] - y).abs() < tol
                }),
            )
        })
        .collect();
    let mut dmax = f64::NEG_INFINITY;
    let mut perr = 0.0f64;
    let t_end = 4e-5;
    while s.time() < t_end {
        s.step().unwrap();
        let p = momentum(&s);
        perr = perr.max((p[0] - p0[0]).abs().max((p[1] - p0[1]).abs()) / scale);
        let x = &s.state().x;
        for (ra, rb) in &rows {
            let xa = ra
                .iter()
                .map(|&n| x[n][0])
                .fold(f64::NEG_INFINITY, f64::max);
            let xb = rb.iter().map(|&n| x[n][0]).fold(f64::INFINITY, f64::min);
            dmax = dmax.max(xa - xb);
        }
    }
    // rigid-body bound: relative kinetic energy 1/2 (M/2) dv^2 (M = rho bw^2 per block) all
    // stored in the contact penalty. A flat face of width W penetrated by d, each side's
    // edge lying in the other's boundary triangles (height h_t = el) at phi = 3 d / h_t,
    // both sides acting: q = 6 p_c d / h_t per unit length, U = 3 p_c W d^2 / h_t, so
    // d_rigid = sqrt(KE_rel h_t / (3 p_c W)). Elastic energy only lowers it; factor-2 margin.
    let pc = case.material.contact_penalty;
    let m_block = RHO * bw * bw;
    let dv = va[0] - vb[0];
    let ke_rel = 0.5 * (0.5 * m_block) * dv * dv;
    let d_bound = (ke_rel * el / (3.0 * pc * bw)).sqrt();
    // impedance estimate: sigma = rho c dv / 2, d = sigma h_t / (6 p_c)
    let d_imp = RHO * (E / RHO).sqrt() * 0.5 * dv * el / (6.0 * pc);
    let v_after = momentum(&s);
    eprintln!(
        "collision: momentum error {perr:.2e} (rel. to sum m|v|), p0 {p0:?} p_end {v_after:?}, \
         max penetration {dmax:.3e} m, rigid bound {d_bound:.3e} m (x2 margin), impedance \
         estimate {d_imp:.3e} m, element {el:e} m, broken joints {}",
        s.joint_counts().1
    );
    assert!(perr < 1e-9, "momentum error {perr:e}");
    assert!(dmax > 0.0, "the blocks never touched");
    assert!(
        dmax < 2.0 * d_bound,
        "penetration {dmax:e} above bound {d_bound:e}"
    );
    assert!(dmax < 1e-3 * el);
    // they bounced: A now moves left relative to B
    let vxa = mean((0..n_a).map(|n| s.state().v[n][0]));
    let vxb = mean((n_a..s.n_nodes()).map(|n| s.state().v[n][0]));
    assert!(vxa < vxb, "no rebound: {vxa} {vxb}");
}

// ---------------------------------------------------------------- 7. energy

#[test]
fn undamped_energy_conservation() {
    let (l, w, el) = (0.1, 0.01, 2e-3);
    let case = granite_case(l, w, el);
    let mesh = structured_rectangle(0.0, 0.0, l, w, 50, 5, 0.0).unwrap();
    let mut s = Solver::from_mesh(&case, mesh).unwrap();
    s.state_mut().platens_enabled = false;
    // first free-free mode: v = v0 cos(pi X / L); strain amplitude v0 / c ~ 2e-6
    let v0 = 0.01;
    let x0 = s.model().x0.clone();
    for (v, p) in s.state_mut().v.iter_mut().zip(&x0) {
        *v = [v0 * (std::f64::consts::PI * p[0] / l).cos(), 0.0];
    }
    let total = |s: &Solver| {
        let e = s.energies();
        e.kinetic + e.elastic_triangles + e.elastic_joints
    };
    let e0 = total(&s);
    let mut dev = 0.0f64;
    for i in 1..=10_000 {
        s.step().unwrap();
        if i % 100 == 0 {
            dev = dev.max((total(&s) - e0).abs() / e0);
        }
    }
    let omega_dt = std::f64::consts::PI * (E / RHO).sqrt() / l * s.dt();
    eprintln!(
        "energy: max |E - E0| / E0 = {dev:.3e} over 10000 steps at dt = {:.3e} s (omega_1 dt = \
         {omega_dt:.3e}), final {:.4e} J/m vs {e0:.4e}, broken {}",
        s.dt(),
        total(&s),
        s.joint_counts().1
    );
    let e = s.energies();
    eprintln!(
        "energy: reported fracture {:.3e} J/m ({:.2e} of E0), damping {:.1e}, joint work sum {:.3e}",
        e.fracture,
        e.fracture / e0,
        e.damping,
        s.state().joint_work.iter().sum::<f64>()
    );
    assert!(dev < 5e-3, "energy drift {dev:e}");
    assert_eq!(s.joint_counts().1, 0);
}

// ---------------------------------------------------------------- 8. determinism

fn compression_solver() -> Solver {
    let case = granite_case(0.02, 0.04, 1e-3);
    let mesh = fdem::setup::mesh::mesh_geometry(&case.geometry, 1e-3).unwrap();
    let mut s = Solver::from_mesh(&case, mesh).unwrap();
    s.set_inputs(2.0, 0.5).unwrap();
    s
}

#[test]
fn determinism_across_thread_counts() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut s = compression_solver();
            assert!(s.n_triangles() > 4 * fdem::solver::step::CHUNK);
            for _ in 0..300 {
                s.step().unwrap();
            }
            s.state().clone()
        })
    };
    let one = run(1);
    let two = run(2);
    eprintln!(
        "determinism: top force {:.4e} N/m, contact pairs {}",
        one.top_force,
        one.contact_pairs.len()
    );
    assert!(one.top_force > 0.0);
    assert!(one.x == two.x, "positions differ between 1 and 2 threads");
    assert!(one == two, "states differ between 1 and 2 threads");
}

// ---------------------------------------------------------------- 9. state round trip

#[test]
fn state_round_trip_and_clone() {
    let mut s = compression_solver();
    for _ in 0..200 {
        s.step().unwrap();
    }
    let saved = s.save_state().unwrap();
    let mut c = s.clone();
    for _ in 0..300 {
        s.step().unwrap();
    }
    let reference = s.state().clone();
    s.load_state(&saved).unwrap();
    assert_eq!(s.state().steps, 200);
    for _ in 0..300 {
        s.step().unwrap();
    }
    assert!(s.state().x == reference.x && s.state().v == reference.v);
    assert!(*s.state() == reference, "state after load_state differs");
    for _ in 0..300 {
        c.step().unwrap();
    }
    assert!(*c.state() == reference, "state of the clone differs");
}

// ---------------------------------------------------------------- energy bookkeeping bugs

/// After two elastic blocks have collided and separated, nothing is stored in the contact
/// penalty any more, so `energies().contact` (the potential of the overlapping pairs) is
/// zero, and KE + elastic + contact + dissipated equals the initial kinetic energy.
#[test]
fn collision_contact_energy_returns_to_zero_after_separation() {
    let (bw, el, gap) = (0.01, 2e-3, 1e-5);
    let a = structured_rectangle(-bw - 0.5 * gap, 0.0, bw, bw, 5, 5, 0.0).unwrap();
    let b = structured_rectangle(0.5 * gap, 0.0, bw, bw, 5, 5, 0.0).unwrap();
    let n_a = 3 * a.triangles.len();
    let mesh = merge_meshes(&[a, b]);
    let case = granite_case(2.0 * bw, bw, el);
    let mut s = Solver::from_mesh(&case, mesh).unwrap();
    s.state_mut().platens_enabled = false;
    for n in 0..s.n_nodes() {
        s.state_mut().v[n] = if n < n_a { [0.6, 0.0] } else { [-0.4, 0.0] };
    }
    let ke0 = s.energies().kinetic;
    s.advance_to(1.6e-5).unwrap();
    // separated: every A node left of every B node
    let x = &s.state().x;
    let xa = (0..n_a).map(|n| x[n][0]).fold(f64::NEG_INFINITY, f64::max);
    let xb = (n_a..s.n_nodes())
        .map(|n| x[n][0])
        .fold(f64::INFINITY, f64::min);
    assert!(xa < xb, "not yet separated");
    let dmax = s
        .state()
        .joint_damage
        .iter()
        .flat_map(|d| d.iter().copied())
        .fold(0.0f64, f64::max);
    eprintln!("collision bookkeeping: max joint damage {dmax:e}");
    let e = s.energies();
    let total = e.kinetic
        + e.elastic_triangles
        + e.elastic_joints
        + e.contact
        + e.friction
        + e.fracture
        + e.damping;
    eprintln!(
        "collision bookkeeping: KE0 {ke0:.4e}, after separation contact {:.4e} ({:.2} of KE0), \
         KE+elastic {:.4e}, fracture {:.4e}, friction {:.4e}, bookkept total {:.4e} ({:+.2} of \
         KE0)",
        e.contact,
        e.contact / ke0,
        e.kinetic + e.elastic_triangles + e.elastic_joints,
        e.fracture,
        e.friction,
        total,
        total / ke0 - 1.0
    );
    // the contact energy is the potential of the overlapping pairs: the blocks no longer
    // overlap; what is left is the triangles that share only a vertex inside a block
    // (their node copies move apart by the joints' openings, about 1e-9 m here; measured
    // 3e-7 of KE0)
    assert!(
        (0.0..1e-5 * ke0).contains(&e.contact),
        "contact energy after separation {:e}",
        e.contact
    );
    assert!((total / ke0 - 1.0).abs() < 0.02);
    // with the contacts' residual work, the balance closes to the integration's accuracy
    let closed = total + e.contact_residual + e.joint_coupling;
    eprintln!(
        "collision bookkeeping: contact residual {:.4e} ({:+.2e} of KE0), closed {:+.2e}",
        e.contact_residual,
        e.contact_residual / ke0,
        closed / ke0 - 1.0
    );
    assert!((closed / ke0 - 1.0).abs() < 1e-3);
}

/// A purely elastic oscillation (no damage anywhere) dissipates nothing in the joints:
/// `energies().fracture` = joint work - joint elastic energy must stay ~0.
#[test]
fn elastic_oscillation_reports_no_fracture_energy() {
    let (l, w, el) = (0.1, 0.01, 2e-3);
    let case = granite_case(l, w, el);
    let mesh = structured_rectangle(0.0, 0.0, l, w, 50, 5, 0.0).unwrap();
    let mut s = Solver::from_mesh(&case, mesh).unwrap();
    s.state_mut().platens_enabled = false;
    let x0 = s.model().x0.clone();
    for (v, p) in s.state_mut().v.iter_mut().zip(&x0) {
        *v = [0.01 * (std::f64::consts::PI * p[0] / l).cos(), 0.0];
    }
    let e0 = s.energies().kinetic;
    for _ in 0..10_000 {
        s.step().unwrap();
    }
    let dmax = s
        .state()
        .joint_damage
        .iter()
        .flat_map(|d| d.iter().copied())
        .fold(0.0f64, f64::max);
    let e = s.energies();
    eprintln!(
        "elastic oscillation: max damage {dmax:e}, reported fracture {:.3e} J/m = {:.2e} of E0",
        e.fracture,
        e.fracture / e0
    );
    assert_eq!(dmax, 0.0);
    assert!(
        e.fracture.abs() < 1e-3 * e0,
        "spurious fracture energy {:e}",
        e.fracture
    );
}
