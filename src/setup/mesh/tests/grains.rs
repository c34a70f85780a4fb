//! Meshes conforming to grain boundaries ([`mesh_grains`]).

use super::*;
use crate::setup::grains::{tessellate, GrainSpec};

fn grains_of(geom: &Geometry, h: f64, size: f64, seed: u64) -> GrainBoundaries {
    let outline = specimen_outline(geom, h).expect("outline");
    let spec = GrainSpec {
        grain_size: size,
        relaxation: 3,
        seed,
        minerals: vec![(0, 0.6), (1, 0.4)],
    };
    let t = tessellate(&outline, &spec).expect("grains");
    GrainBoundaries::of(&t, &outline, GRAIN_MIN_EDGE * h)
}

/// 60 x 120 mm with 4 mm grains at h = 1 mm (about 570 grains): the triangles of each
/// grain cover its polygon exactly (their areas sum to the polygon's within 1e-9
/// relative: no triangle straddles a boundary), every mesh edge between two grains lies
/// on a grain boundary edge, every boundary edge is a chain of mesh edges (their lengths
/// on it sum to its own), and the same inputs give the same mesh.
#[test]
fn the_mesh_conforms_to_the_grains() {
    let geom = rect(0.06, 0.12, Vec::new());
    let h = 1e-3;
    let g = grains_of(&geom, h, 4e-3, 1);
    let m = mesh_grains(&geom, h, 0, &g).expect("mesh");
    assert_eq!(m.face_grain.len(), m.triangles.len());
    let tri_area = |t: &[u32; 3]| {
        let p: Vec<P> = t.iter().map(|&v| m.vertices[v as usize]).collect();
        plane::signed_area(&p)
    };
    let mut area = vec![0.0; g.polygons.len()];
    for (t, &gr) in m.triangles.iter().zip(&m.face_grain) {
        area[gr as usize] += tri_area(t);
    }
    for (i, poly) in g.polygons.iter().enumerate() {
        if poly.is_empty() {
            continue;
        }
        let pos: Vec<P> = poly.iter().map(|&v| g.vertices[v]).collect();
        let want = plane::signed_area(&pos);
        assert!(
            (area[i] / want - 1.0).abs() < 1e-9,
            "grain {i}: {} vs {want}",
            area[i]
        );
    }
    let tol = 1e-9 * h;
    let on_boundary = |a: P, b: P| {
        g.edges.iter().any(|&[x, y]| {
            let (p, q) = (g.vertices[x], g.vertices[y]);
            plane::point_segment_distance(a, p, q) <= tol
                && plane::point_segment_distance(b, p, q) <= tol
        })
    };
    let mut covered = vec![0.0; g.edges.len()];
    for (t, tri) in m.triangles.iter().enumerate() {
        for k in 0..3 {
            if let EdgeKind::Interior { neighbour, .. } = m.edges[t][k] {
                let n = neighbour as usize;
                if n < t || m.face_grain[n] == m.face_grain[t] {
                    continue;
                }
                let a = m.vertices[tri[k] as usize];
                let b = m.vertices[tri[(k + 1) % 3] as usize];
                assert!(
                    on_boundary(a, b),
                    "a mesh edge between grains off the boundaries"
                );
                for (e, &[x, y]) in g.edges.iter().enumerate() {
                    let (p, q) = (g.vertices[x], g.vertices[y]);
                    if plane::point_segment_distance(a, p, q) <= tol
                        && plane::point_segment_distance(b, p, q) <= tol
                    {
                        covered[e] += plane::norm(sub(b, a));
                    }
                }
            }
        }
    }
    for (e, &[x, y]) in g.edges.iter().enumerate() {
        let len = plane::norm(sub(g.vertices[y], g.vertices[x]));
        assert!(
            (covered[e] / len - 1.0).abs() < 1e-9,
            "edge {e}: {} of {len}",
            covered[e]
        );
    }
    assert_eq!(m, mesh_grains(&geom, h, 0, &g).expect("again"));
    assert!(m.stats.min_angle_deg > 20.0, "{}", m.stats.min_angle_deg);
}

/// Grains too small for the mesh, and a specimen with a flaw, are refused by name.
#[test]
fn grains_too_small_or_with_flaws_are_refused() {
    let geom = rect(0.06, 0.12, Vec::new());
    let g = grains_of(&geom, 2e-3, 3e-3, 1);
    let e = mesh_grains(&geom, 2e-3, 0, &g).expect_err("too small");
    assert!(e.to_string().contains("triangles each on average"), "{e}");
    let flawed = rect(0.06, 0.12, vec![flaw([0.0, 0.0], 0.02, 45.0, 1e-3)]);
    let g = grains_of(&flawed, 1e-3, 4e-3, 1);
    let e = mesh_grains(&flawed, 1e-3, 0, &g).expect_err("flaw");
    assert!(e.to_string().contains("not meshed yet"), "{e}");
}
