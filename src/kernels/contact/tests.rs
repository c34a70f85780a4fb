//! Unit tests of the contact kernels: the overlap potential by hand, the force as minus
//! its gradient, an edge through the centroid, and the grid's overlaps.

use super::*;

#[test]
fn overlap_potential_by_hand() {
    let t = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    // a contactor covering the strip y < d of the target: by hand, int phi dA =
    // int_0^d (1.5 y^2 + 3 y (1 - 3 y) + 1.5 y^2) dy = 1.5 d^2 - 2 d^3 (d <= 1/3)
    for d in [0.01, 0.1, 0.3] {
        let c = [[-3.0, d], [-3.0, -10.0], [10.0, d]];
        let e = overlap_potential(&c, &t);
        let hand = 1.5 * d * d - 2.0 * d * d * d;
        assert!((e - hand).abs() < 1e-14, "d {d}: {e} vs {hand}");
        // the orientation of either triangle does not matter
        let cr = [c[0], c[2], c[1]];
        let tr = [t[1], t[0], t[2]];
        assert!((overlap_potential(&cr, &tr) - hand).abs() < 1e-14);
    }
    // a contactor holding the whole target: A / 3 (phi's mean over a triangle is 1/3)
    let big = [[-5.0, -5.0], [10.0, -5.0], [-5.0, 10.0]];
    assert!((overlap_potential(&big, &t) - 0.5 / 3.0).abs() < 1e-15);
    // apart: zero
    let far = [[2.0, 2.0], [3.0, 2.0], [2.0, 3.0]];
    assert_eq!(overlap_potential(&far, &t), 0.0);
}

#[test]
fn contact_force_is_minus_the_gradient_of_the_overlap_potential() {
    // a contactor moved rigidly, in small steps, into a fixed target and sideways:
    // the work of the contact forces on it equals minus the change of
    // p_c (int phi_t + int phi_c) over the overlap (both sides, as the solver's pair)
    let law = ContactLaw {
        penalty: 2.0,
        tangential_stiffness: 0.0,
        friction: 0.0,
    };
    let t = [[0.0, 0.0], [1.0, 0.0], [0.3, 0.9]];
    let c0 = [[0.2, 0.05], [0.8, -0.5], [0.9, 0.3]];
    let path = |s: f64| [0.05 * s, 0.12 * s];
    let energy =
        |c: &[[f64; 2]; 3]| law.penalty * (overlap_potential(c, &t) + overlap_potential(&t, c));
    let at = |s: f64| {
        let d = path(s);
        c0.map(|p| [p[0] + d[0], p[1] + d[1]])
    };
    let zero = [[0.0; 2]; 3];
    let n = 4000;
    let mut work = 0.0;
    for k in 0..n {
        let sm = (k as f64 + 0.5) / n as f64;
        let c = at(sm);
        let bt = Barycentric::new(&t).expect("t");
        let bc = Barycentric::new(&c).expect("c");
        let mut tang = [0.0; 3];
        let a = contact_side(&law, 1e-9, &c, &zero, &zero, &bt, &mut tang);
        let b = contact_side(&law, 1e-9, &t, &zero, &zero, &bc, &mut tang);
        // the force on the contactor: its own nodes in side a, the target's in side b
        let mut f = [0.0; 2];
        for i in 0..3 {
            f[0] += a.forces[i][0] + b.forces[3 + i][0];
            f[1] += a.forces[i][1] + b.forces[3 + i][1];
        }
        let d = [path(1.0)[0] / n as f64, path(1.0)[1] / n as f64];
        work += f[0] * d[0] + f[1] * d[1];
    }
    let (e0, e1) = (energy(&at(0.0)), energy(&at(1.0)));
    assert!(e1 > e0 && e0 > 0.0, "{e0} {e1}");
    assert!(
        (work + (e1 - e0)).abs() < 1e-6 * (e1 - e0),
        "work {work} vs -dE {}",
        -(e1 - e0)
    );
}

#[test]
fn potential_integral_of_edge_through_centroid() {
    // edge crossing the whole triangle through its centroid parallel to edge 1-2:
    // lambda0 = 1/3 constant, lambda1 from 2/3 to -? use a clipped straight line
    let tri = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    let b = Barycentric::new(&tri).expect("valid");
    let (i0, _) = edge_potential_integral(b.at([-1.0, 1.0 / 3.0]), b.at([2.0, 1.0 / 3.0]));
    // along y = 1/3 inside x in [0, 2/3]: phi = 3 min(2/3 - x, x, 1/3); s = (x + 1)/3
    // int phi dx = 3 * [area of min(...)], computed by hand: 3 * (1/18 + 1/27 ...)
    // numerically integrate as the check
    let n = 200_000;
    let mut num = 0.0;
    for i in 0..n {
        let x = (i as f64 + 0.5) / n as f64 * (2.0 / 3.0);
        let l0 = 1.0 - x - 1.0 / 3.0;
        num += 3.0 * l0.min(x).min(1.0 / 3.0) * (2.0 / 3.0) / n as f64;
    }
    assert!((i0 * 3.0 - num).abs() < 1e-9, "{i0} vs {num}");
}

#[test]
fn grid_finds_all_overlaps() {
    let mut boxes = Vec::new();
    let mut ids = Vec::new();
    let mut seed = 7u64;
    for k in 0..300u32 {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let x = (seed >> 11) as f64 / (1u64 << 53) as f64 * 10.0;
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let y = (seed >> 11) as f64 / (1u64 << 53) as f64 * 10.0;
        boxes.push([x, y, x + 0.5, y + 0.4]);
        ids.push(k);
    }
    let mut g = Grid::new();
    let mut out = Vec::new();
    g.pairs(&boxes, &ids, 0.6, |_, _| true, &mut out);
    let mut brute = Vec::new();
    for i in 0..boxes.len() {
        for j in i + 1..boxes.len() {
            let (a, b) = (&boxes[i], &boxes[j]);
            if a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3] {
                brute.push([i as u32, j as u32]);
            }
        }
    }
    assert_eq!(out, brute);
    // the pairs of some boxes only: those of the brute-force list that name one of
    // them, with a filter applied
    let queries = [0usize, 17, 18, 150, 299];
    let accept = |i: u32, j: u32| (i + j) % 5 != 0;
    g.pairs_of(&boxes, &ids, 0.6, &queries, accept, &mut out);
    let want: Vec<[u32; 2]> = brute
        .iter()
        .copied()
        .filter(|p| queries.iter().any(|&q| p.contains(&(q as u32))) && accept(p[0], p[1]))
        .collect();
    assert!(!want.is_empty());
    assert_eq!(out, want);
}
