//! Small mesh builders for the tests (the verification problems): a mesh from raw
//! triangles with its edge adjacency, and a structured (optionally perturbed) rectangle.

use fdem::setup::mesh::{EdgeKind, Mesh, MeshError, MeshStats};
use std::collections::BTreeMap;

/// Build a [`Mesh`] from vertices and counter-clockwise triangles: shared edges become
/// `Interior`, unshared ones `Boundary`. Edges whose vertex pair is in `flaw_edges` become
/// `Flaw` (no joint).
pub fn mesh_from_triangles(
    vertices: Vec<[f64; 2]>,
    triangles: Vec<[u32; 3]>,
    flaw_edges: &[[u32; 2]],
) -> Result<Mesh, MeshError> {
    let mut map: BTreeMap<(u32, u32), (u32, u8)> = BTreeMap::new();
    let mut edges = vec![[EdgeKind::Boundary; 3]; triangles.len()];
    let flaw: std::collections::BTreeSet<(u32, u32)> = flaw_edges
        .iter()
        .map(|e| (e[0].min(e[1]), e[0].max(e[1])))
        .collect();
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let key = (a.min(b), a.max(b));
            if let Some((n, m)) = map.remove(&key) {
                let is_flaw = flaw.contains(&key);
                let mk = |nb: u32, ne: u8| {
                    if is_flaw {
                        EdgeKind::Flaw {
                            flaw: 0,
                            neighbour: nb,
                            neighbour_edge: ne,
                        }
                    } else {
                        EdgeKind::Interior {
                            neighbour: nb,
                            neighbour_edge: ne,
                        }
                    }
                };
                edges[t][k] = mk(n, m);
                edges[n as usize][m as usize] = mk(t as u32, k as u8);
            } else {
                map.insert(key, (t as u32, k as u8));
            }
        }
    }
    let mut stats = MeshStats {
        triangles: triangles.len(),
        vertices: vertices.len(),
        min_angle_deg: 180.0,
        min_edge: f64::INFINITY,
        ..Default::default()
    };
    let mut sum = 0.0;
    let mut cnt = 0usize;
    for (t, tri) in triangles.iter().enumerate() {
        let p: Vec<[f64; 2]> = tri.iter().map(|&i| vertices[i as usize]).collect();
        let area = 0.5
            * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1])
                - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]));
        if area <= 0.0 {
            return Err(MeshError::Failed(format!(
                "triangle {t} is not counter-clockwise"
            )));
        }
        for k in 0..3 {
            let a = p[k];
            let b = p[(k + 1) % 3];
            let c = p[(k + 2) % 3];
            let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            stats.min_edge = stats.min_edge.min(l);
            stats.max_edge = stats.max_edge.max(l);
            sum += l;
            cnt += 1;
            let u = [b[0] - a[0], b[1] - a[1]];
            let w = [c[0] - a[0], c[1] - a[1]];
            let cos = (u[0] * w[0] + u[1] * w[1]) / ((u[0].hypot(u[1])) * (w[0].hypot(w[1])));
            stats.min_angle_deg = stats
                .min_angle_deg
                .min(cos.clamp(-1.0, 1.0).acos().to_degrees());
            match edges[t][k] {
                EdgeKind::Interior { neighbour, .. } if (neighbour as usize) > t => {
                    stats.interior_edges += 1
                }
                EdgeKind::Flaw { neighbour, .. } if (neighbour as usize) > t => {
                    stats.flaw_edges += 1
                }
                EdgeKind::Boundary => stats.boundary_edges += 1,
                _ => {}
            }
        }
    }
    stats.mean_edge = sum / cnt.max(1) as f64;
    Ok(Mesh {
        vertices,
        triangles,
        edges,
        stats,
        face_region: Vec::new(),
        face_grain: Vec::new(),
    })
}

/// A structured rectangle `[x0, x0 + w] x [y0, y0 + h]` of `nx x ny` cells, each cut into
/// two triangles along alternating diagonals; interior vertices moved by up to
/// `perturb` (fraction of the cell size) with a fixed pseudo-random sequence.
pub fn structured_rectangle(
    x0: f64,
    y0: f64,
    w: f64,
    h: f64,
    nx: usize,
    ny: usize,
    perturb: f64,
) -> Result<Mesh, MeshError> {
    let (dx, dy) = (w / nx as f64, h / ny as f64);
    let mut seed = 0x9E3779B97F4A7C15u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut v = Vec::with_capacity((nx + 1) * (ny + 1));
    for j in 0..=ny {
        for i in 0..=nx {
            let (mut px, mut py) = (x0 + i as f64 * dx, y0 + j as f64 * dy);
            if i > 0 && i < nx && j > 0 && j < ny {
                px += perturb * dx * rnd();
                py += perturb * dy * rnd();
            }
            v.push([px, py]);
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut t = Vec::with_capacity(2 * nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if (i + j) % 2 == 0 {
                t.push([a, b, c]);
                t.push([a, c, d]);
            } else {
                t.push([a, b, d]);
                t.push([b, c, d]);
            }
        }
    }
    mesh_from_triangles(v, t, &[])
}
