//! Case files: the shipped cases load, and bad inputs are refused with the key and line.

use std::path::PathBuf;

use fdem::setup::case::*;

fn case_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("cases")
        .join(name)
}

/// A valid case with two flaws; the bad inputs below are edits of it.
const BASE: &str = r#"title = "test"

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
shape = "rectangle"
width = 0.06
height = 0.12

[[geometry.flaws]]
centre = [0.0, 0.0]
length = 0.02
angle_deg = 0.0

[[geometry.flaws]]
centre = [0.0, 0.03]
length = 0.02
angle_deg = 45.0
aperture = 1e-3

[mesh]
element_size = 1e-3

[loading]
platen_velocity = 0.1
platen_friction = 0.5

[loading.stop]
post_peak_fraction = 0.5
end_axial_strain = 0.01
"#;

/// [`BASE`] with a loading schedule of two entries (after its `[loading.stop]` table).
fn scheduled() -> String {
    format!(
        "{BASE}
[[loading.schedule]]
time = 2e-4
platen_velocity = 0.2

[[loading.schedule]]
time = 3e-4
platen_friction = 0.3
"
    )
}

/// Replace the `n`-th (0-based) occurrence of `from` in `text` by `to`.
fn replace_nth(text: &str, from: &str, to: &str, n: usize) -> String {
    let (start, _) = text
        .match_indices(from)
        .nth(n)
        .unwrap_or_else(|| panic!("`{from}` occurs fewer than {} times", n + 1));
    format!("{}{}{}", &text[..start], to, &text[start + from.len()..])
}

fn replace(text: &str, from: &str, to: &str) -> String {
    replace_nth(text, from, to, 0)
}

/// 1-based line of the `n`-th (0-based) line of `text` that starts with `marker`.
fn line_starting(text: &str, marker: &str, n: usize) -> usize {
    text.lines()
        .enumerate()
        .filter(|(_, l)| l.trim_start().starts_with(marker))
        .nth(n)
        .map(|(i, _)| i + 1)
        .unwrap_or_else(|| panic!("no line {n} starting with `{marker}`"))
}

#[test]
fn shipped_cases_load_and_validate() {
    for name in ["ucs.toml", "brazilian.toml"] {
        let case = Case::load(&case_path(name)).unwrap_or_else(|e| panic!("{e}"));
        case.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
        case.check_fracture_energies(case.mesh.element_size)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(!case.title.is_empty(), "{name} has a title");
    }
    let ucs = Case::load(&case_path("ucs.toml")).expect("ucs.toml loads");
    assert_eq!(
        ucs.geometry.outline(),
        Outline::Rectangle {
            width: 0.06,
            height: 0.12
        }
    );
    assert_eq!(ucs.geometry.specimen_height(), 0.12);
    assert_eq!(ucs.geometry.specimen_width(), 0.06);
    assert!(ucs.geometry.flaws.is_empty());
    assert_eq!(ucs.material.youngs_modulus, 55e9);
    assert_eq!(
        ucs.material.joint_penalty,
        10.0 * ucs.material.youngs_modulus
    );
    assert_eq!(ucs.loading.stop.post_peak_fraction, Some(0.5));
    assert_eq!(ucs.loading.stop.end_axial_strain, Some(0.01));
    assert_eq!(ucs.loading.stop.end_time, None);
    assert_eq!(
        ucs.solver,
        SolverSpec {
            platen_penalty: 10.0 * ucs.material.youngs_modulus,
            ..SolverSpec::default()
        }
    );

    let bd = Case::load(&case_path("brazilian.toml")).expect("brazilian.toml loads");
    assert_eq!(bd.geometry.outline(), Outline::Disc { radius: 0.0254 });
    // the flattened disc (Wang et al. 2004), 2 alpha = 20 deg: height 2 R cos(alpha)
    assert_eq!(bd.geometry.flat_angle_deg, Some(20.0));
    assert!(
        (bd.geometry.specimen_height() - 2.0 * 0.0254 * 10f64.to_radians().cos()).abs() < 1e-15
    );
    assert_eq!(bd.loading.stop.end_axial_strain, Some(0.002));
    assert_eq!(bd.material, ucs.material, "both cases use the same rock");
}

#[test]
fn base_case_is_valid() {
    let case = Case::from_toml_str(BASE, "base.toml").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(case.geometry.flaws.len(), 2);
}

/// A bad input: its name, the text, the key the message must name and the line it must
/// point at.
struct Bad {
    name: &'static str,
    text: String,
    key: &'static str,
    line: usize,
    also: &'static str,
}

fn bad_inputs() -> Vec<Bad> {
    let mut v = Vec::new();
    let mut add = |name, text: String, key, line, also| {
        v.push(Bad {
            name,
            text,
            key,
            line,
            also,
        })
    };

    let t = replace(
        BASE,
        "rock_friction = 0.6\n",
        "rock_friction = 0.6\nfoo = 1\n",
    );
    add(
        "unknown key",
        t.clone(),
        "material.foo",
        line_starting(&t, "foo", 0),
        "unknown field",
    );

    let t = replace(BASE, "density = 2650.0\n", "");
    add(
        "missing key",
        t.clone(),
        "material.density",
        line_starting(&t, "[material]", 0),
        "missing field",
    );

    let t = replace(BASE, "[mesh]\nelement_size = 1e-3\n", "");
    add("missing table", t, "mesh", 1, "missing field");

    let t = replace(BASE, "density = 2650.0", "density = \"heavy\"");
    add(
        "wrong type",
        t.clone(),
        "material.density",
        line_starting(&t, "density", 0),
        "invalid type",
    );

    let t = replace(BASE, "shape = \"rectangle\"", "shape = \"square\"");
    add(
        "unknown shape",
        t.clone(),
        "geometry.shape",
        line_starting(&t, "shape", 0),
        "unknown variant",
    );

    let t = replace(BASE, "angle_deg = 45.0\n", "angle_deg = 45.0\ndepth = 1\n");
    add(
        "unknown key in the second flaw",
        t.clone(),
        "geometry.flaws[1].depth",
        line_starting(&t, "depth", 0),
        "unknown field",
    );

    let t = replace(BASE, "width = 0.06", "width = -0.06");
    add(
        "negative width",
        t.clone(),
        "geometry.width",
        line_starting(&t, "width", 0),
        "must be positive and finite, got -0.06",
    );

    let t = replace(BASE, "youngs_modulus = 55e9", "youngs_modulus = nan");
    add(
        "NaN",
        t.clone(),
        "material.youngs_modulus",
        line_starting(&t, "youngs_modulus", 0),
        "got NaN",
    );

    let t = replace(BASE, "tensile_strength = 9.2e6", "tensile_strength = inf");
    add(
        "inf",
        t.clone(),
        "material.tensile_strength",
        line_starting(&t, "tensile_strength", 0),
        "got inf",
    );

    let t = replace(BASE, "rock_friction = 0.6", "rock_friction = -inf");
    add(
        "-inf",
        t.clone(),
        "material.rock_friction",
        line_starting(&t, "rock_friction", 0),
        "got -inf",
    );

    let t = replace(BASE, "centre = [0.0, 0.0]", "centre = [0.025, 0.0]");
    add(
        "first flaw outside",
        t.clone(),
        "geometry.flaws[0]",
        line_starting(&t, "[[geometry.flaws]]", 0),
        "inside the specimen",
    );

    // The slot's centre line fits, but a corner of its 4 mm wide slot does not.
    let t = replace(BASE, "centre = [0.0, 0.03]", "centre = [0.0, 0.0575]");
    let t = replace(&t, "angle_deg = 45.0", "angle_deg = 0.0");
    let t = replace(&t, "aperture = 1e-3", "aperture = 4e-3");
    add(
        "second flaw's slot corner outside",
        t.clone(),
        "geometry.flaws[1]",
        line_starting(&t, "[[geometry.flaws]]", 1),
        "inside the specimen",
    );

    let t = replace_nth(BASE, "length = 0.02", "length = -0.02", 1);
    add(
        "negative flaw length",
        t.clone(),
        "geometry.flaws[1].length",
        line_starting(&t, "length", 1),
        "must be positive",
    );

    let t = replace(BASE, "aperture = 1e-3", "aperture = -1e-3");
    add(
        "negative aperture",
        t.clone(),
        "geometry.flaws[1].aperture",
        line_starting(&t, "aperture", 0),
        ">= 0",
    );

    let t = replace(
        BASE,
        "shape = \"rectangle\"",
        "shape = \"disc\"\nradius = 0.0254",
    );
    add(
        "disc with width",
        t.clone(),
        "geometry.width",
        line_starting(&t, "width", 0),
        "not used by shape = \"disc\"",
    );

    let t = replace(BASE, "width = 0.06\n", "");
    add(
        "rectangle without width",
        t.clone(),
        "geometry.width",
        line_starting(&t, "[geometry]", 0),
        "required",
    );

    let t = replace(
        BASE,
        "post_peak_fraction = 0.5\nend_axial_strain = 0.01\n",
        "",
    );
    add(
        "stop rule empty",
        t.clone(),
        "loading.stop",
        line_starting(&t, "[loading.stop]", 0),
        "at least one of",
    );

    let t = replace(BASE, "post_peak_fraction = 0.5", "post_peak_fraction = 1.0");
    add(
        "post_peak_fraction 1",
        t.clone(),
        "loading.stop.post_peak_fraction",
        line_starting(&t, "post_peak_fraction", 0),
        "(0, 1)",
    );

    let t = replace(BASE, "poissons_ratio = 0.15", "poissons_ratio = 0.5");
    add(
        "poissons_ratio 0.5",
        t.clone(),
        "material.poissons_ratio",
        line_starting(&t, "poissons_ratio", 0),
        "[0, 0.5)",
    );

    let t = replace(BASE, "friction_angle_deg = 35.0", "friction_angle_deg = 90");
    add(
        "friction angle 90",
        t.clone(),
        "material.friction_angle_deg",
        line_starting(&t, "friction_angle_deg", 0),
        "[0, 90)",
    );

    let t = replace(BASE, "platen_velocity = 0.1", "platen_velocity = -0.1");
    add(
        "negative platen velocity",
        t.clone(),
        "loading.platen_velocity",
        line_starting(&t, "platen_velocity", 0),
        "positive closes the platens",
    );

    let t = replace(BASE, "fracture_energy_i = 30.0", "fracture_energy_i = 0.1");
    add(
        "G_I too small for the mesh",
        t.clone(),
        "material.fracture_energy_i",
        line_starting(&t, "fracture_energy_i", 0),
        "too small for the cohesive law",
    );

    let t = replace(
        BASE,
        "fracture_energy_ii = 300.0",
        "fracture_energy_ii = 5.0",
    );
    add(
        "G_II too small for the mesh",
        t.clone(),
        "material.fracture_energy_ii",
        line_starting(&t, "fracture_energy_ii", 0),
        "too small for the cohesive law",
    );

    let t = format!("{BASE}\n[solver]\ndt_safety = 0.0\n");
    add(
        "dt_safety 0",
        t.clone(),
        "solver.dt_safety",
        line_starting(&t, "dt_safety", 0),
        "(0, 1]",
    );

    let t = format!("{BASE}\n[output]\nseries_interval = -1.0\n");
    add(
        "negative series interval",
        t.clone(),
        "output.series_interval",
        line_starting(&t, "series_interval", 0),
        ">= 0",
    );

    let t = format!("{BASE}\n[output]\nframe_interval = -1e-6\n");
    add(
        "negative frame interval",
        t.clone(),
        "output.frame_interval",
        line_starting(&t, "frame_interval", 0),
        ">= 0",
    );

    let t = format!("{BASE}\n[output]\nfields = [\"stress\", \"strain\"]\n");
    add(
        "unknown field",
        t.clone(),
        "output.fields",
        line_starting(&t, "fields", 0),
        "unknown field \"strain\"",
    );

    let t = format!("{BASE}\n[output]\nprecision = \"f16\"\n");
    add(
        "bad precision",
        t.clone(),
        "output.precision",
        line_starting(&t, "precision", 0),
        "\"f32\" or \"f64\"",
    );

    let t = format!("{BASE}\n[output]\ndeflate_level = 12\n");
    add(
        "deflate level too high",
        t.clone(),
        "output.deflate_level",
        line_starting(&t, "deflate_level", 0),
        "0 to 9",
    );

    // Flaws written as an inline array of inline tables, on separate lines.
    let t = replace(
        BASE,
        "height = 0.12\n",
        "height = 0.12\nflaws = [\n  { centre = [0.0, 0.0], length = 0.02, angle_deg = 0.0 },\n  \
         { centre = [0.0, 0.0], length = 0.2, angle_deg = 0.0 },\n]\n",
    );
    let t = t.replace(
        "[[geometry.flaws]]\ncentre = [0.0, 0.0]\nlength = 0.02\nangle_deg = 0.0\n\n",
        "",
    );
    let t = t.replace(
        "[[geometry.flaws]]\ncentre = [0.0, 0.03]\nlength = 0.02\nangle_deg = 45.0\naperture = 1e-3\n\n",
        "",
    );
    add(
        "inline flaw outside",
        t.clone(),
        "geometry.flaws[1]",
        line_starting(&t, "{ centre = [0.0, 0.0], length = 0.2", 0),
        "inside the specimen",
    );

    // Dotted keys inside [loading] instead of a [loading.stop] table.
    let t = replace(
        BASE,
        "\n[loading.stop]\npost_peak_fraction = 0.5\nend_axial_strain = 0.01\n",
        "stop.post_peak_fraction = 1.5\nstop.end_axial_strain = 0.01\n",
    );
    add(
        "dotted key",
        t.clone(),
        "loading.stop.post_peak_fraction",
        line_starting(&t, "stop.post_peak_fraction", 0),
        "(0, 1), got 1.5",
    );

    let sched = scheduled();
    let t = replace(&sched, "time = 3e-4", "time = 2e-4");
    add(
        "schedule times not increasing",
        t.clone(),
        "loading.schedule[1].time",
        line_starting(&t, "time", 1),
        "must be later than loading.schedule[0].time = 0.0002",
    );

    let t = replace(&sched, "time = 3e-4", "time = 1e-4");
    add(
        "schedule times decreasing",
        t.clone(),
        "loading.schedule[1].time",
        line_starting(&t, "time", 1),
        "strictly increasing",
    );

    // 1e-12 relative apart: distinct floats, but the same instant to fmpy's isclose
    let t = replace(&sched, "time = 3e-4", "time = 2.0000000000002e-4");
    add(
        "schedule times isclose",
        t.clone(),
        "loading.schedule[1].time",
        line_starting(&t, "time", 1),
        "not within 1e-9 relative",
    );

    let t = replace(&sched, "time = 2e-4", "time = 0.0");
    add(
        "schedule time 0",
        t.clone(),
        "loading.schedule[0].time",
        line_starting(&t, "time", 0),
        "must be positive and finite, got 0",
    );

    let t = replace(&sched, "time = 2e-4", "time = -1e-4");
    add(
        "schedule time negative",
        t.clone(),
        "loading.schedule[0].time",
        line_starting(&t, "time", 0),
        "must be positive and finite, got -0.0001",
    );

    let t = replace(&sched, "platen_friction = 0.3", "platen_friction = nan");
    add(
        "schedule friction NaN",
        t.clone(),
        "loading.schedule[1].platen_friction",
        line_starting(&t, "platen_friction", 1),
        "must be finite and >= 0, got NaN",
    );

    let t = replace(&sched, "platen_friction = 0.3", "platen_friction = -0.1");
    add(
        "schedule friction negative",
        t.clone(),
        "loading.schedule[1].platen_friction",
        line_starting(&t, "platen_friction", 1),
        "must be finite and >= 0, got -0.1",
    );

    let t = replace(&sched, "platen_velocity = 0.2", "platen_velocity = -0.2");
    add(
        "schedule velocity negative",
        t.clone(),
        "loading.schedule[0].platen_velocity",
        line_starting(&t, "platen_velocity", 1),
        "positive closes the platens), got -0.2",
    );

    let t = replace(&sched, "platen_velocity = 0.2", "platen_velocity = inf");
    add(
        "schedule velocity inf",
        t.clone(),
        "loading.schedule[0].platen_velocity",
        line_starting(&t, "platen_velocity", 1),
        "got inf",
    );

    let t = replace(&sched, "platen_velocity = 0.2\n", "");
    add(
        "schedule entry empty",
        t.clone(),
        "loading.schedule[0]",
        line_starting(&t, "[[loading.schedule]]", 0),
        "needs at least one of platen_velocity, platen_friction",
    );

    let t = replace(
        &sched,
        "platen_friction = 0.3\n",
        "platen_friction = 0.3\nramp = true\n",
    );
    add(
        "schedule unknown key",
        t.clone(),
        "loading.schedule[1].ramp",
        line_starting(&t, "ramp", 0),
        "unknown field",
    );

    let t = replace(&sched, "time = 3e-4", "time = \"later\"");
    add(
        "schedule time not a number",
        t.clone(),
        "loading.schedule[1].time",
        line_starting(&t, "time", 1),
        "invalid type",
    );

    add(
        "syntax error",
        replace(BASE, "cohesion = 55.4e6", "cohesion = 55.4e6 6"),
        "",
        line_starting(BASE, "cohesion", 0),
        "TOML syntax error",
    );

    v
}

#[test]
fn bad_inputs_are_refused_with_key_and_line() {
    let mut failures = Vec::new();
    for bad in bad_inputs() {
        let origin = "cases/bad.toml";
        let err = match Case::from_toml_str(&bad.text, origin) {
            Ok(_) => {
                failures.push(format!("{}: accepted", bad.name));
                continue;
            }
            Err(e) => e,
        };
        let msg = err.to_string();
        let at = format!("{origin}:{}: ", bad.line);
        let ok = msg.starts_with(&at)
            && msg.contains(bad.key)
            && msg.contains(bad.also)
            && err.line() == Some(bad.line)
            && (bad.key.is_empty() || err.key() == Some(bad.key));
        if !ok {
            failures.push(format!(
                "{}: wanted `{at}` + `{}` + `{}`, got `{msg}` (key {:?})",
                bad.name,
                bad.key,
                bad.also,
                err.key()
            ));
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn validate_names_the_key() {
    let mut case = Case::from_toml_str(BASE, "base.toml").expect("base is valid");
    case.material.youngs_modulus = -5.0;
    let err = case.validate().expect_err("negative E");
    assert_eq!(err.key, "material.youngs_modulus");
    assert_eq!(
        err.to_string(),
        "material.youngs_modulus must be positive and finite, got -5"
    );
}

#[test]
fn flattened_disc_keys_are_checked() {
    let mut disc = Case::load(&case_path("brazilian.toml")).expect("brazilian.toml loads");
    disc.geometry.flat_angle_deg = Some(20.0);
    disc.validate()
        .expect("a 20 degree flattened disc is valid");
    assert!(
        (disc.geometry.specimen_height() - 2.0 * 0.0254 * 10f64.to_radians().cos()).abs() < 1e-15
    );
    disc.geometry.flat_angle_deg = Some(75.0);
    let err = disc.validate().expect_err("flats over 60 degrees");
    assert_eq!(err.key, "geometry.flat_angle_deg");
    let mut rect = Case::from_toml_str(BASE, "base.toml").expect("base is valid");
    rect.geometry.flat_angle_deg = Some(20.0);
    let err = rect.validate().expect_err("flats on a rectangle");
    assert_eq!(err.key, "geometry.flat_angle_deg");
    assert!(err.to_string().contains("remove it"), "{err}");
}

#[test]
fn fracture_energy_check_depends_on_element_size() {
    let case = Case::load(&case_path("ucs.toml")).expect("ucs.toml loads");
    // Mode II needs G_II > (2/3) c s_p = (4/3) h c^2 / p: 7.4 J/m2 at 1 mm, so 300 J/m2
    // fails above h of about 40 mm.
    let h_limit = 0.75 * case.material.fracture_energy_ii * case.material.joint_penalty
        / case.material.cohesion.powi(2);
    assert!(case.check_fracture_energies(0.5 * h_limit).is_ok());
    let err = case
        .check_fracture_energies(1.5 * h_limit)
        .expect_err("too coarse");
    assert!(err.contains("material.fracture_energy_ii"), "{err}");
    assert!(err.contains("too small"), "{err}");
    assert!(case.check_fracture_energies(0.0).is_err());
    assert!(case.check_fracture_energies(f64::NAN).is_err());

    let coarse = case.with_element_size(1.5 * h_limit);
    assert_eq!(coarse.mesh.element_size, 1.5 * h_limit);
    let err = coarse.validate().expect_err("too coarse");
    assert_eq!(err.key, "material.fracture_energy_ii");
}

#[test]
fn missing_file_names_the_path() {
    let path = case_path("no_such_case.toml");
    let err = Case::load(&path).expect_err("no such file");
    assert!(matches!(err, CaseError::Io { .. }));
    assert!(err.to_string().contains("no_such_case.toml"), "{err}");
}

#[test]
fn load_errors_carry_the_path() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, replace(BASE, "width = 0.06", "width = -0.06")).expect("write");
    let err = Case::load(&path).expect_err("negative width");
    let want = format!(
        "{}:{}: geometry.width must be positive and finite, got -0.06",
        path.display(),
        line_starting(BASE, "width", 0)
    );
    assert_eq!(err.to_string(), want);
}

#[test]
fn case_round_trips_through_toml() {
    for case in [
        Case::load(&case_path("ucs.toml")).expect("ucs.toml loads"),
        Case::load(&case_path("brazilian.toml")).expect("brazilian.toml loads"),
        Case::from_toml_str(BASE, "base.toml").expect("base is valid"),
        Case::from_toml_str(&scheduled(), "scheduled.toml").expect("scheduled is valid"),
    ] {
        let text = toml::to_string(&case).expect("serialises");
        let back =
            Case::from_toml_str(&text, "round-trip.toml").unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(back, case, "{text}");
    }
}

#[test]
fn schedule_parses() {
    let case =
        Case::from_toml_str(&scheduled(), "scheduled.toml").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        case.loading.schedule,
        vec![
            ScheduleEntry {
                time: 2e-4,
                platen_velocity: Some(0.2),
                platen_friction: None,
            },
            ScheduleEntry {
                time: 3e-4,
                platen_velocity: None,
                platen_friction: Some(0.3),
            },
        ]
    );
    // no schedule: an empty list, and none written back
    let base = Case::from_toml_str(BASE, "base.toml").expect("base is valid");
    assert!(base.loading.schedule.is_empty());
    assert!(!toml::to_string(&base)
        .expect("serialises")
        .contains("schedule"));
    let text = toml::to_string(&case).expect("serialises");
    assert_eq!(text.matches("[[loading.schedule]]").count(), 2, "{text}");
}

#[test]
fn isclose_is_pythons_math_isclose() {
    // values checked against Python's math.isclose(a, b)
    assert!(isclose(1.0, 1.0000000009));
    assert!(!isclose(1.0, 1.000000001));
    assert!(isclose(-1.0, -1.0000000005));
    assert!(isclose(3e-4, 3e-4 * (1.0 + 1e-12)));
    assert!(isclose(3e-4, 3e-4 * (1.0 - 1e-12)));
    assert!(!isclose(3e-4, 3e-4 * (1.0 - 1e-8)));
    assert!(isclose(3.0 * 1e-4, 3e-4));
    assert!(!isclose(0.0, 1e-300));
    assert!(isclose(f64::INFINITY, f64::INFINITY));
    assert!(!isclose(f64::INFINITY, 1e308));
    assert!(!isclose(f64::NAN, f64::NAN));
}

#[test]
fn inputs_at_and_next_change_after() {
    let case = Case::from_toml_str(&scheduled(), "scheduled.toml").expect("valid");
    let l = &case.loading;
    // base values until 2e-4; velocity 0.2 from 2e-4; friction 0.3 (velocity kept) from 3e-4
    assert_eq!(l.inputs_at(0.0), (0.1, 0.5));
    assert_eq!(l.inputs_at(1.5e-4), (0.1, 0.5));
    assert_eq!(l.inputs_at(2e-4 * (1.0 - 1e-8)), (0.1, 0.5));
    assert_eq!(l.inputs_at(2e-4), (0.2, 0.5));
    assert_eq!(l.inputs_at(2.5e-4), (0.2, 0.5));
    assert_eq!(l.inputs_at(3e-4 * (1.0 - 1e-8)), (0.2, 0.5));
    // isclose: a change at 3e-4 is in effect just before and just after it
    assert_eq!(l.inputs_at(3e-4 * (1.0 - 1e-12)), (0.2, 0.3));
    assert_eq!(l.inputs_at(3e-4), (0.2, 0.3));
    assert_eq!(l.inputs_at(3e-4 * (1.0 + 1e-12)), (0.2, 0.3));
    assert_eq!(l.inputs_at(1.0), (0.2, 0.3));

    assert_eq!(l.next_change_after(0.0), Some(2e-4));
    assert_eq!(l.next_change_after(1e-4), Some(2e-4));
    assert_eq!(l.next_change_after(2e-4 * (1.0 - 1e-12)), Some(3e-4));
    assert_eq!(l.next_change_after(2e-4), Some(3e-4));
    assert_eq!(l.next_change_after(3e-4 * (1.0 - 1e-8)), Some(3e-4));
    // a change at 3e-4 is not "after" a time isclose to it
    assert_eq!(l.next_change_after(3e-4 * (1.0 - 1e-12)), None);
    assert_eq!(l.next_change_after(3e-4), None);
    assert_eq!(l.next_change_after(1.0), None);

    let base = Case::from_toml_str(BASE, "base.toml").expect("valid");
    assert_eq!(base.loading.inputs_at(1.0), (0.1, 0.5));
    assert_eq!(base.loading.next_change_after(0.0), None);
}
