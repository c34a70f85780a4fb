//! The layout of `result.nc`, declared once: [`DIMENSIONS`] and [`VARIABLES`], one row per
//! variable (name, dimensions, type, units, long name, attributes, which `output.fields`
//! entry selects it, and where its values come from). The writer defines the file from
//! these rows and fills every variable through its row's [`Source`], so a new field is one
//! row (and its line in `docs/result-format.md`, which a test holds against this table).
//! The global attributes are made by [`Header::of`] from the model and the case.

use super::frames::{FieldSet, Frame, FRAME_FLAG_MEANINGS};
use crate::run::driver::SeriesRow;
use crate::setup::case::{Case, Outline};
use crate::setup::model::Model;
use crate::solver::records::BreakEvent;
use crate::solver::step::{SHEAR_TYPE, TENSILE_TYPE};
use netcdf::{AttributeValue, FileMut};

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

/// What kind of numbers a variable holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    F64,
    /// a frame field: f32, or f64 with `precision = "f64"`
    Field,
    I32,
    I64,
    I8,
}

impl Kind {
    /// The name of the type in `docs/result-format.md`.
    pub fn doc_name(self) -> &'static str {
        match self {
            Kind::F64 => "f64",
            Kind::Field => "field",
            Kind::I32 => "int32",
            Kind::I64 => "int64",
            Kind::I8 => "int8",
        }
    }

    /// Bytes of one value.
    pub fn width(self, double: bool) -> usize {
        match self {
            Kind::F64 | Kind::I64 => 8,
            Kind::Field if double => 8,
            Kind::Field | Kind::I32 => 4,
            Kind::I8 => 1,
        }
    }
}

/// An attribute value of the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Attr {
    Str(&'static str),
    I32(i32),
    I32s(&'static [i32]),
    I8s(&'static [i8]),
}

impl Attr {
    pub fn value(self) -> AttributeValue {
        match self {
            Attr::Str(s) => s.into(),
            Attr::I32(i) => i.into(),
            Attr::I32s(v) => v.to_vec().into(),
            Attr::I8s(v) => v.to_vec().into(),
        }
    }

    /// The value as `docs/result-format.md` writes it (`"text"`, `2`, `0 1 2`).
    pub fn doc_text(self) -> String {
        let join = |v: Vec<String>| v.join(" ");
        match self {
            Attr::Str(s) => format!("\"{s}\""),
            Attr::I32(i) => i.to_string(),
            Attr::I32s(v) => join(v.iter().map(i32::to_string).collect()),
            Attr::I8s(v) => join(v.iter().map(i8::to_string).collect()),
        }
    }
}

/// Where a variable lies on the two UGRID meshes (its `mesh` and `location` attributes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum At {
    /// not a data variable of a mesh (coordinates, connectivity, series, events)
    Nowhere,
    Node,
    Face,
    /// a joint: an edge of the `joints` mesh
    Edge,
}

/// A value of the series, an event or a frame's own scalars.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Num {
    F(f64),
    I(i64),
}

impl Num {
    fn f64(self) -> f64 {
        match self {
            Num::F(x) => x,
            Num::I(i) => i as f64,
        }
    }
    fn i64(self) -> i64 {
        match self {
            Num::F(x) => x as i64,
            Num::I(i) => i,
        }
    }
}

/// The values of a static variable (the mesh and the joints).
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    F64(Vec<f64>),
    I32(Vec<i32>),
}

/// The values of one field of one frame (empty when the frame does not hold it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FieldValues<'a> {
    F64(&'a [f64]),
    I32(&'a [i32]),
    I8(&'a [i8]),
}

impl FieldValues<'_> {
    fn len(self) -> usize {
        match self {
            FieldValues::F64(v) => v.len(),
            FieldValues::I32(v) => v.len(),
            FieldValues::I8(v) => v.len(),
        }
    }
}

/// Where a variable's values come from.
#[derive(Debug, Clone, Copy)]
pub enum Source {
    /// a UGRID topology's container: one 0, written with the mesh
    Topology,
    /// the reference mesh and joints, written once with the definitions
    Static(fn(&Header) -> Values),
    /// a column of the scalar series (the rows of `series.csv`)
    Series(fn(&SeriesRow) -> Num),
    /// one value per field frame
    FrameScalar(fn(&Frame) -> Num),
    /// one field per frame
    Field(for<'a> fn(&'a Frame) -> FieldValues<'a>),
    /// a column of the break-event catalogue
    Event(fn(&BreakEvent) -> Num),
}

/// One variable of `result.nc`.
#[derive(Debug, Clone, Copy)]
pub struct Var {
    pub name: &'static str,
    pub dims: &'static [&'static str],
    pub kind: Kind,
    /// `None`: no `units` attribute (connectivity, flags, identifiers)
    pub units: Option<&'static str>,
    pub long_name: &'static str,
    pub at: At,
    /// further attributes, after `units`, `long_name`, `mesh` and `location`
    pub attrs: &'static [(&'static str, Attr)],
    /// the `output.fields` entry that selects this frame field (`None`: always written)
    pub field: Option<&'static str>,
    pub source: Source,
}

impl Var {
    /// Every attribute of the variable, in the order written.
    pub fn all_attrs(&self) -> Vec<(&'static str, Attr)> {
        // a UGRID role first, as readers list it
        let is_role = |(k, _): &&(&str, Attr)| *k == "cf_role";
        let mut a: Vec<(&'static str, Attr)> = self.attrs.iter().filter(is_role).copied().collect();
        if let Some(u) = self.units {
            a.push(("units", Attr::Str(u)));
        }
        a.push(("long_name", Attr::Str(self.long_name)));
        let (mesh, location) = match self.at {
            At::Nowhere => (None, None),
            At::Node => (Some("mesh"), Some("node")),
            At::Face => (Some("mesh"), Some("face")),
            At::Edge => (Some("joints"), Some("edge")),
        };
        if let (Some(m), Some(l)) = (mesh, location) {
            a.push(("mesh", Attr::Str(m)));
            a.push(("location", Attr::Str(l)));
        }
        a.extend(self.attrs.iter().filter(|x| !is_role(x)));
        a
    }

    /// Whether a file with `fields` holds this variable.
    pub fn written(&self, fields: &FieldSet) -> bool {
        self.field.is_none_or(|f| fields.has(f))
    }

    /// The chunk shape: 1-D variables along an unlimited dimension in blocks, a frame field
    /// one frame per chunk, static data unchunked.
    fn chunking(&self, sizes: &Sizes) -> Option<Vec<usize>> {
        match self.source {
            Source::Series(_) | Source::Event(_) => Some(vec![1024]),
            Source::FrameScalar(_) => Some(vec![64]),
            Source::Field(_) => Some(vec![1, sizes.of(self.dims[1]).max(1)]),
            Source::Topology | Source::Static(_) => None,
        }
    }
}

/// The length of a dimension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Len {
    Nodes,
    Faces,
    Joints,
    Fixed(usize),
    Unlimited,
}

/// The dimensions of `result.nc`, in the order defined.
pub const DIMENSIONS: [(&str, Len); 8] = [
    ("n_node", Len::Nodes),
    ("n_face", Len::Faces),
    ("n_face_nodes", Len::Fixed(3)),
    ("n_joint", Len::Joints),
    ("two", Len::Fixed(2)),
    ("series_time", Len::Unlimited),
    ("time", Len::Unlimited),
    ("event", Len::Unlimited),
];

/// The lengths of the mesh's dimensions.
struct Sizes {
    nodes: usize,
    faces: usize,
    joints: usize,
}

impl Sizes {
    fn of(&self, dim: &str) -> usize {
        match DIMENSIONS.iter().find(|(n, _)| *n == dim).map(|d| d.1) {
            Some(Len::Nodes) => self.nodes,
            Some(Len::Faces) => self.faces,
            Some(Len::Joints) => self.joints,
            Some(Len::Fixed(n)) => n,
            Some(Len::Unlimited) | None => 0,
        }
    }
}

const S: &[&str] = &["series_time"];
const E: &[&str] = &["event"];
const T: &[&str] = &["time"];
const TN: &[&str] = &["time", "n_node"];
const TF: &[&str] = &["time", "n_face"];
const TJ: &[&str] = &["time", "n_joint"];

/// A static variable.
const fn stat(
    name: &'static str,
    dims: &'static [&'static str],
    kind: Kind,
    units: Option<&'static str>,
    long_name: &'static str,
    attrs: &'static [(&'static str, Attr)],
    get: fn(&Header) -> Values,
) -> Var {
    Var {
        name,
        dims,
        kind,
        units,
        long_name,
        at: At::Nowhere,
        attrs,
        field: None,
        source: Source::Static(get),
    }
}

/// A reference coordinate (`standard_name` `projection_x_coordinate` or `..._y_...`).
const fn coord(
    name: &'static str,
    dim: &'static [&'static str],
    long_name: &'static str,
    y: bool,
    get: fn(&Header) -> Values,
) -> Var {
    let std_name: &'static [(&'static str, Attr)] = if y {
        &[("standard_name", Attr::Str("projection_y_coordinate"))]
    } else {
        &[("standard_name", Attr::Str("projection_x_coordinate"))]
    };
    stat(name, dim, Kind::F64, Some("m"), long_name, std_name, get)
}

/// A column of the series (f64 with units, or a count).
const fn series(
    name: &'static str,
    kind: Kind,
    units: &'static str,
    long_name: &'static str,
    get: fn(&SeriesRow) -> Num,
) -> Var {
    Var {
        name,
        dims: S,
        kind,
        units: Some(units),
        long_name,
        at: At::Nowhere,
        attrs: &[],
        field: None,
        source: Source::Series(get),
    }
}

/// A column of the event catalogue.
const fn event(
    name: &'static str,
    kind: Kind,
    units: Option<&'static str>,
    long_name: &'static str,
    attrs: &'static [(&'static str, Attr)],
    get: fn(&BreakEvent) -> Num,
) -> Var {
    Var {
        name,
        dims: E,
        kind,
        units,
        long_name,
        at: At::Nowhere,
        attrs,
        field: None,
        source: Source::Event(get),
    }
}

/// A field of the frames, selected by `output.fields` entry `field`.
#[allow(clippy::too_many_arguments)]
const fn field(
    name: &'static str,
    dims: &'static [&'static str],
    kind: Kind,
    units: Option<&'static str>,
    long_name: &'static str,
    attrs: &'static [(&'static str, Attr)],
    selected_by: &'static str,
    get: for<'a> fn(&'a Frame) -> FieldValues<'a>,
) -> Var {
    let at = match dims[1].as_bytes() {
        b"n_node" => At::Node,
        b"n_face" => At::Face,
        _ => At::Edge,
    };
    Var {
        name,
        dims,
        kind,
        units,
        long_name,
        at,
        attrs,
        field: Some(selected_by),
        source: Source::Field(get),
    }
}

fn xs(h: &Header, k: usize) -> Values {
    Values::F64(h.x0.iter().map(|p| p[k]).collect())
}
fn centroids(h: &Header, k: usize) -> Values {
    let x = &h.x0;
    Values::F64(
        (0..h.n_face)
            .map(|t| (x[3 * t][k] + x[3 * t + 1][k] + x[3 * t + 2][k]) / 3.0)
            .collect(),
    )
}
fn midpoints(h: &Header, k: usize) -> Values {
    Values::F64(
        h.joints
            .iter()
            .map(|j| 0.5 * (h.x0[j[0] as usize][k] + h.x0[j[1] as usize][k]))
            .collect(),
    )
}
fn pairs<const N: usize>(v: &[[u32; N]], a: usize, b: usize) -> Values {
    Values::I32(v.iter().flat_map(|j| [j[a] as i32, j[b] as i32]).collect())
}

/// The damage type class of an event: 0 tensile, 1 shear, 2 mixed.
fn event_class(damage_type: f64) -> i64 {
    if damage_type >= TENSILE_TYPE {
        0
    } else if damage_type <= SHEAR_TYPE {
        1
    } else {
        2
    }
}

const TOPOLOGY_2D: &[(&str, Attr)] = &[
    ("cf_role", Attr::Str("mesh_topology")),
    ("topology_dimension", Attr::I32(2)),
    ("node_coordinates", Attr::Str("node_x node_y")),
    ("face_node_connectivity", Attr::Str("face_nodes")),
    ("face_dimension", Attr::Str("n_face")),
    ("face_coordinates", Attr::Str("face_x face_y")),
];
const TOPOLOGY_1D: &[(&str, Attr)] = &[
    ("cf_role", Attr::Str("mesh_topology")),
    ("topology_dimension", Attr::I32(1)),
    ("node_coordinates", Attr::Str("node_x node_y")),
    ("edge_node_connectivity", Attr::Str("joint_nodes")),
    ("edge_dimension", Attr::Str("n_joint")),
    ("edge_coordinates", Attr::Str("joint_x joint_y")),
];
const F64: Kind = Kind::F64;
const FIELD: Kind = Kind::Field;
const I32: Kind = Kind::I32;
const I8: Kind = Kind::I8;

/// Every variable of `result.nc`, in the order defined (`docs/result-format.md`).
pub const VARIABLES: &[Var] = &[
    // --- the two topologies and the reference mesh
    Var {
        name: "mesh",
        dims: &[],
        kind: I32,
        units: None,
        long_name: "triangle mesh, reference configuration (split: three nodes per triangle)",
        at: At::Nowhere,
        attrs: TOPOLOGY_2D,
        field: None,
        source: Source::Topology,
    },
    Var {
        name: "joints",
        dims: &[],
        kind: I32,
        units: None,
        long_name: "cohesive joints between triangles, as edges over the mesh's nodes",
        at: At::Nowhere,
        attrs: TOPOLOGY_1D,
        field: None,
        source: Source::Topology,
    },
    coord("node_x", &["n_node"], "reference x of the node", false, |h| xs(h, 0)),
    coord("node_y", &["n_node"], "reference y of the node", true, |h| xs(h, 1)),
    coord("face_x", &["n_face"], "reference x of the triangle centroid", false, |h| centroids(h, 0)),
    coord("face_y", &["n_face"], "reference y of the triangle centroid", true, |h| centroids(h, 1)),
    stat(
        "face_nodes",
        &["n_face", "n_face_nodes"],
        I32,
        None,
        "nodes of each triangle, anticlockwise",
        &[("cf_role", Attr::Str("face_node_connectivity")), ("start_index", Attr::I32(0))],
        |h| Values::I32((0..3 * h.n_face as i32).collect()),
    ),
    Var {
        at: At::Face,
        ..stat("face_area", &["n_face"], F64, Some("m2"), "reference area of the triangle", &[], |h| {
            Values::F64(h.area.clone())
        })
    },
    coord("joint_x", &["n_joint"], "reference x of the joint midpoint", false, |h| midpoints(h, 0)),
    coord("joint_y", &["n_joint"], "reference y of the joint midpoint", true, |h| midpoints(h, 1)),
    stat(
        "joint_nodes",
        &["n_joint", "two"],
        I32,
        None,
        "nodes a0 a1 of the joint on triangle A",
        &[("cf_role", Attr::Str("edge_node_connectivity")), ("start_index", Attr::I32(0))],
        |h| pairs(&h.joints, 0, 1),
    ),
    stat(
        "joint_nodes_b",
        &["n_joint", "two"],
        I32,
        None,
        "nodes b0 b1 of the joint on triangle B (b0 at a0, b1 at a1)",
        &[],
        |h| pairs(&h.joints, 2, 3),
    ),
    stat("joint_faces", &["n_joint", "two"], I32, None, "triangles A and B of the joint", &[], |h| {
        pairs(&h.joint_faces, 0, 1)
    }),
    Var {
        at: At::Edge,
        ..stat("joint_length", &["n_joint"], F64, Some("m"), "reference length of the joint", &[], |h| {
            Values::F64(h.joint_length.clone())
        })
    },
    // --- the scalar series
    series("series_time", F64, "s", "simulated time of the series sample", |r| Num::F(r.time)),
    series("platen_displacement", F64, "m", "top platen travel (approach), positive closes", |r| {
        Num::F(r.platen_displacement)
    }),
    series("platen_velocity", F64, "m s-1", "platen velocity input, positive closes", |r| {
        Num::F(r.platen_velocity)
    }),
    series("platen_friction", F64, "1", "platen friction coefficient input", |r| Num::F(r.platen_friction)),
    series("axial_force", F64, "N m-1", "axial force per unit thickness, compression positive", |r| {
        Num::F(r.axial_force)
    }),
    series("axial_stress", F64, "Pa", "axial stress (force / specimen width), compression positive", |r| {
        Num::F(r.axial_stress)
    }),
    series("axial_strain", F64, "1", "axial strain (platen displacement / specimen height)", |r| {
        Num::F(r.axial_strain)
    }),
    series("broken_tensile", I32, "1", "broken joints of tensile damage type", |r| {
        Num::I(r.broken_tensile as i64)
    }),
    series("broken_shear", I32, "1", "broken joints of shear damage type", |r| Num::I(r.broken_shear as i64)),
    series("broken_mixed", I32, "1", "broken joints of mixed damage type", |r| Num::I(r.broken_mixed as i64)),
    series("damaged_joints", I32, "1", "joints with damage at or above damaged_threshold", |r| {
        Num::I(r.damaged_joints as i64)
    }),
    series("fragments", I32, "1", "pieces of triangles held together by unbroken joints", |r| {
        Num::I(r.fragments as i64)
    }),
    series("crack_length_tensile", F64, "m", "reference length of broken tensile joints", |r| {
        Num::F(r.crack_length_tensile)
    }),
    series("crack_length_shear", F64, "m", "reference length of broken shear joints", |r| {
        Num::F(r.crack_length_shear)
    }),
    series("crack_length_mixed", F64, "m", "reference length of broken mixed joints", |r| {
        Num::F(r.crack_length_mixed)
    }),
    series("kinetic_energy", F64, "J m-1", "kinetic energy per unit thickness", |r| Num::F(r.kinetic)),
    series("elastic_energy", F64, "J m-1", "elastic energy of triangles, joints and contacts", |r| {
        Num::F(r.elastic)
    }),
    series("fracture_energy", F64, "J m-1", "energy released by joint damage (softening and breakage)", |r| {
        Num::F(r.fracture)
    }),
    series(
        "joint_coupling_energy",
        F64,
        "J m-1",
        "work of the joints neither stored nor released by damage (Mohr-Coulomb coupling, time integration)",
        |r| Num::F(r.joint_coupling),
    ),
    series(
        "contact_residual_energy",
        F64,
        "J m-1",
        "normal work of the contact forces not stored in the contact potential (Munjiza's force is its gradient for rigid motions only; time integration)",
        |r| Num::F(r.contact_residual),
    ),
    series("friction_energy", F64, "J m-1", "energy dissipated by friction", |r| Num::F(r.friction)),
    series("damping_energy", F64, "J m-1", "energy dissipated by damping", |r| Num::F(r.damping)),
    series("external_work", F64, "J m-1", "work of the platens", |r| Num::F(r.external_work)),
    series("series_steps", Kind::I64, "1", "solver steps so far", |r| Num::I(r.steps as i64)),
    // --- the field frames
    Var {
        name: "time",
        dims: T,
        kind: F64,
        units: Some("s"),
        long_name: "simulated time of the field frame",
        at: At::Nowhere,
        attrs: &[],
        field: None,
        source: Source::FrameScalar(|f| Num::F(f.time)),
    },
    Var {
        name: "frame_kind",
        dims: T,
        kind: I32,
        units: None,
        long_name: "why the frame was written (bit mask)",
        at: At::Nowhere,
        attrs: &[
            ("flag_masks", Attr::I32s(&[1, 2, 4, 8, 16, 32])),
            ("flag_meanings", Attr::Str(FRAME_FLAG_MEANINGS)),
        ],
        field: None,
        source: Source::FrameScalar(|f| Num::I(f.kind as i64)),
    },
    Var {
        name: "frame_series_index",
        dims: T,
        kind: I32,
        units: None,
        long_name: "index into series_time of the frame's sample",
        at: At::Nowhere,
        attrs: &[],
        field: None,
        source: Source::FrameScalar(|f| Num::I(f.series_index as i64)),
    },
    field("node_ux", TN, FIELD, Some("m"), "x displacement of the node", &[], "displacement", |f| {
        FieldValues::F64(&f.ux)
    }),
    field("node_uy", TN, FIELD, Some("m"), "y displacement of the node", &[], "displacement", |f| {
        FieldValues::F64(&f.uy)
    }),
    field("node_vx", TN, FIELD, Some("m s-1"), "x velocity of the node", &[], "velocity", |f| {
        FieldValues::F64(&f.vx)
    }),
    field("node_vy", TN, FIELD, Some("m s-1"), "y velocity of the node", &[], "velocity", |f| {
        FieldValues::F64(&f.vy)
    }),
    field(
        "stress_xx",
        TF,
        FIELD,
        Some("Pa"),
        "Cauchy stress xx of the triangle, tension positive",
        &[],
        "stress",
        |f| FieldValues::F64(&f.sxx),
    ),
    field(
        "stress_yy",
        TF,
        FIELD,
        Some("Pa"),
        "Cauchy stress yy of the triangle, tension positive",
        &[],
        "stress",
        |f| FieldValues::F64(&f.syy),
    ),
    field("stress_xy", TF, FIELD, Some("Pa"), "Cauchy stress xy of the triangle", &[], "stress", |f| {
        FieldValues::F64(&f.sxy)
    }),
    field(
        "stress_max_principal",
        TF,
        FIELD,
        Some("Pa"),
        "maximum principal stress of the triangle, tension positive",
        &[],
        "principal_stress",
        |f| FieldValues::F64(&f.s_max),
    ),
    field(
        "stress_min_principal",
        TF,
        FIELD,
        Some("Pa"),
        "minimum principal stress of the triangle, tension positive",
        &[],
        "principal_stress",
        |f| FieldValues::F64(&f.s_min),
    ),
    field("fragment_id", TF, I32, None, "fragment of the triangle", &[], "fragment", |f| {
        FieldValues::I32(&f.fragment)
    }),
    field(
        "joint_damage",
        TJ,
        FIELD,
        Some("1"),
        "largest damage of the joint's three points, 1 when broken",
        &[],
        "damage",
        |f| FieldValues::F64(&f.damage),
    ),
    field(
        "joint_damage_type",
        TJ,
        FIELD,
        Some("1"),
        "damage type of the joint, 0 pure shear to 1 pure tension",
        &[],
        "damage_type",
        |f| FieldValues::F64(&f.damage_type),
    ),
    field(
        "joint_broken",
        TJ,
        I8,
        None,
        "joint broken",
        &[("flag_values", Attr::I8s(&[0, 1])), ("flag_meanings", Attr::Str("intact broken"))],
        "broken",
        |f| FieldValues::I8(&f.broken),
    ),
    field(
        "face_crack_damage",
        TF,
        FIELD,
        Some("1"),
        "largest joint_damage of the triangle's joints (its cracked edges)",
        &[],
        "damage",
        |f| FieldValues::F64(&f.face_damage),
    ),
    field(
        "face_crack_type",
        TF,
        FIELD,
        Some("1"),
        "joint_damage_type of the triangle's most damaged joint, 0 pure shear to 1 pure tension; NaN while that damage is below damaged_threshold",
        &[],
        "damage_type",
        |f| FieldValues::F64(&f.face_damage_type),
    ),
    field(
        "face_broken_joints",
        TF,
        I8,
        None,
        "number of the triangle's joints that are broken",
        &[("valid_range", Attr::I8s(&[0, 3]))],
        "broken",
        |f| FieldValues::I8(&f.face_broken),
    ),
    field(
        "joint_break_time",
        TJ,
        F64,
        Some("s"),
        "time of breakage of the joint, NaN while intact",
        &[],
        "break_time",
        |f| FieldValues::F64(&f.break_time),
    ),
    // --- the break events
    event("event_time", F64, Some("s"), "time of breakage", &[], |e| Num::F(e.time)),
    event("event_x", F64, Some("m"), "x of the joint midpoint at breakage", &[], |e| Num::F(e.x)),
    event("event_y", F64, Some("m"), "y of the joint midpoint at breakage", &[], |e| Num::F(e.y)),
    event("event_damage_type", F64, Some("1"), "damage type, 0 pure shear to 1 pure tension", &[], |e| {
        Num::F(e.damage_type)
    }),
    event(
        "event_class",
        I8,
        None,
        "damage type class of the broken joint",
        &[("flag_values", Attr::I8s(&[0, 1, 2])), ("flag_meanings", Attr::Str("tensile shear mixed"))],
        |e| Num::I(event_class(e.damage_type)),
    ),
    event("event_energy", F64, Some("J m-1"), "energy the joint dissipated", &[], |e| Num::F(e.energy)),
    event("event_joint", I32, None, "index of the broken joint", &[], |e| Num::I(e.joint as i64)),
];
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
    }
    a.put("specimen_width_m", model.width);
    a.put("specimen_height_m", model.height);
    let flaws = &case.geometry.flaws;
    a.put("flaw_count", flaws.len() as i32);
    a.put(
        "flaw_angle_deg",
        flaws.first().map_or(f64::NAN, |f| f.angle_deg),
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

pub type NcResult<T> = Result<T, netcdf::Error>;

fn var<'f>(file: &'f mut FileMut, name: &str) -> NcResult<netcdf::VariableMut<'f>> {
    file.variable_mut(name)
        .ok_or_else(|| netcdf::Error::NotFound(name.into()))
}

/// Add the variable of row `v` with its attributes, chunking and deflate.
fn define_var(file: &mut FileMut, v: &Var, opts: &ResultOptions, sizes: &Sizes) -> NcResult<()> {
    let mut nc = match v.kind {
        Kind::F64 => file.add_variable::<f64>(v.name, v.dims)?,
        Kind::Field if !opts.double => file.add_variable::<f32>(v.name, v.dims)?,
        Kind::Field => file.add_variable::<f64>(v.name, v.dims)?,
        Kind::I32 => file.add_variable::<i32>(v.name, v.dims)?,
        Kind::I64 => file.add_variable::<i64>(v.name, v.dims)?,
        Kind::I8 => file.add_variable::<i8>(v.name, v.dims)?,
    };
    let chunk = v.chunking(sizes);
    if let Some(c) = &chunk {
        nc.set_chunking(c)?;
    }
    // 1-D variables along an unlimited dimension (series, events, frame times) are left
    // uncompressed: their last chunk is rewritten by every batch, and a compressed chunk
    // that changes size moves to new file space, so a run killed before the next sync
    // would leave the old index pointing at reused space. An uncompressed chunk keeps its
    // place. Static data is written once, frame fields once per chunk: those are
    // compressed.
    let rewritten = chunk.is_some_and(|c| c.len() == 1);
    if opts.deflate_level > 0 && !v.dims.is_empty() && !rewritten {
        nc.set_compression(opts.deflate_level as i32, true)?;
    }
    for (k, x) in v.all_attrs() {
        nc.put_attribute(k, x.value())?;
    }
    Ok(())
}

/// Define the file from [`DIMENSIONS`] and [`VARIABLES`] (the frame fields of
/// `h.opts.fields`) and write the static mesh.
pub fn define(file: &mut FileMut, h: &Header) -> NcResult<()> {
    for (k, v) in &h.attrs {
        file.add_attribute(k, v.clone())?;
    }
    let sizes = Sizes {
        nodes: h.x0.len(),
        faces: h.n_face,
        joints: h.joints.len(),
    };
    for (name, len) in DIMENSIONS {
        match len {
            Len::Unlimited => file.add_unlimited_dimension(name)?,
            _ => file.add_dimension(name, sizes.of(name))?,
        };
    }
    let written = VARIABLES.iter().filter(|v| v.written(&h.opts.fields));
    for v in written.clone() {
        define_var(file, v, &h.opts, &sizes)?;
    }
    for v in written {
        match v.source {
            Source::Topology => var(file, v.name)?.put_values(&[0i32], ..)?,
            Source::Static(get) => match get(h) {
                Values::F64(x) => var(file, v.name)?.put_values(&x, ..)?,
                Values::I32(x) => var(file, v.name)?.put_values(&x, ..)?,
            },
            _ => {}
        }
    }
    file.sync()
}

/// Write the values `get` gives for `items` at `range` of the 1-D variable `v`.
fn put_column<T>(
    file: &mut FileMut,
    v: &Var,
    items: &[T],
    get: impl Fn(&T) -> Num,
    range: std::ops::Range<usize>,
) -> NcResult<()> {
    let mut nc = var(file, v.name)?;
    match v.kind {
        Kind::F64 | Kind::Field => nc.put_values(
            &items.iter().map(|x| get(x).f64()).collect::<Vec<_>>(),
            range,
        ),
        Kind::I32 => nc.put_values(
            &items
                .iter()
                .map(|x| get(x).i64() as i32)
                .collect::<Vec<_>>(),
            range,
        ),
        Kind::I64 => nc.put_values(
            &items.iter().map(|x| get(x).i64()).collect::<Vec<_>>(),
            range,
        ),
        Kind::I8 => nc.put_values(
            &items.iter().map(|x| get(x).i64() as i8).collect::<Vec<_>>(),
            range,
        ),
    }
}

/// Write series rows from index `first` on and break events from `first_event` on.
pub fn write_batch(
    file: &mut FileMut,
    first: usize,
    rows: &[SeriesRow],
    first_event: usize,
    events: &[BreakEvent],
) -> NcResult<()> {
    for v in VARIABLES {
        match v.source {
            Source::Series(get) if !rows.is_empty() => {
                put_column(file, v, rows, get, first..first + rows.len())?
            }
            Source::Event(get) if !events.is_empty() => put_column(
                file,
                v,
                events,
                get,
                first_event..first_event + events.len(),
            )?,
            _ => {}
        }
    }
    Ok(())
}

/// Write frame `f` at frame index `index` (the fields it holds).
pub fn write_frame(file: &mut FileMut, double: bool, index: usize, f: &Frame) -> NcResult<()> {
    let i = index..index + 1;
    // the fields first, then the frame's scalars, and `frame_series_index` last: it is the
    // frame's completeness mark. A run killed in the middle of this call (before the sync
    // that follows it) can leave the `time` dimension one longer than the frames written
    // in full; that last frame's `frame_series_index` is then the fill value, and readers
    // count only the frames before it (`docs/result-format.md`).
    for v in VARIABLES {
        if let Source::Field(get) = v.source {
            let values = get(f);
            if values.len() == 0 {
                continue;
            }
            let mut nc = var(file, v.name)?;
            match values {
                FieldValues::F64(x) if v.kind == Kind::Field && !double => {
                    let x32: Vec<f32> = x.iter().map(|&x| x as f32).collect();
                    nc.put_values(&x32, (i.clone(), ..))?
                }
                FieldValues::F64(x) => nc.put_values(x, (i.clone(), ..))?,
                FieldValues::I32(x) => nc.put_values(x, (i.clone(), ..))?,
                FieldValues::I8(x) => nc.put_values(x, (i.clone(), ..))?,
            }
        }
    }
    let scalars = VARIABLES
        .iter()
        .filter(|v| v.name != COMPLETE_MARK)
        .chain(VARIABLES.iter().filter(|v| v.name == COMPLETE_MARK));
    for v in scalars {
        if let Source::FrameScalar(get) = v.source {
            put_column(file, v, std::slice::from_ref(f), get, i.clone())?
        }
    }
    Ok(())
}

/// The frame variable written last for each frame: a frame whose value is the fill value
/// was cut off by a kill before its sync.
pub const COMPLETE_MARK: &str = "frame_series_index";

/// How many records of each unlimited dimension: the series rows, the break events and
/// the field frames.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Records {
    pub rows: usize,
    pub events: usize,
    pub frames: usize,
}

/// The records a file holds in full: the lengths of its unlimited dimensions, with the
/// frames counted up to the first one without its completeness mark ([`COMPLETE_MARK`]).
pub fn records_in(file: &netcdf::File) -> NcResult<Records> {
    let len = |d: &str| file.dimension_len(d).unwrap_or(0);
    let frames = match file.variable(COMPLETE_MARK) {
        Some(v) if len("time") > 0 => v
            .get_values::<i32, _>(..)?
            .iter()
            .take_while(|&&i| i >= 0)
            .count(),
        _ => 0,
    };
    Ok(Records {
        rows: len("series_time"),
        events: len("event"),
        frames,
    })
}

/// Copy the first `n` records of every series, event and frame variable of `from` (a file
/// of the same layout, as a run killed or stopped left it) into `to`, value for value
/// (a field stored as f32 is copied as f32); one frame at a time.
pub fn copy_records(from: &netcdf::File, to: &mut FileMut, n: Records) -> NcResult<()> {
    fn copy<T: netcdf::NcTypeDescriptor + Copy>(
        from: &netcdf::Variable<'_>,
        to: &mut FileMut,
        name: &str,
        count: usize,
        per_frame: bool,
    ) -> NcResult<()> {
        if per_frame {
            for i in 0..count {
                let x = from.get_values::<T, _>((i..i + 1, ..))?;
                var(to, name)?.put_values(&x, (i..i + 1, ..))?;
            }
            Ok(())
        } else {
            let x = from.get_values::<T, _>(0..count)?;
            var(to, name)?.put_values(&x, 0..count)
        }
    }
    for v in VARIABLES {
        let (count, per_frame) = match v.source {
            Source::Series(_) => (n.rows, false),
            Source::Event(_) => (n.events, false),
            Source::FrameScalar(_) => (n.frames, false),
            Source::Field(_) => (n.frames, true),
            _ => continue,
        };
        if count == 0 || to.variable(v.name).is_none() {
            continue;
        }
        let Some(src) = from.variable(v.name) else {
            return Err(netcdf::Error::Str(format!("it has no variable {}", v.name)));
        };
        let double =
            src.vartype() == netcdf::types::NcVariableType::Float(netcdf::types::FloatType::F64);
        match v.kind {
            Kind::F64 => copy::<f64>(&src, to, v.name, count, per_frame)?,
            Kind::Field if double => copy::<f64>(&src, to, v.name, count, per_frame)?,
            Kind::Field => copy::<f32>(&src, to, v.name, count, per_frame)?,
            Kind::I32 => copy::<i32>(&src, to, v.name, count, per_frame)?,
            Kind::I64 => copy::<i64>(&src, to, v.name, count, per_frame)?,
            Kind::I8 => copy::<i8>(&src, to, v.name, count, per_frame)?,
        }
    }
    Ok(())
}

/// Set the `frame_kind` of frame `index` again (the end flag added to the last frame).
pub fn write_frame_kind(file: &mut FileMut, index: usize, kind: u32) -> NcResult<()> {
    var(file, "frame_kind")?.put_values(&[kind as i32], index..index + 1)
}

/// Uncompressed bytes of a frame's data.
pub fn frame_bytes(f: &Frame, double: bool) -> u64 {
    let fields: usize = VARIABLES
        .iter()
        .map(|v| match v.source {
            Source::Field(get) => get(f).len() * v.kind.width(double),
            _ => 0,
        })
        .sum();
    (fields + 64) as u64
}

/// Uncompressed bytes of a batch of `rows` series rows and `events` events.
pub fn batch_bytes(rows: usize, events: usize) -> u64 {
    let width = |pick: fn(&Source) -> bool| -> usize {
        VARIABLES
            .iter()
            .filter(|v| pick(&v.source))
            .map(|v| v.kind.width(true))
            .sum()
    };
    let row = width(|s| matches!(s, Source::Series(_)));
    let event = width(|s| matches!(s, Source::Event(_)));
    (rows * row + events * event) as u64
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    const DOC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/result-format.md");

    /// The backquoted pieces of a Markdown cell.
    fn quoted(cell: &str) -> Vec<&str> {
        cell.split('`').skip(1).step_by(2).collect()
    }

    /// The table rows (cells) of the section of `doc` whose heading starts with `title`.
    fn rows<'a>(doc: &'a str, title: &str) -> Vec<Vec<&'a str>> {
        let start = doc
            .find(&format!("\n## {title}"))
            .unwrap_or_else(|| panic!("no section '{title}' in {DOC}"));
        let body = &doc[start + 4..];
        let body = &body[..body.find("\n## ").unwrap_or(body.len())];
        body.lines()
            .filter(|l| l.starts_with('|') && !l.starts_with("|---"))
            .skip(1)
            .map(|l| l.trim_matches('|').split(" | ").map(str::trim).collect())
            .collect()
    }

    /// One documented variable: dims, type, units, the attributes its `what` names.
    #[derive(Debug)]
    struct Documented {
        dims: Vec<String>,
        kind: String,
        units: Option<String>,
        attrs: Vec<(String, String)>,
    }

    fn documented() -> BTreeMap<String, Documented> {
        let doc = std::fs::read_to_string(DOC).expect("docs/result-format.md");
        let mut out = BTreeMap::new();
        for section in ["Mesh", "Scalar series", "Field frames", "Break events"] {
            for cells in rows(&doc, section) {
                assert!(
                    cells.len() >= 5,
                    "{section}: a row of {} cells: {cells:?}",
                    cells.len()
                );
                let dims = match cells[1] {
                    "()" => Vec::new(),
                    d => quoted(d).concat().split(", ").map(str::to_string).collect(),
                };
                let what = cells[4..].join(" | ");
                let attrs = quoted(&what)
                    .into_iter()
                    .filter_map(|q| q.split_once(" = "))
                    .map(|(k, v)| (k.to_string(), v.to_string()))
                    .collect::<Vec<_>>();
                for name in quoted(cells[0]) {
                    let d = Documented {
                        dims: dims.clone(),
                        kind: cells[2].to_string(),
                        units: Some(cells[3].to_string()).filter(|u| !u.is_empty()),
                        attrs: attrs.clone(),
                    };
                    assert!(
                        out.insert(name.to_string(), d).is_none(),
                        "{name} twice in {DOC}"
                    );
                }
            }
        }
        out
    }

    #[test]
    fn every_variable_of_the_table_is_documented_as_declared_and_back() {
        let doc = documented();
        let mut wrong = Vec::new();
        for v in VARIABLES {
            let Some(d) = doc.get(v.name) else {
                wrong.push(format!("{}: in format.rs, not in {DOC}", v.name));
                continue;
            };
            if d.dims != v.dims {
                wrong.push(format!(
                    "{}: dims {:?} documented, {:?} declared",
                    v.name, d.dims, v.dims
                ));
            }
            if d.kind != v.kind.doc_name() {
                wrong.push(format!(
                    "{}: type {} documented, {} declared",
                    v.name,
                    d.kind,
                    v.kind.doc_name()
                ));
            }
            if d.units.as_deref() != v.units {
                wrong.push(format!(
                    "{}: units {:?} documented, {:?} declared",
                    v.name, d.units, v.units
                ));
            }
            let attrs = v.all_attrs();
            for (k, val) in &d.attrs {
                match attrs.iter().find(|(a, _)| a == k) {
                    Some((_, a)) if a.doc_text() == *val => {}
                    Some((_, a)) => wrong.push(format!(
                        "{}: {k} = {val} documented, {} declared",
                        v.name,
                        a.doc_text()
                    )),
                    None => wrong.push(format!("{}: {k} documented, not declared", v.name)),
                }
            }
        }
        for name in doc.keys() {
            if !VARIABLES.iter().any(|v| v.name == name) {
                wrong.push(format!("{name}: in {DOC}, not in format.rs"));
            }
        }
        assert!(
            wrong.is_empty(),
            "result.nc's table and its documentation differ:\n{}",
            wrong.join("\n")
        );
    }

    #[test]
    fn every_dimension_is_documented_and_back() {
        let doc = std::fs::read_to_string(DOC).expect("docs/result-format.md");
        let documented: Vec<(String, bool)> = rows(&doc, "Dimensions")
            .iter()
            .map(|c| (quoted(c[0]).concat(), c[1] == "unlimited"))
            .collect();
        let declared: Vec<(String, bool)> = DIMENSIONS
            .iter()
            .map(|(n, l)| (n.to_string(), *l == Len::Unlimited))
            .collect();
        assert_eq!(documented, declared);
        // and every variable's dimensions are declared ones
        for v in VARIABLES {
            for d in v.dims {
                assert!(
                    DIMENSIONS.iter().any(|(n, _)| n == d),
                    "{}: dimension {d}",
                    v.name
                );
            }
        }
    }

    #[test]
    fn the_table_is_consistent() {
        let mut names = std::collections::BTreeSet::new();
        for v in VARIABLES {
            assert!(names.insert(v.name), "{} twice", v.name);
            // the source agrees with the dimensions
            let ok = match v.source {
                Source::Topology => v.dims.is_empty(),
                Source::Static(_) => !v.dims.is_empty() && !v.dims.contains(&"time"),
                Source::Series(_) => v.dims == ["series_time"],
                Source::Event(_) => v.dims == ["event"],
                Source::FrameScalar(_) => v.dims == ["time"],
                Source::Field(_) => v.dims.len() == 2 && v.dims[0] == "time",
            };
            assert!(ok, "{}: source and dims {:?} disagree", v.name, v.dims);
            // only frame fields are selected by output.fields, by a known name
            match (v.field, v.source) {
                (Some(f), Source::Field(_)) => {
                    assert!(
                        crate::setup::case::FIELD_NAMES.contains(&f),
                        "{}: {f}",
                        v.name
                    )
                }
                (None, Source::Field(_)) => panic!("{}: a field without its fields entry", v.name),
                (Some(_), _) => panic!("{}: only frame fields are selected", v.name),
                (None, _) => {}
            }
        }
        // every output.fields name selects at least one variable
        for f in crate::setup::case::FIELD_NAMES {
            assert!(
                VARIABLES.iter().any(|v| v.field == Some(f)),
                "{f} selects nothing"
            );
        }
    }

    /// A row that disagrees with the documentation is named: the check can fail.
    #[test]
    fn a_wrong_row_is_named() {
        let doc = documented();
        let d = &doc["axial_stress"];
        assert_eq!(d.units.as_deref(), Some("Pa"));
        let v = VARIABLES
            .iter()
            .find(|v| v.name == "frame_kind")
            .expect("frame_kind");
        let flags = doc["frame_kind"]
            .attrs
            .iter()
            .find(|(k, _)| k == "flag_masks")
            .expect("documented");
        let declared = v.all_attrs();
        let (_, a) = declared
            .iter()
            .find(|(k, _)| *k == "flag_masks")
            .expect("declared");
        assert_eq!(a.doc_text(), flags.1);
        assert_ne!(Attr::I32s(&[1, 2, 4]).doc_text(), flags.1);
    }
}
