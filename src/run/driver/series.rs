//! One sample of the scalar series ([`SeriesRow`]) and its file, `series.csv`: written a
//! row at a time and flushed ([`SeriesWriter`]), read back ([`read_series_csv`]).

use super::RunError;
use crate::solver::records::{Energies, Observables};
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Header of `series.csv` (names with units).
pub const SERIES_HEADER: &str = "time_s,platen_displacement_m,axial_force_n_per_m,\
axial_stress_pa,axial_strain,broken_tensile,broken_shear,broken_mixed,damaged_joints,\
kinetic_energy_j_per_m,elastic_energy_j_per_m,fracture_energy_j_per_m,\
friction_energy_j_per_m,damping_energy_j_per_m,external_work_j_per_m,\
crack_length_tensile_m,crack_length_shear_m,crack_length_mixed_m,fragments,\
platen_velocity_m_per_s,platen_friction,steps,joint_coupling_energy_j_per_m,\
contact_residual_energy_j_per_m,confining_pressure_pa,deviatoric_stress_pa,lateral_strain,\
volumetric_strain";

/// Columns of `series.csv`.
pub const SERIES_COLUMNS: usize = 28;

/// The columns of a `series.csv` written before the confinement's four (the confining
/// pressure, the deviatoric stress, the lateral and volumetric strains): read back with
/// no confining pressure, the deviatoric stress the axial one, and the strains NaN (not
/// measured).
pub const SERIES_COLUMNS_BEFORE_CONFINEMENT: usize = 24;

/// One sample of the scalar series.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct SeriesRow {
    /// simulated time [s]
    pub time: f64,
    /// platen approach [m]
    pub platen_displacement: f64,
    /// axial force per unit thickness, compression positive [N m-1]
    pub axial_force: f64,
    /// axial stress [Pa]
    pub axial_stress: f64,
    /// axial strain [1]
    pub axial_strain: f64,
    pub broken_tensile: usize,
    pub broken_shear: usize,
    pub broken_mixed: usize,
    pub damaged_joints: usize,
    /// kinetic energy [J m-1]
    pub kinetic: f64,
    /// elastic triangles + elastic joints + contact [J m-1]
    pub elastic: f64,
    /// released by joint damage (softening and breakage) [J m-1]
    pub fracture: f64,
    /// the joints' work neither stored nor released by damage: the Mohr-Coulomb
    /// coupling and time integration (`Energies::joint_coupling`) [J m-1]
    pub joint_coupling: f64,
    /// the contact forces' normal work not stored in their potential
    /// (`Energies::contact_residual`) [J m-1]
    pub contact_residual: f64,
    /// dissipated by friction [J m-1]
    pub friction: f64,
    /// dissipated by damping [J m-1]
    pub damping: f64,
    /// work of the platens [J m-1]
    pub external_work: f64,
    /// summed reference length of broken joints by damage type class [m]
    pub crack_length_tensile: f64,
    pub crack_length_shear: f64,
    pub crack_length_mixed: f64,
    /// connected pieces held together by unbroken joints
    pub fragments: usize,
    /// inputs held over the last step [m s-1], [1]
    pub platen_velocity: f64,
    pub platen_friction: f64,
    /// solver steps so far
    pub steps: u64,
    /// the confining pressure held over the last step [Pa]
    pub confining_pressure: f64,
    /// width change at mid-height over the width at rest, compression positive [1]
    pub lateral_strain: f64,
    /// axial + lateral strain, compression positive [1]
    pub volumetric_strain: f64,
}

impl SeriesRow {
    pub fn new(obs: &Observables, en: &Energies) -> SeriesRow {
        SeriesRow {
            time: obs.time,
            platen_displacement: obs.platen_displacement,
            axial_force: obs.axial_force,
            axial_stress: obs.axial_stress,
            axial_strain: obs.axial_strain,
            broken_tensile: obs.broken.tensile,
            broken_shear: obs.broken.shear,
            broken_mixed: obs.broken.mixed,
            damaged_joints: obs.damaged_joints,
            kinetic: en.kinetic,
            elastic: en.elastic_triangles + en.elastic_joints + en.contact,
            fracture: en.fracture,
            joint_coupling: en.joint_coupling,
            contact_residual: en.contact_residual,
            friction: en.friction,
            damping: en.damping,
            external_work: en.external_work,
            crack_length_tensile: obs.crack_length.tensile,
            crack_length_shear: obs.crack_length.shear,
            crack_length_mixed: obs.crack_length.mixed,
            fragments: obs.fragments,
            platen_velocity: obs.platen_velocity,
            platen_friction: obs.platen_friction,
            steps: obs.steps,
            confining_pressure: obs.confining_pressure,
            lateral_strain: obs.lateral_strain,
            volumetric_strain: obs.volumetric_strain,
        }
    }

    /// The axial stress less the confining pressure [Pa] (the axial stress itself without
    /// confinement, to the bit).
    pub fn deviatoric_stress(&self) -> f64 {
        self.axial_stress - self.confining_pressure
    }

    pub fn broken_total(&self) -> usize {
        self.broken_tensile + self.broken_shear + self.broken_mixed
    }
}

fn fmt_f64(x: f64) -> String {
    // `{:e}` prints the shortest digits that read back to the same f64
    format!("{x:e}")
}

fn row_to_csv(r: &SeriesRow) -> String {
    [
        fmt_f64(r.time),
        fmt_f64(r.platen_displacement),
        fmt_f64(r.axial_force),
        fmt_f64(r.axial_stress),
        fmt_f64(r.axial_strain),
        r.broken_tensile.to_string(),
        r.broken_shear.to_string(),
        r.broken_mixed.to_string(),
        r.damaged_joints.to_string(),
        fmt_f64(r.kinetic),
        fmt_f64(r.elastic),
        fmt_f64(r.fracture),
        fmt_f64(r.friction),
        fmt_f64(r.damping),
        fmt_f64(r.external_work),
        fmt_f64(r.crack_length_tensile),
        fmt_f64(r.crack_length_shear),
        fmt_f64(r.crack_length_mixed),
        r.fragments.to_string(),
        fmt_f64(r.platen_velocity),
        fmt_f64(r.platen_friction),
        r.steps.to_string(),
        fmt_f64(r.joint_coupling),
        fmt_f64(r.contact_residual),
        fmt_f64(r.confining_pressure),
        fmt_f64(r.deviatoric_stress()),
        fmt_f64(r.lateral_strain),
        fmt_f64(r.volumetric_strain),
    ]
    .join(",")
}

/// Appends rows to a `series.csv`, flushing after each, so that a killed run keeps every
/// row written so far.
#[derive(Debug)]
pub struct SeriesWriter {
    path: PathBuf,
    out: BufWriter<File>,
}

impl SeriesWriter {
    /// Create (truncate) `path` and write the header.
    pub fn create(path: &Path) -> Result<SeriesWriter, RunError> {
        let file = File::create(path).map_err(|e| RunError::io(path, e))?;
        let mut w = SeriesWriter {
            path: path.to_path_buf(),
            out: BufWriter::new(file),
        };
        w.write_line(SERIES_HEADER)?;
        Ok(w)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    fn write_line(&mut self, line: &str) -> Result<(), RunError> {
        writeln!(self.out, "{line}")
            .and_then(|()| self.out.flush())
            .map_err(|e| RunError::io(&self.path, e))
    }

    /// Append one row and flush.
    pub fn write_row(&mut self, row: &SeriesRow) -> Result<(), RunError> {
        self.write_line(&row_to_csv(row))
    }
}

/// Write a whole series to `path` (header + rows).
pub fn write_series_csv(path: &Path, rows: &[SeriesRow]) -> Result<(), RunError> {
    let mut w = SeriesWriter::create(path)?;
    for r in rows {
        w.write_row(r)?;
    }
    Ok(())
}

/// Read a series written by [`write_series_csv`] / [`SeriesWriter`], or by an fdem before
/// the confinement's columns ([`SERIES_COLUMNS_BEFORE_CONFINEMENT`]).
pub fn read_series_csv(path: &Path) -> Result<Vec<SeriesRow>, RunError> {
    let file = File::open(path).map_err(|e| RunError::io(path, e))?;
    let perr = |line: usize, message: String| RunError::Parse {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut rows = Vec::new();
    let mut columns = SERIES_COLUMNS;
    for (i, line) in BufReader::new(file).lines().enumerate() {
        let line = line.map_err(|e| RunError::io(path, e))?;
        let n = i + 1;
        if n == 1 {
            let old = SERIES_HEADER
                .split(',')
                .take(SERIES_COLUMNS_BEFORE_CONFINEMENT)
                .collect::<Vec<_>>()
                .join(",");
            if line.trim() == old {
                columns = SERIES_COLUMNS_BEFORE_CONFINEMENT;
            } else if line.trim() != SERIES_HEADER {
                return Err(perr(n, "not a series.csv header".into()));
            }
            continue;
        }
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != columns {
            return Err(perr(
                n,
                format!("expected {columns} fields, got {}", fields.len()),
            ));
        }
        let f = |j: usize| {
            fields[j]
                .parse::<f64>()
                .map_err(|e| perr(n, format!("field {}: {e}", j + 1)))
        };
        let u = |j: usize| {
            fields[j]
                .parse::<usize>()
                .map_err(|e| perr(n, format!("field {}: {e}", j + 1)))
        };
        // the deviatoric stress (column 26) is the axial stress less the confining
        // pressure: not read
        let (confining_pressure, lateral_strain, volumetric_strain) = if columns == SERIES_COLUMNS {
            (f(24)?, f(26)?, f(27)?)
        } else {
            (0.0, f64::NAN, f64::NAN)
        };
        rows.push(SeriesRow {
            time: f(0)?,
            platen_displacement: f(1)?,
            axial_force: f(2)?,
            axial_stress: f(3)?,
            axial_strain: f(4)?,
            broken_tensile: u(5)?,
            broken_shear: u(6)?,
            broken_mixed: u(7)?,
            damaged_joints: u(8)?,
            kinetic: f(9)?,
            elastic: f(10)?,
            fracture: f(11)?,
            friction: f(12)?,
            damping: f(13)?,
            external_work: f(14)?,
            crack_length_tensile: f(15)?,
            crack_length_shear: f(16)?,
            crack_length_mixed: f(17)?,
            fragments: u(18)?,
            platen_velocity: f(19)?,
            platen_friction: f(20)?,
            steps: fields[21]
                .parse::<u64>()
                .map_err(|e| perr(n, format!("field 22: {e}")))?,
            joint_coupling: f(22)?,
            contact_residual: f(23)?,
            confining_pressure,
            lateral_strain,
            volumetric_strain,
        });
    }
    Ok(rows)
}
