//! Case files (`cases/*.toml`): the material, the specimen, the mesh size and the loading.
//!
//! All quantities are SI (m, Pa, kg m-3, J m-2, s). The specimen is centred on the origin:
//! a rectangle spans `x` in `[-W/2, W/2]` and `y` in `[-H/2, H/2]`; a disc of radius `R`
//! is centred at `(0, 0)`. Flaw centres are given in the same frame.

//!
//! Load a case with [`Case::load`] or [`Case::from_toml_str`]. Both refuse, before any
//! work starts, a file that is not valid TOML, that does not match the schema (unknown
//! key, missing key, wrong type) or whose values make no sense ([`Case::validate`]).
//! Every refusal names the file, the line and the dotted key, e.g.
//!
//! ```text
//! cases/ucs.toml:14: material.youngs_modulus must be positive and finite, got -5
//! cases/ucs.toml:13: material.density: missing field `density`
//! ```

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use toml_edit::{ImDocument, Item, TableLike, Value};

/// A whole case file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Free text shown in outputs.
    #[serde(default)]
    pub title: String,
    pub material: Material,
    pub geometry: Geometry,
    pub mesh: MeshSpec,
    pub loading: Loading,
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

/// The specimen outline and its flaws.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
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
    /// pre-existing flaws (any number)
    #[serde(default)]
    pub flaws: Vec<Flaw>,
}

/// The outline kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    Rectangle,
    Disc,
}

/// The resolved outline with its dimensions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outline {
    /// width and height [m]
    Rectangle { width: f64, height: f64 },
    /// radius [m]
    Disc { radius: f64 },
}

impl Geometry {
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
        }
    }

    /// Half the loading angle of a flattened disc, alpha [rad] (0 for a full disc and for
    /// a rectangle).
    pub fn flat_half_angle(&self) -> f64 {
        match self.shape {
            Shape::Disc => 0.5 * self.flat_angle_deg.unwrap_or(0.0).to_radians(),
            Shape::Rectangle => 0.0,
        }
    }

    /// Specimen height between the platens [m] (H, or 2R cos(alpha) for a disc).
    pub fn specimen_height(&self) -> f64 {
        match self.outline() {
            Outline::Rectangle { height, .. } => height,
            Outline::Disc { radius } => 2.0 * radius * self.flat_half_angle().cos(),
        }
    }

    /// Width that turns axial force per unit thickness into axial stress [m] (W, or 2R).
    pub fn specimen_width(&self) -> f64 {
        match self.outline() {
            Outline::Rectangle { width, .. } => width,
            Outline::Disc { radius } => 2.0 * radius,
        }
    }
}

/// A straight pre-existing flaw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Flaw {
    /// centre (x, y) [m]
    pub centre: [f64; 2],
    /// length [m]
    pub length: f64,
    /// angle from horizontal, counter-clockwise [degrees]
    pub angle_deg: f64,
    /// aperture [m]: 0 = closed frictional crack (no joints across it), > 0 = cut-out slot
    #[serde(default)]
    pub aperture: f64,
}

impl Flaw {
    /// End points of the flaw's centre line [m].
    pub fn endpoints(&self) -> ([f64; 2], [f64; 2]) {
        let a = self.angle_deg.to_radians();
        let (dx, dy) = (0.5 * self.length * a.cos(), 0.5 * self.length * a.sin());
        (
            [self.centre[0] - dx, self.centre[1] - dy],
            [self.centre[0] + dx, self.centre[1] + dy],
        )
    }
}

/// Mesh resolution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// target element size h [m]
    pub element_size: f64,
    /// mesh realisation: 0 (the default) the mesh as always, another integer a different
    /// mesh of the same element size and quality
    /// ([`mesh_realisation`](crate::setup::mesh::mesh_realisation)); left out of the
    /// case's serialised form when 0, so that the cases before it keep their fingerprints
    #[serde(default, skip_serializing_if = "is_zero")]
    pub seed: u64,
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
    /// The first problem with these options as (dotted key, message), if any.
    pub fn problem(&self) -> Option<(&'static str, String)> {
        let finite_nonneg = |x: f64| x.is_finite() && x >= 0.0;
        if !finite_nonneg(self.series_interval) {
            return Some((
                "output.series_interval",
                format!("must be finite and >= 0, got {}", self.series_interval),
            ));
        }
        if !finite_nonneg(self.frame_interval) {
            return Some((
                "output.frame_interval",
                format!("must be finite and >= 0, got {}", self.frame_interval),
            ));
        }
        if let Some(f) = self
            .fields
            .iter()
            .find(|f| !FIELD_NAMES.contains(&f.as_str()))
        {
            return Some((
                "output.fields",
                format!(
                    "unknown field {f:?}; the fields are {}",
                    FIELD_NAMES.join(", ")
                ),
            ));
        }
        if self.precision != "f32" && self.precision != "f64" {
            return Some((
                "output.precision",
                format!("must be \"f32\" or \"f64\", got {:?}", self.precision),
            ));
        }
        if self.deflate_level > 9 {
            return Some((
                "output.deflate_level",
                format!("must be 0 to 9, got {}", self.deflate_level),
            ));
        }
        None
    }

    /// Whether the frames hold field `name`.
    pub fn has_field(&self, name: &str) -> bool {
        self.fields.iter().any(|f| f == name)
    }
}

// ---------------------------------------------------------------------------------------
// Loading and validation
// ---------------------------------------------------------------------------------------

/// Why a case file was refused. Every variant but [`CaseError::Io`] carries the file name
/// (`origin`), the 1-based line and, where one is known, the dotted key.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The file could not be read.
    #[error("{}: cannot read case file: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The text is not valid TOML.
    #[error("{origin}:{line}: TOML syntax error: {message}")]
    Syntax {
        origin: String,
        line: usize,
        message: String,
    },
    /// Valid TOML that does not fit the schema: unknown key, missing key, wrong type,
    /// unknown variant. `message` is the deserialiser's (e.g. "missing field `density`").
    #[error("{origin}:{line}: {key}: {message}")]
    Schema {
        origin: String,
        line: usize,
        key: String,
        message: String,
    },
    /// A value that fits the schema but makes no sense ([`Case::validate`]).
    #[error("{origin}:{line}: {key} {reason}")]
    Invalid {
        origin: String,
        line: usize,
        key: String,
        reason: String,
    },
}

impl CaseError {
    /// The 1-based line the error points at (`None` for I/O errors).
    pub fn line(&self) -> Option<usize> {
        match self {
            CaseError::Io { .. } => None,
            CaseError::Syntax { line, .. }
            | CaseError::Schema { line, .. }
            | CaseError::Invalid { line, .. } => Some(*line),
        }
    }

    /// The dotted key the error is about, e.g. `geometry.flaws[1].length`, where known.
    pub fn key(&self) -> Option<&str> {
        match self {
            CaseError::Schema { key, .. } | CaseError::Invalid { key, .. } => Some(key),
            CaseError::Io { .. } | CaseError::Syntax { .. } => None,
        }
    }
}

/// One semantic problem found by [`Case::validate`]: the dotted key (e.g.
/// `material.poissons_ratio`, `geometry.flaws[0]`, `loading.stop`) and what is wrong.
/// Displays as `"{key} {reason}"`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Invalid {
    /// dotted key path, array entries as `[i]`
    pub key: String,
    /// the rest of the sentence, e.g. "must be positive and finite, got -5"
    pub reason: String,
}

impl Invalid {
    fn new(key: impl Into<String>, reason: impl Into<String>) -> Invalid {
        Invalid {
            key: key.into(),
            reason: reason.into(),
        }
    }
}

impl fmt::Display for Invalid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {}", self.key, self.reason)
    }
}

impl std::error::Error for Invalid {}

/// A flaw must keep at least this fraction of the specimen's smaller dimension (min(W, H),
/// or 2R for a disc) between every point of it and the outline.
pub const FLAW_MARGIN_FRACTION: f64 = 0.01;

type Check = Result<(), Invalid>;

/// A geometry dimension: its key name in `[geometry]` and its value if given.
type Dim = (&'static str, Option<f64>);

fn positive(key: &str, v: f64) -> Check {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Invalid::new(
            key,
            format!("must be positive and finite, got {v}"),
        ))
    }
}

fn non_negative(key: &str, v: f64) -> Check {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Invalid::new(
            key,
            format!("must be finite and >= 0, got {v}"),
        ))
    }
}

fn finite(key: &str, v: f64) -> Check {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Invalid::new(key, format!("must be finite, got {v}")))
    }
}

/// `v` in the interval from `lo` to `hi`, each end closed or open as told.
fn in_range(key: &str, v: f64, lo: f64, lo_closed: bool, hi: f64, hi_closed: bool) -> Check {
    let above = if lo_closed { v >= lo } else { v > lo };
    let below = if hi_closed { v <= hi } else { v < hi };
    if v.is_finite() && above && below {
        Ok(())
    } else {
        let (l, r) = (
            if lo_closed { '[' } else { '(' },
            if hi_closed { ']' } else { ')' },
        );
        Err(Invalid::new(
            key,
            format!("must be in {l}{lo}, {hi}{r}, got {v}"),
        ))
    }
}

impl Case {
    /// Parse and validate a case from TOML text. `origin` names the text in messages
    /// (usually the file name). Every error carries `origin`, the line and the dotted key.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Case, CaseError> {
        let doc = ImDocument::parse(text).map_err(|e| CaseError::Syntax {
            origin: origin.to_string(),
            line: line_of(text, e.span().map_or(0, |r| r.start)),
            message: one_line(e.message()),
        })?;
        let case: Case = toml::from_str(text).map_err(|e| {
            let pos = e.span().map_or(0, |r| r.start);
            let message = one_line(e.message());
            // A missing key is reported at its table's span: find that table and name
            // the key in it.
            let missing = backquoted_after(&message, "missing field `");
            let mut key = path_at(doc.as_table(), pos, missing.is_some());
            if let Some(field) = missing {
                if !key.is_empty() {
                    key.push('.');
                }
                key.push_str(field);
            }
            if key.is_empty() {
                key.push_str("(top level)");
            }
            CaseError::Schema {
                origin: origin.to_string(),
                line: line_of(text, pos),
                key,
                message,
            }
        })?;
        case.validate().map_err(|inv| CaseError::Invalid {
            origin: origin.to_string(),
            line: line_of(
                text,
                span_of_key(doc.as_table(), &inv.key).map_or(0, |r| r.start),
            ),
            key: inv.key,
            reason: inv.reason,
        })?;
        Ok(case)
    }

    /// Read, parse and validate a case file. I/O errors name the path; the others carry
    /// the path as their `origin`.
    pub fn load(path: &Path) -> Result<Case, CaseError> {
        let text = std::fs::read_to_string(path).map_err(|source| CaseError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Case::from_toml_str(&text, &path.display().to_string())
    }

    /// A copy of this case meshed at element size `h` (m; not validated).
    pub fn with_element_size(&self, h: f64) -> Case {
        let mut case = self.clone();
        case.mesh.element_size = h;
        case
    }

    /// Semantic checks of a deserialised case: finite numbers, signs and ranges, the
    /// dimensions the shape needs, flaws inside the specimen, a usable stop rule, and
    /// fracture energies large enough for the cohesive law at `mesh.element_size`
    /// ([`Case::check_fracture_energies`]). Reports the first problem found.
    pub fn validate(&self) -> Result<(), Invalid> {
        self.validate_material()?;
        self.validate_geometry()?;
        positive("mesh.element_size", self.mesh.element_size)?;
        self.validate_loading()?;
        self.validate_solver()?;
        if let Some((key, message)) = self.output.problem() {
            return Err(Invalid::new(key, message));
        }
        self.fracture_energy_problem(self.mesh.element_size)
    }

    /// Check that the fracture energies leave a positive softening range at element size
    /// `h` (m). The pre-peak work of a joint is `(2/3) f_t o_p` in mode I with
    /// `o_p = 2 h f_t / p` and `(2/3) c s_p` in mode II with `s_p = 2 h c / p`, so
    /// `G_I > (2/3) f_t o_p` and `G_II > (2/3) c s_p` are required. The solver calls this
    /// for every element size it meshes at.
    pub fn check_fracture_energies(&self, h: f64) -> Result<(), String> {
        self.fracture_energy_problem(h).map_err(|e| e.to_string())
    }

    fn fracture_energy_problem(&self, h: f64) -> Check {
        positive("mesh.element_size", h)?;
        let m = &self.material;
        positive("material.joint_penalty", m.joint_penalty)?;
        let modes = [
            (
                "material.fracture_energy_i",
                "mode I",
                "G_I",
                "f_t",
                "o_p",
                m.fracture_energy_i,
                m.tensile_strength,
            ),
            (
                "material.fracture_energy_ii",
                "mode II",
                "G_II",
                "c",
                "s_p",
                m.fracture_energy_ii,
                m.cohesion,
            ),
        ];
        for (key, mode, g_name, f_name, d_name, g, f) in modes {
            positive(key, g)?;
            let d = 2.0 * h * f / m.joint_penalty;
            let needed = 2.0 / 3.0 * f * d;
            if g <= needed {
                return Err(Invalid::new(
                    key,
                    format!(
                        "= {g} J/m2 is too small for the cohesive law at element size \
                         {h} m: {mode} needs {g_name} > (2/3) {f_name} {d_name} = {needed:.4e} \
                         J/m2 with {d_name} = 2 h {f_name} / p = {d:.4e} m, otherwise the \
                         softening range is <= 0; raise {g_name}, raise \
                         material.joint_penalty or use a smaller element size"
                    ),
                ));
            }
        }
        Ok(())
    }

    fn validate_material(&self) -> Check {
        let m = &self.material;
        positive("material.youngs_modulus", m.youngs_modulus)?;
        in_range(
            "material.poissons_ratio",
            m.poissons_ratio,
            0.0,
            true,
            0.5,
            false,
        )?;
        positive("material.density", m.density)?;
        positive("material.tensile_strength", m.tensile_strength)?;
        positive("material.cohesion", m.cohesion)?;
        in_range(
            "material.friction_angle_deg",
            m.friction_angle_deg,
            0.0,
            true,
            90.0,
            false,
        )?;
        positive("material.fracture_energy_i", m.fracture_energy_i)?;
        positive("material.fracture_energy_ii", m.fracture_energy_ii)?;
        positive("material.joint_penalty", m.joint_penalty)?;
        positive("material.contact_penalty", m.contact_penalty)?;
        in_range(
            "material.damping_ratio",
            m.damping_ratio,
            0.0,
            true,
            1.0,
            true,
        )?;
        non_negative("material.mass_damping", m.mass_damping)?;
        non_negative("material.rock_friction", m.rock_friction)
    }

    fn validate_geometry(&self) -> Check {
        let g = &self.geometry;
        let rect = [("width", g.width), ("height", g.height)];
        let disc = [("radius", g.radius)];
        let (shape_name, needed, unused): (&str, &[Dim], &[Dim]) = match g.shape {
            Shape::Rectangle => ("rectangle", &rect, &disc),
            Shape::Disc => ("disc", &disc, &rect),
        };
        for &(name, value) in needed {
            let key = format!("geometry.{name}");
            match value {
                Some(v) => positive(&key, v)?,
                None => {
                    return Err(Invalid::new(
                        key,
                        format!("is required for shape = \"{shape_name}\" but missing"),
                    ))
                }
            }
        }
        for &(name, value) in unused {
            if value.is_some() {
                return Err(Invalid::new(
                    format!("geometry.{name}"),
                    format!("is not used by shape = \"{shape_name}\": remove it"),
                ));
            }
        }
        if let Some(a) = g.flat_angle_deg {
            if g.shape == Shape::Rectangle {
                return Err(Invalid::new(
                    "geometry.flat_angle_deg",
                    "is not used by shape = \"rectangle\": remove it",
                ));
            }
            in_range("geometry.flat_angle_deg", a, 0.0, true, 60.0, true)?;
        }
        let outline = g.outline();
        let margin = FLAW_MARGIN_FRACTION
            * match outline {
                Outline::Rectangle { width, height } => width.min(height),
                Outline::Disc { radius } => 2.0 * radius,
            };
        for (i, flaw) in g.flaws.iter().enumerate() {
            let key = format!("geometry.flaws[{i}]");
            finite(&format!("{key}.centre"), flaw.centre[0])?;
            finite(&format!("{key}.centre"), flaw.centre[1])?;
            positive(&format!("{key}.length"), flaw.length)?;
            finite(&format!("{key}.angle_deg"), flaw.angle_deg)?;
            non_negative(&format!("{key}.aperture"), flaw.aperture)?;
            for p in flaw.outline_points() {
                let inside = match outline {
                    Outline::Rectangle { width, height } => {
                        p[0].abs() <= 0.5 * width - margin && p[1].abs() <= 0.5 * height - margin
                    }
                    Outline::Disc { radius } => {
                        p[0].hypot(p[1]) <= radius - margin
                            && p[1].abs() <= radius * g.flat_half_angle().cos() - margin
                    }
                };
                if !inside {
                    let bound = match outline {
                        Outline::Rectangle { width, height } => format!(
                            "|x| <= {:.6} m and |y| <= {:.6} m",
                            0.5 * width - margin,
                            0.5 * height - margin
                        ),
                        Outline::Disc { radius } => format!(
                            "distance from the centre <= {:.6} m and |y| <= {:.6} m",
                            radius - margin,
                            radius * g.flat_half_angle().cos() - margin
                        ),
                    };
                    return Err(Invalid::new(
                        key,
                        format!(
                            "(centre ({}, {}) m, length {} m, angle {} deg, aperture {} m) \
                             must lie strictly inside the specimen, at least {margin} m from \
                             its outline: point ({:.6}, {:.6}) m breaks {bound}",
                            flaw.centre[0],
                            flaw.centre[1],
                            flaw.length,
                            flaw.angle_deg,
                            flaw.aperture,
                            p[0],
                            p[1]
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    fn validate_loading(&self) -> Check {
        let l = &self.loading;
        non_negative("loading.platen_velocity", l.platen_velocity).map_err(|e| {
            Invalid::new(
                e.key,
                format!(
                    "must be finite and >= 0 (positive closes the platens), got {}",
                    l.platen_velocity
                ),
            )
        })?;
        non_negative("loading.platen_friction", l.platen_friction)?;
        let mut previous: Option<f64> = None;
        for (i, e) in l.schedule.iter().enumerate() {
            let key = format!("loading.schedule[{i}]");
            let time_key = format!("{key}.time");
            positive(&time_key, e.time)?;
            if let Some(p) = previous {
                if e.time <= p || isclose(e.time, p) {
                    return Err(Invalid::new(
                        time_key,
                        format!(
                            "must be later than loading.schedule[{}].time = {p} (times \
                             strictly increasing, not within 1e-9 relative), got {}",
                            i - 1,
                            e.time
                        ),
                    ));
                }
            }
            previous = Some(e.time);
            if e.platen_velocity.is_none() && e.platen_friction.is_none() {
                return Err(Invalid::new(
                    key,
                    "needs at least one of platen_velocity, platen_friction",
                ));
            }
            if let Some(v) = e.platen_velocity {
                let v_key = format!("{key}.platen_velocity");
                non_negative(&v_key, v).map_err(|e| {
                    Invalid::new(
                        e.key,
                        format!("must be finite and >= 0 (positive closes the platens), got {v}"),
                    )
                })?;
            }
            if let Some(mu) = e.platen_friction {
                non_negative(&format!("{key}.platen_friction"), mu)?;
            }
        }
        let s = &l.stop;
        if s.end_time.is_none() && s.end_axial_strain.is_none() && s.post_peak_fraction.is_none() {
            return Err(Invalid::new(
                "loading.stop",
                "needs at least one of end_time, end_axial_strain, post_peak_fraction",
            ));
        }
        if let Some(t) = s.end_time {
            positive("loading.stop.end_time", t)?;
        }
        if let Some(e) = s.end_axial_strain {
            in_range("loading.stop.end_axial_strain", e, 0.0, false, 1.0, false)?;
        }
        if let Some(f) = s.post_peak_fraction {
            in_range("loading.stop.post_peak_fraction", f, 0.0, false, 1.0, false)?;
        }
        Ok(())
    }

    fn validate_solver(&self) -> Check {
        let s = &self.solver;
        in_range("solver.dt_safety", s.dt_safety, 0.0, false, 1.0, true)?;
        non_negative("solver.platen_penalty", s.platen_penalty)?;
        positive(
            "solver.tangential_penalty_ratio",
            s.tangential_penalty_ratio,
        )?;
        in_range(
            "solver.damaged_threshold",
            s.damaged_threshold,
            0.0,
            false,
            1.0,
            false,
        )
    }
}

impl Flaw {
    /// The points that must lie inside the specimen (m): the two end points, and for a
    /// slot (aperture > 0) also the four corners of the slot rectangle.
    pub fn outline_points(&self) -> Vec<[f64; 2]> {
        let (a, b) = self.endpoints();
        let mut points = vec![a, b];
        if self.aperture > 0.0 {
            let t = self.angle_deg.to_radians();
            let (nx, ny) = (
                -0.5 * self.aperture * t.sin(),
                0.5 * self.aperture * t.cos(),
            );
            for p in [a, b] {
                points.push([p[0] + nx, p[1] + ny]);
                points.push([p[0] - nx, p[1] - ny]);
            }
        }
        points
    }
}

// ---------------------------------------------------------------------------------------
// Spans: from a byte offset to a line and a dotted key, and back
// ---------------------------------------------------------------------------------------

/// 1-based line of byte offset `pos` in `text`.
fn line_of(text: &str, pos: usize) -> usize {
    let end = pos.min(text.len());
    1 + text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

fn one_line(message: &str) -> String {
    message
        .trim()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

/// The text between `prefix` and the next backquote, if `message` starts with `prefix`.
fn backquoted_after<'a>(message: &'a str, prefix: &str) -> Option<&'a str> {
    let rest = message.strip_prefix(prefix)?;
    rest.find('`').map(|end| &rest[..end])
}

#[derive(Debug, Clone, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

fn dotted(path: &[Seg]) -> String {
    let mut out = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(k);
            }
            Seg::Index(i) => out.push_str(&format!("[{i}]")),
        }
    }
    out
}

/// Parse `a.b[1].c` into segments (case keys contain no dots or brackets).
fn parse_dotted(key: &str) -> Vec<Seg> {
    let mut segs = Vec::new();
    for part in key.split('.') {
        let mut pieces = part.split('[');
        if let Some(name) = pieces.next() {
            if !name.is_empty() {
                segs.push(Seg::Key(name.to_string()));
            }
        }
        for piece in pieces {
            if let Ok(i) = piece.trim_end_matches(']').parse() {
                segs.push(Seg::Index(i));
            }
        }
    }
    segs
}

fn contains(span: Option<Range<usize>>, pos: usize) -> bool {
    span.is_some_and(|r| r.start <= pos && pos < r.end.max(r.start + 1))
}

/// Dotted path of the deepest key, value or table (only tables if `tables_only`) whose
/// span contains byte `pos` (empty at the top level).
fn path_at(root: &toml_edit::Table, pos: usize, tables_only: bool) -> String {
    let mut search = Search {
        pos,
        tables_only,
        path: Vec::new(),
        best: None,
    };
    search.table(root);
    search.best.map(|p| dotted(&p)).unwrap_or_default()
}

/// A walk over the document looking for the deepest node at byte `pos`.
struct Search {
    pos: usize,
    tables_only: bool,
    path: Vec<Seg>,
    best: Option<Vec<Seg>>,
}

impl Search {
    fn record(&mut self, span: Option<Range<usize>>, is_table: bool) {
        if (is_table || !self.tables_only)
            && contains(span, self.pos)
            && self.best.as_ref().is_none_or(|b| self.path.len() > b.len())
        {
            self.best = Some(self.path.clone());
        }
    }

    fn table(&mut self, t: &dyn TableLike) {
        for (name, _) in t.iter() {
            if let Some((key, item)) = t.get_key_value(name) {
                self.path.push(Seg::Key(name.to_string()));
                self.record(key.span(), false);
                self.item(item);
                self.path.pop();
            }
        }
    }

    fn item(&mut self, item: &Item) {
        match item {
            Item::None => {}
            Item::Table(t) => {
                self.record(t.span(), true);
                self.table(t);
            }
            Item::ArrayOfTables(a) => {
                for (i, t) in a.iter().enumerate() {
                    self.path.push(Seg::Index(i));
                    self.record(t.span(), true);
                    self.table(t);
                    self.path.pop();
                }
            }
            Item::Value(v) => self.value(v),
        }
    }

    fn value(&mut self, v: &Value) {
        self.record(v.span(), matches!(v, Value::InlineTable(_)));
        match v {
            Value::Array(a) => {
                for (i, el) in a.iter().enumerate() {
                    self.path.push(Seg::Index(i));
                    self.value(el);
                    self.path.pop();
                }
            }
            Value::InlineTable(t) => self.table(t),
            _ => {}
        }
    }
}

enum Node<'a> {
    Table(&'a dyn TableLike),
    Array(&'a toml_edit::Array),
    Tables(&'a toml_edit::ArrayOfTables),
    Leaf,
}

fn node_of_item(item: &Item) -> Node<'_> {
    match item {
        Item::Table(t) => Node::Table(t),
        Item::ArrayOfTables(a) => Node::Tables(a),
        Item::Value(v) => node_of_value(v),
        Item::None => Node::Leaf,
    }
}

fn node_of_value(v: &Value) -> Node<'_> {
    match v {
        Value::Array(a) => Node::Array(a),
        Value::InlineTable(t) => Node::Table(t),
        _ => Node::Leaf,
    }
}

/// Span of the dotted `key` in the document, or of its nearest ancestor that is written
/// there (a missing key: its table's header). `None` when not even the first part is.
fn span_of_key(root: &toml_edit::Table, key: &str) -> Option<Range<usize>> {
    let mut node = Node::Table(root);
    let mut span = None;
    for seg in parse_dotted(key) {
        node = match (&seg, node) {
            (Seg::Key(k), Node::Table(t)) => match t.get_key_value(k) {
                Some((key, item)) => {
                    span = key.span().or_else(|| item.span()).or(span);
                    node_of_item(item)
                }
                None => break,
            },
            (Seg::Index(i), Node::Tables(a)) => match a.get(*i) {
                Some(t) => {
                    span = t.span().or(span);
                    Node::Table(t)
                }
                None => break,
            },
            (Seg::Index(i), Node::Array(a)) => match a.get(*i) {
                Some(v) => {
                    span = v.span().or(span);
                    node_of_value(v)
                }
                None => break,
            },
            _ => break,
        };
    }
    span
}
