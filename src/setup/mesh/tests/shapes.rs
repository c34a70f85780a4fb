//! The mesher on the general specimens: polygon outlines (convex or not), holes (polygons
//! and circles), flaws along paths (closed and slots), and the inputs it refuses.

use super::*;
use crate::setup::case::{Circle, Hole};

fn polygon(outline: Vec<P>, holes: Vec<Hole>, flaws: Vec<Flaw>) -> Geometry {
    Geometry {
        shape: Shape::Polygon,
        width: None,
        height: None,
        radius: None,
        flat_angle_deg: None,
        outline_vertices: Some(outline),
        holes,
        regions: Vec::new(),
        flaws,
        plane: Default::default(),
    }
}

fn circle(centre: P, radius: f64) -> Hole {
    Hole {
        polygon: None,
        circle: Some(Circle { centre, radius }),
    }
}

fn hole(poly: Vec<P>) -> Hole {
    Hole {
        polygon: Some(poly),
        circle: None,
    }
}

/// An L: 60 x 100 mm with a 30 x 50 mm notch out of the upper right, clockwise.
fn ell() -> Vec<P> {
    vec![
        [0.0, 0.0],
        [0.0, 0.1],
        [0.03, 0.1],
        [0.03, 0.05],
        [0.06, 0.05],
        [0.06, 0.0],
    ]
}

/// Sum of the free faces' lengths whose both ends satisfy `on`.
fn free_length(m: &Mesh, on: impl Fn(P) -> bool) -> f64 {
    boundary_edges(m)
        .into_iter()
        .filter(|(a, b)| on(*a) && on(*b))
        .map(|(a, b)| norm(sub(b, a)))
        .sum()
}

/// Sum of the lengths of the closed-flaw edges (each pair once).
fn flaw_length(m: &Mesh) -> f64 {
    let mut total = 0.0;
    for t in 0..m.triangles.len() {
        for k in 0..3 {
            if let EdgeKind::Flaw { neighbour, .. } = m.edges[t][k] {
                if (neighbour as usize) > t {
                    total += edge_len(m, t, k);
                }
            }
        }
    }
    total
}

#[test]
fn concave_polygon_with_and_without_a_crack() {
    let h = 4e-3;
    let area_l = 0.06 * 0.1 - 0.03 * 0.05;
    let m = mesh_geometry(&polygon(ell(), vec![], vec![]), h).expect("mesh");
    let area = check(&m, h);
    assert!((area / area_l - 1.0).abs() < 1e-9, "area {area}");
    let perimeter = free_length(&m, |_| true);
    assert!((perimeter - 0.32).abs() < 1e-9, "perimeter {perimeter}");
    // no triangle in the notch
    assert!(m.triangles.iter().all(|t| {
        let c = t.iter().fold([0.0; 2], |c, &v| {
            add(c, scale(m.vertices[v as usize], 1.0 / 3.0))
        });
        !(c[0] > 0.03 && c[1] > 0.05)
    }));
    // with a closed crack the convex hull is refined too and its notch removed
    let crack = Flaw::straight([0.015, 0.03], 0.012, 30.0, 0.0);
    let m = mesh_geometry(&polygon(ell(), vec![], vec![crack]), h).expect("mesh");
    let area = check(&m, h);
    assert!((area / area_l - 1.0).abs() < 1e-9, "area {area}");
    assert!((flaw_length(&m) - 0.012).abs() < 1e-9);
    assert!((free_length(&m, |_| true) - 0.32).abs() < 1e-9);
}

#[test]
fn circular_and_polygon_holes() {
    let (w, hgt, r, h) = (0.08, 0.16, 0.01, 2e-3);
    let g = Geometry {
        holes: vec![
            circle([0.0, 0.0], r),
            hole(vec![[0.01, 0.04], [0.03, 0.04], [0.02, 0.06]]),
        ],
        ..rect(w, hgt, vec![flaw([0.0, -0.05], 0.02, 45.0, 0.0)])
    };
    let m = mesh_geometry(&g, h).expect("mesh");
    let area = check(&m, h);
    let sides = plane::circle_sides(r, h);
    let n = sides as f64;
    let circle_area = 0.5 * n * r * r * (2.0 * std::f64::consts::PI / n).sin();
    let expected = w * hgt - circle_area - 0.5 * 0.02 * 0.02;
    assert!(
        (area / expected - 1.0).abs() < 1e-9,
        "area {area} vs {expected}"
    );
    // the circle's faces: every point on the circle, the polygon's perimeter
    let on_circle = |p: P| (norm(p) - r).abs() < 1e-12;
    let around = free_length(&m, on_circle);
    let polygon_perimeter = n * 2.0 * r * (std::f64::consts::PI / n).sin();
    assert!((around / polygon_perimeter - 1.0).abs() < 1e-9, "{around}");
    assert!(sides >= 31, "{sides} sides for 2 pi r / h = 31.4");
    let triangle_perimeter = 0.02 + 2.0 * 0.01f64.hypot(0.02);
    let on_triangle = |p: P| p[1] > 0.039 && p[1] < 0.061 && p[0] > 0.009 && p[0] < 0.031;
    assert!((free_length(&m, on_triangle) / triangle_perimeter - 1.0).abs() < 1e-9);
    // and a realisation of it keeps its points out of the holes
    let m = mesh_realisation(&g, h, 3).expect("realisation");
    assert!((check(&m, h) / expected - 1.0).abs() < 1e-9);
}

#[test]
fn flaws_along_paths() {
    let (w, hgt, h) = (0.06, 0.12, 2e-3);
    // a closed crack bent twice, and a curved slot (an arc of 7 points)
    let zigzag = vec![[-0.02, 0.02], [-0.01, 0.03], [0.0, 0.02], [0.01, 0.03]];
    let arc: Vec<P> = (0..7)
        .map(|i| {
            let a = std::f64::consts::PI * (0.25 + 0.5 * i as f64 / 6.0);
            [0.02 * a.cos(), -0.05 + 0.02 * a.sin()]
        })
        .collect();
    let aperture = 1e-3;
    let g = rect(
        w,
        hgt,
        vec![
            Flaw::along(zigzag.clone(), 0.0),
            Flaw::along(arc.clone(), aperture),
        ],
    );
    let m = mesh_geometry(&g, h).expect("mesh");
    let area = check(&m, h);
    let slot = plane::slot_outline(&arc, aperture);
    let expected = w * hgt - plane::signed_area(&slot);
    assert!((area / expected - 1.0).abs() < 1e-9, "area {area}");
    // the crack's faces: the path's length exactly, none across a bend's corner
    let length = plane::polyline_length(&zigzag);
    assert!(
        (flaw_length(&m) / length - 1.0).abs() < 1e-9,
        "{}",
        flaw_length(&m)
    );
    // the slot's faces: its outline's perimeter
    let perimeter: f64 = plane::sides(&slot, true)
        .into_iter()
        .map(|(a, b)| norm(sub(b, a)))
        .sum();
    let near_arc = |p: P| (norm(sub(p, [0.0, -0.05])) - 0.02).abs() < 1e-3;
    assert!((free_length(&m, near_arc) / perimeter - 1.0).abs() < 1e-9);
    // a straight flaw given as a two-point path is the same mesh as the straight flaw
    let (a, b) = flaw([0.0, 0.0], 0.02, 30.0, 0.0).endpoints();
    let by_path = mesh_geometry(&rect(w, hgt, vec![Flaw::along(vec![a, b], 0.0)]), h);
    let straight = mesh_geometry(&rect(w, hgt, vec![flaw([0.0, 0.0], 0.02, 30.0, 0.0)]), h);
    assert_eq!(
        by_path.expect("path").triangles,
        straight.expect("straight").triangles
    );
}

#[test]
fn general_shapes_refused_by_name() {
    let h = 4e-3;
    let mesh = |g: Geometry| mesh_geometry(&g, h);
    let bow = vec![[0.0, 0.0], [0.1, 0.1], [0.1, 0.0], [0.0, 0.1]];
    match mesh(polygon(bow, vec![], vec![])) {
        Err(MeshError::InvalidGeometry(m)) => assert!(m.contains("crosses itself"), "{m}"),
        other => panic!("{other:?}"),
    }
    let outside = rect(0.06, 0.12, vec![]);
    let with = |holes: Vec<Hole>, flaws: Vec<Flaw>| Geometry {
        holes,
        flaws,
        ..outside.clone()
    };
    match mesh(with(vec![circle([0.025, 0.0], 0.01)], vec![])) {
        Err(MeshError::InvalidHole { hole: 0, reason }) => {
            assert!(reason.contains("not strictly inside"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
    match mesh(with(
        vec![circle([0.0, 0.0], 0.01), circle([0.0, 0.015], 0.01)],
        vec![],
    )) {
        Err(MeshError::InvalidHole { hole: 1, reason }) => {
            assert!(reason.contains("hole 0"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
    // a hole inside another
    match mesh(with(
        vec![circle([0.0, 0.0], 0.02), circle([0.0, 0.0], 0.005)],
        vec![],
    )) {
        Err(MeshError::InvalidHole { hole: 1, .. }) => {}
        other => panic!("{other:?}"),
    }
    let leaves = Flaw::along(vec![[0.0, 0.0], [0.02, 0.02], [0.04, 0.0]], 0.0);
    match mesh(with(vec![], vec![leaves])) {
        Err(MeshError::InvalidFlaw { flaw: 0, reason }) => {
            assert!(reason.contains("not strictly inside"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
    let into_hole = Flaw::along(vec![[-0.02, 0.0], [0.0, 0.0]], 0.0);
    match mesh(with(vec![circle([0.0, 0.0], 0.01)], vec![into_hole])) {
        Err(MeshError::InvalidFlaw { flaw: 0, reason }) => {
            assert!(reason.contains("hole 0"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
    let crossing = vec![
        Flaw::along(vec![[-0.01, -0.01], [0.01, 0.01]], 0.0),
        Flaw::along(vec![[-0.01, 0.01], [0.0, 0.0], [0.01, -0.01]], 0.0),
    ];
    match mesh(with(vec![], crossing)) {
        Err(MeshError::FlawsIntersect {
            first: 0,
            second: 1,
        }) => {}
        other => panic!("{other:?}"),
    }
    // a flaw in the notch of the L: inside the bounding box, outside the outline
    let in_notch = Flaw::straight([0.045, 0.075], 0.01, 0.0, 0.0);
    match mesh(polygon(ell(), vec![], vec![in_notch])) {
        Err(MeshError::InvalidFlaw { flaw: 0, .. }) => {}
        other => panic!("{other:?}"),
    }
    // a flaw across the L's inner corner: both ends inside, a side outside
    let across = Flaw::along(vec![[0.02, 0.06], [0.04, 0.04]], 0.0);
    match mesh(polygon(ell(), vec![], vec![across])) {
        Err(MeshError::InvalidFlaw { flaw: 0, .. }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn closed_cracks_holes_and_regions_mesh_the_same_every_time() {
    // spade's bulk load inserts the vertices it skips in a HashSet's order, which differs
    // from one set to the next; a closed crack at 30 degrees took that path (4444 or 4522
    // triangles). Everything but a convex outline and straight slots now goes in one by one
    let g = Geometry {
        holes: vec![circle([0.0, 0.03], 0.008)],
        ..rect(
            0.06,
            0.12,
            vec![
                flaw([0.0, 0.0], 0.02, 30.0, 0.0),
                Flaw::along(vec![[-0.02, -0.03], [0.0, -0.035], [0.02, -0.03]], 0.0),
            ],
        )
    };
    let first = mesh_geometry(&g, 2e-3).expect("mesh");
    for _ in 0..6 {
        let again = mesh_geometry(&g, 2e-3).expect("mesh");
        assert_eq!(again.vertices, first.vertices);
        assert_eq!(again.triangles, first.triangles);
    }
}
