//! Criterion bench of one solver step on `cases/ucs.toml` at element size 2.5 mm (small, so
//! that CI can compile and run it quickly). Throughput is reported in triangle-steps per
//! second (elements = triangles per step).
//!
//! `cargo bench --bench step`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use fdem::case::Case;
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

criterion_group!(benches, bench_step);
criterion_main!(benches);
