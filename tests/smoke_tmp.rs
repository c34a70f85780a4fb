mod common;
use fdem::Solver;

#[test]
#[ignore]
fn smoke_ucs() {
    let h: f64 = std::env::var("H")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2.5e-3);
    let file = std::env::var("CASE").unwrap_or("cases/ucs.toml".into());
    let case = fdem::Case::load(std::path::Path::new(&file)).unwrap();
    let mut s = Solver::with_element_size(&case, h).unwrap();
    println!(
        "tri {} joints {} dt {:e} minang {}",
        s.n_triangles(),
        s.n_joints(),
        s.dt(),
        s.mesh_stats().min_angle_deg
    );
    let t0 = std::time::Instant::now();
    let mut peak: f64 = 0.0;
    let dtout: f64 = std::env::var("DTOUT")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1e-4);
    for i in 0..400 {
        s.advance_to((i + 1) as f64 * dtout).unwrap();
        let o = s.observables();
        let e = s.energies();
        peak = peak.max(o.axial_stress);
        println!("t {:.2e} strain {:.3e} stress {:.4e} broken {:?} dmg {} E_bal {:.2e} ext {:.3e} ke {:.2e} el {:.3e} j {:.3e} fr {:.3e} c {:.3e} d {:.3e} f {:.3e} pairs {} wall {:.1}", o.time, o.axial_strain, o.axial_stress, o.broken, o.damaged_joints, e.balance_error(), e.external_work, e.kinetic, e.elastic_triangles, e.elastic_joints, e.fracture, e.contact, e.damping, e.friction, s.state().contact_pairs.len(), t0.elapsed().as_secs_f64());
        if o.axial_stress < 0.5 * peak && o.broken.total() > 0 {
            break;
        }
    }
    println!(
        "steps {} wall {:?} peak {:e}",
        s.state().steps,
        t0.elapsed(),
        peak
    );
}
