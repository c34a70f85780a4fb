mod common;
use fdem::meshutil::structured_rectangle;
use fdem::Solver;

#[test]
fn smoke_compression() {
    let mut case = common::granite_case(0.02, 0.04, 2e-3);
    case.material.damping_ratio = 0.5;
    case.loading.platen_velocity = 1.0;
    let mesh = structured_rectangle(-0.01, -0.02, 0.02, 0.04, 10, 20, 0.2).unwrap();
    let mut s = Solver::from_mesh(&case, mesh).unwrap();
    println!("tri {} joints {} dt {:e}", s.n_triangles(), s.n_joints(), s.dt());
    let t0 = std::time::Instant::now();
    for i in 0..40 {
        s.advance_to((i + 1) as f64 * 2e-6).unwrap();
        let o = s.observables();
        let e = s.energies();
        println!("t {:.2e} strain {:.2e} stress {:.3e} broken {:?} E_bal {:.3e} ext {:.3e} ke {:.2e} el {:.3e} j {:.3e} fr {:.3e} c {:.3e} d {:.3e} f {:.3e}", o.time, o.axial_strain, o.axial_stress, o.broken, e.balance_error(), e.external_work, e.kinetic, e.elastic_triangles, e.elastic_joints, e.fracture, e.contact, e.damping, e.friction);
    }
    println!("steps {} wall {:?}", s.state().steps, t0.elapsed());
}
