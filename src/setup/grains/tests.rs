use super::*;

const W: f64 = 0.06;
const H: f64 = 0.12;

fn rectangle() -> Vec<P> {
    vec![
        [-W / 2.0, -H / 2.0],
        [W / 2.0, -H / 2.0],
        [W / 2.0, H / 2.0],
        [-W / 2.0, H / 2.0],
    ]
}

/// A typical granite's modal composition (quartz, K-feldspar, plagioclase, biotite).
fn granite(grain_size: f64, seed: u64) -> GrainSpec {
    GrainSpec {
        grain_size,
        relaxation: 3,
        seed,
        minerals: vec![(0, 0.3), (1, 0.35), (2, 0.25), (3, 0.1)],
    }
}

/// 60 x 120 mm at a 3 mm mean grain size (about 1,000 grains): the cells tile the
/// rectangle (their areas sum to its 7.2e-3 m2 within 1e-12 relative, each convex and
/// counter-clockwise), the mean grain size is within 2 % of 3 mm, and each mineral's
/// area fraction within one mean grain's share of the area (0.1 %) of its target; the
/// size spread of 3 Lloyd iterations lies below a Poisson-Voronoi tessellation's.
#[test]
fn grains_tile_the_specimen_at_their_size_and_mineral_fractions() {
    let spec = granite(3e-3, 1);
    let t = tessellate(&rectangle(), &spec).expect("grains");
    let n = t.cells.len();
    assert!((900..1100).contains(&n), "{n} grains");
    let total: f64 = t.areas().iter().sum();
    assert!((total / (W * H) - 1.0).abs() < 1e-12, "{total:e}");
    for c in &t.cells {
        assert!(c.len() >= 3 && plane::is_convex(c) && plane::signed_area(c) > 0.0);
    }
    let d = t.mean_size();
    assert!((d / 3e-3 - 1.0).abs() < 0.02, "mean size {d:e}");
    let share = 1.0 / n as f64;
    for (k, f) in t.mineral_fractions(4).iter().enumerate() {
        let target = spec.minerals[k].1;
        assert!(
            (f - target).abs() <= share.max(1e-3),
            "mineral {k}: {f} vs {target}"
        );
    }
    let relaxed = t.size_spread();
    let poisson = tessellate(
        &rectangle(),
        &GrainSpec {
            relaxation: 0,
            ..spec.clone()
        },
    )
    .expect("grains")
    .size_spread();
    assert!(relaxed < 0.8 * poisson, "{relaxed} vs {poisson}");
    assert!(
        (0.2..0.45).contains(&poisson),
        "Poisson-Voronoi spread {poisson}"
    );
}

/// Each grain holds its own seed, and every point of the specimen lies in the cell of
/// its nearest seed (the Voronoi property), checked on a grid of points.
#[test]
fn a_point_lies_in_the_cell_of_its_nearest_seed() {
    let t = tessellate(&rectangle(), &granite(6e-3, 7)).expect("grains");
    for (s, c) in t.seeds.iter().zip(&t.cells) {
        assert!(plane::point_in_polygon(*s, c));
    }
    for i in 0..30 {
        for j in 0..60 {
            let p = [
                -W / 2.0 + (i as f64 + 0.5) * W / 30.0,
                -H / 2.0 + (j as f64 + 0.5) * H / 60.0,
            ];
            let nearest = (0..t.seeds.len())
                .min_by(|&a, &b| {
                    let da = plane::norm(sub(p, t.seeds[a]));
                    let db = plane::norm(sub(p, t.seeds[b]));
                    da.total_cmp(&db)
                })
                .expect("seeds");
            assert!(plane::point_in_polygon(p, &t.cells[nearest]), "{p:?}");
        }
    }
}

/// The same seed gives the same grains bit for bit, on 1 and on 2 threads; another
/// seed other grains. A disc (a convex polygon) takes grains too.
#[test]
fn the_same_seed_gives_the_same_grains_on_any_thread_count() {
    let spec = granite(4e-3, 3);
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| tessellate(&rectangle(), &spec).expect("grains"))
    };
    let (a, b) = (on(1), on(2));
    assert_eq!(a, b);
    let c = tessellate(&rectangle(), &GrainSpec { seed: 4, ..spec }).expect("grains");
    assert_ne!(a.seeds, c.seeds);
    let disc = plane::circle_polygon([0.0, 0.0], 0.025, 96);
    let t = tessellate(&disc, &granite(3e-3, 1)).expect("grains in a disc");
    let total: f64 = t.areas().iter().sum();
    assert!((total / plane::signed_area(&disc) - 1.0).abs() < 1e-12);
}

#[test]
fn bad_grains_are_refused_by_name() {
    let base = granite(3e-3, 1);
    let cases: Vec<(GrainSpec, &str)> = vec![
        (
            GrainSpec {
                grain_size: 0.0,
                ..base.clone()
            },
            "grain_size",
        ),
        (
            GrainSpec {
                grain_size: f64::NAN,
                ..base.clone()
            },
            "grain_size",
        ),
        (
            GrainSpec {
                minerals: vec![(0, 0.5), (1, 0.4)],
                ..base.clone()
            },
            "sum to 0.9",
        ),
        (
            GrainSpec {
                minerals: vec![(0, 1.2), (1, -0.2)],
                ..base.clone()
            },
            "mineral 1's area fraction",
        ),
        (
            GrainSpec {
                minerals: vec![],
                ..base.clone()
            },
            "no minerals",
        ),
        (
            GrainSpec {
                grain_size: 1e-9,
                ..base.clone()
            },
            "at most",
        ),
    ];
    for (spec, what) in cases {
        let e = tessellate(&rectangle(), &spec).expect_err(what);
        assert!(e.to_string().contains(what), "{e} lacks {what}");
    }
    let l_shape = vec![
        [0.0, 0.0],
        [0.02, 0.0],
        [0.02, 0.01],
        [0.01, 0.01],
        [0.01, 0.02],
        [0.0, 0.02],
    ];
    let e = tessellate(&l_shape, &base).expect_err("not convex");
    assert!(e.to_string().contains("not convex"), "{e}");
}

/// The boundaries of 3 mm grains merged at 0.5 mm (a mesh of h = 1 mm): no boundary edge
/// shorter than 0.5 mm; the grains' polygons still tile the rectangle (area within 1e-12
/// relative) and each is simple; every interior vertex joins at least three edges (no
/// dangling edge: the boundaries close); the outline's vertices lie on it. Before
/// merging (0 shortest edge) the welded tessellation's edges obey Euler's formula for a
/// planar graph: V - E + F = 1 with the outline counted in E and F the grains.
#[test]
fn merged_boundaries_have_no_short_edge_and_still_tile_the_specimen() {
    let outline = rectangle();
    let t = tessellate(&outline, &granite(3e-3, 2)).expect("grains");
    let raw = GrainBoundaries::of(&t, &outline, 0.0);
    assert!(raw.shortest_edge() < 0.5e-3, "{}", raw.shortest_edge());
    let v = raw.vertices.len() as i64;
    let outline_edges = raw.on_outline.iter().filter(|&&o| o).count() as i64;
    let e = raw.edges.len() as i64 + outline_edges;
    let f = raw.polygons.iter().filter(|p| !p.is_empty()).count() as i64;
    assert_eq!(v - e + f, 1, "V {v} E {e} F {f}");
    let b = GrainBoundaries::of(&t, &outline, 0.5e-3);
    assert!(b.shortest_edge() >= 0.5e-3 * 0.999, "{}", b.shortest_edge());
    let area: f64 = b
        .polygons
        .iter()
        .filter(|p| !p.is_empty())
        .map(|p| {
            let pos: Vec<P> = p.iter().map(|&i| b.vertices[i]).collect();
            assert!(plane::polyline_problem(&pos, true).is_none());
            plane::signed_area(&pos)
        })
        .sum();
    assert!((area / (W * H) - 1.0).abs() < 1e-12, "{area:e}");
    let mut degree = vec![0usize; b.vertices.len()];
    for &[x, y] in &b.edges {
        degree[x] += 1;
        degree[y] += 1;
    }
    for (i, &d) in degree.iter().enumerate() {
        if b.on_outline[i] {
            let p = b.vertices[i];
            assert!((p[0].abs() - W / 2.0).abs() < 1e-15 || (p[1].abs() - H / 2.0).abs() < 1e-15);
        } else if d > 0 {
            assert!(d >= 3, "vertex {i} joins {d} edges");
        }
    }
    let merged = raw.vertices.len() - b.vertices.len();
    assert!(merged > 0 && b.polygons.iter().filter(|p| !p.is_empty()).count() > 900);
}
