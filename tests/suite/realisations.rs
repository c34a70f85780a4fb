//! Mesh realisations (`mesh.seed`): the same seed gives the same model bit for bit on 1
//! and 2 threads, another seed another mesh, and the seed is recorded in `summary.json`
//! and `result.nc`, set by the case key or by `--mesh-seed`.

use fdem::setup::case::Case;
use fdem::solver::Solver;
use netcdf::AttributeValue;
use std::path::Path;
use std::process::Command;

const FDEM: &str = env!("CARGO_BIN_EXE_fdem");

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn single_flaw(seed: u64) -> Case {
    let mut case = Case::load(&root().join("cases/single_flaw.toml"))
        .expect("case")
        .with_element_size(2.5e-3);
    case.mesh.seed = seed;
    case
}

/// The model's reference positions and the joints' triangles, as bits.
fn model_bits(case: &Case, threads: usize) -> (Vec<[u64; 2]>, usize, usize) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    pool.install(|| {
        let s = Solver::new(case).expect("model");
        let x0 = s.model().x0.iter().map(|p| p.map(f64::to_bits)).collect();
        (x0, s.n_triangles(), s.n_joints())
    })
}

#[test]
fn a_seed_is_one_mesh_on_any_thread_count_and_seeds_differ() {
    let one = model_bits(&single_flaw(3), 1);
    assert_eq!(
        one,
        model_bits(&single_flaw(3), 2),
        "seed 3: 1 and 2 threads"
    );
    assert_eq!(one, model_bits(&single_flaw(3), 1), "seed 3: again");
    let zero = model_bits(&single_flaw(0), 1);
    assert_ne!(one.0, zero.0, "seed 3 is not seed 0's mesh");
    // seed 0 is the mesh without the key
    let mut plain = Case::load(&root().join("cases/single_flaw.toml"))
        .expect("case")
        .with_element_size(2.5e-3);
    assert_eq!(plain.mesh.seed, 0);
    assert_eq!(model_bits(&plain, 2), zero);
    // the key left out of the serialised case when 0 (the fingerprints of the cases
    // before it stay), written when set
    let json = serde_json::to_string(&plain).expect("json");
    assert!(!json.contains("\"seed\""), "{json}");
    plain.mesh.seed = 7;
    assert!(serde_json::to_string(&plain)
        .expect("json")
        .contains("\"seed\":7"));
}

fn i64_attr(f: &netcdf::File, name: &str) -> i64 {
    match f.attribute(name).map(|a| a.value()) {
        Some(Ok(AttributeValue::Longlong(x))) => x,
        Some(Ok(AttributeValue::Int(x))) => x as i64,
        other => panic!("attribute {name}: {other:?}"),
    }
}

/// `--mesh-seed N` and the case key `mesh.seed = N` give the same run, recorded as
/// `mesh_seed` in `summary.json` and `result.nc`; a negative seed is refused.
#[test]
fn the_seed_is_set_by_key_or_flag_and_recorded() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(root().join("tests/cases/tiny.toml")).expect("tiny");
    let keyed = dir.path().join("keyed.toml");
    std::fs::write(
        &keyed,
        text.replace("element_size = 4e-3", "element_size = 4e-3\nseed = 5"),
    )
    .expect("write");
    let run = |args: &[&str], out: &str| {
        let o = Command::new(FDEM)
            .arg("run")
            .args(args)
            .args(["--quiet", "--out"])
            .arg(dir.path().join(out))
            .current_dir(root())
            .output()
            .expect("fdem runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let s: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join(out).join("summary.json")).expect("json"),
        )
        .expect("json");
        let f = netcdf::open(dir.path().join(out).join("result.nc")).expect("result.nc");
        (s, i64_attr(&f, "mesh_seed"))
    };
    let (by_flag, nc_flag) = run(&["tests/cases/tiny.toml", "--mesh-seed", "5"], "flag");
    let keyed_path = keyed.display().to_string();
    let (by_key, nc_key) = run(&[&keyed_path], "key");
    let (plain, nc_plain) = run(&["tests/cases/tiny.toml"], "plain");
    assert_eq!((nc_flag, nc_key, nc_plain), (5, 5, 0));
    assert_eq!(by_flag["mesh_seed"], 5);
    assert_eq!(by_key["mesh_seed"], 5);
    assert_eq!(plain["mesh_seed"], 0);
    for k in [
        "peak_axial_stress_pa",
        "steps",
        "triangles",
        "joints",
        "energies",
    ] {
        assert_eq!(by_flag[k], by_key[k], "{k}: flag and key");
    }
    assert_ne!(by_flag["mesh"], plain["mesh"], "another mesh");
    let o = Command::new(FDEM)
        .args(["mesh", "tests/cases/tiny.toml", "--mesh-seed", "-1"])
        .current_dir(root())
        .output()
        .expect("fdem runs");
    assert!(!o.status.success());
}
