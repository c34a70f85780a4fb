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

/// Replace the first occurrence of `from` in `text` by `to`.
fn replace(text: &str, from: &str, to: &str) -> String {
    let start = text
        .find(from)
        .unwrap_or_else(|| panic!("`{from}` does not occur"));
    format!("{}{}{}", &text[..start], to, &text[start + from.len()..])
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

/// The text a bad input is an edit of.
#[derive(Clone, Copy)]
enum Start {
    /// [`BASE`]
    Base,
    /// [`scheduled`]: [`BASE`] with a schedule of two entries
    Scheduled,
}

/// A bad input: its name, the edit of a valid case that makes it (each `(from, to)` of
/// `edits` replaces the first `from`, in order, then `append` is added), the key the
/// message must name, the line it must point at (the `n`-th, 0-based, line of the edited
/// text that starts with the marker of `at = (marker, n)`) and a piece of the message.
struct Bad {
    name: &'static str,
    start: Start,
    edits: &'static [(&'static str, &'static str)],
    append: &'static str,
    key: &'static str,
    at: (&'static str, usize),
    also: &'static str,
}

impl Bad {
    /// The edited text.
    fn text(&self) -> String {
        let mut t = match self.start {
            Start::Base => BASE.to_string(),
            Start::Scheduled => scheduled(),
        };
        for (from, to) in self.edits {
            t = replace(&t, from, to);
        }
        t.push_str(self.append);
        t
    }

    /// The 1-based line the message must point at.
    fn line(&self, text: &str) -> usize {
        line_starting(text, self.at.0, self.at.1)
    }
}

/// A bad edit of [`BASE`].
const fn base(
    name: &'static str,
    edits: &'static [(&'static str, &'static str)],
    key: &'static str,
    at: (&'static str, usize),
    also: &'static str,
) -> Bad {
    Bad {
        name,
        start: Start::Base,
        edits,
        append: "",
        key,
        at,
        also,
    }
}

/// A bad edit of [`scheduled`].
const fn sched(
    name: &'static str,
    edits: &'static [(&'static str, &'static str)],
    key: &'static str,
    at: (&'static str, usize),
    also: &'static str,
) -> Bad {
    Bad {
        start: Start::Scheduled,
        ..base(name, edits, key, at, also)
    }
}

/// [`BASE`] with `append` added at its end.
const fn appended(
    name: &'static str,
    append: &'static str,
    key: &'static str,
    at: (&'static str, usize),
    also: &'static str,
) -> Bad {
    Bad {
        append,
        ..base(name, &[], key, at, also)
    }
}

/// The bad inputs: the schema's refusals, the values out of range, the flaws outside, the
/// output options, the schedule, and a syntax error.
#[rustfmt::skip]
const BAD: &[Bad] = &[
    // the schema: unknown, missing, wrong type, unknown variant
    base("unknown key", &[("rock_friction = 0.6\n", "rock_friction = 0.6\nfoo = 1\n")],
        "material.foo", ("foo", 0), "unknown field"),
    base("missing key", &[("density = 2650.0\n", "")],
        "material.density", ("[material]", 0), "missing field"),
    // reported at the top level: line 1
    base("missing table", &[("[mesh]\nelement_size = 1e-3\n", "")],
        "mesh", ("title", 0), "missing field"),
    base("wrong type", &[("density = 2650.0", "density = \"heavy\"")],
        "material.density", ("density", 0), "invalid type"),
    base("unknown shape", &[("shape = \"rectangle\"", "shape = \"square\"")],
        "geometry.shape", ("shape", 0), "unknown variant"),
    base("unknown key in the second flaw", &[("angle_deg = 45.0\n", "angle_deg = 45.0\ndepth = 1\n")],
        "geometry.flaws[1].depth", ("depth", 0), "unknown field"),
    // values: signs, NaN and infinities, ranges
    base("negative width", &[("width = 0.06", "width = -0.06")],
        "geometry.width", ("width", 0), "must be positive and finite, got -0.06"),
    base("NaN", &[("youngs_modulus = 55e9", "youngs_modulus = nan")],
        "material.youngs_modulus", ("youngs_modulus", 0), "got NaN"),
    base("inf", &[("tensile_strength = 9.2e6", "tensile_strength = inf")],
        "material.tensile_strength", ("tensile_strength", 0), "got inf"),
    base("-inf", &[("rock_friction = 0.6", "rock_friction = -inf")],
        "material.rock_friction", ("rock_friction", 0), "got -inf"),
    // flaws
    base("first flaw outside", &[("centre = [0.0, 0.0]", "centre = [0.025, 0.0]")],
        "geometry.flaws[0]", ("[[geometry.flaws]]", 0), "inside the specimen"),
    // The slot's centre line fits, but a corner of its 4 mm wide slot does not.
    base("second flaw's slot corner outside",
        &[
            ("centre = [0.0, 0.03]", "centre = [0.0, 0.0575]"),
            ("angle_deg = 45.0", "angle_deg = 0.0"),
            ("aperture = 1e-3", "aperture = 4e-3"),
        ],
        "geometry.flaws[1]", ("[[geometry.flaws]]", 1), "inside the specimen"),
    // the second flaw's length (the first one is followed by angle_deg = 0.0)
    base("negative flaw length", &[("length = 0.02\nangle_deg = 45.0", "length = -0.02\nangle_deg = 45.0")],
        "geometry.flaws[1].length", ("length", 1), "must be positive"),
    base("negative aperture", &[("aperture = 1e-3", "aperture = -1e-3")],
        "geometry.flaws[1].aperture", ("aperture", 0), ">= 0"),
    // the shape's dimensions
    base("disc with width", &[("shape = \"rectangle\"", "shape = \"disc\"\nradius = 0.0254")],
        "geometry.width", ("width", 0), "not used by shape = \"disc\""),
    base("rectangle without width", &[("width = 0.06\n", "")],
        "geometry.width", ("[geometry]", 0), "required"),
    // the stop rule and the ranges of the material
    base("stop rule empty", &[("post_peak_fraction = 0.5\nend_axial_strain = 0.01\n", "")],
        "loading.stop", ("[loading.stop]", 0), "at least one of"),
    base("post_peak_fraction 1", &[("post_peak_fraction = 0.5", "post_peak_fraction = 1.0")],
        "loading.stop.post_peak_fraction", ("post_peak_fraction", 0), "(0, 1)"),
    base("poissons_ratio 0.5", &[("poissons_ratio = 0.15", "poissons_ratio = 0.5")],
        "material.poissons_ratio", ("poissons_ratio", 0), "[0, 0.5)"),
    base("friction angle 90", &[("friction_angle_deg = 35.0", "friction_angle_deg = 90")],
        "material.friction_angle_deg", ("friction_angle_deg", 0), "[0, 90)"),
    base("negative platen velocity", &[("platen_velocity = 0.1", "platen_velocity = -0.1")],
        "loading.platen_velocity", ("platen_velocity", 0), "positive closes the platens"),
    // fracture energies too small for the cohesive law at the element size
    base("G_I too small for the mesh", &[("fracture_energy_i = 30.0", "fracture_energy_i = 0.1")],
        "material.fracture_energy_i", ("fracture_energy_i", 0), "too small for the cohesive law"),
    base("G_II too small for the mesh", &[("fracture_energy_ii = 300.0", "fracture_energy_ii = 5.0")],
        "material.fracture_energy_ii", ("fracture_energy_ii", 0), "too small for the cohesive law"),
    // [solver] and [output]
    appended("dt_safety 0", "\n[solver]\ndt_safety = 0.0\n",
        "solver.dt_safety", ("dt_safety", 0), "(0, 1]"),
    appended("negative series interval", "\n[output]\nseries_interval = -1.0\n",
        "output.series_interval", ("series_interval", 0), ">= 0"),
    appended("negative frame interval", "\n[output]\nframe_interval = -1e-6\n",
        "output.frame_interval", ("frame_interval", 0), ">= 0"),
    appended("unknown field", "\n[output]\nfields = [\"stress\", \"strain\"]\n",
        "output.fields", ("fields", 0), "unknown field \"strain\""),
    appended("bad precision", "\n[output]\nprecision = \"f16\"\n",
        "output.precision", ("precision", 0), "\"f32\" or \"f64\""),
    appended("deflate level too high", "\n[output]\ndeflate_level = 12\n",
        "output.deflate_level", ("deflate_level", 0), "0 to 9"),
    // Flaws written as an inline array of inline tables, on separate lines.
    base("inline flaw outside",
        &[
            ("height = 0.12\n", "height = 0.12\nflaws = [\n  { centre = [0.0, 0.0], length = 0.02, angle_deg = 0.0 },\n  \
              { centre = [0.0, 0.0], length = 0.2, angle_deg = 0.0 },\n]\n"),
            ("[[geometry.flaws]]\ncentre = [0.0, 0.0]\nlength = 0.02\nangle_deg = 0.0\n\n", ""),
            ("[[geometry.flaws]]\ncentre = [0.0, 0.03]\nlength = 0.02\nangle_deg = 45.0\naperture = 1e-3\n\n", ""),
        ],
        "geometry.flaws[1]", ("{ centre = [0.0, 0.0], length = 0.2", 0), "inside the specimen"),
    // Dotted keys inside [loading] instead of a [loading.stop] table.
    base("dotted key",
        &[(
            "\n[loading.stop]\npost_peak_fraction = 0.5\nend_axial_strain = 0.01\n",
            "stop.post_peak_fraction = 1.5\nstop.end_axial_strain = 0.01\n",
        )],
        "loading.stop.post_peak_fraction", ("stop.post_peak_fraction", 0), "(0, 1), got 1.5"),
    // the schedule: its times, its values, its entries
    sched("schedule times not increasing", &[("time = 3e-4", "time = 2e-4")],
        "loading.schedule[1].time", ("time", 1), "must be later than loading.schedule[0].time = 0.0002"),
    sched("schedule times decreasing", &[("time = 3e-4", "time = 1e-4")],
        "loading.schedule[1].time", ("time", 1), "strictly increasing"),
    // 1e-12 relative apart: distinct floats, but the same instant to fmpy's isclose
    sched("schedule times isclose", &[("time = 3e-4", "time = 2.0000000000002e-4")],
        "loading.schedule[1].time", ("time", 1), "not within 1e-9 relative"),
    sched("schedule time 0", &[("time = 2e-4", "time = 0.0")],
        "loading.schedule[0].time", ("time", 0), "must be positive and finite, got 0"),
    sched("schedule time negative", &[("time = 2e-4", "time = -1e-4")],
        "loading.schedule[0].time", ("time", 0), "must be positive and finite, got -0.0001"),
    sched("schedule friction NaN", &[("platen_friction = 0.3", "platen_friction = nan")],
        "loading.schedule[1].platen_friction", ("platen_friction", 1), "must be finite and >= 0, got NaN"),
    sched("schedule friction negative", &[("platen_friction = 0.3", "platen_friction = -0.1")],
        "loading.schedule[1].platen_friction", ("platen_friction", 1), "must be finite and >= 0, got -0.1"),
    sched("schedule velocity negative", &[("platen_velocity = 0.2", "platen_velocity = -0.2")],
        "loading.schedule[0].platen_velocity", ("platen_velocity", 1), "positive closes the platens), got -0.2"),
    sched("schedule velocity inf", &[("platen_velocity = 0.2", "platen_velocity = inf")],
        "loading.schedule[0].platen_velocity", ("platen_velocity", 1), "got inf"),
    sched("schedule entry empty", &[("platen_velocity = 0.2\n", "")],
        "loading.schedule[0]", ("[[loading.schedule]]", 0), "needs at least one of platen_velocity, platen_friction"),
    sched("schedule unknown key", &[("platen_friction = 0.3\n", "platen_friction = 0.3\nramp = true\n")],
        "loading.schedule[1].ramp", ("ramp", 0), "unknown field"),
    sched("schedule time not a number", &[("time = 3e-4", "time = \"later\"")],
        "loading.schedule[1].time", ("time", 1), "invalid type"),
    // TOML itself: no key
    base("syntax error", &[("cohesion = 55.4e6", "cohesion = 55.4e6 6")],
        "", ("cohesion", 0), "TOML syntax error"),
];

#[test]
fn bad_inputs_are_refused_with_key_and_line() {
    let mut failures = Vec::new();
    for bad in BAD {
        let origin = "cases/bad.toml";
        let text = bad.text();
        let line = bad.line(&text);
        let err = match Case::from_toml_str(&text, origin) {
            Ok(_) => {
                failures.push(format!("{}: accepted", bad.name));
                continue;
            }
            Err(e) => e,
        };
        let msg = err.to_string();
        let at = format!("{origin}:{line}: ");
        let ok = msg.starts_with(&at)
            && msg.contains(bad.key)
            && msg.contains(bad.also)
            && err.line() == Some(line)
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
                confining_pressure: None,
            },
            ScheduleEntry {
                time: 3e-4,
                platen_velocity: None,
                platen_friction: Some(0.3),
                confining_pressure: None,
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
