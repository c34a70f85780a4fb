//! The table of `result.nc`: what one row says ([`Var`]: name, dimensions, [`Kind`],
//! units, long name, attributes, the `output.fields` entry that selects it, and its
//! [`Source`]), the file's [`DIMENSIONS`], and [`VARIABLES`], every row in the order
//! defined. Declarations only: `write` defines and fills the file from them.

use super::header::Header;
use crate::kernels::joint::{damage_class, DamageClass};
use crate::run::driver::SeriesRow;
use crate::run::output::frames::{FieldSet, Frame, FRAME_FLAG_MEANINGS};
use crate::solver::records::BreakEvent;
use netcdf::AttributeValue;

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
    pub(super) fn f64(self) -> f64 {
        match self {
            Num::F(x) => x,
            Num::I(i) => i as f64,
        }
    }
    pub(super) fn i64(self) -> i64 {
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
    I8(Vec<i8>),
}

/// The values of one field of one frame (empty when the frame does not hold it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FieldValues<'a> {
    F64(&'a [f64]),
    I32(&'a [i32]),
    I8(&'a [i8]),
}

impl FieldValues<'_> {
    pub(super) fn len(self) -> usize {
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
    match damage_class(damage_type) {
        DamageClass::Tensile => 0,
        DamageClass::Shear => 1,
        DamageClass::Mixed => 2,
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
    Var {
        at: At::Face,
        ..stat(
            "face_material",
            &["n_face"],
            I32,
            None,
            "material of the triangle (flag_values, flag_meanings: the case's material names)",
            &[],
            |h| Values::I32(h.face_material.clone()),
        )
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
        ..stat(
            "joint_interface",
            &["n_joint"],
            I8,
            None,
            "1 for a joint on an interface between two materials, 0 inside one",
            &[("flag_values", Attr::I8s(&[0, 1])), ("flag_meanings", Attr::Str("inside interface"))],
            |h| Values::I8(h.joint_interface.clone()),
        )
    },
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
    series("confining_pressure", F64, "Pa", "confining pressure on the free sides held over the last step", |r| {
        Num::F(r.confining_pressure)
    }),
    series("deviatoric_stress", F64, "Pa", "axial stress less the confining pressure, compression positive", |r| {
        Num::F(r.deviatoric_stress())
    }),
    series(
        "lateral_strain",
        F64,
        "1",
        "width change at mid-height over the width at rest, compression positive (bulging reads negative)",
        |r| Num::F(r.lateral_strain),
    ),
    series("volumetric_strain", F64, "1", "in-plane (area) strain: axial + lateral, compression positive", |r| {
        Num::F(r.volumetric_strain)
    }),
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
