//! The case's types: the serde structs of a case file with their defaults, and the small
//! questions they answer themselves (the outline, the specimen's size, a flaw's points,
//! the platen inputs at a time). What makes a value wrong is in `validate`.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A whole case file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Free text shown in outputs.
    #[serde(default)]
    pub title: String,
    /// the material of everything outside the regions (`"default"` in `[[interfaces]]`)
    pub material: Material,
    /// named materials (`[materials.NAME]`) for `[[geometry.regions]]`
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub materials: BTreeMap<String, Material>,
    /// the outline, holes, regions and flaws; absent with `mesh.file` (the mesh is the
    /// geometry: [`Shape::Mesh`], filled in from the file by
    /// [`gmsh::complete`](crate::setup::gmsh::complete))
    #[serde(default = "Geometry::of_mesh_file")]
    pub geometry: Geometry,
    pub mesh: MeshSpec,
    pub loading: Loading,
    /// the joint laws of the edges between two materials (`[[interfaces]]`); a pair not
    /// listed takes the weaker of the two laws, term by term
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub interfaces: Vec<Interface>,
    #[serde(default)]
    pub solver: SolverSpec,
    #[serde(default)]
    pub output: OutputSpec,
}

/// Rock and interface properties.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Young's modulus E [Pa]
    pub youngs_modulus: f64,
    /// Poisson's ratio nu [1]
    pub poissons_ratio: f64,
    /// density rho [kg m-3]
    pub density: f64,
    /// tensile strength f_t [Pa]
    pub tensile_strength: f64,
    /// cohesion c [Pa]
    pub cohesion: f64,
    /// internal friction angle phi [degrees]
    pub friction_angle_deg: f64,
    /// mode I fracture energy G_I [J m-2]
    pub fracture_energy_i: f64,
    /// mode II fracture energy G_II [J m-2]
    pub fracture_energy_ii: f64,
    /// joint (cohesive) penalty p [Pa]
    pub joint_penalty: f64,
    /// contact penalty p_c [Pa]
    pub contact_penalty: f64,
    /// element viscosity as a fraction xi of critical damping of the highest mode, 0..=1 [1]
    pub damping_ratio: f64,
    /// optional mass-proportional damping alpha [s-1] (force -alpha m v)
    #[serde(default)]
    pub mass_damping: f64,
    /// rock-rock Coulomb friction coefficient [1]
    pub rock_friction: f64,
}

/// The joint law of the edges between two materials: each value left out is the weaker
/// (the smaller) of the two materials' values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Interface {
    /// the two materials' names (`"default"` for `[material]`)
    pub between: [String; 2],
    /// tensile strength f_t [Pa]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tensile_strength: Option<f64>,
    /// cohesion c [Pa]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cohesion: Option<f64>,
    /// friction angle phi [degrees]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction_angle_deg: Option<f64>,
    /// mode I fracture energy G_I [J m-2]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fracture_energy_i: Option<f64>,
    /// mode II fracture energy G_II [J m-2]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fracture_energy_ii: Option<f64>,
}

/// A region of the specimen of another material: a polygon (a layer, a vein, an
/// inclusion) whose triangles take `material`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// a name of `[materials]`
    pub material: String,
    /// the region's vertices `[[x, y], ...]` [m]: a simple polygon; on a rectangle or a
    /// disc it may reach past the outline (a layer across the specimen), which cuts it
    pub polygon: Vec<[f64; 2]>,
}

/// The specimen outline and its flaws.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// the outline kind; left out only with `mesh.file` ([`Shape::Mesh`])
    #[serde(default = "Shape::mesh")]
    pub shape: Shape,
    /// width W of a rectangle [m]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width: Option<f64>,
    /// height H of a rectangle [m]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<f64>,
    /// radius R of a disc [m]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// loading angle 2 alpha of a flattened disc [deg]: two parallel flats at the top and
    /// bottom, each the chord of 2 alpha of the circle, on which the platens bear (Wang
    /// et al. 2004; 20 deg or more starts the split at the centre). Absent or 0: a full
    /// disc
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flat_angle_deg: Option<f64>,
    /// the vertices of a polygon outline (`shape = "polygon"`), `[[x, y], ...]` [m]: a
    /// simple polygon in either orientation, not closed by repeating the first point
    #[serde(default, rename = "outline", skip_serializing_if = "Option::is_none")]
    pub outline_vertices: Option<Vec<[f64; 2]>>,
    /// holes cut out of the specimen (`[[geometry.holes]]`, any number, any shape)
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub holes: Vec<Hole>,
    /// regions of other materials (`[[geometry.regions]]`), apart from each other
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub regions: Vec<Region>,
    /// pre-existing flaws (any number)
    #[serde(default)]
    pub flaws: Vec<Flaw>,
    /// the 2-D idealisation: plane stress (the default, the seed's: a thin specimen) or
    /// plane strain (a long one: no strain along the third axis); left out of the case's
    /// serialised form for plane stress, so that the cases before it keep their
    /// fingerprints
    #[serde(default, skip_serializing_if = "Plane::is_stress")]
    pub plane: Plane,
}

/// The 2-D idealisation of the specimen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Plane {
    /// sigma_zz = 0 (a thin plate; the seed's)
    #[default]
    Stress,
    /// eps_zz = 0 (a long body)
    Strain,
}

impl Plane {
    fn is_stress(&self) -> bool {
        *self == Plane::Stress
    }

    /// The in-plane Young's modulus and Poisson's ratio that give this idealisation with the
    /// plane-stress relations: (E, nu) for plane stress, (E / (1 - nu^2), nu / (1 - nu))
    /// for plane strain (the plane-strain law is the plane-stress law of these).
    pub fn constants(self, e: f64, nu: f64) -> (f64, f64) {
        match self {
            Plane::Stress => (e, nu),
            Plane::Strain => (e / (1.0 - nu * nu), nu / (1.0 - nu)),
        }
    }
}

/// A hole through the specimen: a polygon or a circle (exactly one of the two).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hole {
    /// the hole's vertices `[[x, y], ...]` [m], a simple polygon
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polygon: Option<Vec<[f64; 2]>>,
    /// a circular hole, meshed as a polygon of about 2 pi r / h sides on the circle
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub circle: Option<Circle>,
}

/// A circle of a centre and a radius [m].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Circle {
    pub centre: [f64; 2],
    pub radius: f64,
}

/// A hole resolved: its polygon, or its circle.
#[derive(Debug, Clone, PartialEq)]
pub enum HoleShape<'a> {
    Polygon(&'a [[f64; 2]]),
    Circle(Circle),
}

impl Hole {
    /// The hole's shape. Call after [`Case::validate`], which guarantees exactly one is
    /// given; a hole with neither reads as an empty polygon.
    pub fn shape(&self) -> HoleShape<'_> {
        match (&self.polygon, self.circle) {
            (_, Some(c)) => HoleShape::Circle(c),
            (Some(p), None) => HoleShape::Polygon(p),
            (None, None) => HoleShape::Polygon(&[]),
        }
    }

    /// The hole as a polygon, a circle with `sides` sides.
    pub fn polygon(&self, sides: usize) -> Vec<[f64; 2]> {
        match self.shape() {
            HoleShape::Polygon(p) => p.to_vec(),
            HoleShape::Circle(c) => crate::setup::plane::circle_polygon(c.centre, c.radius, sides),
        }
    }
}

/// The outline kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    Rectangle,
    Disc,
    Polygon,
    /// the geometry of an imported mesh (`mesh.file`): not written in a case file, but
    /// what the geometry reads once the mesh is read: its outer boundary as `outline`,
    /// its inner boundaries as polygon `holes`, its `flaw*` curves as `flaws` (paths of
    /// aperture 0)
    Mesh,
}

impl Shape {
    fn mesh() -> Shape {
        Shape::Mesh
    }
}

/// The resolved outline with its dimensions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outline {
    /// width and height [m]
    Rectangle { width: f64, height: f64 },
    /// radius [m]
    Disc { radius: f64 },
    /// a polygon: the lower-left and upper-right corners of its bounding box [m]
    Polygon { lo: [f64; 2], hi: [f64; 2] },
}

impl Geometry {
    /// The geometry of a case with `mesh.file` before its mesh is read: nothing but
    /// [`Shape::Mesh`].
    pub fn of_mesh_file() -> Geometry {
        Geometry {
            shape: Shape::Mesh,
            width: None,
            height: None,
            radius: None,
            flat_angle_deg: None,
            outline_vertices: None,
            holes: Vec::new(),
            regions: Vec::new(),
            flaws: Vec::new(),
            plane: Plane::Stress,
        }
    }

    /// The outline with its dimensions. Call after [`Case::validate`], which guarantees the
    /// right dimensions are present; a missing one reads as 0.
    pub fn outline(&self) -> Outline {
        match self.shape {
            Shape::Rectangle => Outline::Rectangle {
                width: self.width.unwrap_or(0.0),
                height: self.height.unwrap_or(0.0),
            },
            Shape::Disc => Outline::Disc {
                radius: self.radius.unwrap_or(0.0),
            },
            Shape::Polygon | Shape::Mesh => {
                let (lo, hi) =
                    crate::setup::plane::bounds(self.outline_vertices.as_deref().unwrap_or(&[]));
                if lo[0].is_finite() && hi[0].is_finite() {
                    Outline::Polygon { lo, hi }
                } else {
                    Outline::Polygon {
                        lo: [0.0; 2],
                        hi: [0.0; 2],
                    }
                }
            }
        }
    }

    /// The outline's vertices counter-clockwise for a polygon (`None` for a rectangle and
    /// a disc, which the mesher draws itself).
    pub fn polygon_outline(&self) -> Option<Vec<[f64; 2]>> {
        match self.shape {
            Shape::Polygon | Shape::Mesh => self
                .outline_vertices
                .as_deref()
                .map(crate::setup::plane::counter_clockwise),
            Shape::Rectangle | Shape::Disc => None,
        }
    }

    /// The top and bottom of the specimen, where the platens bear [m]: the rectangle's
    /// sides, the disc's flats (or its poles), a polygon's highest and lowest points.
    pub fn platen_lines(&self) -> (f64, f64) {
        match self.outline() {
            Outline::Rectangle { height, .. } => (0.5 * height, -0.5 * height),
            Outline::Disc { radius } => {
                let top = radius * self.flat_half_angle().cos();
                (top, -top)
            }
            Outline::Polygon { lo, hi } => (hi[1], lo[1]),
        }
    }

    /// Half the loading angle of a flattened disc, alpha [rad] (0 for a full disc and for
    /// a rectangle).
    pub fn flat_half_angle(&self) -> f64 {
        match self.shape {
            Shape::Disc => 0.5 * self.flat_angle_deg.unwrap_or(0.0).to_radians(),
            Shape::Rectangle | Shape::Polygon | Shape::Mesh => 0.0,
        }
    }

    /// Specimen height between the platens [m] (H, or 2R cos(alpha) for a disc, the
    /// height of a polygon's bounding box).
    pub fn specimen_height(&self) -> f64 {
        match self.outline() {
            Outline::Rectangle { height, .. } => height,
            Outline::Disc { radius } => 2.0 * radius * self.flat_half_angle().cos(),
            Outline::Polygon { lo, hi } => hi[1] - lo[1],
        }
    }

    /// Width that turns axial force per unit thickness into axial stress [m] (W, or 2R,
    /// or the width of a polygon's bounding box: the gross section, holes not taken off).
    pub fn specimen_width(&self) -> f64 {
        match self.outline() {
            Outline::Rectangle { width, .. } => width,
            Outline::Disc { radius } => 2.0 * radius,
            Outline::Polygon { lo, hi } => hi[0] - lo[0],
        }
    }
}

/// A pre-existing flaw: straight (centre, length, angle) or along a path (an open
/// polyline), closed (aperture 0) or a slot of the aperture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Flaw {
    /// centre (x, y) of a straight flaw [m]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub centre: Option<[f64; 2]>,
    /// length of a straight flaw [m]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length: Option<f64>,
    /// angle of a straight flaw from horizontal, counter-clockwise [degrees]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_deg: Option<f64>,
    /// aperture [m]: 0 = closed frictional crack (no joints across it), > 0 = cut-out slot
    #[serde(default)]
    pub aperture: f64,
    /// a flaw of any shape: the points `[[x, y], ...]` of an open polyline [m], in place
    /// of centre, length and angle
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<Vec<[f64; 2]>>,
}

impl Flaw {
    /// A straight flaw.
    pub fn straight(centre: [f64; 2], length: f64, angle_deg: f64, aperture: f64) -> Flaw {
        Flaw {
            centre: Some(centre),
            length: Some(length),
            angle_deg: Some(angle_deg),
            aperture,
            path: None,
        }
    }

    /// A flaw along an open polyline.
    pub fn along(path: Vec<[f64; 2]>, aperture: f64) -> Flaw {
        Flaw {
            centre: None,
            length: None,
            angle_deg: None,
            aperture,
            path: Some(path),
        }
    }

    /// End points of a straight flaw's centre line [m] (a missing key reads as 0).
    pub fn endpoints(&self) -> ([f64; 2], [f64; 2]) {
        let c = self.centre.unwrap_or([0.0; 2]);
        let length = self.length.unwrap_or(0.0);
        let a = self.angle_deg.unwrap_or(0.0).to_radians();
        let (dx, dy) = (0.5 * length * a.cos(), 0.5 * length * a.sin());
        ([c[0] - dx, c[1] - dy], [c[0] + dx, c[1] + dy])
    }

    /// The flaw's centre line: its path, or the straight flaw's two end points [m].
    pub fn polyline(&self) -> Vec<[f64; 2]> {
        match &self.path {
            Some(p) => p.clone(),
            None => {
                let (a, b) = self.endpoints();
                vec![a, b]
            }
        }
    }

    /// The points that must lie inside the specimen (m): the centre line's points, and
    /// for a slot (aperture > 0) the corners of the slot's outline.
    pub fn outline_points(&self) -> Vec<[f64; 2]> {
        let mut points = self.polyline();
        if self.aperture > 0.0 {
            points.extend(crate::setup::plane::slot_outline(&points, self.aperture));
        }
        points
    }
}

/// Mesh resolution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// target element size h [m]; with `file` left out (NaN until the mesh is read, then
    /// the imported mesh's mean edge)
    #[serde(default = "f64_nan")]
    pub element_size: f64,
    /// mesh realisation: 0 (the default) the mesh as always, another integer a different
    /// mesh of the same element size and quality
    /// ([`mesh_realisation`](crate::setup::mesh::mesh_realisation)); left out of the
    /// case's serialised form when 0, so that the cases before it keep their fingerprints
    #[serde(default, skip_serializing_if = "is_zero")]
    pub seed: u64,
    /// a Gmsh mesh (MSH 4.1, ASCII or binary) to run on instead of meshing `[geometry]`,
    /// relative to the case file ([`gmsh`](crate::setup::gmsh))
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// what fdem read from `file` (written by fdem, never in a case file): the file's
    /// hash, the mesh's element size and counts
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imported: Option<ImportedMesh>,
    /// `file` found: its path from the working directory, set by
    /// [`gmsh::locate`](crate::setup::gmsh::locate) (not part of the case's text)
    #[serde(skip)]
    pub file_path: Option<std::path::PathBuf>,
}

/// What fdem read from a case's `mesh.file`: recorded in the case as run (`case_json`,
/// checkpoints), so that a resume, or a solver built later, refuses a file that changed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportedMesh {
    /// 64-bit FNV-1a of the file's bytes, 16 hexadecimal digits
    pub fnv1a: String,
    /// the mesh's mean edge [m] (the element size the run uses)
    pub element_size: f64,
    pub triangles: usize,
    pub vertices: usize,
}

fn f64_nan() -> f64 {
    f64::NAN
}

fn is_zero(x: &u64) -> bool {
    *x == 0
}

/// Platen loading and when to stop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Loading {
    /// top platen velocity from the start, positive closes the platens [m s-1]
    pub platen_velocity: f64,
    /// platen-specimen Coulomb friction coefficient from the start [1]
    pub platen_friction: f64,
    /// confining pressure p on the specimen's free outer boundary from the start [Pa]: a
    /// follower load on the deforming edges (0, the default: none); left out of the
    /// case's serialised form when 0, so that the cases before it keep their
    /// fingerprints
    #[serde(default, skip_serializing_if = "is_zero_f64")]
    pub confining_pressure: f64,
    /// the confined test's hydrostatic stage (true, the default): while the confining
    /// pressure has not yet reached its value, the sides carry the axial stress (the
    /// pressure follows it up, sample by sample, never down), so that the specimen is
    /// loaded hydrostatically by the closing platens until the axial stress equals the
    /// confining pressure; the deviatoric stage follows at the same platen velocity.
    /// false: the pressure acts in full from the start. Left out of the serialised form
    /// when true
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub hydrostatic_stage: bool,
    /// piecewise-constant changes of the inputs (`[[loading.schedule]]`), in strictly
    /// increasing time; empty = the inputs above throughout
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub schedule: Vec<ScheduleEntry>,
    pub stop: StopRule,
}

/// One change of the platen inputs: from `time` on, the values given here (a value left
/// out keeps the one in effect before).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScheduleEntry {
    /// simulated time from which the entry holds, > 0 [s]
    pub time: f64,
    /// top platen velocity from `time` on, positive closes the platens [m s-1];
    /// omitted = keep the previous value
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub platen_velocity: Option<f64>,
    /// platen-specimen Coulomb friction coefficient from `time` on [1]; omitted = keep the
    /// previous value
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub platen_friction: Option<f64>,
    /// confining pressure from `time` on [Pa]; omitted = keep the previous value
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confining_pressure: Option<f64>,
}

fn yes() -> bool {
    true
}

fn is_true(x: &bool) -> bool {
    *x
}

fn is_zero_f64(x: &f64) -> bool {
    *x == 0.0
}

/// Python's `math.isclose(a, b)` with its defaults (`rel_tol = 1e-9`, `abs_tol = 0`): equal,
/// or both finite and `|a - b| <= 1e-9 max(|a|, |b|)`. The co-simulation master (fmpy)
/// compares communication points and input-event times with it, and the run driver
/// mirrors that.
pub fn isclose(a: f64, b: f64) -> bool {
    if a == b {
        return true;
    }
    if a.is_infinite() || b.is_infinite() {
        return false;
    }
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

impl Loading {
    /// The inputs in effect at time `t` [s]: (platen velocity [m s-1], platen friction [1]),
    /// from the base values and every schedule entry whose time is before `t` or
    /// [`isclose`] to it (a change at `T` holds from `T` on, as fmpy's after-event input).
    pub fn inputs_at(&self, t: f64) -> (f64, f64) {
        let mut v = self.platen_velocity;
        let mut mu = self.platen_friction;
        for e in &self.schedule {
            if !(e.time < t || isclose(e.time, t)) {
                break;
            }
            if let Some(x) = e.platen_velocity {
                v = x;
            }
            if let Some(x) = e.platen_friction {
                mu = x;
            }
        }
        (v, mu)
    }

    /// The confining pressure in effect at time `t` [Pa]: the schedule's latest value at
    /// or before `t` ([`isclose`] counting as at), else `confining_pressure`.
    pub fn confining_at(&self, t: f64) -> f64 {
        let mut p = self.confining_pressure;
        for e in &self.schedule {
            if !(e.time < t || isclose(e.time, t)) {
                break;
            }
            if let Some(x) = e.confining_pressure {
                p = x;
            }
        }
        p
    }

    /// The first schedule time strictly after `t` and not [`isclose`] to it [s] (fmpy's
    /// `Input.nextEvent`), if any.
    pub fn next_change_after(&self, t: f64) -> Option<f64> {
        self.schedule
            .iter()
            .map(|e| e.time)
            .find(|&time| time > t && !isclose(time, t))
    }
}

/// When a run ends: whichever of the given rules is met first (at least one is required).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopRule {
    /// simulated end time [s]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end_time: Option<f64>,
    /// axial strain (platen approach / specimen height) at which to stop [1]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end_axial_strain: Option<f64>,
    /// stop once the axial stress has dropped below this fraction of its peak [1]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub post_peak_fraction: Option<f64>,
}

/// Numerical settings (all optional).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSpec {
    /// fraction of the stable time step used [1]
    pub dt_safety: f64,
    /// platen penalty [Pa]; 0 = the contact penalty
    pub platen_penalty: f64,
    /// contact tangential penalty as a fraction of the normal one [1]
    pub tangential_penalty_ratio: f64,
    /// joints with damage at or above this count as damaged [1]
    pub damaged_threshold: f64,
    /// stiffen the triangles so that triangles and joints in series have the material's
    /// E and nu (the joints' penalty adds a compliance of about 2 E / p); see `model`
    pub compensate_joint_compliance: bool,
    /// how the stable time step is found: "eigenvalue" (Lanczos on the assembled
    /// operator, the default) or "gershgorin" (the node rows' bound, shorter)
    pub stable_step: StableStepMethod,
}

/// How the stable time step is found (see `stability`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StableStepMethod {
    /// the highest eigenvalue of the assembled operator, by Lanczos iterations
    #[default]
    Eigenvalue,
    /// Gershgorin's bound of each node's rows (an upper bound of the eigenvalue)
    Gershgorin,
}

impl Default for SolverSpec {
    fn default() -> Self {
        SolverSpec {
            dt_safety: 0.8,
            platen_penalty: 0.0,
            tangential_penalty_ratio: 0.1,
            damaged_threshold: 0.1,
            compensate_joint_compliance: true,
            stable_step: StableStepMethod::Eigenvalue,
        }
    }
}

/// What the CLI records (all optional).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// interval of the scalar series [s]; 0 = automatic (about 10,000 samples to the estimated stop time)
    pub series_interval: f64,
    /// write `result.nc` (NetCDF-4, UGRID) beside `summary.json`
    pub netcdf: bool,
    /// interval of the field frames in `result.nc` [s]; 0 = automatic (about 100 frames to
    /// the estimated stop time); frames are taken at series samples
    pub frame_interval: f64,
    /// which fields the frames hold (see [`FIELD_NAMES`])
    pub fields: Vec<String>,
    /// floating-point width of the fields: "f32" or "f64" (time and series are always f64)
    pub precision: String,
    /// deflate level of the NetCDF variables, 0 (off) to 9
    pub deflate_level: u32,
}

/// The field names `output.fields` accepts.
pub const FIELD_NAMES: [&str; 9] = [
    "displacement",
    "velocity",
    "stress",
    "principal_stress",
    "fragment",
    "damage",
    "damage_type",
    "broken",
    "break_time",
];

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            series_interval: 0.0,
            netcdf: true,
            frame_interval: 0.0,
            fields: FIELD_NAMES.iter().map(|s| s.to_string()).collect(),
            precision: "f32".into(),
            deflate_level: 1,
        }
    }
}

impl OutputSpec {
    /// Whether the frames hold field `name`.
    pub fn has_field(&self, name: &str) -> bool {
        self.fields.iter().any(|f| f == name)
    }
}

impl Case {
    /// A copy of this case meshed at element size `h` (m; not validated).
    pub fn with_element_size(&self, h: f64) -> Case {
        let mut case = self.clone();
        case.mesh.element_size = h;
        case
    }
}

/// The joint values of a material or of an interface between two.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointValues {
    pub tensile_strength: f64,
    pub cohesion: f64,
    pub friction_angle_deg: f64,
    pub fracture_energy_i: f64,
    pub fracture_energy_ii: f64,
    pub joint_penalty: f64,
}

impl Material {
    /// The values of this material's joints.
    pub fn joint_values(&self) -> JointValues {
        JointValues {
            tensile_strength: self.tensile_strength,
            cohesion: self.cohesion,
            friction_angle_deg: self.friction_angle_deg,
            fracture_energy_i: self.fracture_energy_i,
            fracture_energy_ii: self.fracture_energy_ii,
            joint_penalty: self.joint_penalty,
        }
    }
}

impl Case {
    /// The materials' names in index order: `"default"` (`[material]`) first, then
    /// `[materials]` by name.
    pub fn material_names(&self) -> Vec<&str> {
        std::iter::once("default")
            .chain(self.materials.keys().map(String::as_str))
            .collect()
    }

    /// The material of index `i` ([`Case::material_names`]'s order); `[material]` for an
    /// index past the end.
    pub fn material_at(&self, i: usize) -> &Material {
        match i {
            0 => &self.material,
            _ => self.materials.values().nth(i - 1).unwrap_or(&self.material),
        }
    }

    /// The index of a material's name, if it is one.
    pub fn material_index(&self, name: &str) -> Option<usize> {
        if name == "default" {
            return Some(0);
        }
        self.materials.keys().position(|k| k == name).map(|i| i + 1)
    }

    /// The joint values between materials `a` and `b` (indices): the material's own for
    /// `a == b`; otherwise the `[[interfaces]]` entry of the pair where it gives a value,
    /// and the smaller of the two materials' values where it does not (the penalty always
    /// the smaller).
    pub fn interface_values(&self, a: usize, b: usize) -> JointValues {
        let va = self.material_at(a).joint_values();
        if a == b {
            return va;
        }
        let vb = self.material_at(b).joint_values();
        let names = self.material_names();
        let (na, nb) = (
            names.get(a).copied().unwrap_or(""),
            names.get(b).copied().unwrap_or(""),
        );
        let entry = self.interfaces.iter().find(|it| {
            (it.between[0] == na && it.between[1] == nb)
                || (it.between[0] == nb && it.between[1] == na)
        });
        let pick = |given: Option<f64>, x: f64, y: f64| given.unwrap_or(x.min(y));
        let e = |f: fn(&Interface) -> Option<f64>| entry.and_then(f);
        JointValues {
            tensile_strength: pick(
                e(|i| i.tensile_strength),
                va.tensile_strength,
                vb.tensile_strength,
            ),
            cohesion: pick(e(|i| i.cohesion), va.cohesion, vb.cohesion),
            friction_angle_deg: pick(
                e(|i| i.friction_angle_deg),
                va.friction_angle_deg,
                vb.friction_angle_deg,
            ),
            fracture_energy_i: pick(
                e(|i| i.fracture_energy_i),
                va.fracture_energy_i,
                vb.fracture_energy_i,
            ),
            fracture_energy_ii: pick(
                e(|i| i.fracture_energy_ii),
                va.fracture_energy_ii,
                vb.fracture_energy_ii,
            ),
            joint_penalty: va.joint_penalty.min(vb.joint_penalty),
        }
    }
}
