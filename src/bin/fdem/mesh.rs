//! `fdem mesh CASE`: mesh a case and print the mesh statistics as JSON (with several
//! materials, each one's triangles, area and joints' compliance, and the interface
//! joints); with
//! `--netcdf FILE`, also write the mesh as a `result.nc` without records (what a run
//! digest's mesh is regenerated from).

use crate::{build_solver, ModelArgs};
use anyhow::{anyhow, Context, Result};
use clap::Args;
use fdem::run::driver::sample_interval;
use fdem::run::output::{write_mesh_file, CaseSource, ResultOptions};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub(crate) struct MeshArgs {
    /// case file (TOML)
    case: PathBuf,
    #[command(flatten)]
    model: ModelArgs,
    /// also write the mesh, the joints and the attributes to FILE, defined as a run's
    /// `result.nc` defines them, with no series, frame or event
    #[arg(long, value_name = "FILE")]
    netcdf: Option<PathBuf>,
}

/// The 5, 25, 50, 75 and 95 % quantiles of `x` (nearest rank), as `{"5": .., ...}`.
fn quantiles(mut x: Vec<f64>) -> serde_json::Map<String, serde_json::Value> {
    x.sort_by(f64::total_cmp);
    [5, 25, 50, 75, 95]
        .iter()
        .filter(|_| !x.is_empty())
        .map(|&q| {
            let i = ((q as f64 / 100.0) * (x.len() - 1) as f64).round() as usize;
            (q.to_string(), serde_json::json!(x[i]))
        })
        .collect()
}

pub(crate) fn cmd_mesh(a: MeshArgs) -> Result<()> {
    let case = a.model.case(&a.case)?;
    let pool = a.model.pool()?;
    pool.install(|| -> Result<()> {
        let solver = build_solver(&case, &a.case)?;
        if let Some(path) = &a.netcdf {
            let interval =
                sample_interval(&case, case.output.series_interval).map_err(|e| anyhow!("{e}"))?;
            let source = CaseSource {
                path: a.case.display().to_string(),
                text: std::fs::read_to_string(&a.case)
                    .with_context(|| format!("cannot read {}", a.case.display()))?,
            };
            let opts = ResultOptions::for_case(&case, interval, None);
            write_mesh_file(path, &solver, &opts, &source).map_err(|e| anyhow!("{e}"))?;
        }
        let mut v = serde_json::to_value(solver.mesh_stats()).context("mesh stats to JSON")?;
        if let Some(obj) = v.as_object_mut() {
            let model = solver.model();
            let h = case.mesh.element_size;
            let lengths: Vec<f64> = model.ranges.iter().map(|r| r.length / h).collect();
            let areas: Vec<f64> = model.area0.iter().map(|a| a / (h * h)).collect();
            obj.insert("joints".into(), serde_json::json!(solver.n_joints()));
            obj.insert("element_size_m".into(), serde_json::json!(h));
            obj.insert("mesh_seed".into(), serde_json::json!(case.mesh.seed));
            if let (Some(file), Some(info)) = (&case.mesh.file, &case.mesh.imported) {
                // an imported mesh: the file, its hash, where the element size came from
                obj.insert("mesh_file".into(), serde_json::json!(file));
                obj.insert("mesh_file_fnv1a".into(), serde_json::json!(info.fnv1a));
                obj.insert(
                    "element_size_from".into(),
                    serde_json::json!("the mesh file's mean edge"),
                );
            }
            obj.insert(
                "joint_compliance_c".into(),
                serde_json::json!(model.joint_compliance),
            );
            obj.insert(
                "joint_length_quantiles_h".into(),
                serde_json::json!(quantiles(lengths)),
            );
            obj.insert(
                "triangle_area_quantiles_h2".into(),
                serde_json::json!(quantiles(areas)),
            );
            // several materials: each one's triangles, area and joints' c, and the joints
            // on the interfaces
            if model.material_names.len() > 1 {
                let mut per = serde_json::Map::new();
                for (i, name) in model.material_names.iter().enumerate() {
                    let tris: Vec<usize> = (0..model.n_triangles())
                        .filter(|&t| model.tri_material[t] as usize == i)
                        .collect();
                    let area: f64 = tris.iter().map(|&t| model.area0[t]).sum();
                    let c = model.material_constants.get(i).map_or(f64::NAN, |k| k[2]);
                    per.insert(
                        name.clone(),
                        serde_json::json!({
                            "triangles": tris.len(),
                            "area_m2": area,
                            "joint_compliance_c": c,
                        }),
                    );
                }
                obj.insert("materials".into(), serde_json::Value::Object(per));
                let on_interfaces = model.joint_interface.iter().filter(|&&k| k == 1).count();
                obj.insert("interface_joints".into(), serde_json::json!(on_interfaces));
            }
        }
        println!(
            "{}",
            serde_json::to_string_pretty(&v).context("mesh stats to JSON")?
        );
        Ok(())
    })
}
