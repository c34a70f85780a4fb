//! Case files (`cases/*.toml`): the material, the specimen, the mesh size and the loading.
//!
//! All quantities are SI (m, Pa, kg m-3, J m-2, s). The specimen is centred on the origin:
//! a rectangle spans `x` in `[-W/2, W/2]` and `y` in `[-H/2, H/2]`; a disc of radius `R`
//! is centred at `(0, 0)`. Flaw centres are given in the same frame.

use serde::{Deserialize, Serialize};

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

    /// Specimen height between the platens [m] (H, or 2R for a disc).
    pub fn specimen_height(&self) -> f64 {
        match self.outline() {
            Outline::Rectangle { height, .. } => height,
            Outline::Disc { radius } => 2.0 * radius,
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
}

/// Platen loading and when to stop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Loading {
    /// top platen velocity, positive closes the platens [m s-1]
    pub platen_velocity: f64,
    /// platen-specimen Coulomb friction coefficient [1]
    pub platen_friction: f64,
    pub stop: StopRule,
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
}

impl Default for SolverSpec {
    fn default() -> Self {
        SolverSpec {
            dt_safety: 0.5,
            platen_penalty: 0.0,
            tangential_penalty_ratio: 0.1,
            damaged_threshold: 0.1,
        }
    }
}

/// What the CLI records (all optional).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// interval of the scalar series [s]; 0 = automatic (about 2000 samples to the stop rule)
    pub series_interval: f64,
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            series_interval: 0.0,
        }
    }
}
