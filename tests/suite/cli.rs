//! Tests of the `fdem` binary: `run` outputs, refusals of bad case files and output paths,
//! `bench --json` (fresh and from a saved state) and `mesh`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

const FDEM: &str = env!("CARGO_BIN_EXE_fdem");

/// The documented columns of `series.csv` (README.md).
const COLUMNS: [&str; 28] = [
    "time_s",
    "platen_displacement_m",
    "axial_force_n_per_m",
    "axial_stress_pa",
    "axial_strain",
    "broken_tensile",
    "broken_shear",
    "broken_mixed",
    "damaged_joints",
    "kinetic_energy_j_per_m",
    "elastic_energy_j_per_m",
    "fracture_energy_j_per_m",
    "friction_energy_j_per_m",
    "damping_energy_j_per_m",
    "external_work_j_per_m",
    "crack_length_tensile_m",
    "crack_length_shear_m",
    "crack_length_mixed_m",
    "fragments",
    "platen_velocity_m_per_s",
    "platen_friction",
    "steps",
    "joint_coupling_energy_j_per_m",
    "contact_residual_energy_j_per_m",
    "confining_pressure_pa",
    "deviatoric_stress_pa",
    "lateral_strain",
    "volumetric_strain",
];

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A test case under tests/cases/.
fn test_case(name: &str) -> PathBuf {
    root().join("tests").join("cases").join(name)
}

fn fdem(args: &[&str]) -> Output {
    Command::new(FDEM)
        .args(args)
        .current_dir(root())
        .output()
        .expect("fdem starts")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn path_str(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// `fdem run CASE --out DIR --quiet [extra]`, asserting success.
fn run_ok(case: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["run", path_str(case), "--out", path_str(out), "--quiet"];
    args.extend_from_slice(extra);
    let o = fdem(&args);
    assert!(
        o.status.success(),
        "fdem {args:?} failed: {}\n{}",
        text(&o.stderr),
        text(&o.stdout)
    );
    o
}

// ---------------------------------------------------------------------------------------
// 6. run outputs
// ---------------------------------------------------------------------------------------

#[test]
fn run_writes_result_nc_with_the_chosen_options() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    run_ok(
        &test_case("tiny.toml"),
        &out,
        &[
            "--fields",
            "stress,damage",
            "--precision",
            "f64",
            "--deflate",
            "4",
            "--frame-interval",
            "2.5e-4",
        ],
    );
    let f = netcdf::open(out.join("result.nc")).expect("result.nc opens");
    // frames at 0, 2.5e-4 and 5e-4 s
    assert_eq!(f.dimension_len("time"), Some(3));
    assert!(f.variable("stress_xx").is_some() && f.variable("joint_damage").is_some());
    assert!(f.variable("node_ux").is_none() && f.variable("fragment_id").is_none());
    let v = f.variable("stress_yy").expect("stress_yy");
    assert!(v.get_values::<f64, _>((2..3, ..)).is_ok(), "f64 fields");
    match f.attribute("deflate_level").map(|a| a.value()) {
        Some(Ok(netcdf::AttributeValue::Int(4))) => {}
        other => panic!("deflate_level: {other:?}"),
    }
}

#[test]
fn run_without_netcdf_writes_no_result_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    run_ok(&test_case("tiny.toml"), &out, &["--no-netcdf"]);
    assert!(out.join("summary.json").is_file());
    assert!(!out.join("result.nc").exists());
}

#[test]
fn a_second_run_into_a_finished_runs_folder_is_refused_without_overwrite() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let case = test_case("tiny.toml");
    run_ok(&case, &out, &[]);
    let files = ["result.nc", "series.csv", "summary.json"];
    let before: Vec<Vec<u8>> = files
        .iter()
        .map(|f| std::fs::read(out.join(f)).expect("a run's file"))
        .collect();
    // refused, naming the folder and the flag, and nothing of the first run is touched
    let o = fdem(&["run", path_str(&case), "--out", path_str(&out), "--quiet"]);
    let err = text(&o.stderr);
    assert!(!o.status.success(), "a second run must be refused");
    assert!(
        err.contains(path_str(&out)) && err.contains("--overwrite"),
        "{err}"
    );
    assert!(err.contains("result.nc, series.csv, summary.json"), "{err}");
    for (f, b) in files.iter().zip(&before) {
        assert_eq!(&std::fs::read(out.join(f)).expect("kept"), b, "{f} changed");
    }
    // a folder holding only series.csv (a killed run) is refused too
    let partial = dir.path().join("partial");
    std::fs::create_dir_all(&partial).expect("mkdir");
    std::fs::write(partial.join("series.csv"), "time_s\n").expect("write");
    let o = fdem(&[
        "run",
        path_str(&case),
        "--out",
        path_str(&partial),
        "--quiet",
    ]);
    assert!(!o.status.success() && text(&o.stderr).contains("series.csv"));
    // with --overwrite, the run replaces the files (the summary is written again)
    std::fs::write(out.join("summary.json"), "{}").expect("write");
    run_ok(&case, &out, &["--overwrite"]);
    let s: Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("summary"))
            .expect("json");
    assert!(s.get("peak_axial_stress_pa").is_some(), "{s}");
}

#[test]
fn bad_output_options_are_refused_by_name() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let case = test_case("tiny.toml");
    for (extra, needle) in [
        (&["--fields", "stress,strain"][..], "--fields"),
        (&["--precision", "f16"][..], "--precision"),
        (&["--deflate", "11"][..], "--deflate"),
        (&["--frame-interval", "-1"][..], "--frame-interval"),
    ] {
        let mut args = vec!["run", path_str(&case), "--out", path_str(&out), "--quiet"];
        args.extend_from_slice(extra);
        let o = fdem(&args);
        let err = text(&o.stderr);
        assert!(!o.status.success(), "{extra:?} must fail");
        assert!(err.contains(needle), "{extra:?}: {err}");
    }
}

#[test]
fn run_writes_series_csv_and_summary_json() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let o = run_ok(&test_case("tiny.toml"), &out, &[]);
    // --quiet keeps the final summary on stdout
    assert!(
        text(&o.stdout).contains("peak axial stress"),
        "{}",
        text(&o.stdout)
    );

    let csv = std::fs::read_to_string(out.join("series.csv")).expect("series.csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(header, COLUMNS);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|x| x.parse::<f64>().unwrap_or_else(|e| panic!("{x:?}: {e}")))
                .collect()
        })
        .collect();
    assert!(rows.len() >= 100, "{} rows", rows.len());
    assert!(rows.iter().all(|r| r.len() == COLUMNS.len()));
    assert!(rows.iter().flatten().all(|x| x.is_finite()));
    assert_eq!(rows[0][0], 0.0, "first row at t = 0");
    assert!(
        rows.windows(2).all(|w| w[1][0] > w[0][0]),
        "time not strictly increasing"
    );
    let last = rows.last().expect("rows");
    assert!(
        (last[0] - 5e-4).abs() < 1e-12,
        "ends at end_time: {}",
        last[0]
    );
    // strain = displacement / height (40 mm)
    assert!((last[4] - last[1] / 0.04).abs() <= 1e-9 * last[4].abs());

    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("summary.json")).expect("summary.json"),
    )
    .expect("summary.json parses");
    for key in [
        "peak_axial_stress_pa",
        "axial_strain_at_peak",
        "youngs_modulus_pa",
        "tensile_strength_pa",
        "broken_joints",
        "energy_balance_error",
        "triangles",
        "joints",
        "steps",
        "dt_s",
        "wall_time_s",
        "triangle_steps_per_second",
    ] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
    for key in ["tensile", "shear", "mixed"] {
        assert!(
            summary["broken_joints"][key].is_u64(),
            "broken_joints.{key}: {}",
            summary["broken_joints"]
        );
    }
    assert!(
        summary["tensile_strength_pa"].is_null(),
        "a rectangle has no Brazilian strength"
    );
    assert_eq!(summary["stop_reason"], "end_time");
    let num = |k: &str| {
        summary[k]
            .as_f64()
            .unwrap_or_else(|| panic!("{k} not a number"))
    };
    assert!(num("peak_axial_stress_pa") > 0.0);
    assert!(num("youngs_modulus_pa") > 0.0);
    assert!(num("triangles") > 0.0 && num("joints") > 0.0 && num("steps") > 0.0);
    assert!(num("dt_s") > 0.0 && num("wall_time_s") > 0.0);
    assert!(num("triangle_steps_per_second") > 0.0);
    assert!(num("energy_balance_error") < 1e-2);
    // the summary's peak is the series' peak
    let peak = rows.iter().map(|r| r[3]).fold(f64::MIN, f64::max);
    assert_eq!(num("peak_axial_stress_pa"), peak);
}

/// `series.csv` of `dir` as rows of numbers (header checked).
fn read_series(dir: &Path) -> Vec<Vec<f64>> {
    let csv = std::fs::read_to_string(dir.join("series.csv")).expect("series.csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(header, COLUMNS);
    lines
        .map(|l| {
            l.split(',')
                .map(|x| x.parse::<f64>().unwrap_or_else(|e| panic!("{x:?}: {e}")))
                .collect()
        })
        .collect()
}

fn column(name: &str) -> usize {
    COLUMNS
        .iter()
        .position(|c| *c == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

/// A `[[loading.schedule]]` with one change between series samples (1.5e-4 s) and one on
/// a sample (3e-4 s, the regular point 3 * 1e-4 = 3.0000000000000003e-4 within fmpy's
/// isclose): the rows fall where fmpy's co-simulation loop puts its communication points,
/// the input columns switch on the row after each change, and the platen travel is the
/// integral of the scheduled velocity.
#[test]
fn run_follows_the_loading_schedule() {
    let dir = tempfile::tempdir().expect("tempdir");
    let case = edited_case(
        dir.path(),
        "scheduled.toml",
        "end_time = 5e-4\n",
        "end_time = 5e-4\n\n\
         [[loading.schedule]]\ntime = 1.5e-4\nplaten_velocity = 0.2\n\n\
         [[loading.schedule]]\ntime = 3e-4\nplaten_velocity = 0.05\nplaten_friction = 0.2\n\n\
         [output]\nseries_interval = 1e-4\nnetcdf = false\n",
    );
    let out = dir.path().join("out");
    run_ok(&case, &out, &[]);
    let rows = read_series(&out);

    let (t, d) = (column("time_s"), column("platen_displacement_m"));
    let (v, mu) = (column("platen_velocity_m_per_s"), column("platen_friction"));
    let times: Vec<f64> = rows.iter().map(|r| r[t]).collect();
    // regular points k * 1e-4 (the float fmpy computes), the off-grid change exactly, and
    // no separate row at 3e-4: it is isclose to the regular point 3 * 1e-4
    assert_ne!(3.0 * 1e-4, 3e-4);
    assert_eq!(times, [0.0, 1e-4, 1.5e-4, 2e-4, 3.0 * 1e-4, 4e-4, 5e-4]);
    // a row shows the inputs held over the step that ended there: the row at a change
    // time still has the old inputs, the next one the new
    let vel: Vec<f64> = rows.iter().map(|r| r[v]).collect();
    assert_eq!(vel, [0.1, 0.1, 0.1, 0.2, 0.2, 0.05, 0.05]);
    let fric: Vec<f64> = rows.iter().map(|r| r[mu]).collect();
    assert_eq!(fric, [0.5, 0.5, 0.5, 0.5, 0.5, 0.2, 0.2]);

    // platen travel by hand: 0.1 m/s to 1.5e-4 s, 0.2 m/s to 3e-4 s, 0.05 m/s after
    let travel = |t: f64| {
        0.1 * t.min(1.5e-4) + 0.2 * (t.clamp(1.5e-4, 3e-4) - 1.5e-4) + 0.05 * (t.max(3e-4) - 3e-4)
    };
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs());
    assert_eq!(rows[0][d], 0.0);
    for r in &rows[1..] {
        assert!(
            close(r[d], travel(r[t])),
            "t = {:e}: travel {:e}, by hand {:e}",
            r[t],
            r[d],
            travel(r[t])
        );
    }
    // per segment: velocity * duration
    let at = |time: f64| rows[times.iter().position(|&x| x == time).expect("row")][d];
    assert!(close(at(1.5e-4), 0.1 * 1.5e-4));
    assert!(close(at(3.0 * 1e-4) - at(1.5e-4), 0.2 * 1.5e-4));
    assert!(close(at(5e-4) - at(3.0 * 1e-4), 0.05 * 2e-4));

    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary"))
            .expect("parse");
    assert_eq!(summary["stop_reason"], "end_time");
}

// ---------------------------------------------------------------------------------------
// 7. malformed case files
// ---------------------------------------------------------------------------------------

/// Write `tests/cases/tiny.toml` with `from` replaced by `to` into `dir`.
fn edited_case(dir: &Path, name: &str, from: &str, to: &str) -> PathBuf {
    let base = std::fs::read_to_string(test_case("tiny.toml")).expect("tiny.toml");
    assert!(base.contains(from), "{from:?} not in tiny.toml");
    let p = dir.join(name);
    std::fs::write(&p, base.replacen(from, to, 1)).expect("write case");
    p
}

/// 1-based line of the first line of `path` that starts with `prefix`.
fn line_of(path: &Path, prefix: &str) -> usize {
    std::fs::read_to_string(path)
        .expect("read")
        .lines()
        .position(|l| l.starts_with(prefix))
        .expect("line present")
        + 1
}

#[test]
fn malformed_case_is_refused_with_key_and_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cases = [
        (
            "unknown.toml",
            "density = 2650.0",
            "density = 2650.0\ndensty = 2650.0",
            "densty",
            "densty",
        ),
        (
            "negative.toml",
            "width = 0.02",
            "width = -0.02",
            "width",
            "width",
        ),
        (
            "nan.toml",
            "cohesion = 55.4e6",
            "cohesion = nan",
            "cohesion",
            "cohesion",
        ),
    ];
    for (name, from, to, key, line_prefix) in cases {
        let case = edited_case(dir.path(), name, from, to);
        let line = line_of(&case, line_prefix);
        let out = dir.path().join(format!("out-{name}"));
        let o = fdem(&["run", path_str(&case), "--out", path_str(&out), "--quiet"]);
        let err = text(&o.stderr);
        assert!(!o.status.success(), "{name}: exit 0\n{err}");
        assert!(
            err.contains(key),
            "{name}: stderr does not name {key}: {err}"
        );
        assert!(
            err.contains(&format!(":{line}:")),
            "{name}: stderr lacks :{line}: {err}"
        );
        assert!(
            err.contains(name),
            "{name}: stderr does not name the file: {err}"
        );
        assert!(
            !out.join("summary.json").exists(),
            "{name}: summary.json written"
        );
    }
}

// ---------------------------------------------------------------------------------------
// 8. unwritable output path
// ---------------------------------------------------------------------------------------

#[test]
fn unwritable_output_is_refused_naming_the_path() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("a_regular_file");
    std::fs::write(&file, "x").expect("write");
    let under_file = file.join("out");
    let case = test_case("tiny.toml");
    for out in [PathBuf::from("/proc/fdem-test"), under_file] {
        let o = fdem(&["run", path_str(&case), "--out", path_str(&out), "--quiet"]);
        let err = text(&o.stderr);
        assert!(!o.status.success(), "{}: exit 0", out.display());
        assert!(
            err.contains(path_str(&out)),
            "stderr does not name {}: {err}",
            out.display()
        );
    }
    // the regular file is untouched
    assert_eq!(std::fs::read_to_string(&file).expect("read"), "x");
}

// ---------------------------------------------------------------------------------------
// 9, 10. bench
// ---------------------------------------------------------------------------------------

const STAGES: [&str; 6] = [
    "joints",
    "contact_detection",
    "contact_forces",
    "platens",
    "triangles_integrate",
    "fracture",
];

/// Run `fdem bench ... --json` and parse its single JSON object.
fn bench_json(args: &[&str]) -> Value {
    let mut all = vec!["bench"];
    all.extend_from_slice(args);
    all.push("--json");
    let o = fdem(&all);
    let stdout = text(&o.stdout);
    assert!(
        o.status.success(),
        "fdem {all:?} failed: {}",
        text(&o.stderr)
    );
    let mut objects = serde_json::Deserializer::from_str(&stdout).into_iter::<Value>();
    let v = objects
        .next()
        .expect("one JSON object")
        .unwrap_or_else(|e| panic!("bad JSON {stdout:?}: {e}"));
    assert!(
        objects.next().is_none(),
        "more than one JSON value: {stdout}"
    );
    assert!(v.is_object(), "{v}");
    v
}

fn check_bench(v: &Value, steps: u64) {
    let tsps = v["triangle_steps_per_second"]
        .as_f64()
        .expect("triangle_steps_per_second");
    assert!(tsps > 0.0 && tsps.is_finite(), "{tsps}");
    let stages = v["stages"].as_object().expect("stages object");
    for s in STAGES {
        let t = stages
            .get(s)
            .unwrap_or_else(|| panic!("stage {s} missing: {stages:?}"))
            .as_f64()
            .expect("stage seconds");
        assert!(t >= 0.0 && t.is_finite(), "{s}: {t}");
    }
    assert_eq!(v["steps"].as_u64(), Some(steps));
    assert!(v["triangles"].as_u64().expect("triangles") > 0);
    assert!(v["joints"].as_u64().expect("joints") > 0);
    assert!(v["dt_s"].as_f64().expect("dt_s") > 0.0);
    assert!(v["memory_per_triangle_bytes"].as_f64().expect("memory") > 0.0);
}

#[test]
fn bench_json_has_throughput_and_stages() {
    let case = test_case("tiny.toml");
    let v = bench_json(&[path_str(&case), "--steps", "20"]);
    check_bench(&v, 20);
}

#[test]
fn bench_from_saved_fractured_state() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let state = dir.path().join("state").join("final.bin");
    let case = test_case("tiny_fail.toml");
    run_ok(&case, &out, &["--save-state", path_str(&state)]);
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary"))
            .expect("parse");
    assert_eq!(summary["stop_reason"], "post_peak", "{summary}");
    let broken: u64 = ["tensile", "shear", "mixed"]
        .iter()
        .map(|k| summary["broken_joints"][k].as_u64().expect("count"))
        .sum();
    assert!(broken > 0, "the saved state is not fractured");
    assert!(state.metadata().expect("state file").len() > 0);

    let v = bench_json(&[
        path_str(&case),
        "--state",
        path_str(&state),
        "--steps",
        "10",
    ]);
    check_bench(&v, 10);
    // a fractured state has broken-joint contact: the contact stage did work
    assert!(v["stages"]["contact_forces"].as_f64().expect("contact") > 0.0);

    // a state of another model is refused, naming the state file
    let other = test_case("tiny.toml");
    let o = fdem(&[
        "bench",
        path_str(&other),
        "--element-size",
        "5e-3",
        "--state",
        path_str(&state),
        "--steps",
        "1",
        "--json",
    ]);
    assert!(!o.status.success(), "a mismatched state must be refused");
    assert!(text(&o.stderr).contains("final.bin"), "{}", text(&o.stderr));
}

// ---------------------------------------------------------------------------------------
// 11. mesh
// ---------------------------------------------------------------------------------------

#[test]
fn mesh_prints_stats_json() {
    let o = fdem(&["mesh", "cases/ucs.toml", "--element-size", "5e-3"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).expect("mesh JSON");
    let triangles = v["triangles"].as_u64().expect("triangles");
    assert!(triangles > 0);
    let min_angle = v["min_angle_deg"].as_f64().expect("min_angle_deg");
    assert!(min_angle >= 20.0, "min angle {min_angle}");
    assert_eq!(v["element_size_m"].as_f64(), Some(5e-3));
    assert!(v["joints"].as_u64().expect("joints") > 0);
    // 60 x 120 mm at 5 mm: about 2 A / (sqrt(3)/2 h^2) ~ 660 triangles
    assert!(
        (300..=2000).contains(&triangles),
        "{triangles} triangles at 5 mm"
    );
}

/// `fdem mesh --netcdf FILE`: the mesh and joints of the run's `result.nc`, defined as a
/// run defines them, with no series sample, frame or event; a path that cannot be
/// created is refused by name.
#[test]
fn mesh_netcdf_writes_the_mesh_without_records() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("mesh.nc");
    let mesh_to = |p: &Path| {
        fdem(&[
            "mesh",
            "cases/ucs.toml",
            "--element-size",
            "5e-3",
            "--netcdf",
            path_str(p),
        ])
    };
    let o = mesh_to(&path);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).expect("mesh JSON");
    let triangles = v["triangles"].as_u64().expect("triangles") as usize;
    let joints = v["joints"].as_u64().expect("joints") as usize;
    let file = netcdf::open(&path).expect("the mesh file opens");
    let len = |d: &str| file.dimension(d).map(|d| d.len());
    assert_eq!(len("n_face"), Some(triangles));
    assert_eq!(len("n_node"), Some(3 * triangles));
    assert_eq!(len("n_joint"), Some(joints));
    for d in ["series_time", "time", "event"] {
        assert_eq!(len(d), Some(0), "{d}");
    }
    let x: Vec<f64> = file
        .variable("node_x")
        .expect("node_x")
        .get_values(..)
        .expect("node_x values");
    assert_eq!(x.len(), 3 * triangles);
    assert!(
        x.iter().all(|v| v.abs() <= 0.03 + 1e-12),
        "inside the 60 mm width"
    );
    let bad = dir.path().join("no-such-folder").join("mesh.nc");
    let o = mesh_to(&bad);
    assert!(!o.status.success());
    let err = text(&o.stderr);
    assert!(
        err.contains("cannot create the mesh file") && err.contains("no-such-folder"),
        "{err}"
    );
}
