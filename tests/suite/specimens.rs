//! Any specimen: polygon outlines, holes and flaws along paths. Kirsch's plate with a hole
//! under frictionless platens against the closed form, and the new keys' bad inputs each
//! refused by name.

use fdem::setup::case::Case;
use fdem::setup::plane;
use fdem::Solver;

use crate::common::{granite_case, mean_displacement, ramp_and_hold, settling};

// ---------------------------------------------------------------- Kirsch

/// Kirsch's stresses (sxx, syy, sxy) at `p` around a hole of radius `a` at the origin in
/// an infinite plate under a uniaxial far-field stress `s` along y (tension positive).
/// In polar coordinates with theta from the load axis y: s_rr = s/2 (1 - a2/r2) + s/2 (1 -
/// 4 a2/r2 + 3 a4/r4) cos 2 theta, s_tt = s/2 (1 + a2/r2) - s/2 (1 + 3 a4/r4) cos 2 theta,
/// s_rt = -s/2 (1 + 2 a2/r2 - 3 a4/r4) sin 2 theta; at the springline (theta = 90 deg,
/// on the x axis) s_tt = 3 s, at the crown (theta = 0, on the y axis) s_tt = -s.
fn kirsch(p: [f64; 2], a: f64, s: f64) -> [f64; 3] {
    let r = p[0].hypot(p[1]);
    // theta measured from the y axis (the load), towards x
    let th = p[0].atan2(p[1]);
    let (q2, q4) = ((a / r).powi(2), (a / r).powi(4));
    let (c2, s2) = ((2.0 * th).cos(), (2.0 * th).sin());
    let srr = 0.5 * s * (1.0 - q2) + 0.5 * s * (1.0 - 4.0 * q2 + 3.0 * q4) * c2;
    let stt = 0.5 * s * (1.0 + q2) - 0.5 * s * (1.0 + 3.0 * q4) * c2;
    let srt = -0.5 * s * (1.0 + 2.0 * q2 - 3.0 * q4) * s2;
    // the radial unit vector e_r = (sin th, cos th), e_t = (cos th, -sin th)
    let (er, et) = ([th.sin(), th.cos()], [th.cos(), -th.sin()]);
    let comp = |i: usize, j: usize| {
        srr * er[i] * er[j] + stt * et[i] * et[j] + srt * (er[i] * et[j] + et[i] * er[j])
    };
    [comp(0, 0), comp(1, 1), comp(0, 1)]
}

/// Heywood's gross-section concentration factor of a central hole of diameter d in a strip
/// of width W under tension: K_tg = (2 + (1 - d/W)^3) / (1 - d/W) (within about 1 % of
/// Howland's series for d/W <= 0.5; Pilkey & Pilkey, Peterson's Stress Concentration
/// Factors, chart 4.1).
fn heywood(d_over_w: f64) -> f64 {
    let k = 1.0 - d_over_w;
    (2.0 + k * k * k) / k
}

struct Kirsch {
    /// hoop stress at the springline / nominal stress (gross section)
    springline: f64,
    /// hoop stress at the crown / nominal stress (Kirsch: -1)
    crown: f64,
    triangles: usize,
}

/// A `w` x 160 mm plate with a central hole of radius 8 mm (d/W = 0.2 at w = 80 mm)
/// compressed between frictionless platens to 1 MPa and held until at rest, meshed at `h`.
/// Each concentration
/// is the factor that fits the triangles' stress near the hole (centroids within 1.5 a of
/// the centre, within 25 degrees of the springline or the crown) to Kirsch's field of the
/// measured nominal stress, by least squares: the field's shape extrapolates the
/// constant-strain triangles' stresses to the hole's edge.
fn kirsch_plate_of(w: f64, h: f64) -> Kirsch {
    let (hgt, a) = (0.16, 0.008);
    let mut case = granite_case(w, hgt, h);
    case.geometry.holes = vec![fdem::setup::case::Hole {
        polygon: None,
        circle: Some(fdem::setup::case::Circle {
            centre: [0.0, 0.0],
            radius: a,
        }),
    }];
    let (e, rho) = (case.material.youngs_modulus, case.material.density);
    case.material.damping_ratio = 0.3;
    case.material.mass_damping = std::f64::consts::PI * (e / rho).sqrt() / (2.0 * hgt);
    case.loading.platen_friction = 0.0;
    case.solver.platen_penalty = 10.0 * case.material.contact_penalty;
    case.validate().expect("the Kirsch case is valid");
    let mut s = Solver::new(&case).expect("solver");
    // a ramp to 1 MPa nominal (the platens' compliance included by measuring the force)
    let t_ramp = 1.5e-4;
    let strain = 1e6 / e;
    s.set_inputs(strain * hgt / t_ramp, 0.0).expect("inputs");
    s.advance_to(t_ramp).expect("ramp");
    s.set_inputs(0.0, 0.0).expect("hold");
    s.advance_to(t_ramp + 2e-4).expect("hold");
    let obs = s.observables();
    let nominal = -obs.axial_stress;
    assert!(obs.broken.total() == 0, "a joint broke: {:?}", obs.broken);
    let sigma = s.triangle_stresses();
    let model = s.model();
    let (mut num_s, mut den_s, mut num_c, mut den_c) = (0.0, 0.0, 0.0, 0.0);
    for (t, st) in sigma.iter().enumerate() {
        let c = (0..3).fold([0.0; 2], |c, k| {
            let x = model.x0[3 * t + k];
            [c[0] + x[0] / 3.0, c[1] + x[1] / 3.0]
        });
        let r = c[0].hypot(c[1]);
        if r > 1.5 * a {
            continue;
        }
        let k = kirsch(c, a, nominal);
        let from_x = c[1].atan2(c[0].abs()).abs().to_degrees();
        if from_x < 25.0 {
            // springline: the hoop stress is syy
            num_s += st[1] * k[1];
            den_s += k[1] * k[1];
        } else if from_x > 65.0 {
            // crown: the hoop stress is sxx
            num_c += st[0] * k[0];
            den_c += k[0] * k[0];
        }
    }
    let (fit_s, fit_c) = (num_s / den_s, num_c / den_c);
    Kirsch {
        springline: 3.0 * fit_s,
        crown: -fit_c,
        triangles: model.n_triangles(),
    }
}

#[test]
fn kirsch_plate_with_a_hole() {
    let kt = heywood(0.2);
    let coarse = kirsch_plate_of(0.08, 3.2e-3);
    let fine = kirsch_plate_of(0.08, 1.6e-3);
    let wide = kirsch_plate_of(0.16, 3.2e-3);
    let err = |k: &Kirsch| k.springline / kt - 1.0;
    for (w, h, k) in [(80, 3.2, &coarse), (80, 1.6, &fine), (160, 3.2, &wide)] {
        eprintln!(
            "Kirsch W = {w} mm, h = {h} mm ({} triangles): springline {:.3} (Heywood \
             {:.3}), crown {:.3} (Kirsch's infinite plate -1)",
            k.triangles,
            k.springline,
            heywood(16.0 / w as f64),
            k.crown
        );
    }
    // at 3.2 mm (a = 2.5 h, 16 sides) within 5 %, at 1.6 mm within 3 %, and closer
    // (measured: -3.4 % and -1.3 %)
    assert!(err(&coarse).abs() < 0.05, "coarse {}", coarse.springline);
    assert!(err(&fine).abs() < 0.03, "fine {}", fine.springline);
    assert!(err(&fine).abs() < err(&coarse).abs());
    let wide_err = wide.springline / heywood(0.1) - 1.0;
    assert!(wide_err.abs() < 0.05, "wide {}", wide.springline);
    // the crown's tension: the finite width raises it above Kirsch's sigma at d/W = 0.2
    // (measured: 1.13 and 1.18 sigma at 3.2 and 1.6 mm, 1.17-1.18 at 2.5 and 1.25 mm; 0.99
    // at d/W = 0.1 and 0.97 at 0.05), and it comes to Kirsch's within 5 % at d/W = 0.1
    for k in [&coarse, &fine] {
        assert!(k.crown < -1.0 && k.crown > -1.3, "crown {}", k.crown);
    }
    assert!(
        (wide.crown + 1.0).abs() < 0.05,
        "crown at d/W = 0.1: {}",
        wide.crown
    );
}

#[test]
fn kirsch_closed_form_is_kirsch() {
    // the closed form itself: 3 s at the springline, -s at the crown, s far away
    let a = 0.01;
    let at = |p: [f64; 2]| kirsch(p, a, 1.0);
    assert!((at([a, 0.0])[1] - 3.0).abs() < 1e-12);
    assert!((at([0.0, a])[0] + 1.0).abs() < 1e-12);
    let far = at([30.0, 40.0]);
    assert!((far[1] - 1.0).abs() < 1e-6 && far[0].abs() < 1e-6 && far[2].abs() < 1e-6);
    // free edge: the traction on the hole is zero at any angle
    for deg in [10.0f64, 37.0, 71.0] {
        let t = deg.to_radians();
        let n = [t.cos(), t.sin()];
        let s = at([a * n[0], a * n[1]]);
        let tr = [s[0] * n[0] + s[2] * n[1], s[2] * n[0] + s[1] * n[1]];
        assert!(tr[0].abs() < 1e-12 && tr[1].abs() < 1e-12, "{tr:?}");
    }
    assert!((heywood(0.0) - 3.0).abs() < 1e-12);
}

// ---------------------------------------------------------------- bad inputs

/// A valid polygon specimen with a circular and a triangular hole, a bent closed flaw and
/// a straight slot; the bad inputs below are edits of it.
const POLY: &str = r#"title = "polygon"

[material]
youngs_modulus = 55e9
poissons_ratio = 0.15
density = 2650.0
tensile_strength = 9.2e6
cohesion = 55.4e6
friction_angle_deg = 35.0
fracture_energy_i = 30.0
fracture_energy_ii = 300.0
joint_penalty = 5.5e11
contact_penalty = 5.5e11
damping_ratio = 0.5
rock_friction = 0.6

[geometry]
shape = "polygon"
outline = [[-0.04, -0.08], [0.04, -0.08], [0.04, 0.08], [-0.04, 0.08]]

[[geometry.holes]]
circle = { centre = [0.0, 0.0], radius = 0.01 }

[[geometry.holes]]
polygon = [[0.01, 0.04], [0.03, 0.04], [0.02, 0.06]]

[[geometry.flaws]]
path = [[-0.02, -0.04], [-0.01, -0.03], [0.0, -0.04]]

[[geometry.flaws]]
centre = [0.0, -0.06]
length = 0.02
angle_deg = 30.0
aperture = 1e-3

[mesh]
element_size = 4e-3

[loading]
platen_velocity = 0.1
platen_friction = 0.5

[loading.stop]
end_axial_strain = 0.01
"#;

#[test]
fn the_polygon_case_loads_and_meshes() {
    let case = Case::from_toml_str(POLY, "poly.toml").expect("valid");
    let g = &case.geometry;
    assert_eq!((g.specimen_width(), g.specimen_height()), (0.08, 0.16));
    assert_eq!(g.platen_lines(), (0.08, -0.08));
    let mesh = fdem::setup::mesh::mesh_geometry(g, case.mesh.element_size).expect("mesh");
    let area: f64 = mesh
        .triangles
        .iter()
        .map(|t| plane::signed_area(&t.map(|v| mesh.vertices[v as usize])))
        .sum();
    let sides = plane::circle_sides(0.01, 4e-3) as f64;
    let circle = 0.5 * sides * 1e-4 * (2.0 * std::f64::consts::PI / sides).sin();
    let expected = 0.08 * 0.16 - circle - 0.5 * 0.02 * 0.02 - 0.02 * 1e-3;
    assert!((area / expected - 1.0).abs() < 1e-9, "{area} vs {expected}");
    // the serialised case reads back as itself
    let back: Case = toml::from_str(&toml::to_string(&case).expect("toml")).expect("reads");
    assert_eq!(back, case);
}

/// A bad edit of [`POLY`]: its name, the replacements, the key named, a phrase of the
/// message.
type Bad = (
    &'static str,
    &'static [(&'static str, &'static str)],
    &'static str,
    &'static str,
);

#[rustfmt::skip]
const BAD: &[Bad] = &[
    ("self-intersecting outline",
        &[("[0.04, 0.08], [-0.04, 0.08]]", "[-0.04, 0.08], [0.04, 0.08]]")],
        "geometry.outline", "crosses itself"),
    ("outline of two points",
        &[("outline = [[-0.04, -0.08], [0.04, -0.08], [0.04, 0.08], [-0.04, 0.08]]",
           "outline = [[-0.04, -0.08], [0.04, -0.08]]")],
        "geometry.outline", "at least 3 points"),
    ("polygon without outline",
        &[("outline = [[-0.04, -0.08], [0.04, -0.08], [0.04, 0.08], [-0.04, 0.08]]\n", "")],
        "geometry.outline", "required for shape = \"polygon\""),
    ("polygon with width",
        &[("shape = \"polygon\"", "shape = \"polygon\"\nwidth = 0.08")],
        "geometry.width", "not used by shape = \"polygon\""),
    ("rectangle with outline",
        &[("shape = \"polygon\"", "shape = \"rectangle\"\nwidth = 0.08\nheight = 0.16")],
        "geometry.outline", "not used by shape = \"rectangle\""),
    ("hole outside the outline",
        &[("centre = [0.0, 0.0], radius = 0.01", "centre = [0.035, 0.0], radius = 0.01")],
        "geometry.holes[0]", "inside the specimen"),
    ("holes overlapping",
        &[("[[0.01, 0.04], [0.03, 0.04], [0.02, 0.06]]", "[[0.0, 0.0], [0.03, 0.0], [0.02, 0.02]]")],
        "geometry.holes[1]", "overlaps geometry.holes[0]"),
    ("hole inside a hole",
        &[("[[0.01, 0.04], [0.03, 0.04], [0.02, 0.06]]", "[[0.0, 0.0], [0.003, 0.0], [0.002, 0.002]]")],
        "geometry.holes[1]", "overlaps geometry.holes[0]"),
    ("hole with a polygon and a circle",
        &[("circle = { centre = [0.0, 0.0], radius = 0.01 }",
           "circle = { centre = [0.0, 0.0], radius = 0.01 }\npolygon = [[0.0, 0.0], [0.001, 0.0], [0.0, 0.001]]")],
        "geometry.holes[0]", "exactly one of"),
    ("hole radius negative",
        &[("radius = 0.01", "radius = -0.01")],
        "geometry.holes[0].circle.radius", "must be positive"),
    ("unknown key in a hole",
        &[("circle = { centre = [0.0, 0.0], radius = 0.01 }", "square = 1")],
        "geometry.holes[0].square", "unknown field"),
    ("flaw path leaving the specimen",
        &[("path = [[-0.02, -0.04], [-0.01, -0.03], [0.0, -0.04]]",
           "path = [[-0.02, -0.04], [-0.01, -0.03], [0.05, -0.04]]")],
        "geometry.flaws[0]", "inside the specimen"),
    ("flaw path into a hole",
        &[("path = [[-0.02, -0.04], [-0.01, -0.03], [0.0, -0.04]]",
           "path = [[-0.02, -0.04], [-0.01, -0.03], [0.0, -0.005]]")],
        "geometry.flaws[0]", "meets geometry.holes[0]"),
    ("flaw path crossing itself",
        &[("path = [[-0.02, -0.04], [-0.01, -0.03], [0.0, -0.04]]",
           "path = [[-0.02, -0.04], [-0.01, -0.03], [-0.01, -0.045], [-0.02, -0.03]]")],
        "geometry.flaws[0].path", "crosses itself"),
    ("flaw path of one point",
        &[("path = [[-0.02, -0.04], [-0.01, -0.03], [0.0, -0.04]]", "path = [[-0.02, -0.04]]")],
        "geometry.flaws[0].path", "at least 2 points"),
    ("flaw with a path and a centre",
        &[("path = [[-0.02, -0.04], [-0.01, -0.03], [0.0, -0.04]]",
           "path = [[-0.02, -0.04], [-0.01, -0.03], [0.0, -0.04]]\ncentre = [0.0, 0.0]")],
        "geometry.flaws[0].centre", "not used by a flaw with a path"),
    ("straight flaw without a length",
        &[("length = 0.02\n", "")],
        "geometry.flaws[1].length", "required for a straight flaw"),
    ("slot too wide for its bend",
        &[("path = [[-0.02, -0.04], [-0.01, -0.03], [0.0, -0.04]]",
           "path = [[-0.02, -0.04], [-0.01, -0.04], [-0.01, -0.039], [-0.02, -0.039]]\naperture = 2e-3")],
        "geometry.flaws[0].aperture", "cross itself"),
    ("hole in the notch of an L",
        &[("outline = [[-0.04, -0.08], [0.04, -0.08], [0.04, 0.08], [-0.04, 0.08]]",
           "outline = [[-0.04, -0.08], [0.04, -0.08], [0.04, -0.05], [-0.03, -0.05], [-0.03, 0.08], [-0.04, 0.08]]")],
        "geometry.holes[0]", "inside the specimen"),
];

#[test]
fn bad_specimens_are_refused_by_name() {
    let mut failures = Vec::new();
    for &(name, edits, key, also) in BAD {
        let mut text = POLY.to_string();
        for (from, to) in edits {
            assert!(text.contains(from), "{name}: {from:?} not in the base case");
            text = text.replacen(from, to, 1);
        }
        match Case::from_toml_str(&text, "bad.toml") {
            Ok(_) => failures.push(format!("{name}: accepted")),
            Err(e) => {
                let msg = e.to_string();
                let ok = e.key() == Some(key) && msg.contains(also) && e.line().is_some();
                if !ok {
                    failures.push(format!(
                        "{name}: key {:?}, line {:?}, message {msg}",
                        e.key(),
                        e.line()
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

// ---------------------------------------------------------------- layers

/// The apparent modulus of a 40 x 80 mm specimen (h = 2 mm) between frictionless platens,
/// loaded to 1 MPa and held at rest, with a region of `soft` (E / 2, its own joint
/// penalty 10 E / 2) over `half`: the strain from the mean displacement of the top and
/// bottom nodes, the stress from the platen force over the width.
fn layered_modulus(half: Option<[[f64; 2]; 4]>) -> f64 {
    let (w, hgt, h) = (0.04, 0.08, 2e-3);
    let mut case = settling(granite_case(w, hgt, h), hgt);
    let e = case.material.youngs_modulus;
    if let Some(poly) = half {
        let mut soft = case.material.clone();
        soft.youngs_modulus = 0.5 * e;
        soft.joint_penalty = 0.5 * case.material.joint_penalty;
        case.materials.insert("soft".into(), soft);
        case.geometry.regions = vec![fdem::setup::case::Region {
            material: "soft".into(),
            polygon: poly.to_vec(),
        }];
    }
    case.validate().expect("the layered case is valid");
    let mut s = Solver::new(&case).expect("solver");
    ramp_and_hold(&mut s, 1e6 / e, hgt);
    let strain = (mean_displacement(&s, 1, -0.5 * hgt) - mean_displacement(&s, 1, 0.5 * hgt)) / hgt;
    s.observables().axial_stress / strain
}

#[test]
fn layers_in_series_and_side_by_side() {
    let e = 55e9;
    let whole = layered_modulus(None);
    // the upper half soft: in series along the load (a band past the outline, cut by it)
    let series = layered_modulus(Some([
        [-0.03, 0.0],
        [0.03, 0.0],
        [0.03, 0.05],
        [-0.03, 0.05],
    ]));
    // the right half soft: side by side along the load
    let side = layered_modulus(Some([
        [0.0, -0.05],
        [0.03, -0.05],
        [0.03, 0.05],
        [0.0, 0.05],
    ]));
    let reuss = 1.0 / (0.5 / e + 0.5 / (0.5 * e));
    let voigt = 0.5 * (e + 0.5 * e);
    eprintln!(
        "layers: one material {:.2} GPa (E {:.2}); in series {:.2} GPa (Reuss {:.2}, error \
         {:+.2} %, {:+.2} % against the one material's ratio); side by side {:.2} GPa (Voigt \
         {:.2}, error {:+.2} %, {:+.2} %)",
        whole / 1e9,
        e / 1e9,
        series / 1e9,
        reuss / 1e9,
        100.0 * (series / reuss - 1.0),
        100.0 * (series / whole / (reuss / e) - 1.0),
        side / 1e9,
        voigt / 1e9,
        100.0 * (side / voigt - 1.0),
        100.0 * (side / whole / (voigt / e) - 1.0),
    );
    // each within 3 % of its closed form, and within 1.5 % once the one material's own
    // departure from E (the joints' compliance left over) is divided out
    assert!((series / reuss - 1.0).abs() < 0.03, "series {series:e}");
    assert!((side / voigt - 1.0).abs() < 0.03, "side by side {side:e}");
    assert!((series / whole / (reuss / e) - 1.0).abs() < 0.015);
    assert!((side / whole / (voigt / e) - 1.0).abs() < 0.015);
}

#[test]
fn bad_materials_are_refused_by_name() {
    // POLY's [material] block as a named material, with an edit
    let block = |name: &str, edit: (&str, &str)| {
        let start = POLY.find("[material]").expect("material");
        let end = POLY.find("[geometry]").expect("geometry");
        POLY[start..end]
            .replace("[material]", &format!("[materials.{name}]"))
            .replacen(edit.0, edit.1, 1)
    };
    let region = |material: &str| {
        format!(
            "[[geometry.regions]]\nmaterial = \"{material}\"\npolygon = [[-0.05, 0.065], \
             [0.05, 0.065], [0.05, 0.075], [-0.05, 0.075]]\n\n"
        )
    };
    let with = |materials: String, regions: String, interfaces: &str| {
        let text = POLY.replacen("[geometry]", &format!("{materials}[geometry]"), 1);
        let text = text.replacen("[mesh]", &format!("{regions}[mesh]"), 1);
        format!("{text}{interfaces}")
    };
    let vein = block("vein", ("", ""));
    let cases: Vec<(&str, String, &str, &str)> = vec![
        (
            "a region of an unknown material",
            with(String::new(), region("vein"), ""),
            "geometry.regions[0].material",
            "names no material",
        ),
        (
            "a material named default",
            with(block("default", ("", "")), String::new(), ""),
            "materials.default",
            "reserved",
        ),
        (
            "a material with its own contact penalty",
            with(
                block(
                    "vein",
                    ("contact_penalty = 5.5e11", "contact_penalty = 1e11"),
                ),
                region("vein"),
                "",
            ),
            "materials.vein.contact_penalty",
            "one for the whole specimen",
        ),
        (
            "a material's negative modulus",
            with(
                block("vein", ("youngs_modulus = 55e9", "youngs_modulus = -1")),
                region("vein"),
                "",
            ),
            "materials.vein.youngs_modulus",
            "positive",
        ),
        (
            "an interface of an unknown material",
            with(
                vein.clone(),
                region("vein"),
                "\n[[interfaces]]\nbetween = [\"default\", \"dyke\"]\n",
            ),
            "interfaces[0].between",
            "no material",
        ),
        (
            "an interface's negative strength",
            with(
                vein.clone(),
                region("vein"),
                "\n[[interfaces]]\nbetween = [\"default\", \"vein\"]\ntensile_strength = -1\n",
            ),
            "interfaces[0].tensile_strength",
            "positive",
        ),
        (
            "regions overlapping",
            with(
                vein.clone(),
                format!("{}{}", region("vein"), region("vein")),
                "",
            ),
            "geometry.regions[1]",
            "overlaps or touches geometry.regions[0]",
        ),
        (
            "a region across a hole",
            with(
                vein.clone(),
                "[[geometry.regions]]\nmaterial = \"vein\"\npolygon = [[-0.05, -0.005], \
                 [0.05, -0.005], [0.05, 0.005], [-0.05, 0.005]]\n\n"
                    .to_string(),
                "",
            ),
            "geometry.regions[0]",
            "geometry.holes[0]",
        ),
    ];
    let mut failures = Vec::new();
    for (name, text, key, also) in &cases {
        match Case::from_toml_str(text, "bad.toml") {
            Ok(_) => failures.push(format!("{name}: accepted")),
            Err(e) => {
                let msg = e.to_string();
                if !(e.key() == Some(*key) && msg.contains(also)) {
                    failures.push(format!("{name}: key {:?}, message {msg}", e.key()));
                }
            }
        }
    }
    // and the good one loads, meshes and builds, its band's triangles the vein's
    let good = with(
        vein,
        region("vein"),
        "\n[[interfaces]]\nbetween = [\"vein\", \"default\"]\ncohesion = 20e6\n",
    );
    let case = Case::from_toml_str(&good, "good.toml").expect("valid");
    let s = Solver::new(&case).expect("solver");
    let m = s.model();
    assert_eq!(m.material_names, ["default", "vein"]);
    let in_band = (0..m.n_triangles())
        .filter(|&t| m.tri_material[t] == 1)
        .count();
    assert!(in_band > 0 && in_band < m.n_triangles());
    assert!(m.joint_interface.contains(&1));
    let interface_law =
        m.joint_law_of(m.joint_interface.iter().position(|&k| k == 1).expect("one"));
    assert_eq!(interface_law.cohesion, 20e6);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn fdem_mesh_prints_each_materials_share() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_fdem"))
        .args([
            "mesh",
            "cases/gallery/layered.toml",
            "--element-size",
            "4e-3",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("fdem runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let m = &v["materials"];
    let area = |n: &str| m[n]["area_m2"].as_f64().expect("area");
    // the two materials tile the 60 x 120 mm specimen; the seven 6 mm layers at 30
    // degrees cover about a third of it (a band's area is its width times its chord)
    assert!((area("default") + area("shale") - 0.06 * 0.12).abs() < 1e-12);
    let share = area("shale") / (0.06 * 0.12);
    assert!((0.3..0.37).contains(&share), "shale share {share}");
    assert!(v["interface_joints"].as_u64().expect("count") > 0);
    assert!(m["shale"]["triangles"].as_u64().expect("count") > 0);
}

#[test]
fn an_interface_takes_the_weaker_law_term_by_term_unless_told() {
    let mut case = granite_case(0.04, 0.08, 4e-3);
    let mut vein = case.material.clone();
    vein.tensile_strength = 3e6; // weaker in tension
    vein.cohesion = 80e6; // stronger in shear
    vein.friction_angle_deg = 40.0;
    vein.fracture_energy_i = 50.0;
    vein.joint_penalty = 2e11;
    case.materials.insert("vein".into(), vein);
    let v = case.interface_values(0, 1);
    assert_eq!(v.tensile_strength, 3e6);
    assert_eq!(v.cohesion, case.material.cohesion);
    assert_eq!(v.friction_angle_deg, 35.0);
    assert_eq!(v.fracture_energy_i, 30.0);
    assert_eq!(v.fracture_energy_ii, 300.0);
    assert_eq!(v.joint_penalty, 2e11);
    assert_eq!(case.interface_values(1, 0), v);
    // an entry sets what it gives, in either order of the pair; the rest stays the weaker
    case.interfaces.push(fdem::setup::case::Interface {
        between: ["vein".into(), "default".into()],
        tensile_strength: Some(1e6),
        cohesion: None,
        friction_angle_deg: Some(20.0),
        fracture_energy_i: None,
        fracture_energy_ii: None,
    });
    let w = case.interface_values(0, 1);
    assert_eq!((w.tensile_strength, w.friction_angle_deg), (1e6, 20.0));
    assert_eq!(w.cohesion, case.material.cohesion);
    assert_eq!(case.interface_values(1, 1).cohesion, 80e6);
}
