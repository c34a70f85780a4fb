//! The driver's unit tests, one file per room (`summary`, `series`, `timing`,
//! `run_loop`), and the helpers they share: a series row, a synthetic case.

use super::*;
use crate::setup::case::StopRule;
use crate::setup::case::{
    Geometry, Loading, Material, MeshSpec, OutputSpec, ScheduleEntry, Shape, SolverSpec,
};
use crate::setup::mesh::MeshStats;
use crate::solver::records::{Energies, Observables};
use std::sync::atomic::Ordering;

fn row(strain: f64, stress: f64) -> SeriesRow {
    SeriesRow {
        time: strain,
        axial_strain: strain,
        axial_stress: stress,
        axial_force: stress * 0.05,
        ..SeriesRow::default()
    }
}

fn test_case(shape: Shape, stop: StopRule) -> Case {
    Case {
        title: "synthetic".into(),
        material: Material {
            youngs_modulus: 50e9,
            poissons_ratio: 0.25,
            density: 2700.0,
            tensile_strength: 10e6,
            cohesion: 30e6,
            friction_angle_deg: 30.0,
            fracture_energy_i: 50.0,
            fracture_energy_ii: 500.0,
            joint_penalty: 500e9,
            contact_penalty: 500e9,
            damping_ratio: 0.5,
            mass_damping: 0.0,
            rock_friction: 0.5,
        },
        materials: Default::default(),
        interfaces: vec![],
        geometry: Geometry {
            shape,
            width: Some(0.05),
            height: Some(0.1),
            radius: Some(0.025),
            flat_angle_deg: None,
            outline_vertices: None,
            holes: vec![],
            regions: vec![],
            flaws: vec![],
            plane: Default::default(),
        },
        mesh: MeshSpec {
            element_size: 1e-3,
            seed: 0,
            file: None,
            imported: None,
            file_path: None,
        },
        loading: Loading {
            platen_velocity: 0.1,
            platen_friction: 0.1,
            confining_pressure: 0.0,
            hydrostatic_stage: true,
            schedule: vec![],
            stop,
        },
        solver: SolverSpec::default(),
        output: OutputSpec::default(),
    }
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs())
}

fn broken(mut r: SeriesRow, n: usize) -> SeriesRow {
    r.broken_tensile = n;
    r
}

mod run_loop;
mod series;
mod summary;
mod timing;
