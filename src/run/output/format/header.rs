//! What the writer thread needs to define `result.nc`: the options ([`ResultOptions`]),
//! where the case came from ([`CaseSource`]), and the [`Header`]: the reference mesh and
//! joints and the global attributes, made from the model and the case.

use crate::kernels::joint::{SHEAR_TYPE, TENSILE_TYPE};
use crate::run::output::frames::FieldSet;
use crate::setup::case::{Case, Outline};
use crate::setup::model::Model;
use netcdf::AttributeValue;

/// Frames when the frame interval is automatic: the estimated stop time / this.
pub const AUTO_FRAMES: f64 = 100.0;

/// How to write `result.nc`.
#[derive(Debug, Clone, PartialEq)]
pub struct ResultOptions {
    pub fields: FieldSet,
    /// fields as f64 (else f32)
    pub double: bool,
    /// 0 (off) to 9
    pub deflate_level: u32,
    /// interval of the regular frames [s]; frames are taken at series samples
    pub frame_interval: f64,
    /// interval of the series [s] (recorded as an attribute)
    pub series_interval: f64,
}

impl ResultOptions {
    /// From the case's `[output]` table: `series_interval` is the run's actual interval,
    /// `stop_time` the estimated stop time (for the automatic frame interval).
    pub fn for_case(case: &Case, series_interval: f64, stop_time: Option<f64>) -> ResultOptions {
        let spec = &case.output;
        let frame_interval = if spec.frame_interval > 0.0 {
            spec.frame_interval
        } else {
            stop_time.map_or(series_interval * 20.0, |t| t / AUTO_FRAMES)
        };
        ResultOptions {
            fields: FieldSet::from_spec(spec),
            double: spec.precision == "f64",
            deflate_level: spec.deflate_level,
            // whole series samples, at least one
            frame_interval: frame_interval.max(series_interval),
            series_interval,
        }
    }
}

/// Where a run's case came from, for the file's attributes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CaseSource {
    /// the case file's path
    pub path: String,
    /// the case file's own text
    pub text: String,
}

fn min_max(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    })
}

/// Every key of a JSON value flattened with dots (`a.b.0.c`), as attributes.
fn flatten_json(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, AttributeValue)>) {
    use serde_json::Value;
    match v {
        Value::Null => {}
        Value::Bool(b) => out.push((prefix.into(), if *b { "true" } else { "false" }.into())),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                out.push((prefix.into(), i.into()));
            } else if let Some(x) = n.as_f64() {
                out.push((prefix.into(), x.into()));
            }
        }
        Value::String(s) => out.push((prefix.into(), s.clone().into())),
        Value::Array(a) => {
            if !a.is_empty() && a.iter().all(Value::is_number) {
                let xs: Vec<f64> = a.iter().filter_map(Value::as_f64).collect();
                out.push((prefix.into(), xs.into()));
            } else {
                for (i, x) in a.iter().enumerate() {
                    flatten_json(&format!("{prefix}.{i}"), x, out);
                }
            }
        }
        Value::Object(m) => {
            for (k, x) in m {
                flatten_json(&format!("{prefix}.{k}"), x, out);
            }
        }
    }
}

/// Everything the writer thread needs to define the file: the reference mesh and joints,
/// the options and the global attributes.
#[derive(Debug, Clone)]
pub struct Header {
    pub n_face: usize,
    pub x0: Vec<[f64; 2]>,
    pub area: Vec<f64>,
    pub joints: Vec<[u32; 4]>,
    pub joint_faces: Vec<[u32; 2]>,
    pub joint_length: Vec<f64>,
    /// each triangle's material and the materials' names (`face_material`)
    pub face_material: Vec<i32>,
    pub material_names: Vec<String>,
    /// 1 for a joint between two materials (`joint_interface`)
    pub joint_interface: Vec<i8>,
    pub opts: ResultOptions,
    pub attrs: Vec<(String, AttributeValue)>,
}

/// The global attributes being gathered.
#[derive(Default)]
struct Attrs(Vec<(String, AttributeValue)>);

impl Attrs {
    fn put(&mut self, k: &str, v: impl Into<AttributeValue>) {
        self.0.push((k.to_string(), v.into()));
    }
}

impl Header {
    /// The header of a run of `model` written with `opts`.
    pub fn of(model: &Model, opts: &ResultOptions, source: &CaseSource) -> Header {
        let mut a = Attrs::default();
        identity_attrs(&mut a, &model.case);
        case_attrs(&mut a, model, source);
        model_attrs(&mut a, model);
        output_attrs(&mut a, opts);
        Header {
            n_face: model.n_triangles(),
            x0: model.x0.clone(),
            area: model.area0.clone(),
            joints: model.joints.iter().map(|j| j.nodes).collect(),
            joint_faces: model.joints.iter().map(|j| j.tris).collect(),
            joint_length: model.ranges.iter().map(|r| r.length).collect(),
            face_material: model.tri_material.iter().map(|&m| m as i32).collect(),
            material_names: model.material_names.clone(),
            joint_interface: model.joint_interface.iter().map(|&k| k as i8).collect(),
            opts: opts.clone(),
            attrs: a.0,
        }
    }
}

/// CF's identification: conventions, title, source, history, version.
fn identity_attrs(a: &mut Attrs, case: &Case) {
    let version = env!("CARGO_PKG_VERSION");
    a.put("Conventions", "CF-1.11 UGRID-1.0");
    let title = if case.title.is_empty() {
        "FDEM run".to_string()
    } else {
        case.title.clone()
    };
    a.put("title", title);
    a.put(
        "source",
        format!("fdem {version}, 2-D combined finite-discrete element solver"),
    );
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    a.put(
        "history",
        format!("written by fdem {version} (unix time {now} s)"),
    );
    a.put("fdem_version", version);
}

/// The case as run (TOML, JSON, its own text, every key flattened) and the specimen.
fn case_attrs(a: &mut Attrs, model: &Model, source: &CaseSource) {
    let case = &model.case;
    a.put("case_toml", toml::to_string(case).unwrap_or_default());
    let json = serde_json::to_value(case).unwrap_or(serde_json::Value::Null);
    a.put("case_json", json.to_string());
    a.put("case_source", source.text.clone());
    a.put("case_path", source.path.clone());
    flatten_json("case", &json, &mut a.0);
    match case.geometry.outline() {
        Outline::Rectangle { .. } => a.put("shape", "rectangle"),
        Outline::Disc { radius } => {
            a.put("shape", "disc");
            a.put("disc_radius_m", radius);
        }
        Outline::Polygon { .. } => a.put("shape", "polygon"),
    }
    if let Some(file) = &case.mesh.file {
        a.put("mesh_file", file.clone());
    }
    a.put("hole_count", case.geometry.holes.len() as i32);
    a.put("specimen_width_m", model.width);
    a.put("specimen_height_m", model.height);
    let flaws = &case.geometry.flaws;
    a.put("flaw_count", flaws.len() as i32);
    a.put(
        "flaw_angle_deg",
        flaws.first().and_then(|f| f.angle_deg).unwrap_or(f64::NAN),
    );
}

/// The model's derived parameters: the time step, the sizes, the laws' constants.
fn model_attrs(a: &mut Attrs, model: &Model) {
    let case = &model.case;
    a.put("dt_s", model.dt);
    a.put("dt_gershgorin_s", model.dt_gershgorin);
    if model.dt_eigenvalue > 0.0 {
        a.put("dt_eigenvalue_s", model.dt_eigenvalue);
    }
    a.put("element_size_m", model.h);
    a.put("mesh_seed", case.mesh.seed as i64);
    a.put("n_triangles", model.n_triangles() as i64);
    a.put("n_joints", model.n_joints() as i64);
    a.put("joint_penalty_pa", model.joint_law.penalty);
    a.put("joint_compliance_c", model.joint_compliance);
    a.put(
        "plane",
        match model.case.geometry.plane {
            crate::setup::case::Plane::Stress => "stress",
            crate::setup::case::Plane::Strain => "strain",
        },
    );
    a.put("triangle_youngs_modulus_pa", model.triangle_youngs_modulus);
    a.put("triangle_poissons_ratio", model.triangle_poissons_ratio);
    a.put("contact_penalty_pa", model.contact_law.penalty);
    let platen = if case.solver.platen_penalty > 0.0 {
        case.solver.platen_penalty
    } else {
        model.contact_law.penalty
    };
    a.put("platen_penalty_pa", platen);
    a.put(
        "contact_tangential_stiffness_pa_per_m",
        model.contact_law.tangential_stiffness,
    );
    let r = &model.ranges;
    for (name, (lo, hi)) in [
        ("opening_elastic_limit_m", min_max(r.iter().map(|r| r.op))),
        ("opening_softening_range_m", min_max(r.iter().map(|r| r.ot))),
        ("slip_softening_range_m", min_max(r.iter().map(|r| r.st))),
        ("viscosity_pa_s", min_max(model.tri_eta.iter().copied())),
    ] {
        a.put(&format!("{name}_min"), lo);
        a.put(&format!("{name}_max"), hi);
    }
    a.put("softening_integral", model.softening_integral);
    a.put("mass_damping_per_s", model.mass_damping);
    a.put("damaged_threshold", model.damaged_threshold);
    a.put("damage_type_tensile_min", TENSILE_TYPE);
    a.put("damage_type_shear_max", SHEAR_TYPE);
    a.put("contact_buffer_m", model.contact_buffer);
}

/// How the file itself is written.
fn output_attrs(a: &mut Attrs, opts: &ResultOptions) {
    a.put("series_interval_s", opts.series_interval);
    a.put("frame_interval_s", opts.frame_interval);
    a.put("field_precision", if opts.double { "f64" } else { "f32" });
    a.put("deflate_level", opts.deflate_level as i32);
}
