//! Meshes from Gmsh (`mesh.file`): the shipped UCS rectangle meshed by Gmsh against the
//! built-in mesher (modulus within 1 %, peak within the built-in meshes' scatter at the
//! same h), ASCII and binary MSH 4.1 read alike, flaws and materials from physical names,
//! and every bad file refused by name with nothing written.

use fdem::setup::case::{Case, Shape};
use fdem::setup::gmsh::{self, read_file};
use std::path::{Path, PathBuf};
use std::process::Command;

const FDEM: &str = env!("CARGO_BIN_EXE_fdem");

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A small MSH 4.1 ASCII file: `nodes` (tags 1, 2, ...), surfaces `(tag, physical
/// tags, element type, elements)`, curves `(tag, physical tags, 2-node lines)`, physical
/// names `(dim, tag, name)`.
/// One surface: its tag, physical tags, element type and elements (node indices).
type SurfaceBlock = (i32, Vec<i32>, u8, Vec<Vec<usize>>);

struct Msh<'a> {
    version: &'a str,
    names: Vec<(i32, i32, &'a str)>,
    nodes: Vec<[f64; 3]>,
    surfaces: Vec<SurfaceBlock>,
    curves: Vec<(i32, Vec<i32>, Vec<[usize; 2]>)>,
}

impl Msh<'_> {
    fn text(&self) -> String {
        let mut s = format!("$MeshFormat\n{} 0 8\n$EndMeshFormat\n", self.version);
        if !self.names.is_empty() {
            s += &format!("$PhysicalNames\n{}\n", self.names.len());
            for (d, t, n) in &self.names {
                s += &format!("{d} {t} \"{n}\"\n");
            }
            s += "$EndPhysicalNames\n";
        }
        let bbox = "0 0 0 1 1 0";
        s += &format!(
            "$Entities\n0 {} {} 0\n",
            self.curves.len(),
            self.surfaces.len()
        );
        let tags = |t: &[i32]| {
            let mut o = format!("{}", t.len());
            for x in t {
                o += &format!(" {x}");
            }
            o
        };
        for (tag, phys, _) in &self.curves {
            s += &format!("{tag} {bbox} {} 0\n", tags(phys));
        }
        for (tag, phys, _, _) in &self.surfaces {
            s += &format!("{tag} {bbox} {} 0\n", tags(phys));
        }
        s += "$EndEntities\n";
        let n = self.nodes.len();
        s += &format!("$Nodes\n1 {n} 1 {n}\n2 1 0 {n}\n");
        for i in 1..=n {
            s += &format!("{i}\n");
        }
        for p in &self.nodes {
            s += &format!("{} {} {}\n", p[0], p[1], p[2]);
        }
        s += "$EndNodes\n";
        let blocks = self.surfaces.len() + self.curves.len();
        let count: usize = self.surfaces.iter().map(|s| s.3.len()).sum::<usize>()
            + self.curves.iter().map(|c| c.2.len()).sum::<usize>();
        let min = usize::from(count > 0);
        s += &format!("$Elements\n{blocks} {count} {min} {count}\n");
        let mut tag = 1;
        for (ctag, _, lines) in &self.curves {
            s += &format!("1 {ctag} 1 {}\n", lines.len());
            for l in lines {
                s += &format!("{tag} {} {}\n", l[0] + 1, l[1] + 1);
                tag += 1;
            }
        }
        for (stag, _, ty, els) in &self.surfaces {
            s += &format!("2 {stag} {ty} {}\n", els.len());
            for e in els {
                s += &format!("{tag}");
                for v in e {
                    s += &format!(" {}", v + 1);
                }
                s += "\n";
                tag += 1;
            }
        }
        s += "$EndElements\n";
        s
    }
}

/// A 30 x 30 mm square of 4 x 4 nodes and 18 triangles: the left two columns of squares
/// surface 1, the right one surface 2. Node `(i, j)` is `4 j + i`.
fn grid<'a>() -> Msh<'a> {
    let mut nodes = Vec::new();
    for j in 0..4 {
        for i in 0..4 {
            nodes.push([0.01 * i as f64 - 0.015, 0.01 * j as f64 - 0.015, 0.0]);
        }
    }
    let (mut left, mut right) = (Vec::new(), Vec::new());
    for j in 0..3 {
        for i in 0..3 {
            let (a, b, c, d) = (4 * j + i, 4 * j + i + 1, 4 * j + i + 5, 4 * j + i + 4);
            let side = if i < 2 { &mut left } else { &mut right };
            side.push(vec![a, b, c]);
            side.push(vec![a, c, d]);
        }
    }
    Msh {
        version: "4.1",
        names: Vec::new(),
        nodes,
        surfaces: vec![(1, vec![], 2, left), (2, vec![], 2, right)],
        curves: Vec::new(),
    }
}

/// The case of `cases/ucs.toml` with `[geometry]` and `[mesh]` replaced by `mesh` (TOML
/// lines) and `extra` appended.
fn case_text(mesh: &str, extra: &str) -> String {
    let base = std::fs::read_to_string(root().join("cases/ucs.toml")).expect("ucs.toml");
    let (start, end) = (
        base.find("[geometry]").expect("geometry"),
        base.find("[loading]").expect("loading"),
    );
    format!(
        "{}[mesh]\n{mesh}\n\n{}\n{extra}\n",
        &base[..start],
        &base[end..]
    )
}

/// Write `msh` and a case naming it into a fresh folder; the case file's path.
fn write_case(dir: &Path, msh: &str, mesh_keys: &str, extra: &str) -> PathBuf {
    std::fs::write(dir.join("m.msh"), msh).expect("write msh");
    let case = dir.join("case.toml");
    let keys = format!("file = \"m.msh\"\n{mesh_keys}");
    std::fs::write(&case, case_text(&keys, extra)).expect("write case");
    case
}

/// Load and complete a case file; the error text if either refuses.
fn load(case: &Path) -> Result<Case, String> {
    let mut c = Case::load(case).map_err(|e| e.to_string())?;
    gmsh::complete(&mut c, case).map_err(|e| e.to_string())?;
    Ok(c)
}

#[test]
fn ascii_and_binary_msh_read_the_same_mesh() {
    let names = ["default"];
    let a = read_file(&root().join("tests/meshes/ucs.msh"), &names).expect("ascii");
    let b = read_file(&root().join("tests/meshes/ucs_binary.msh"), &names).expect("binary");
    // the same mesh from ASCII (16 digits) and binary (the doubles themselves)
    assert!(a.mesh.triangles == b.mesh.triangles, "the same triangles");
    assert!(a.mesh.edges == b.mesh.edges, "the same edges");
    assert_eq!(a.mesh.vertices.len(), b.mesh.vertices.len());
    let far = a
        .mesh
        .vertices
        .iter()
        .zip(&b.mesh.vertices)
        .map(|(p, q)| (p[0] - q[0]).abs().max((p[1] - q[1]).abs()))
        .fold(0.0, f64::max);
    assert!(far < 1e-15, "vertices {far:e} m apart");
    assert_ne!(a.info.fnv1a, b.info.fnv1a, "two files, two hashes");
    // the outline is the rectangle's four corners, counter-clockwise; no holes, no flaws
    let mut corners = a.geometry.outline_vertices.clone().expect("outline");
    corners.sort_by(|p, q| p.partial_cmp(q).expect("finite"));
    let want = [[-0.03, -0.06], [-0.03, 0.06], [0.03, -0.06], [0.03, 0.06]];
    assert_eq!(corners.len(), 4, "{corners:?}");
    for (p, q) in corners.iter().zip(want) {
        assert!((p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12);
    }
    assert!(a.geometry.holes.is_empty() && a.geometry.flaws.is_empty());
    assert_eq!(a.geometry.shape, Shape::Mesh);
    assert_eq!(a.surfaces.len(), 1);
    assert_eq!(a.surfaces[0].name.as_deref(), Some("default"));
    assert_eq!(a.mesh.stats.flaw_edges, 0);
    // Gmsh at h = 5 mm: a mean edge within 10 % of it
    let h = a.info.element_size;
    assert!((h / 5e-3 - 1.0).abs() < 0.1, "mean edge {h}");
    assert_eq!(
        a.mesh.stats.boundary_edges, 72,
        "2 (60 + 120) mm / 5 mm sides"
    );
}

/// The peak axial stress and Young's modulus of `fdem run CASE ARGS`.
fn peak_and_modulus(case: &Path, args: &[&str], out: &Path) -> (f64, f64) {
    let s = crate::common::run_summary(case, args, out);
    (
        s["peak_axial_stress_pa"].as_f64().expect("peak"),
        s["youngs_modulus_pa"].as_f64().expect("E"),
    )
}

/// The shipped UCS case on Gmsh's mesh of its rectangle (tests/meshes/ucs.geo, Delaunay,
/// h = 5 mm) against the built-in mesher's five realisations (mesh.seed 0 to 4) at the
/// same h, the imported mesh's mean edge: Young's modulus within 1 % of theirs (mean), the
/// peak inside their mean +- 3 standard deviations. Measured when written: E 54.22 GPa
/// against 54.30 (-0.15 %), peak 198.3 MPa against 175.9 to 198.8 (mean 186.0, sd 8.8).
#[test]
fn imported_ucs_rectangle_matches_the_built_in_mesher() {
    let dir = tempfile::tempdir().expect("tempdir");
    let stop = "[loading.stop]\npost_peak_fraction = 0.9\nend_axial_strain = 0.01\n";
    let strip = |t: String| {
        let i = t.find("[loading.stop]").expect("stop");
        let j = t[i..].find("\n\n").map_or(t.len(), |k| i + k);
        format!("{}{stop}{}", &t[..i], &t[j..])
    };
    let msh = root().join("tests/meshes/ucs.msh");
    let imported_case = dir.path().join("imported.toml");
    std::fs::write(
        &imported_case,
        strip(case_text(
            &format!("file = {:?}", msh.display().to_string()),
            "",
        )),
    )
    .expect("write");
    let built_case = dir.path().join("built.toml");
    let base = std::fs::read_to_string(root().join("cases/ucs.toml")).expect("ucs");
    std::fs::write(&built_case, strip(base)).expect("write");
    let h = load(&imported_case)
        .expect("imported case")
        .mesh
        .element_size;
    let hs = format!("{h:e}");
    let runs: Vec<(f64, f64)> = std::thread::scope(|s| {
        let mut handles =
            vec![s.spawn(|| peak_and_modulus(&imported_case, &[], &dir.path().join("i")))];
        for k in 0..5 {
            let (case, hs, out) = (&built_case, &hs, dir.path().join(format!("b{k}")));
            handles.push(s.spawn(move || {
                let seed = k.to_string();
                peak_and_modulus(case, &["--element-size", hs, "--mesh-seed", &seed], &out)
            }));
        }
        handles
            .into_iter()
            .map(|h| h.join().expect("run"))
            .collect()
    });
    let (peak, e) = runs[0];
    let built = &runs[1..];
    let n = built.len() as f64;
    let mean = |f: fn(&(f64, f64)) -> f64| built.iter().map(f).sum::<f64>() / n;
    let (peak_mean, e_mean) = (mean(|r| r.0), mean(|r| r.1));
    let sd = (built.iter().map(|r| (r.0 - peak_mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let report = format!(
        "imported: peak {:.1} MPa, E {:.2} GPa; built-in (5 seeds at h = {hs} m): peaks {:?} \
         MPa (mean {:.1}, sd {:.1}), E mean {:.2} GPa",
        peak / 1e6,
        e / 1e9,
        built
            .iter()
            .map(|r| (r.0 / 1e5).round() / 10.0)
            .collect::<Vec<_>>(),
        peak_mean / 1e6,
        sd / 1e6,
        e_mean / 1e9
    );
    eprintln!("{report}");
    assert!((e / e_mean - 1.0).abs() < 0.01, "modulus: {report}");
    assert!((peak - peak_mean).abs() <= 3.0 * sd, "peak: {report}");
}

#[test]
fn flaws_and_materials_come_from_physical_names() {
    let mut m = grid();
    m.names = vec![(2, 1, "default"), (2, 2, "soft"), (1, 3, "flaw_a")];
    m.surfaces[0].1 = vec![1];
    m.surfaces[1].1 = vec![2];
    // the interior edge from node (1, 1) to (2, 1), and a boundary curve not named flaw*
    m.curves = vec![(1, vec![3], vec![[5, 6]]), (2, vec![], vec![[0, 1]])];
    let dir = tempfile::tempdir().expect("tempdir");
    let soft = "[materials.soft]\nyoungs_modulus = 20e9\npoissons_ratio = 0.2\ndensity = 2500.0\n\
                tensile_strength = 3e6\ncohesion = 20e6\nfriction_angle_deg = 30.0\n\
                fracture_energy_i = 10.0\nfracture_energy_ii = 100.0\njoint_penalty = 2e11\n\
                contact_penalty = 1.1e11\ndamping_ratio = 0.5\nmass_damping = 0.0\n\
                rock_friction = 0.6\n";
    let case = write_case(dir.path(), &m.text(), "", soft);
    let c = load(&case).expect("valid");
    assert_eq!(c.geometry.flaws.len(), 1);
    let path = c.geometry.flaws[0].path.clone().expect("a path");
    assert_eq!(path.len(), 2);
    assert!((path[0][1] + 0.005).abs() < 1e-12 && (path[1][1] + 0.005).abs() < 1e-12);
    let imp = gmsh::read(&c).expect("read");
    assert_eq!(imp.mesh.stats.flaw_edges, 1);
    assert_eq!(imp.mesh.stats.triangles, 18);
    let soft_faces = imp.mesh.face_region.iter().filter(|&&m| m == 1).count();
    assert_eq!(soft_faces, 6, "the right column of squares is soft");
    // the model takes them: each face its material, the flaw no joint
    let s = fdem::solver::Solver::new(&c).expect("solver");
    assert_eq!(
        s.model().tri_material.iter().filter(|&&m| m == 1).count(),
        6
    );
    assert_eq!(s.n_joints(), imp.mesh.stats.interior_edges);
    let on_interface = s
        .model()
        .joint_interface
        .iter()
        .filter(|&&k| k == 1)
        .count();
    assert_eq!(on_interface, 3, "the three edges along x = 5 mm");
    // a surface whose triangles all turn clockwise is turned round
    let mut cw = grid();
    for t in cw.surfaces[1].3.iter_mut() {
        t.swap(1, 2);
    }
    let imp = read_file(&write_msh(dir.path(), "cw.msh", &cw.text()), &["default"]).expect("cw");
    assert_eq!(imp.turned, 1);
    assert_eq!(imp.mesh.stats.triangles, 18);
}

fn write_msh(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write");
    p
}

#[test]
fn bad_msh_files_are_refused_by_name() {
    let dir = tempfile::tempdir().expect("tempdir");
    type Edit = fn(&mut Msh);
    let cases: Vec<(&str, Edit, &str)> = vec![
        ("another version", |m| m.version = "2.2", "MSH version 2.2"),
        (
            "quadratic triangles",
            |m| {
                m.surfaces[0].2 = 9;
                for t in m.surfaces[0].3.iter_mut() {
                    let extra = t.clone();
                    t.extend(extra);
                }
            },
            "second- or higher-order triangles (Gmsh element type Tri6 = 9)",
        ),
        (
            "quadrangles",
            |m| m.surfaces[1] = (2, vec![], 3, vec![vec![2, 3, 7, 6]]),
            "quadrangles",
        ),
        (
            "an inverted triangle",
            |m| m.surfaces[0].3[3].swap(1, 2),
            "triangle 4 of surface 1 is inverted",
        ),
        (
            "a degenerate triangle",
            |m| m.surfaces[0].3[0] = vec![0, 1, 2],
            "triangle 1 is degenerate",
        ),
        (
            "a physical name that names no material",
            |m| {
                m.names = vec![(2, 7, "granite")];
                m.surfaces[0].1 = vec![7];
            },
            "physical surface \"granite\" (of surface 1) names no material of the case \
             (it has default)",
        ),
        (
            "a node off the plane",
            |m| m.nodes[0][2] = 0.001,
            "off the x-y plane",
        ),
        (
            "a flaw on the outline",
            |m| {
                m.names = vec![(1, 3, "flaw")];
                m.curves = vec![(1, vec![3], vec![[0, 1]])];
            },
            "physical curve \"flaw\": its line 1 is not an interior edge",
        ),
        (
            "two pieces",
            |m| {
                // the right column's nodes doubled: a seam the surfaces do not share
                let n = m.nodes.len();
                let copy: Vec<[f64; 3]> = m.nodes.clone();
                m.nodes.extend(copy);
                for t in m.surfaces[1].3.iter_mut() {
                    for v in t.iter_mut() {
                        *v += n;
                    }
                }
            },
            "form 2 separate pieces",
        ),
        (
            "no triangles",
            |m| {
                // only lines: Gmsh's file of a mesh whose surfaces are not in a physical
                // group when some curve is
                m.surfaces.clear();
                m.curves = vec![(1, vec![], vec![[5, 6]])];
            },
            "has no triangles",
        ),
    ];
    let mut failures = Vec::new();
    for (what, edit, want) in cases {
        let mut m = grid();
        edit(&mut m);
        let sub = dir.path().join(what.replace(' ', "_"));
        std::fs::create_dir_all(&sub).expect("dir");
        let case = write_case(&sub, &m.text(), "", "");
        match load(&case) {
            Ok(_) => failures.push(format!("{what}: accepted")),
            Err(e) if !e.contains(want) || !e.contains("m.msh") => {
                failures.push(format!("{what}: {e}\n  (wanted {want:?})"))
            }
            Err(_) => {}
        }
        // the CLI refuses it too, and writes nothing
        let out = sub.join("out");
        let st = Command::new(FDEM)
            .arg("run")
            .arg(&case)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("fdem");
        let stderr = String::from_utf8_lossy(&st.stderr);
        if st.status.success() || !stderr.contains(want) || out.exists() {
            failures.push(format!("{what}: CLI status {}, {stderr}", st.status));
        }
    }
    // garbage after a good header
    let bad = write_msh(
        dir.path(),
        "garbage.msh",
        "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\nnot numbers\n$EndNodes\n",
    );
    match read_file(&bad, &["default"]) {
        Err(e) if e.to_string().contains("is not a readable MSH 4.1 file") => {}
        other => failures.push(format!("garbage: {other:?}")),
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_case_with_a_mesh_file_refuses_the_keys_the_mesh_replaces() {
    let dir = tempfile::tempdir().expect("tempdir");
    let msh = grid().text();
    let cases = [
        (
            "element_size = 1e-3",
            "",
            "mesh.element_size is taken from the mesh",
        ),
        ("seed = 3", "", "mesh.seed = 3: an imported mesh"),
        (
            "",
            "[geometry]\nshape = \"rectangle\"\nwidth = 0.06\nheight = 0.12\n",
            "geometry.shape is not used with mesh.file",
        ),
        (
            "",
            "[geometry]\nflaws = [{ centre = [0.0, 0.0], length = 0.01, angle_deg = 0.0 }]\n",
            "geometry.flaws is not used with mesh.file",
        ),
    ];
    for (i, (mesh_keys, extra, want)) in cases.iter().enumerate() {
        let sub = dir.path().join(i.to_string());
        std::fs::create_dir_all(&sub).expect("dir");
        let case = write_case(&sub, &msh, mesh_keys, extra);
        let e = load(&case).expect_err(want);
        assert!(e.contains(want), "{e}\n  (wanted {want:?})");
    }
    // not a .msh, a missing file, and no geometry and no mesh file
    let sub = dir.path().join("names");
    std::fs::create_dir_all(&sub).expect("dir");
    let case = sub.join("case.toml");
    std::fs::write(&case, case_text("file = \"m.vtk\"", "")).expect("write");
    assert!(load(&case).expect_err("vtk").contains("is not a Gmsh mesh"));
    std::fs::write(&case, case_text("file = \"absent.msh\"", "")).expect("write");
    let e = load(&case).expect_err("absent");
    assert!(e.contains("absent.msh: cannot read it"), "{e}");
    std::fs::write(&case, case_text("element_size = 1e-3", "")).expect("write");
    let e = load(&case).expect_err("no geometry");
    assert!(e.contains("geometry.shape is missing"), "{e}");
    // an imported mesh runs at its own element size only
    let case = write_case(&sub, &msh, "", "");
    let st = Command::new(FDEM)
        .args(["mesh"])
        .arg(&case)
        .args(["--element-size", "1e-3"])
        .output()
        .expect("fdem");
    assert!(!st.status.success());
    assert!(String::from_utf8_lossy(&st.stderr).contains("do not apply to an imported mesh"));
}

#[test]
fn a_changed_mesh_file_is_refused_by_a_case_read_before() {
    let dir = tempfile::tempdir().expect("tempdir");
    let case = write_case(dir.path(), &grid().text(), "", "");
    let c = load(&case).expect("valid");
    // the case as a run records it (JSON) completes again against the same file
    let json = serde_json::to_string(&c).expect("json");
    let mut again: Case = serde_json::from_str(&json).expect("back");
    gmsh::complete(&mut again, &case).expect("the same file");
    assert_eq!(again, c);
    // a node moved: the solver and a completion both refuse it
    let mut m = grid();
    m.nodes[5][0] += 1e-4;
    std::fs::write(dir.path().join("m.msh"), m.text()).expect("write");
    let e = gmsh::complete(&mut again, &case).expect_err("changed");
    assert!(e.to_string().contains("the file changed"), "{e}");
    let e = fdem::solver::Solver::new(&c).err().expect("changed");
    assert!(e.to_string().contains("mesh.file changed"), "{e}");
}

#[test]
fn fdem_mesh_reports_an_imported_mesh() {
    let out = Command::new(FDEM)
        .arg("mesh")
        .arg(root().join("tests/cases/ucs_gmsh.toml"))
        .output()
        .expect("fdem mesh");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let imp = read_file(&root().join("tests/meshes/ucs.msh"), &["default"]).expect("read");
    assert_eq!(v["triangles"], imp.mesh.stats.triangles);
    assert_eq!(v["element_size_m"].as_f64(), Some(imp.info.element_size));
    assert_eq!(v["mesh_file"], "../meshes/ucs.msh");
    assert_eq!(v["mesh_file_fnv1a"], imp.info.fnv1a.as_str());
}

/// Random line edits of two good files (a line dropped, doubled, or a number in it
/// changed): the reader refuses or reads each, and never panics.
#[test]
fn mutated_msh_files_never_panic_the_reader() {
    let texts = [
        grid().text(),
        std::fs::read_to_string(root().join("tests/meshes/ucs.msh")).expect("ucs.msh"),
    ];
    let dir = tempfile::tempdir().expect("tempdir");
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = move |n: usize| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % n as u64) as usize
    };
    let (mut read, mut refused) = (0, 0);
    for (f, text) in texts.iter().enumerate() {
        for i in 0..150 {
            let mut lines: Vec<String> = text.lines().map(String::from).collect();
            for _ in 0..1 + next(3) {
                let k = next(lines.len());
                match next(3) {
                    0 => {
                        lines.remove(k);
                    }
                    1 => lines.insert(k, lines[k].clone()),
                    _ => {
                        let words: Vec<String> = lines[k]
                            .split(' ')
                            .map(|w| {
                                if next(3) == 0 {
                                    ["0", "-1", "7", "1e300", "nan", "99999999"][next(6)].into()
                                } else {
                                    w.to_string()
                                }
                            })
                            .collect();
                        lines[k] = words.join(" ");
                    }
                }
            }
            let path = dir.path().join(format!("m{f}_{i}.msh"));
            std::fs::write(&path, lines.join("\n") + "\n").expect("write");
            let r = std::panic::catch_unwind(|| read_file(&path, &["default"]).map(|_| ()));
            match r {
                Err(_) => panic!("the reader panicked on {}", path.display()),
                Ok(Ok(())) => read += 1,
                Ok(Err(_)) => refused += 1,
            }
        }
    }
    eprintln!("{read} mutants read, {refused} refused");
    assert!(refused > 0);
}
