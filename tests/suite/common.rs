//! Shared helpers of the integration tests.

use fdem::setup::case::Case;
use fdem::Solver;
use std::path::Path;

/// Granite of the seed's Table 1 with our first fracture energies and penalties, and a
/// rectangle of `w x h` [m] at element size `el` [m].
pub fn granite_case(w: f64, h: f64, el: f64) -> Case {
    let text = format!(
        r#"
title = "test"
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
damping_ratio = 0.0
rock_friction = 0.6
[geometry]
shape = "rectangle"
width = {w}
height = {h}
[mesh]
element_size = {el}
[loading]
platen_velocity = 0.1
platen_friction = 0.5
[loading.stop]
end_axial_strain = 0.01
"#
    );
    toml::from_str(&text).expect("test case parses")
}

/// Summary keys that are the wall clock's, not the run's.
pub const WALL: [&str; 3] = ["wall_time_s", "triangle_steps_per_second", "threads"];

/// `summary.json` of the run folder `dir` less its wall-clock keys ([`WALL`]).
pub fn summary(dir: &Path) -> serde_json::Map<String, serde_json::Value> {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    let mut s: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(&text).expect("json");
    for k in WALL {
        assert!(s.remove(k).is_some(), "summary.json has {k}");
    }
    s
}

/// Every value of a variable, as the bits of f64 (f32, the integers and f64 convert
/// exactly).
pub fn bits(v: &netcdf::Variable<'_>) -> Vec<u64> {
    v.get_values::<f64, _>(..)
        .unwrap_or_else(|e| panic!("{}: {e}", v.name()))
        .iter()
        .map(|x| x.to_bits())
        .collect()
}

/// The files of the run folder `b` are those of `a`, and the finished run `b` has no
/// checkpoint left: `series.csv` byte for byte, `summary.json` key for key less its
/// wall-clock keys ([`WALL`]), and in `result.nc` every dimension, every value of every
/// variable (bit for bit) and every global attribute but `history` (it says when the file
/// was written and resumed) and `summary_json` (compared as `summary.json`).
pub fn assert_same_run(a: &Path, b: &Path, what: &str) {
    let csv = |d: &Path| std::fs::read(d.join("series.csv")).expect("series.csv");
    assert!(csv(a) == csv(b), "{what}: series.csv differs");
    assert_eq!(summary(a), summary(b), "{what}: summary.json");
    let fa = netcdf::open(a.join("result.nc")).expect("result.nc");
    let fb = netcdf::open(b.join("result.nc")).expect("result.nc");
    for d in fa.dimensions() {
        assert_eq!(
            Some(d.len()),
            fb.dimension(&d.name()).map(|x| x.len()),
            "{what}: dimension {}",
            d.name()
        );
    }
    let names = |f: &netcdf::File| f.variables().map(|v| v.name()).collect::<Vec<_>>();
    assert_eq!(names(&fa), names(&fb), "{what}: variables");
    for v in fa.variables() {
        let w = fb.variable(&v.name()).expect("variable");
        assert!(
            bits(&v) == bits(&w),
            "{what}: result.nc {} differs",
            v.name()
        );
    }
    let attrs = |f: &netcdf::File| -> Vec<(String, String)> {
        f.attributes()
            .filter(|x| !["history", "summary_json"].contains(&x.name()))
            .map(|x| (x.name().to_string(), format!("{:?}", x.value())))
            .collect()
    };
    assert_eq!(attrs(&fa), attrs(&fb), "{what}: global attributes");
    let summary_json = |f: &netcdf::File| {
        let Some(Ok(netcdf::AttributeValue::Str(s))) =
            f.attribute("summary_json").map(|x| x.value())
        else {
            panic!("{what}: no summary_json")
        };
        let mut v: serde_json::Map<String, serde_json::Value> =
            serde_json::from_str(&s).expect("json");
        for k in WALL {
            v.remove(k);
        }
        v
    };
    assert_eq!(summary_json(&fa), summary_json(&fb), "{what}: summary_json");
    assert!(
        !b.join("checkpoint").exists() && !b.join("checkpoint.json").exists(),
        "{what}: the finished run's checkpoints are removed"
    );
}

/// A case made to settle in the elastic range: frictionless platens, a damping ratio of
/// 0.3 and mass damping of the first axial mode of a specimen `hgt` [m] high.
pub fn settling(mut case: Case, hgt: f64) -> Case {
    let (e, rho) = (case.material.youngs_modulus, case.material.density);
    case.material.damping_ratio = 0.3;
    case.material.mass_damping = std::f64::consts::PI * (e / rho).sqrt() / (2.0 * hgt);
    case.loading.platen_friction = 0.0;
    case
}

/// Close the top platen by `strain` of the height `hgt` [m] over 1.5e-4 s, then hold it
/// for 2e-4 s (a [`settling`] case comes to rest).
pub fn ramp_and_hold(s: &mut Solver, strain: f64, hgt: f64) {
    let t_ramp = 1.5e-4;
    let t0 = s.state().time;
    s.set_inputs(strain * hgt / t_ramp, 0.0).expect("inputs");
    s.advance_to(t0 + t_ramp).expect("ramp");
    s.set_inputs(0.0, 0.0).expect("hold");
    s.advance_to(t0 + t_ramp + 2e-4).expect("hold");
}

/// The mean displacement along axis `d` of the nodes whose reference coordinate `d` is
/// `at` [m] (a side or an end of a rectangle).
pub fn mean_displacement(s: &Solver, d: usize, at: f64) -> f64 {
    let (model, x) = (s.model(), &s.state().x);
    let nodes: Vec<usize> = (0..model.n_nodes())
        .filter(|&n| (model.x0[n][d] - at).abs() < 1e-9)
        .collect();
    assert!(!nodes.is_empty(), "no node at {at} on axis {d}");
    nodes.iter().map(|&n| x[n][d] - model.x0[n][d]).sum::<f64>() / nodes.len() as f64
}

/// `fdem run CASE ARGS --threads 1 --quiet --no-netcdf --out OUT`, which must succeed:
/// its `summary.json`.
pub fn run_summary(case: &Path, args: &[&str], out: &Path) -> serde_json::Value {
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_fdem"))
        .arg("run")
        .arg(case)
        .args(args)
        .args(["--threads", "1", "--quiet", "--no-netcdf", "--out"])
        .arg(out)
        .output()
        .expect("fdem run");
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("summary"))
        .expect("json")
}
