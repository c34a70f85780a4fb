//! The value-reference table: every variable of the FMU, in one place.
//!
//! `modelDescription/fmi2/modelDescription.xml`, `modelDescription/fmi3/modelDescription.xml`
//! and the packed FMUs' `documentation/index.html` are generated from [`VARIABLES`]
//! (`fdem-fmu-describe`), and a test checks the committed XML against it. The names are the
//! contract with the masters: never rename one, add new ones with new value references.

/// FMI base type of a variable (FMI 3: Float64, Int32, Boolean, String).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Type {
    Real,
    Integer,
    Boolean,
    String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// FMI 3 only: the independent variable (time)
    Independent,
    Parameter,
    Input,
    Output,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    Fixed,
    Discrete,
    Continuous,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Calculated,
}

/// A start value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Start {
    None,
    Real(f64),
    Integer(i32),
    Bool(bool),
    Str(&'static str),
}

/// A unit: its name in the model description and its SI base-unit exponents
/// (kg, m, s) for FMI's `<BaseUnit>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Unit {
    pub name: &'static str,
    /// the FMI 3 `Float64Type` that declares this unit
    pub quantity: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
}

pub const M: Unit = Unit {
    name: "m",
    quantity: "Length",
    kg: 0,
    m: 1,
    s: 0,
};
pub const S: Unit = Unit {
    name: "s",
    quantity: "Time",
    kg: 0,
    m: 0,
    s: 1,
};
pub const M_PER_S: Unit = Unit {
    name: "m/s",
    quantity: "Velocity",
    kg: 0,
    m: 1,
    s: -1,
};
pub const PA: Unit = Unit {
    name: "Pa",
    quantity: "Stress",
    kg: 1,
    m: -1,
    s: -2,
};
pub const N_PER_M: Unit = Unit {
    name: "N/m",
    quantity: "ForcePerThickness",
    kg: 1,
    m: 0,
    s: -2,
};
pub const J_PER_M: Unit = Unit {
    name: "J/m",
    quantity: "EnergyPerThickness",
    kg: 1,
    m: 1,
    s: -2,
};
pub const ONE: Unit = Unit {
    name: "1",
    quantity: "Dimensionless",
    kg: 0,
    m: 0,
    s: 0,
};

/// Every unit the table uses, in the order the model descriptions declare them.
pub const UNITS: [Unit; 7] = [M, S, M_PER_S, PA, N_PER_M, J_PER_M, ONE];

/// One variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Var {
    pub name: &'static str,
    pub vr: u32,
    pub ty: Type,
    pub causality: Causality,
    pub variability: Variability,
    /// `None` where the standard wants no `initial` attribute (inputs, the independent variable)
    pub initial: Option<Initial>,
    pub unit: Option<Unit>,
    pub start: Start,
    /// lower bound declared in the model description (and enforced on set)
    pub min: Option<f64>,
    pub description: &'static str,
}

/// Value references (the numbers are the contract too).
pub mod vr {
    pub const TIME: u32 = 0;
    pub const PLATEN_VELOCITY: u32 = 1;
    pub const PLATEN_FRICTION: u32 = 2;
    pub const CONFINING_PRESSURE: u32 = 3;
    pub const CASE: u32 = 10;
    pub const ELEMENT_SIZE: u32 = 11;
    pub const OUTPUT_DIR: u32 = 12;
    pub const FIELD_INTERVAL: u32 = 13;
    pub const THREADS: u32 = 14;
    pub const OVERWRITE: u32 = 15;
    pub const MAX_SUBSTEPS: u32 = 16;
    pub const MESH_SEED: u32 = 17;
    pub const AXIAL_FORCE: u32 = 20;
    pub const AXIAL_STRESS: u32 = 21;
    pub const AXIAL_STRAIN: u32 = 22;
    pub const PLATEN_DISPLACEMENT: u32 = 23;
    pub const PEAK_AXIAL_STRESS: u32 = 24;
    pub const BROKEN_JOINTS_TENSILE: u32 = 25;
    pub const BROKEN_JOINTS_SHEAR: u32 = 26;
    pub const BROKEN_JOINTS_MIXED: u32 = 27;
    pub const DAMAGED_JOINTS: u32 = 28;
    pub const CRACK_LENGTH_TENSILE: u32 = 29;
    pub const CRACK_LENGTH_SHEAR: u32 = 30;
    pub const FRAGMENTS: u32 = 31;
    pub const KINETIC_ENERGY: u32 = 32;
    pub const FRACTURE_ENERGY: u32 = 33;
    pub const FAILED: u32 = 34;
    pub const LATERAL_STRAIN: u32 = 35;
    pub const VOLUMETRIC_STRAIN: u32 = 36;
    pub const DEVIATORIC_STRESS: u32 = 37;
    pub const CONFINING_PRESSURE_HELD: u32 = 38;
}

/// The seed paper's platen velocity [m/s] and platen friction [1]: the inputs' start values.
pub const START_PLATEN_VELOCITY: f64 = 0.1;
pub const START_PLATEN_FRICTION: f64 = 0.5;
/// The case used when the master sets none.
pub const START_CASE: &str = "ucs";

const fn output(name: &'static str, vr: u32, ty: Type, unit: Option<Unit>, d: &'static str) -> Var {
    Var {
        name,
        vr,
        ty,
        causality: Causality::Output,
        variability: match ty {
            Type::Real => Variability::Continuous,
            _ => Variability::Discrete,
        },
        initial: Some(Initial::Calculated),
        unit,
        start: Start::None,
        min: None,
        description: d,
    }
}

const fn parameter(
    name: &'static str,
    vr: u32,
    ty: Type,
    unit: Option<Unit>,
    start: Start,
    min: Option<f64>,
    d: &'static str,
) -> Var {
    Var {
        name,
        vr,
        ty,
        causality: Causality::Parameter,
        variability: Variability::Fixed,
        initial: Some(Initial::Exact),
        unit,
        start,
        min,
        description: d,
    }
}

const fn input(
    name: &'static str,
    vr: u32,
    unit: Unit,
    start: f64,
    min: Option<f64>,
    d: &'static str,
) -> Var {
    Var {
        name,
        vr,
        ty: Type::Real,
        causality: Causality::Input,
        // piecewise constant: held over each communication step (zero-order hold), so a
        // master does not interpolate them between its input samples
        variability: Variability::Discrete,
        initial: None,
        unit: Some(unit),
        start: Start::Real(start),
        min,
        description: d,
    }
}

/// The FMI 3 independent variable (FMI 2 has none in the table).
pub const TIME_VAR: Var = Var {
    name: "time",
    vr: vr::TIME,
    ty: Type::Real,
    causality: Causality::Independent,
    variability: Variability::Continuous,
    initial: None,
    unit: Some(S),
    start: Start::None,
    min: None,
    description: "simulated time",
};

/// Every variable but time, in model-description order.
pub const VARIABLES: [Var; 30] = [
    input(
        "platen_velocity",
        vr::PLATEN_VELOCITY,
        M_PER_S,
        START_PLATEN_VELOCITY,
        None,
        "velocity of the top platen, positive closes the platens (the platen displacement rate); held over each communication step",
    ),
    input(
        "platen_friction",
        vr::PLATEN_FRICTION,
        ONE,
        START_PLATEN_FRICTION,
        Some(0.0),
        "Coulomb friction coefficient between the platens and the specimen; held over each communication step",
    ),
    input(
        "confining_pressure",
        vr::CONFINING_PRESSURE,
        PA,
        0.0,
        Some(0.0),
        "normal pressure on the specimen's free sides (a follower load on the deforming boundary between the platens), finite and >= 0; held over each communication step from the next one; until the master sets it, the case's loading.confining_pressure holds (0 in the shipped cases)",
    ),
    parameter(
        "case",
        vr::CASE,
        Type::String,
        None,
        Start::Str(START_CASE),
        None,
        "the case: the stem of a case file shipped in resources/ (ucs, brazilian, single_flaw, double_flaw) or the path of a case file (TOML)",
    ),
    parameter(
        "element_size",
        vr::ELEMENT_SIZE,
        Type::Real,
        Some(M),
        Start::Real(0.0),
        Some(0.0),
        "target element size; 0 = the case's",
    ),
    parameter(
        "mesh_seed",
        vr::MESH_SEED,
        Type::Integer,
        None,
        Start::Integer(-1),
        Some(-1.0),
        "mesh realisation (the case key mesh.seed): 0 = the mesh as always, another integer = a different mesh of the same element size and quality; -1 = the case's",
    ),
    parameter(
        "output_dir",
        vr::OUTPUT_DIR,
        Type::String,
        None,
        Start::Str(""),
        None,
        "directory for result.nc (NetCDF-4, UGRID) and summary.json, created if missing; empty = no files",
    ),
    parameter(
        "field_interval",
        vr::FIELD_INTERVAL,
        Type::Real,
        Some(S),
        Start::Real(0.0),
        Some(0.0),
        "interval of the field frames in result.nc; 0 = the case's output.frame_interval, or about 100 frames to the case's estimated stop time",
    ),
    parameter(
        "threads",
        vr::THREADS,
        Type::Integer,
        None,
        Start::Integer(0),
        Some(0.0),
        "solver threads of this instance; 0 = all cores",
    ),
    parameter(
        "overwrite",
        vr::OVERWRITE,
        Type::Boolean,
        None,
        Start::Bool(false),
        None,
        "replace the result.nc and summary.json of an earlier run in output_dir; false = an output_dir holding either is refused (Error from fmi2ExitInitializationMode / fmi3ExitInitializationMode, the reason logged)",
    ),
    parameter(
        "max_substeps",
        vr::MAX_SUBSTEPS,
        Type::Integer,
        None,
        Start::Integer(1_000_000),
        Some(1.0),
        "most solver steps one communication step may take (ceil(h / dt)); a longer step is refused with Error before it starts, the reason logged, so that a mistyped step size does not run for hours",
    ),
    output("axial_force", vr::AXIAL_FORCE, Type::Real, Some(N_PER_M), "force on the platens per unit thickness, mean of top and bottom, compression positive"),
    output("axial_stress", vr::AXIAL_STRESS, Type::Real, Some(PA), "axial force / specimen width, compression positive"),
    output("axial_strain", vr::AXIAL_STRAIN, Type::Real, Some(ONE), "platen displacement / specimen height"),
    output("platen_displacement", vr::PLATEN_DISPLACEMENT, Type::Real, Some(M), "travel of the top platen since the start (the platen approach)"),
    output("peak_axial_stress", vr::PEAK_AXIAL_STRESS, Type::Real, Some(PA), "largest axial stress at a communication point so far"),
    output("broken_joints_tensile", vr::BROKEN_JOINTS_TENSILE, Type::Integer, None, "broken joints of tensile type (damage type >= 0.75)"),
    output("broken_joints_shear", vr::BROKEN_JOINTS_SHEAR, Type::Integer, None, "broken joints of shear type (damage type <= 0.25)"),
    output("broken_joints_mixed", vr::BROKEN_JOINTS_MIXED, Type::Integer, None, "broken joints of mixed type"),
    output("damaged_joints", vr::DAMAGED_JOINTS, Type::Integer, None, "joints whose damage reached the damaged threshold (0.1 by default)"),
    output("crack_length_tensile", vr::CRACK_LENGTH_TENSILE, Type::Real, Some(M), "summed length of the broken tensile-type joints"),
    output("crack_length_shear", vr::CRACK_LENGTH_SHEAR, Type::Real, Some(M), "summed length of the broken shear-type joints"),
    output("fragments", vr::FRAGMENTS, Type::Integer, None, "pieces of rock held together by unbroken joints"),
    output("kinetic_energy", vr::KINETIC_ENERGY, Type::Real, Some(J_PER_M), "kinetic energy of the specimen per unit thickness"),
    output("fracture_energy", vr::FRACTURE_ENERGY, Type::Real, Some(J_PER_M), "energy dissipated by joint softening and breakage per unit thickness"),
    output("failed", vr::FAILED, Type::Boolean, None, "the specimen has failed: the deviatoric stress (the axial stress less the confining pressure; the axial stress without confinement) fell below the case's post_peak_fraction (0.5 if it has none) of its peak after joints broke; stays true"),
    output("lateral_strain", vr::LATERAL_STRAIN, Type::Real, Some(ONE), "the specimen's width change at mid-height over its width at rest, compression positive like axial_strain (a bulging specimen reads negative)"),
    output("volumetric_strain", vr::VOLUMETRIC_STRAIN, Type::Real, Some(ONE), "in-plane (area) strain: axial_strain + lateral_strain, compression positive; its reversal marks the crack damage threshold"),
    output("deviatoric_stress", vr::DEVIATORIC_STRESS, Type::Real, Some(PA), "axial stress less the confining pressure held over the last step, compression positive"),
    output("confining_pressure_held", vr::CONFINING_PRESSURE_HELD, Type::Real, Some(PA), "the confining pressure the solver held over the last step (the input, or the case's until the master sets it)"),
];

/// The variable with value reference `vr` (time included).
pub fn find(vr: u32) -> Option<&'static Var> {
    if vr == TIME_VAR.vr {
        return Some(&TIME_VAR);
    }
    VARIABLES.iter().find(|v| v.vr == vr)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_value_references_are_unique() {
        let mut names: Vec<&str> = VARIABLES.iter().map(|v| v.name).collect();
        let mut vrs: Vec<u32> = VARIABLES.iter().map(|v| v.vr).collect();
        names.push(TIME_VAR.name);
        vrs.push(TIME_VAR.vr);
        let n = names.len();
        names.sort();
        names.dedup();
        vrs.sort();
        vrs.dedup();
        assert_eq!(names.len(), n);
        assert_eq!(vrs.len(), n);
    }

    #[test]
    fn combinations_are_legal() {
        for v in VARIABLES {
            match v.causality {
                Causality::Parameter => {
                    assert_eq!(v.variability, Variability::Fixed, "{}", v.name);
                    assert_eq!(v.initial, Some(Initial::Exact), "{}", v.name);
                    assert_ne!(v.start, Start::None, "{}", v.name);
                }
                Causality::Input => {
                    assert!(matches!(v.start, Start::Real(_)), "{}", v.name);
                    assert_eq!(v.initial, None, "{}", v.name);
                }
                Causality::Output => {
                    assert_eq!(v.initial, Some(Initial::Calculated), "{}", v.name);
                    assert_eq!(v.start, Start::None, "{}", v.name);
                    assert!(
                        v.ty == Type::Real || v.variability == Variability::Discrete,
                        "{}",
                        v.name
                    );
                }
                Causality::Independent => panic!("time is not in VARIABLES"),
            }
        }
    }
}
