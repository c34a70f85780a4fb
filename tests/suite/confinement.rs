//! Confinement (`loading.confining_pressure`): a follower pressure on the specimen's free
//! outer boundary. It does no work in a rigid motion; under pressure on every side (the
//! sides by the pressure, the top and bottom by the platens closed to the hydrostatic
//! strain) the interior stress is -p both ways and the strains are Hooke's, in plane
//! stress and in plane strain; the energy balance holds; a confined block is stronger.

use fdem::kernels::triangle::edge_pressure_force;
use fdem::setup::case::{Case, Plane};
use fdem::Solver;

use crate::common::{granite_case, mean_displacement, run_summary, settling};

/// Over the closed outline of a square, counter-clockwise, and over its two vertical sides
/// alone, the pressure forces do no work in a rigid rotation about the centre plus a
/// translation (closed outline) or a rotation alone (the two sides).
#[test]
fn the_follower_load_does_no_work_in_a_rigid_motion() {
    let p = 10e6;
    let n = 8; // nodes a side
    let mut outline = Vec::new();
    let side = |a: [f64; 2], b: [f64; 2], out: &mut Vec<[f64; 2]>| {
        for i in 0..n {
            let s = i as f64 / n as f64;
            out.push([a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]);
        }
    };
    let c = [[-0.02, -0.04], [0.02, -0.04], [0.02, 0.04], [-0.02, 0.04]];
    for k in 0..4 {
        side(c[k], c[(k + 1) % 4], &mut outline);
    }
    let (omega, u) = (3.0, [0.4, -0.7]);
    let v = |x: [f64; 2], trans: bool| {
        let t = if trans { u } else { [0.0; 2] };
        [t[0] - omega * x[1], t[1] + omega * x[0]]
    };
    let power = |edges: &[([f64; 2], [f64; 2])], trans: bool| {
        let mut w = 0.0;
        for &(a, b) in edges {
            let f = edge_pressure_force(a, b, p);
            for x in [a, b] {
                let vx = v(x, trans);
                w += f[0] * vx[0] + f[1] * vx[1];
            }
        }
        w
    };
    let m = outline.len();
    let all: Vec<_> = (0..m).map(|i| (outline[i], outline[(i + 1) % m])).collect();
    // a scale: the power of the pressure on one side at the rotation's speed
    let scale = p * 0.08 * omega * 0.04;
    let closed = power(&all, true);
    assert!(closed.abs() < 1e-12 * scale, "closed outline: {closed:e}");
    let sides: Vec<_> = all
        .iter()
        .copied()
        .filter(|(a, b)| (a[0] - b[0]).abs() < 1e-15)
        .collect();
    assert_eq!(sides.len(), 2 * n);
    let rot = power(&sides, false);
    assert!(rot.abs() < 1e-12 * scale, "two sides: {rot:e}");
    // and the force points inwards on the right side
    let f = edge_pressure_force([0.02, 0.0], [0.02, 0.01], p);
    assert!(f[0] < 0.0 && f[1] == 0.0 && (f[0] + 0.5 * p * 0.01).abs() < 1e-6);
}

/// A 40 x 80 mm block at h = 4 mm between frictionless platens: the pressure p ramped on
/// its sides with the platens held, then the top platen closed to the hydrostatic strain
/// and held. The area-weighted mean stress, the lateral strain, the platens' axial stress
/// and the energy balance at the end.
fn hydrostatic(plane: Plane, p: f64) -> (f64, f64, f64, f64, f64, f64) {
    let (w, hgt, h) = (0.04, 0.08, 4e-3);
    let mut case = settling(granite_case(w, hgt, h), hgt);
    let (e, nu) = (case.material.youngs_modulus, case.material.poissons_ratio);
    case.geometry.plane = plane;
    case.validate().expect("valid");
    let (e1, nu1) = plane.constants(e, nu);
    // the hydrostatic strain of the idealisation
    let strain = p * (1.0 - nu1) / e1;
    let mut s = Solver::new(&case).expect("solver");
    s.set_inputs(0.0, 0.0).expect("inputs");
    let (t1, t2) = (1.5e-4, 1.0e-4);
    for i in 1..=30 {
        s.set_confining_pressure(p * i as f64 / 30.0).expect("p");
        s.advance_to(t1 * i as f64 / 30.0).expect("ramp p");
    }
    // the hydrostatic stage: a servo closes the top platen until the platens' axial
    // stress is p (the gap closed in tau at each sample), then holds it there
    let tau = 5e-5;
    let n = 80;
    for i in 1..=n {
        let gap = p - s.observables().axial_stress;
        s.set_inputs(gap / e1 * hgt / tau, 0.0).expect("servo");
        s.advance_to(t1 + (t2 + 2.5e-4) * i as f64 / n as f64)
            .expect("servo");
    }
    let model = s.model();
    let stresses = s.triangle_stresses();
    let area: f64 = model.area0.iter().sum();
    let mean = |k: usize| {
        stresses
            .iter()
            .zip(&model.area0)
            .map(|(st, a)| st[k] * a)
            .sum::<f64>()
            / area
    };
    let u = |d, at| mean_displacement(&s, d, at);
    let lateral = (u(0, 0.5 * w) - u(0, -0.5 * w)) / w;
    let axial = (u(1, 0.5 * hgt) - u(1, -0.5 * hgt)) / hgt;
    (
        mean(0),
        mean(1),
        lateral / -strain,
        axial / -strain,
        s.observables().axial_stress,
        s.energies().balance_error(),
    )
}

/// sigma_xx = sigma_yy = -p within 1 %, the platens' axial stress p within 1 %, the
/// strains -p (1 - nu) / E (plane stress) or -p (1 + nu)(1 - 2 nu) / E (plane strain):
/// the axial one within 1 %, the lateral one within 2.5 % (at this h the mesh's band of
/// boundary triangles, with fewer joints than the compensation counts on, stiffens the 10
/// elements across the width more than the 20 along the height), the energy balance
/// within 1e-2 (today's tolerance). Measured when written: sigma_xx -10.0000, sigma_yy
/// -9.992 MPa, axial strain +0.3 %, lateral -1.8 %, balance 1.5e-4, in both.
#[test]
fn hydrostatic_pressure_gives_minus_p_and_hookes_strains() {
    let p = 10e6;
    let mut failures = Vec::new();
    for plane in [Plane::Stress, Plane::Strain] {
        let (sxx, syy, lat, ax, axial, balance) = hydrostatic(plane, p);
        let report = format!(
            "{plane:?}: sigma_xx {:.4} MPa, sigma_yy {:.4} MPa, strains / closed form: \
             lateral {lat:.4}, axial {ax:.4}; axial stress {:.4} MPa, balance error \
             {balance:.2e}",
            sxx / 1e6,
            syy / 1e6,
            axial / 1e6
        );
        eprintln!("{report}");
        if (sxx / -p - 1.0).abs() > 0.01
            || (syy / -p - 1.0).abs() > 0.01
            || (axial / p - 1.0).abs() > 0.01
            || (lat - 1.0).abs() > 0.025
            || (ax - 1.0).abs() > 0.01
            || balance > 1e-2
        {
            failures.push(report);
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The key reads, the schedule changes it, and a negative or non-finite pressure is
/// refused by name (case and solver).
#[test]
fn the_confining_pressure_reads_and_refuses_by_name() {
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/cases/ucs.toml"))
        .expect("ucs.toml");
    let plain = Case::from_toml_str(&base, "ucs.toml").expect("ucs");
    assert_eq!(plain.loading.confining_pressure, 0.0);
    assert!(!serde_json::to_string(&plain)
        .expect("json")
        .contains("confining"));
    let with = |keys: &str| {
        base.replace(
            "platen_friction = 0.5 ",
            &format!("platen_friction = 0.5\n{keys}\n#"),
        )
    };
    let c = Case::from_toml_str(
        &with(
            "confining_pressure = 5e6\n[[loading.schedule]]\ntime = 1e-3\nconfining_pressure = 2e7",
        ),
        "c.toml",
    )
    .expect("confined");
    assert_eq!(c.loading.confining_at(0.0), 5e6);
    assert_eq!(c.loading.confining_at(2e-3), 2e7);
    for (keys, want) in [
        ("confining_pressure = -1e6", "loading.confining_pressure"),
        ("confining_pressure = nan", "loading.confining_pressure"),
        (
            "[[loading.schedule]]\ntime = 1e-3\nconfining_pressure = -5.0",
            "loading.schedule[0].confining_pressure",
        ),
    ] {
        let e = Case::from_toml_str(&with(keys), "c.toml")
            .expect_err(keys)
            .to_string();
        assert!(e.contains(want), "{keys}: {e}");
    }
    let mut s = Solver::new(&granite_case(0.02, 0.04, 5e-3)).expect("solver");
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        let e = s.set_confining_pressure(bad).expect_err("bad").to_string();
        assert!(
            e.contains("confining_pressure must be finite and >= 0"),
            "{e}"
        );
    }
    // a saved state carries the pressure, and one without it keeps its old form
    let plain_bytes = s.save_state().expect("save");
    s.set_confining_pressure(7e6).expect("p");
    let bytes = s.save_state().expect("save");
    assert_eq!(bytes.len(), plain_bytes.len() + 16);
    s.set_confining_pressure(0.0).expect("p");
    s.load_state(&bytes).expect("load");
    assert_eq!(s.state().confining_pressure, 7e6);
    s.load_state(&plain_bytes).expect("load");
    assert_eq!(s.state().confining_pressure, 0.0);
}

/// The series of a run folder as rows of named numbers.
fn series(dir: &std::path::Path) -> Vec<std::collections::HashMap<String, f64>> {
    let text = std::fs::read_to_string(dir.join("series.csv")).expect("series.csv");
    let mut lines = text.lines();
    let names: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(str::to_string)
        .collect();
    lines
        .map(|l| {
            names
                .iter()
                .cloned()
                .zip(l.split(',').map(|x| x.parse::<f64>().expect("number")))
                .collect()
        })
        .collect()
}

/// The confined test's procedure from a case file: the shipped UCS case at h = 5 mm,
/// unconfined and at p_c = 10 MPa, each stopped by the post-peak rule at 80 % of the
/// deviatoric peak.
///
/// - The hydrostatic stage: the sides carry the axial stress of the sample before, never
///   less than before and at most p_c (exactly), until the axial stress reaches p_c; then
///   p_c. It ends when the platens have closed the hydrostatic strain (1 - nu) p_c / E
///   (plane stress, the sides at the axial stress), i.e. at (1 - nu) p_c H / (E v): within
///   15 % (the platen penalty's compliance and the start-up transient).
/// - The deviatoric stage stops on the drop of the deviatoric stress (post_peak), and the
///   summary's deviatoric peak is the axial one less p_c.
/// - The confined peak is higher: by more than p_c (sigma_1 rises by (1 + sin phi) /
///   (1 - sin phi) = 3.7 times p_c for Mohr-Coulomb at phi = 35 degrees; the joints'
///   cohesion and friction give the specimen a slope of about 3 at this mesh), and by
///   less than 3.7 p_c + 10 MPa.
#[test]
fn a_confined_test_runs_its_hydrostatic_stage_and_is_stronger() {
    let dir = tempfile::tempdir().expect("tempdir");
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/cases/ucs.toml"))
        .expect("ucs.toml")
        .replace("post_peak_fraction = 0.5 ", "post_peak_fraction = 0.8 #");
    let p_c = 10e6;
    let run = |name: &str, extra: &str| {
        let case = dir.path().join(format!("{name}.toml"));
        let text = base.replace(
            "platen_friction = 0.5 ",
            &format!("platen_friction = 0.5\n{extra}\n#"),
        );
        std::fs::write(&case, text).expect("write");
        let out = dir.path().join(name);
        let s = run_summary(&case, &["--element-size", "5e-3"], &out);
        (s, series(&out))
    };
    let ((free, _), (confined, rows)) = std::thread::scope(|s| {
        let a = s.spawn(|| run("free", ""));
        let b = s.spawn(|| run("confined", &format!("confining_pressure = {p_c:e}")));
        (a.join().expect("free"), b.join().expect("confined"))
    });
    let num = |s: &serde_json::Value, k: &str| s[k].as_f64().unwrap_or(f64::NAN);
    let c = &confined["confined"];
    // the hydrostatic stage, sample by sample
    let t_h = num(c, "hydrostatic_end_time_s");
    let mut held: f64 = 0.0;
    let mut prev_sigma = f64::NAN;
    for (i, r) in rows.iter().enumerate() {
        let p = r["confining_pressure_pa"];
        if i > 0 {
            // set at the sample before from its axial stress; p_c from the stage's end on
            let want = held.max(prev_sigma).min(p_c);
            assert_eq!(p, want, "row {i} at t = {:e}", r["time_s"]);
            if r["time_s"] > t_h * (1.0 + 1e-12) {
                assert_eq!(p, p_c, "row {i} after the stage");
            }
            held = p;
        }
        assert_eq!(
            r["deviatoric_stress_pa"],
            r["axial_stress_pa"] - p,
            "row {i}"
        );
        prev_sigma = r["axial_stress_pa"];
    }
    let (e, nu, hgt, v) = (55e9, 0.15, 0.12, 0.1);
    let t_want = (1.0 - nu) * p_c / e * hgt / v;
    eprintln!("hydrostatic stage to {t_h:e} s, (1 - nu) p H / (E v) = {t_want:e} s");
    assert!(
        (t_h - t_want).abs() < 0.15 * t_want,
        "{t_h:e} vs {t_want:e}"
    );
    // the stop and the deviatoric peak
    assert_eq!(confined["stop_reason"], "post_peak");
    assert_eq!(free["stop_reason"], "post_peak");
    assert_eq!(num(c, "confining_pressure_pa"), p_c);
    let (q, peak) = (
        num(c, "peak_deviatoric_stress_pa"),
        num(&confined, "peak_axial_stress_pa"),
    );
    assert!((q - (peak - p_c)).abs() < 1e-6 * peak, "{q:e} {peak:e}");
    let free_peak = num(&free, "peak_axial_stress_pa");
    assert_eq!(
        num(&free["confined"], "peak_deviatoric_stress_pa"),
        free_peak
    );
    assert_eq!(num(&free["confined"], "confining_pressure_pa"), 0.0);
    assert!(free["confined"]["hydrostatic_end_time_s"].is_null());
    eprintln!(
        "peak unconfined {:.1} MPa, at 10 MPa {:.1} MPa (q = {:.1} MPa); balance {:.1e}",
        free_peak / 1e6,
        peak / 1e6,
        q / 1e6,
        num(&confined, "energy_balance_error")
    );
    assert!(peak > free_peak + p_c, "{free_peak:e} {peak:e}");
    assert!(
        peak < free_peak + 3.7 * p_c + 10e6,
        "{free_peak:e} {peak:e}"
    );
    assert!(num(&confined, "energy_balance_error") < 1e-2);
    // where the first joints broke: inside the specimen, in time order
    let breaks = c["first_breaks"].as_array().expect("first_breaks");
    assert!(!breaks.is_empty());
    let mut t_prev = 0.0;
    for b in breaks {
        let (t, x, y) = (num(b, "time_s"), num(b, "x_m"), num(b, "y_m"));
        assert!(t >= t_prev && (0.0..=0.06).contains(&x) && (0.0..=0.12).contains(&y));
        t_prev = t;
    }
}
