//! Unit tests of the mesher: rectangles, discs and flattened discs, closed flaws and
//! slots, determinism and realisations, refused inputs, and the quality figures.

use super::*;
use crate::setup::case::{Flaw, Shape};

fn rect(w: f64, hgt: f64, flaws: Vec<Flaw>) -> Geometry {
    Geometry {
        shape: Shape::Rectangle,
        width: Some(w),
        height: Some(hgt),
        radius: None,
        flat_angle_deg: None,
        outline_vertices: None,
        holes: Vec::new(),
        regions: Vec::new(),
        flaws,
        plane: Default::default(),
    }
}

fn disc(r: f64, flaws: Vec<Flaw>) -> Geometry {
    Geometry {
        shape: Shape::Disc,
        width: None,
        height: None,
        radius: Some(r),
        flat_angle_deg: None,
        outline_vertices: None,
        holes: Vec::new(),
        regions: Vec::new(),
        flaws,
        plane: Default::default(),
    }
}

fn flaw(centre: [f64; 2], length: f64, angle_deg: f64, aperture: f64) -> Flaw {
    Flaw::straight(centre, length, angle_deg, aperture)
}

fn tri_area(m: &Mesh, t: usize) -> f64 {
    let p = m.triangles[t].map(|v| m.vertices[v as usize]);
    0.5 * cross(sub(p[1], p[0]), sub(p[2], p[0]))
}

fn edge_len(m: &Mesh, t: usize, k: usize) -> f64 {
    let tr = m.triangles[t];
    norm(sub(
        m.vertices[tr[(k + 1) % 3] as usize],
        m.vertices[tr[k] as usize],
    ))
}

/// Topology, orientation and quality checks; returns the total area.
fn check(m: &Mesh, h: f64) -> f64 {
    let area = check_topology(m);
    let s = &m.stats;
    assert!(
        s.min_angle_deg >= 20.0,
        "min angle {} < 20 deg",
        s.min_angle_deg
    );
    assert!(
        s.mean_edge > 0.8 * h && s.mean_edge < 1.2 * h,
        "mean edge {} not within 0.8..1.2 h = {h}",
        s.mean_edge
    );
    assert!(s.max_edge <= 2.0 * h, "max edge {}", s.max_edge);
    area
}

/// Checks valid for every mesh; returns the total area.
fn check_topology(m: &Mesh) -> f64 {
    let s = &m.stats;
    assert_eq!(s.triangles, m.triangles.len());
    assert_eq!(s.vertices, m.vertices.len());
    assert_eq!(m.edges.len(), m.triangles.len());
    let mut area = 0.0;
    let mut used = vec![false; m.vertices.len()];
    let (mut ni, mut nf, mut nb) = (0, 0, 0);
    for t in 0..m.triangles.len() {
        let a = tri_area(m, t);
        assert!(a > 0.0, "triangle {t} not counter-clockwise");
        area += a;
        for k in 0..3 {
            used[m.triangles[t][k] as usize] = true;
            let tr = m.triangles[t];
            let (va, vb) = (tr[k], tr[(k + 1) % 3]);
            match m.edges[t][k] {
                EdgeKind::Boundary => nb += 1,
                EdgeKind::Interior {
                    neighbour,
                    neighbour_edge,
                }
                | EdgeKind::Flaw {
                    neighbour,
                    neighbour_edge,
                    ..
                } => {
                    let (n, e) = (neighbour as usize, neighbour_edge as usize);
                    assert_ne!(n, t);
                    let back = m.edges[n][e];
                    let nt = m.triangles[n];
                    // the neighbour traverses the edge the other way
                    assert_eq!((nt[e], nt[(e + 1) % 3]), (vb, va));
                    match (m.edges[t][k], back) {
                        (
                            EdgeKind::Interior { .. },
                            EdgeKind::Interior {
                                neighbour: bn,
                                neighbour_edge: be,
                            },
                        ) => {
                            assert_eq!((bn as usize, be as usize), (t, k));
                            ni += 1;
                        }
                        (
                            EdgeKind::Flaw { flaw: f, .. },
                            EdgeKind::Flaw {
                                flaw: bf,
                                neighbour: bn,
                                neighbour_edge: be,
                            },
                        ) => {
                            assert_eq!(f, bf);
                            assert_eq!((bn as usize, be as usize), (t, k));
                            nf += 1;
                        }
                        other => panic!("inconsistent edge pair {other:?}"),
                    }
                }
            }
        }
    }
    assert!(used.iter().all(|&u| u), "unused vertex");
    assert_eq!(ni, 2 * s.interior_edges);
    assert_eq!(nf, 2 * s.flaw_edges);
    assert_eq!(nb, s.boundary_edges);
    assert!(s.min_edge > 0.0 && s.min_edge <= s.mean_edge && s.mean_edge <= s.max_edge);
    area
}

fn boundary_edges(m: &Mesh) -> Vec<(P, P)> {
    let mut out = Vec::new();
    for t in 0..m.triangles.len() {
        for k in 0..3 {
            if m.edges[t][k] == EdgeKind::Boundary {
                let tr = m.triangles[t];
                out.push((
                    m.vertices[tr[k] as usize],
                    m.vertices[tr[(k + 1) % 3] as usize],
                ));
            }
        }
    }
    out
}

#[test]
fn rectangle() {
    let (w, hgt) = (0.06, 0.12);
    for h in [5e-3, 2.5e-3, 1e-3] {
        let m = mesh_geometry(&rect(w, hgt, vec![]), h).expect("mesh");
        let area = check(&m, h);
        assert!(((area - w * hgt) / (w * hgt)).abs() < 1e-9, "area {area}");
        assert_eq!(m.stats.flaw_edges, 0);
        let mut perimeter = 0.0;
        for (a, b) in boundary_edges(&m) {
            let on = |c: usize, v: f64| a[c] == v && b[c] == v;
            assert!(
                on(0, -0.5 * w) || on(0, 0.5 * w) || on(1, -0.5 * hgt) || on(1, 0.5 * hgt),
                "boundary edge {a:?}-{b:?} not on the outline"
            );
            perimeter += norm(sub(b, a));
        }
        assert!((perimeter - 2.0 * (w + hgt)).abs() < 1e-9 * (w + hgt));
        // Euler: V - E + F = 1 for a disc-like domain
        let e = m.stats.interior_edges + m.stats.boundary_edges;
        assert_eq!(m.stats.vertices + m.stats.triangles, e + 1);
    }
}

#[test]
fn flattened_disc_has_its_flats() {
    let r = 0.0254;
    let two_alpha = 20.0f64;
    let alpha = 0.5 * two_alpha.to_radians();
    let mut g = disc(r, vec![]);
    g.flat_angle_deg = Some(two_alpha);
    // 0.7 mm and 0.6 mm did not mesh while the flats' end points came from the sine and
    // cosine of their angles (one ulp apart in y)
    for h in [2.5e-3, 1e-3, 7e-4, 6e-4] {
        let m = mesh_geometry(&g, h).expect("mesh");
        let area = check(&m, h);
        // the circle less two circular segments of angle 2 alpha: r^2 (2a - sin 2a) / 2
        let exact = std::f64::consts::PI * r * r - r * r * (2.0 * alpha - (2.0 * alpha).sin());
        assert!(
            ((area - exact) / exact).abs() < 0.01,
            "area {area} vs {exact}"
        );
        // the flats: boundary edges at y = +-R cos(alpha), |x| <= R sin(alpha), of
        // total length 2 R sin(alpha) each
        let y_flat = r * alpha.cos();
        let (mut top, mut bottom) = (0.0, 0.0);
        for (a, b) in boundary_edges(&m) {
            assert!(
                a[1].abs() <= y_flat * (1.0 + 1e-12),
                "vertex {a:?} above the flat"
            );
            if a[1] == y_flat && b[1] == y_flat {
                top += norm(sub(b, a));
            }
            if a[1] == -y_flat && b[1] == -y_flat {
                bottom += norm(sub(b, a));
            }
        }
        let chord = 2.0 * r * alpha.sin();
        assert!(
            (top - chord).abs() < 1e-9 * chord,
            "top flat {top} vs {chord}"
        );
        assert!(
            (bottom - chord).abs() < 1e-9 * chord,
            "bottom flat {bottom}"
        );
        assert!(
            m.stats.min_angle_deg > 25.0,
            "min angle {}",
            m.stats.min_angle_deg
        );
    }
}

#[test]
fn disc_area_and_quality() {
    let r = 0.0254;
    for h in [5e-3, 2.5e-3, 1e-3] {
        let m = mesh_geometry(&disc(r, vec![]), h).expect("mesh");
        let area = check(&m, h);
        let n = match Domain::new(&disc(r, vec![]), h).expect("domain") {
            Domain::Disc { n, .. } => n,
            _ => unreachable!(),
        };
        let polygon = 0.5 * n as f64 * r * r * (2.0 * std::f64::consts::PI / n as f64).sin();
        assert!(
            ((area - polygon) / polygon).abs() < 1e-9,
            "area {area} vs {polygon}"
        );
        let circle = std::f64::consts::PI * r * r;
        assert!(((area - circle) / circle).abs() < 0.01);
        for (a, b) in boundary_edges(&m) {
            for p in [a, b] {
                assert!(
                    (norm(p) - r).abs() < 1e-12,
                    "boundary vertex off the circle"
                );
            }
        }
    }
}

#[test]
fn closed_flaw() {
    let h = 2.5e-3;
    let l = 0.02;
    let m =
        mesh_geometry(&rect(0.06, 0.12, vec![flaw([0.0, 0.0], l, 45.0, 0.0)]), h).expect("mesh");
    let area = check(&m, h);
    assert!(((area - 0.06 * 0.12) / (0.06 * 0.12)).abs() < 1e-9);
    assert!(m.stats.flaw_edges > 0);
    let f = flaw([0.0, 0.0], l, 45.0, 0.0);
    let (a, b) = f.endpoints();
    let (mut total, mut count) = (0.0, 0);
    for t in 0..m.triangles.len() {
        for k in 0..3 {
            let tr = m.triangles[t];
            let (p, q) = (
                m.vertices[tr[k] as usize],
                m.vertices[tr[(k + 1) % 3] as usize],
            );
            let on = |x: P| cross(sub(b, a), sub(x, a)).abs() / l < 1e-9 * h;
            let between = |x: P| {
                let s = dot(sub(x, a), sub(b, a)) / (l * l);
                (-1e-9..=1.0 + 1e-9).contains(&s)
            };
            let geometric = on(p) && on(q) && between(p) && between(q);
            match m.edges[t][k] {
                EdgeKind::Flaw { flaw, .. } => {
                    assert_eq!(flaw, 0);
                    assert!(geometric);
                    // one side: the side where the edge runs from a towards b
                    if dot(sub(q, p), sub(b, a)) > 0.0 {
                        total += norm(sub(q, p));
                        count += 1;
                    }
                }
                _ => assert!(!geometric, "edge on the flaw is not a Flaw edge"),
            }
        }
    }
    assert_eq!(count, m.stats.flaw_edges);
    assert!(((total - l) / l).abs() < 1e-9, "flaw length {total}");
}

#[test]
fn slot() {
    let (w, hgt, h, l, ap) = (0.06, 0.12, 2.5e-3, 0.02, 1e-3);
    let s = flaw([0.0, 0.0], l, 45.0, ap);
    let m = mesh_geometry(&rect(w, hgt, vec![s.clone()]), h).expect("mesh");
    let area = check(&m, h);
    let expect = w * hgt - l * ap;
    assert!(((area - expect) / expect).abs() < 1e-9, "area {area}");
    assert_eq!(m.stats.flaw_edges, 0);
    let perimeter: f64 = boundary_edges(&m)
        .iter()
        .map(|(a, b)| norm(sub(*b, *a)))
        .sum();
    let expect = 2.0 * (w + hgt) + 2.0 * (l + ap);
    assert!(
        ((perimeter - expect) / expect).abs() < 1e-9,
        "perimeter {perimeter}"
    );
    // no triangle inside the slot
    let geom = rect(w, hgt, vec![s]);
    let d = Domain::new(&geom, h).expect("domain");
    let pf = &prepare_flaws(&geom, &d, &[], h).expect("flaws")[0];
    for t in &m.triangles {
        let c = scale(
            add(
                add(m.vertices[t[0] as usize], m.vertices[t[1] as usize]),
                m.vertices[t[2] as usize],
            ),
            1.0 / 3.0,
        );
        assert!(!pf.slot_contains(c));
    }
    // Euler with one hole: V - E + F = 0
    let e = m.stats.interior_edges + m.stats.boundary_edges;
    assert_eq!(m.stats.vertices + m.stats.triangles, e);
}

#[test]
fn several_flaws_and_disc_flaws() {
    let h = 2.5e-3;
    let flaws = vec![
        flaw([-0.012, -0.02], 0.015, 30.0, 0.0),
        flaw([0.012, 0.02], 0.015, 30.0, 0.0),
        flaw([0.0, -0.045], 0.012, 120.0, 1e-3),
        flaw([0.0, 0.045], 0.012, 0.0, 2e-3),
    ];
    let m = mesh_geometry(&rect(0.06, 0.12, flaws.clone()), h).expect("mesh");
    check(&m, h);
    let mut per_flaw = [0.0f64; 4];
    for t in 0..m.triangles.len() {
        for k in 0..3 {
            if let EdgeKind::Flaw { flaw, .. } = m.edges[t][k] {
                per_flaw[flaw as usize] += 0.5 * edge_len(&m, t, k);
            }
        }
    }
    assert!((per_flaw[0] - 0.015).abs() < 1e-9 * 0.015);
    assert!((per_flaw[1] - 0.015).abs() < 1e-9 * 0.015);
    assert_eq!(per_flaw[2], 0.0);
    assert_eq!(per_flaw[3], 0.0);

    let d = mesh_geometry(&disc(0.0254, vec![flaw([0.0, 0.0], 0.02, 60.0, 0.0)]), h).expect("mesh");
    check(&d, h);
    assert!(d.stats.flaw_edges >= 8);
    let ds =
        mesh_geometry(&disc(0.0254, vec![flaw([0.0, 0.0], 0.02, 60.0, 1e-3)]), h).expect("mesh");
    check(&ds, h);
}

#[test]
fn deterministic() {
    let g = rect(
        0.06,
        0.12,
        vec![
            flaw([0.0, 0.0], 0.02, 45.0, 0.0),
            flaw([0.0, 0.04], 0.01, 0.0, 1e-3),
        ],
    );
    let a = mesh_geometry(&g, 2.5e-3).expect("mesh");
    let b = mesh_geometry(&g, 2.5e-3).expect("mesh");
    assert_eq!(a, b);
    let c = mesh_geometry(&disc(0.0254, vec![]), 2.5e-3).expect("mesh");
    let d = mesh_geometry(&disc(0.0254, vec![]), 2.5e-3).expect("mesh");
    assert_eq!(c, d);
}

/// Mesh realisations: seed 0 is `mesh_geometry`'s mesh; other seeds give meshes whose
/// interior vertices are almost all elsewhere (at most 10 % within 0.05 h of one of
/// seed 0's at this coarse 2.5 mm, with few seed points; at 1 mm 1.2-1.3 %, what
/// chance alone puts there), with the outline and flaw points of
/// seed 0, the same quality bounds (`check`: min angle >= 20 degrees, mean edge
/// 0.8-1.2 h, max edge <= 2 h), a triangle count within 3 % and a mean edge within 2 %
/// of seed 0's; a seed gives the same mesh each time.
#[test]
fn realisations_differ_with_the_same_quality() {
    let h = 2.5e-3;
    for g in [
        rect(
            0.06,
            0.12,
            vec![
                flaw([0.0, 0.0], 0.02, 45.0, 0.0),
                flaw([0.0, 0.04], 0.01, 0.0, 1e-3),
            ],
        ),
        disc(0.0254, vec![]),
    ] {
        let m0 = mesh_geometry(&g, h).expect("mesh");
        assert_eq!(mesh_realisation(&g, h, 0).expect("mesh"), m0);
        let near = |p: &P, m: &Mesh| m.vertices.iter().any(|q| norm(sub(*p, *q)) < 0.05 * h);
        let boundary0: Vec<&P> = m0
            .vertices
            .iter()
            .filter(|p| {
                let [w, hh] = [0.03, 0.06];
                let on_rect = (p[0].abs() - w).abs() < 1e-12 || (p[1].abs() - hh).abs() < 1e-12;
                on_rect || (norm(**p) - 0.0254).abs() < 1e-9
            })
            .collect();
        for seed in 1..5 {
            let m = mesh_realisation(&g, h, seed).expect("mesh");
            check(&m, h);
            assert_eq!(
                m,
                mesh_realisation(&g, h, seed).expect("mesh"),
                "seed {seed}: another mesh the second time"
            );
            let (n0, n) = (m0.stats.triangles as f64, m.stats.triangles as f64);
            assert!(
                (n / n0 - 1.0).abs() < 0.03,
                "seed {seed}: {n} triangles, seed 0 {n0}"
            );
            let (e0, e) = (m0.stats.mean_edge, m.stats.mean_edge);
            assert!(
                (e / e0 - 1.0).abs() < 0.02,
                "seed {seed}: mean edge {e}, seed 0 {e0}"
            );
            for p in &boundary0 {
                assert!(
                    m.vertices.contains(p),
                    "seed {seed}: outline point {p:?} moved"
                );
            }
            let interior = m.vertices.len() - boundary0.len();
            let same = m.vertices.iter().filter(|p| near(p, &m0)).count() - boundary0.len();
            assert!(
                (same as f64) < 0.10 * interior as f64,
                "seed {seed}: {same} of {interior} interior vertices where seed 0 has one"
            );
        }
    }
}

#[test]
fn errors() {
    let g = rect(0.06, 0.12, vec![]);
    for h in [0.0, -1e-3, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(matches!(
            mesh_geometry(&g, h),
            Err(MeshError::InvalidElementSize(_))
        ));
    }
    assert!(matches!(
        mesh_geometry(&g, 1e-7),
        Err(MeshError::TooFine { .. })
    ));
    // a thin, huge specimen meshed coarser than it is thick: few triangles by area,
    // but 1.2e8 cells of h along it (the case-mutation test's find; it asked for 26 GB)
    let thin = rect(1e12, 0.12, vec![]);
    match mesh_geometry(&thin, 8.3e3) {
        Err(e @ MeshError::TooManyCells { .. }) => {
            let m = e.to_string();
            assert!(
                m.contains("1e12 x 1.2e-1 m") && m.contains("h = 8.3e3 m"),
                "{m}"
            );
        }
        other => panic!("{other:?}"),
    }
    // missing / invalid dimensions
    let mut bad = g.clone();
    bad.height = None;
    assert!(matches!(
        mesh_geometry(&bad, 1e-3),
        Err(MeshError::InvalidGeometry(_))
    ));
    bad.height = Some(f64::NAN);
    assert!(mesh_geometry(&bad, 1e-3).is_err());
    bad.height = Some(-1.0);
    assert!(mesh_geometry(&bad, 1e-3).is_err());
    let mut bd = disc(0.0254, vec![]);
    bd.radius = None;
    assert!(mesh_geometry(&bd, 1e-3).is_err());
    bd.radius = Some(0.0);
    assert!(mesh_geometry(&bd, 1e-3).is_err());

    let with = |f: Flaw| rect(0.06, 0.12, vec![flaw([0.0, 0.0], 0.01, 0.0, 0.0), f]);
    let flaw_err = |geom: &Geometry| match mesh_geometry(geom, 2.5e-3) {
        Err(MeshError::InvalidFlaw { flaw, .. }) => flaw,
        other => panic!("expected a flaw error, got {other:?}"),
    };
    // outside, crossing the outline, touching the outline
    assert_eq!(flaw_err(&with(flaw([0.1, 0.0], 0.01, 0.0, 0.0))), 1);
    assert_eq!(flaw_err(&with(flaw([0.025, 0.0], 0.02, 0.0, 0.0))), 1);
    assert_eq!(flaw_err(&with(flaw([0.025, 0.0], 0.01, 0.0, 0.0))), 1);
    assert_eq!(flaw_err(&with(flaw([0.0, 0.0595], 0.01, 0.0, 1e-3))), 1);
    // invalid values
    assert_eq!(flaw_err(&with(flaw([0.0, 0.03], 0.0, 0.0, 0.0))), 1);
    assert_eq!(flaw_err(&with(flaw([0.0, 0.03], 0.01, f64::NAN, 0.0))), 1);
    assert_eq!(flaw_err(&with(flaw([0.0, 0.03], 0.01, 0.0, -1e-3))), 1);
    assert_eq!(flaw_err(&with(flaw([f64::NAN, 0.03], 0.01, 0.0, 0.0))), 1);
    assert_eq!(
        flaw_err(&disc(0.0254, vec![flaw([0.0, 0.0], 0.06, 0.0, 0.0)])),
        0
    );
    // intersecting flaws: crossing, collinear overlapping, touching slot
    for f in [
        flaw([0.0, 0.0], 0.01, 90.0, 0.0),
        flaw([0.008, 0.0], 0.01, 0.0, 0.0),
        flaw([0.0, 0.0008], 0.02, 0.0, 2e-3),
    ] {
        assert!(matches!(
            mesh_geometry(&with(f), 2.5e-3),
            Err(MeshError::FlawsIntersect {
                first: 0,
                second: 1
            })
        ));
    }
    // collinear but separate is fine
    assert!(mesh_geometry(&with(flaw([0.02, 0.0], 0.01, 0.0, 0.0)), 2.5e-3).is_ok());
}

#[test]
fn awkward_inputs_do_not_panic() {
    let cases = [
        (rect(0.06, 0.12, vec![]), 1.0),
        (disc(0.0254, vec![]), 1.0),
        (
            rect(0.06, 0.12, vec![flaw([0.0, 0.0], 1e-4, 10.0, 0.0)]),
            5e-3,
        ),
        (
            rect(0.06, 0.12, vec![flaw([0.0, 0.0], 0.01, 10.0, 1e-5)]),
            5e-3,
        ),
        (
            rect(0.06, 0.12, vec![flaw([0.0, 0.0595], 0.01, 0.0, 0.0)]),
            5e-3,
        ),
        (
            rect(0.06, 0.12, vec![flaw([0.0, 0.0590], 0.01, 0.0, 1e-3)]),
            5e-3,
        ),
        (disc(0.0254, vec![flaw([0.0, 0.02], 0.01, 0.0, 0.0)]), 5e-3),
        (
            rect(
                0.06,
                0.12,
                vec![
                    flaw([0.0, 0.0], 0.02, 0.0, 0.0),
                    flaw([0.0, 1e-4], 0.02, 0.0, 0.0),
                ],
            ),
            5e-3,
        ),
    ];
    for (g, h) in cases {
        let m = mesh_geometry(&g, h).expect("mesh");
        check_topology(&m);
        assert!(m.stats.min_angle_deg >= 20.0, "{:?}", m.stats);
    }
}

/// Figures for the report: `cargo test --release --lib mesh::tests::figures -- --ignored --nocapture`
#[test]
#[ignore]
fn figures() {
    for (name, g) in [
        ("rectangle 0.06x0.12", rect(0.06, 0.12, vec![])),
        ("disc R=0.0254", disc(0.0254, vec![])),
        (
            "rectangle + crack",
            rect(0.06, 0.12, vec![flaw([0.0, 0.0], 0.02, 45.0, 0.0)]),
        ),
        (
            "rectangle + slot",
            rect(0.06, 0.12, vec![flaw([0.0, 0.0], 0.02, 45.0, 1e-3)]),
        ),
        (
            "rectangle + slot + crack",
            rect(
                0.06,
                0.12,
                vec![
                    flaw([0.0, 0.0], 0.02, 45.0, 1e-3),
                    flaw([0.0, 0.04], 0.01, 0.0, 0.0),
                ],
            ),
        ),
    ] {
        for h in [1e-3, 2.5e-3] {
            let t0 = std::time::Instant::now();
            let m = mesh_geometry(&g, h).expect("mesh");
            let dt = t0.elapsed();
            let s = &m.stats;
            println!(
                "{name} h={h:e}: {} tris, {} verts, min angle {:.2} deg, edges min/mean/max \
                 {:.3}/{:.3}/{:.3} h, {:.1} ms",
                s.triangles,
                s.vertices,
                s.min_angle_deg,
                s.min_edge / h,
                s.mean_edge / h,
                s.max_edge / h,
                dt.as_secs_f64() * 1e3
            );
        }
    }
}

mod grains;
mod shapes;
