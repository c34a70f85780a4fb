//! Plane strain beside plane stress (`geometry.plane`): the same block under frictionless
//! platens in the elastic range, its apparent modulus and its lateral contraction against
//! the closed forms of each idealisation.

use fdem::setup::case::{Case, Plane};
use fdem::Solver;

use crate::common::{granite_case, mean_displacement, ramp_and_hold, settling};

/// The apparent modulus (axial stress over axial strain) and the lateral over the axial
/// strain of a 40 x 80 mm block at h = 2 mm, frictionless platens, loaded to 1 MPa and
/// held (mass damping of the first mode: the block settles).
fn elastic_block(plane: Plane) -> (f64, f64) {
    let (w, hgt, h) = (0.04, 0.08, 2e-3);
    let mut case = settling(granite_case(w, hgt, h), hgt);
    case.geometry.plane = plane;
    case.validate().expect("the block is valid");
    let mut s = Solver::new(&case).expect("solver");
    ramp_and_hold(&mut s, 1e6 / case.material.youngs_modulus, hgt);
    let u = |d, at| mean_displacement(&s, d, at);
    let axial = (u(1, 0.5 * hgt) - u(1, -0.5 * hgt)) / hgt;
    let lateral = (u(0, 0.5 * w) - u(0, -0.5 * w)) / w;
    (s.observables().axial_stress / -axial, lateral / axial)
}

/// Plane stress: E and -nu. Plane strain: E / (1 - nu^2) and -nu / (1 - nu). Each
/// within 1.5 % of its closed form (the joints' compliance is compensated to about that
/// on this mesh), and the ratio of the two moduli 1 / (1 - nu^2) within 0.5 % (the mesh's
/// departure divides out).
#[test]
fn plane_strain_stiffens_by_one_over_one_minus_nu_squared() {
    let case = granite_case(0.04, 0.08, 2e-3);
    let (e, nu) = (case.material.youngs_modulus, case.material.poissons_ratio);
    let (e_stress, r_stress) = elastic_block(Plane::Stress);
    let (e_strain, r_strain) = elastic_block(Plane::Strain);
    let report = format!(
        "plane stress: E {:.3} GPa (closed form {:.3}), lateral/axial {:.4} ({:.4}); plane \
         strain: E {:.3} GPa ({:.3}), lateral/axial {:.4} ({:.4}); ratio {:.5} ({:.5})",
        e_stress / 1e9,
        e / 1e9,
        r_stress,
        -nu,
        e_strain / 1e9,
        e / (1.0 - nu * nu) / 1e9,
        r_strain,
        -nu / (1.0 - nu),
        e_strain / e_stress,
        1.0 / (1.0 - nu * nu)
    );
    eprintln!("{report}");
    assert!((e_stress / e - 1.0).abs() < 0.015, "{report}");
    assert!(
        (e_strain * (1.0 - nu * nu) / e - 1.0).abs() < 0.015,
        "{report}"
    );
    assert!(
        (e_strain / e_stress * (1.0 - nu * nu) - 1.0).abs() < 0.005,
        "{report}"
    );
    assert!((r_stress / -nu - 1.0).abs() < 0.05, "{report}");
    assert!(
        (r_strain / (-nu / (1.0 - nu)) - 1.0).abs() < 0.05,
        "{report}"
    );
}

/// The key reads and is written only when it is not the default (old cases keep their
/// fingerprints); an unknown value is refused by name.
#[test]
fn the_plane_key_reads_and_refuses_by_name() {
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/cases/ucs.toml"))
        .expect("ucs.toml");
    let stress = Case::from_toml_str(&base, "ucs.toml").expect("ucs");
    assert_eq!(stress.geometry.plane, Plane::Stress);
    assert!(!serde_json::to_string(&stress)
        .expect("json")
        .contains("plane"));
    let strain_text = base.replace("[geometry]", "[geometry]\nplane = \"strain\"");
    let strain = Case::from_toml_str(&strain_text, "ucs.toml").expect("strain");
    assert_eq!(strain.geometry.plane, Plane::Strain);
    assert!(serde_json::to_string(&strain)
        .expect("json")
        .contains("\"plane\":\"strain\""));
    let bad = base.replace("[geometry]", "[geometry]\nplane = \"shell\"");
    let e = Case::from_toml_str(&bad, "ucs.toml")
        .expect_err("shell")
        .to_string();
    assert!(e.contains("geometry.plane") && e.contains("shell"), "{e}");
}
