//! Criterion benches: one solver step on `cases/ucs.toml` at element size 2.5 mm (small, so
//! that it runs quickly), in triangle-steps per second (elements = triangles per step);
//! and the three kernels on their own, in kernel calls per second:
//! * `kernels/joint_intact`: `joint::joint_forces` of an intact joint below its elastic
//!   limit (nearly every joint before the peak);
//! * `kernels/joint_softening`: the same joint opened past its elastic limit;
//! * `kernels/triangle`: `triangle::triangle_forces` of a strained, moving triangle;
//! * `kernels/contact_side_penetrating` and `kernels/contact_side_separated`: one side of
//!   `contact::contact_side` for an overlapping pair and for a pair apart along one edge
//!   line (the early exit).
//!
//! `cargo bench --bench step` (the whole matrix at 1 mm: `scripts/bench.sh`)

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use fdem::kernels::contact::{contact_side, Barycentric, ContactLaw};
use fdem::kernels::joint::{joint_forces, JointLaw, JointRanges};
use fdem::kernels::triangle::{reference_inverse, triangle_forces, TriangleLaw};
use fdem::setup::case::Case;
use fdem::solver::Solver;
use std::time::Duration;

const ELEMENT_SIZE: f64 = 2.5e-3;

fn load_ucs() -> Case {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/cases/ucs.toml");
    Case::load(std::path::Path::new(path)).unwrap_or_else(|e| panic!("{e}"))
}

fn bench_step(c: &mut Criterion) {
    let case = load_ucs();
    let mut solver = Solver::with_element_size(&case, ELEMENT_SIZE).expect("set up the solver");
    solver
        .set_inputs(case.loading.platen_velocity, case.loading.platen_friction)
        .expect("set the platen inputs");
    for _ in 0..20 {
        solver.step().expect("warm-up step");
    }
    let mut group = c.benchmark_group("step");
    group.throughput(Throughput::Elements(solver.n_triangles() as u64));
    group.sample_size(20);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(3));
    group.bench_function("ucs_h2.5mm", |b| {
        b.iter(|| solver.step().expect("step"));
    });
    group.finish();
}

fn bench_kernels(c: &mut Criterion) {
    let mut group = c.benchmark_group("kernels");
    group.throughput(Throughput::Elements(1));
    group.warm_up_time(Duration::from_millis(300));
    group.measurement_time(Duration::from_secs(2));

    // the granite of cases/ucs.toml, a 1 mm joint
    let law = JointLaw {
        ft: 9.2e6,
        cohesion: 55.4e6,
        tan_phi: 35f64.to_radians().tan(),
        penalty: 5.5e11,
    };
    let ranges = JointRanges::new(
        &law,
        1e-3,
        24.0,
        300.0,
        fdem::kernels::joint::softening_integral(),
    )
    .expect("joint ranges");
    let joint = |open: f64| {
        [
            [0.0, 0.0],
            [1e-3, 0.0],
            [0.2 * open, -open],
            [1e-3 + 0.1 * open, -0.8 * open],
        ]
    };
    let v = [[0.0, 0.0], [0.0, 0.1], [0.0, -0.1], [0.05, 0.0]];
    let intact = joint(0.3 * ranges.op);
    group.bench_function("joint_intact", |b| {
        b.iter(|| joint_forces(&law, &ranges, black_box(&intact), &v, [0.0; 3]))
    });
    let softening = joint(ranges.op + 0.3 * ranges.ot);
    group.bench_function("joint_softening", |b| {
        b.iter(|| joint_forces(&law, &ranges, black_box(&softening), &v, [0.1; 3]))
    });

    let tri_law = TriangleLaw::plane_stress(55e9, 0.15, 40.0);
    let x0 = [[0.0, 0.0], [1e-3, 0.0], [0.0, 1e-3]];
    let (dm_inv, _) = reference_inverse(x0).expect("reference triangle");
    let x = [[0.0, 0.0], [1.001e-3, 2e-7], [-1e-7, 0.998e-3]];
    let vt = [[0.0, 0.0], [0.01, 0.0], [0.0, -0.02]];
    group.bench_function("triangle", |b| {
        b.iter(|| triangle_forces(&tri_law, &dm_inv, black_box(x), vt))
    });

    let contact = ContactLaw {
        penalty: 1.1e11,
        tangential_stiffness: 0.1 * 1.1e11 / 1e-3,
        friction: 0.6,
    };
    let target = [[0.0, 0.0], [1e-3, 0.0], [0.5e-3, 1e-3]];
    let bt = Barycentric::new(&target).expect("target triangle");
    let over = [[0.2e-3, 1e-5], [0.5e-3, -1e-3], [0.8e-3, 1e-5]];
    let apart = [[0.2e-3, -1e-5], [0.5e-3, -1e-3], [0.8e-3, -1e-5]];
    let dt = 2e-8;
    group.bench_function("contact_side_penetrating", |b| {
        let mut tang = [0.0; 3];
        b.iter(|| contact_side(&contact, dt, black_box(&over), &vt, &vt, &bt, &mut tang))
    });
    group.bench_function("contact_side_separated", |b| {
        let mut tang = [0.0; 3];
        b.iter(|| contact_side(&contact, dt, black_box(&apart), &vt, &vt, &bt, &mut tang))
    });
    group.finish();
}

criterion_group!(benches, bench_step, bench_kernels);
criterion_main!(benches);
