//! The run driver: advance a [`Solver`] sample by sample under a case's stop rule, record the
//! scalar series, and reduce it to a [`Summary`] (peak stress, secant modulus, tensile
//! strength, broken joints, energy balance, throughput).
//!
//! The summary arithmetic lives in small pure functions ([`find_peak`], [`secant_modulus`],
//! [`brazilian_tensile_strength`], [`PostPeakDetector`]) so that it can be tested on
//! synthetic series without a solver.

use crate::setup::case::{isclose, Case, Loading, Outline, StopRule};
use crate::setup::mesh::MeshStats;
use crate::solver::records::{BrokenCounts, Energies, Observables, SolverError};
use crate::solver::Solver;
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Samples of the series up to the estimated stop time when the interval is automatic.
/// Runs that stop on the post-peak rule end at 20-50 % of that estimate (Brazilian disc,
/// UCS), so this gives them 2,000-5,000 samples, and always more than 1,000.
pub const AUTO_SAMPLES: f64 = 10000.0;

/// Default hard bound on the steps of one run.
pub const DEFAULT_MAX_STEPS: u64 = 1_000_000_000;

/// Axial strain used to estimate the stop time when the case gives neither an end time nor
/// an end strain [1].
pub const FALLBACK_STOP_STRAIN: f64 = 0.01;

/// The post-peak rule needs the peak to be at least this many times the stress of the first
/// sample (guards against stopping on the start-up transient).
pub const POST_PEAK_MIN_RATIO: f64 = 10.0;

/// The post-peak rule needs at least this many samples after the peak.
pub const POST_PEAK_MIN_SAMPLES: usize = 3;

/// Without any broken joint, the post-peak rule needs the stress to have fallen for this
/// many consecutive samples.
pub const POST_PEAK_FALLING_SAMPLES: usize = 5;

/// Header of `series.csv` (names with units).
pub const SERIES_HEADER: &str = "time_s,platen_displacement_m,axial_force_n_per_m,\
axial_stress_pa,axial_strain,broken_tensile,broken_shear,broken_mixed,damaged_joints,\
kinetic_energy_j_per_m,elastic_energy_j_per_m,fracture_energy_j_per_m,\
friction_energy_j_per_m,damping_energy_j_per_m,external_work_j_per_m,\
crack_length_tensile_m,crack_length_shear_m,crack_length_mixed_m,fragments,\
platen_velocity_m_per_s,platen_friction,steps,joint_coupling_energy_j_per_m,\
contact_residual_energy_j_per_m";

/// Columns of `series.csv`.
pub const SERIES_COLUMNS: usize = 24;

/// Errors of the run driver.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The case cannot be run as given (e.g. it would never stop).
    #[error("cannot run this case: {0}")]
    InvalidCase(String),
    /// The solver failed; `partial` holds everything computed before the failure (its
    /// summary has stop reason [`StopReason::SolverError`]).
    #[error("solver failed: {source}")]
    Solver {
        #[source]
        source: SolverError,
        partial: Box<RunOutcome>,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The sample callback (an output writer) failed; `partial` holds everything computed
    /// up to and including the sample it failed on (stop reason
    /// [`StopReason::OutputError`]).
    #[error("output failed: {message}")]
    Output {
        message: String,
        partial: Box<RunOutcome>,
    },
    /// A series file could not be parsed.
    #[error("{path}:{line}: {message}")]
    Parse {
        path: PathBuf,
        line: usize,
        message: String,
    },
}

impl RunError {
    fn io(path: &Path, source: std::io::Error) -> RunError {
        RunError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// the case's `end_time` was reached
    EndTime,
    /// the axial strain reached the case's `end_axial_strain`
    EndAxialStrain,
    /// the axial stress dropped below `post_peak_fraction` of its peak
    PostPeak,
    /// the stop flag was set (Ctrl-C)
    Interrupted,
    /// the hard step bound was exceeded
    StepLimit,
    /// the solver returned an error
    SolverError,
    /// writing the output failed
    OutputError,
    /// the FMI master ended the simulation (`fmi2Terminate` / `fmi3Terminate`)
    Terminated,
}

impl StopReason {
    pub fn as_str(&self) -> &'static str {
        match self {
            StopReason::EndTime => "end_time",
            StopReason::EndAxialStrain => "end_axial_strain",
            StopReason::PostPeak => "post_peak",
            StopReason::Interrupted => "interrupted",
            StopReason::StepLimit => "step_limit",
            StopReason::SolverError => "solver_error",
            StopReason::OutputError => "output_error",
            StopReason::Terminated => "terminated",
        }
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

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
        }
    }

    pub fn broken_total(&self) -> usize {
        self.broken_tensile + self.broken_shear + self.broken_mixed
    }
}

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// interval of the series [s]; 0 = automatic (about [`AUTO_SAMPLES`] samples up to the
    /// estimated stop time, see [`estimated_stop_time`])
    pub series_interval: f64,
    /// set (e.g. by a Ctrl-C handler) to stop after the current sample
    pub stop: Arc<AtomicBool>,
    /// hard bound on the solver's step count; exceeding it stops with [`StopReason::StepLimit`]
    pub max_steps: u64,
    /// wall time between checkpoints ([`run_with_checkpoints`], [`resume`]); `None`: none
    /// but the one at a stop by the stop flag
    pub checkpoint_every: Option<std::time::Duration>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            series_interval: 0.0,
            stop: Arc::new(AtomicBool::new(false)),
            max_steps: DEFAULT_MAX_STEPS,
            checkpoint_every: None,
        }
    }
}

impl RunOptions {
    /// Options with the case's `output.series_interval`.
    pub fn for_case(case: &Case) -> RunOptions {
        RunOptions {
            series_interval: case.output.series_interval,
            ..RunOptions::default()
        }
    }
}

/// The result of a run.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    pub series: Vec<SeriesRow>,
    pub reason: StopReason,
    pub summary: Summary,
}

/// The peak of the axial stress.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// index of the sample in the series
    pub index: usize,
    /// [Pa]
    pub stress: f64,
    /// [1]
    pub strain: f64,
    /// [s]
    pub time: f64,
    /// axial force per unit thickness at the peak [N m-1]
    pub force: f64,
}

/// What the model knows of itself, for the summary.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ModelInfo {
    pub triangles: usize,
    pub joints: usize,
    /// [s]
    pub dt: f64,
    /// Gershgorin's stable step, and the eigenvalue's (0 when not computed) [s]
    pub dt_gershgorin: f64,
    pub dt_eigenvalue: f64,
    pub mesh: MeshStats,
    pub threads: usize,
}

impl ModelInfo {
    /// From a built solver; `threads` is the size of the current rayon pool.
    pub fn of(solver: &Solver) -> ModelInfo {
        ModelInfo {
            triangles: solver.n_triangles(),
            joints: solver.n_joints(),
            dt: solver.dt(),
            dt_gershgorin: solver.model().dt_gershgorin,
            dt_eigenvalue: solver.model().dt_eigenvalue,
            mesh: solver.mesh_stats().clone(),
            threads: rayon::current_num_threads(),
        }
    }
}

/// The keys of `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// the case title
    pub case: String,
    pub stop_reason: StopReason,
    /// [Pa]
    pub peak_axial_stress_pa: f64,
    /// [1]
    pub axial_strain_at_peak: f64,
    /// [s]
    pub peak_time_s: f64,
    /// secant modulus between 20 % and 50 % of the peak on the pre-peak branch [Pa]
    pub youngs_modulus_pa: Option<f64>,
    /// Brazilian tensile strength 2 P / (pi D) (k 2 P / (pi D) for a flattened disc) at
    /// the peak force P (discs only) [Pa]
    pub tensile_strength_pa: Option<f64>,
    /// the crack initiation ([`find_initiation`]: the first 1 % load drop after a joint
    /// broke): its axial stress [Pa], time [s] and, for a disc, the tensile strength at
    /// its force [Pa] (the flattened disc's strength, Wang et al. 2004); null without
    /// such a drop
    pub initiation_axial_stress_pa: Option<f64>,
    pub initiation_time_s: Option<f64>,
    pub initiation_tensile_strength_pa: Option<f64>,
    pub broken_joints: BrokenCounts,
    pub damaged_joints: usize,
    /// relative energy balance error at the end [1]
    pub energy_balance_error: f64,
    /// the final energies [J m-1]
    pub energies: Energies,
    pub triangles: usize,
    pub joints: usize,
    /// steps taken in this run
    pub steps: u64,
    /// the step in use [s]: `solver.dt_safety` times the stable step
    pub dt_s: f64,
    /// the stable step from the operator's highest eigenvalue [s] (null with
    /// `solver.stable_step = "gershgorin"`)
    pub dt_eigenvalue_s: Option<f64>,
    /// Gershgorin's bound of the stable step [s]
    pub dt_gershgorin_s: f64,
    /// [s]
    pub end_time_s: f64,
    /// [m]
    pub element_size_m: f64,
    /// the mesh realisation (`mesh.seed`; 0: the mesh as always)
    pub mesh_seed: u64,
    /// [s]
    pub wall_time_s: f64,
    /// triangles * steps / wall time [s-1]
    pub triangle_steps_per_second: f64,
    pub threads: usize,
    pub mesh: MeshStats,
}

/// A load drop of this fraction of the running maximum, after the first broken joint,
/// marks the crack initiation ([`find_initiation`]).
pub const INITIATION_DROP: f64 = 0.01;

/// The crack initiation of a series, as a laboratory reads it off the load record: the
/// first local maximum of the axial stress that is followed by a drop of at least
/// [`INITIATION_DROP`] of it, counted from the first row with a broken joint on (drops
/// before any joint breaks are the loading's own oscillations). The returned point is the
/// running maximum at that drop (Wang et al. 2004's critical load of the flattened
/// Brazilian disc). `None` if no such drop happens.
pub fn find_initiation(series: &[SeriesRow]) -> Option<Peak> {
    let mut best: Option<Peak> = None;
    let mut broken = false;
    for (index, r) in series.iter().enumerate() {
        if r.axial_stress.is_nan() {
            continue;
        }
        broken |= r.broken_total() > 0;
        if let Some(p) = best {
            if broken && p.stress > 0.0 && r.axial_stress < (1.0 - INITIATION_DROP) * p.stress {
                return Some(p);
            }
        }
        if best.is_none_or(|p| r.axial_stress > p.stress) {
            best = Some(Peak::at(index, r));
        }
    }
    None
}

/// The peak (largest axial stress, first occurrence) of a series; `None` if empty or if a
/// stress is NaN throughout.
pub fn find_peak(series: &[SeriesRow]) -> Option<Peak> {
    let mut best: Option<Peak> = None;
    for (index, r) in series.iter().enumerate() {
        if r.axial_stress.is_nan() {
            continue;
        }
        if best.is_none_or(|p| r.axial_stress > p.stress) {
            best = Some(Peak::at(index, r));
        }
    }
    best
}

impl Peak {
    /// The series row `r` (at `index`) as a peak.
    fn at(index: usize, r: &SeriesRow) -> Peak {
        Peak {
            index,
            stress: r.axial_stress,
            strain: r.axial_strain,
            time: r.time,
            force: r.axial_force,
        }
    }
}

/// Strain at which the stress first reaches `level` from below, interpolated linearly
/// between the two samples around the crossing. `None` if the first sample is already at or
/// above the level (no crossing from below) or the level is never reached.
fn first_crossing(strain: &[f64], stress: &[f64], level: f64) -> Option<f64> {
    let n = strain.len().min(stress.len());
    if n == 0 || stress[0] >= level {
        return None;
    }
    for i in 1..n {
        if stress[i] >= level {
            let (s0, s1) = (stress[i - 1], stress[i]);
            let (e0, e1) = (strain[i - 1], strain[i]);
            let w = (level - s0) / (s1 - s0);
            return Some(e0 + w * (e1 - e0));
        }
    }
    None
}

/// Secant modulus between 20 % and 50 % of `peak_stress` on the branch `strain`, `stress`
/// (which should end at the peak): `(0.5 - 0.2) peak / (eps(50 %) - eps(20 %))`, with the
/// strains at the first crossings interpolated linearly. `None` if the peak is not positive,
/// a level is not crossed from below, or the strains do not increase.
pub fn secant_modulus(strain: &[f64], stress: &[f64], peak_stress: f64) -> Option<f64> {
    if !peak_stress.is_finite() || peak_stress <= 0.0 {
        return None;
    }
    let (lo, hi) = (0.2 * peak_stress, 0.5 * peak_stress);
    let e_lo = first_crossing(strain, stress, lo)?;
    let e_hi = first_crossing(strain, stress, hi)?;
    let de = e_hi - e_lo;
    if de.is_nan() || de <= 0.0 {
        return None;
    }
    let e = (hi - lo) / de;
    e.is_finite().then_some(e)
}

/// Secant modulus of a series on its pre-peak branch (see [`secant_modulus`]).
pub fn series_modulus(series: &[SeriesRow]) -> Option<f64> {
    let peak = find_peak(series)?;
    let branch = &series[..=peak.index];
    let strain: Vec<f64> = branch.iter().map(|r| r.axial_strain).collect();
    let stress: Vec<f64> = branch.iter().map(|r| r.axial_stress).collect();
    secant_modulus(&strain, &stress, peak.stress)
}

/// Brazilian (indirect) tensile strength `2 P / (pi D)` [Pa] for a peak force per unit
/// thickness `P` [N m-1] on a disc of diameter `D` [m].
pub fn brazilian_tensile_strength(peak_force: f64, diameter: f64) -> f64 {
    2.0 * peak_force / (std::f64::consts::PI * diameter)
}

/// Wang et al. (2004)'s factor k of a flattened Brazilian disc with loading angle
/// `2 alpha`: the tensile stress at the centre when a crack starts there is
/// `k 2 P / (pi D)`, `k = (2 cos^3 a + cos a + sin a / a)^2 / (8 (cos a + sin a / a))
/// * a / sin a` (1 for a full disc, 0.96 at 2 alpha = 20 deg).
pub fn flattened_disc_factor(alpha: f64) -> f64 {
    if alpha <= 0.0 {
        return 1.0;
    }
    let (c, s) = (alpha.cos(), alpha.sin());
    let q = s / alpha;
    (2.0 * c * c * c + c + q).powi(2) / (8.0 * (c + q)) / q
}

/// The Brazilian tensile strength of a case at a peak force: `Some` for a disc (with
/// [`flattened_disc_factor`] for a flattened one), `None` for a rectangle.
pub fn case_tensile_strength(case: &Case, peak_force: f64) -> Option<f64> {
    match case.geometry.outline() {
        Outline::Disc { radius } if radius > 0.0 => Some(
            flattened_disc_factor(case.geometry.flat_half_angle())
                * brazilian_tensile_strength(peak_force, 2.0 * radius),
        ),
        _ => None,
    }
}

/// Estimated simulated time at which the case's stop rule ends the run [s]: the end time;
/// else the time to reach `end_axial_strain`; else the time to reach a strain of
/// [`FALLBACK_STOP_STRAIN`]. When both an end time and an end strain are given, the earlier.
/// `None` when it cannot be estimated (no end time and a platen that does not close).
pub fn estimated_stop_time(case: &Case) -> Option<f64> {
    let stop = &case.loading.stop;
    let v = case.loading.platen_velocity;
    let h = case.geometry.specimen_height();
    let strain_time = |eps: f64| {
        let t = eps * h / v;
        (v > 0.0 && h > 0.0 && t.is_finite() && t > 0.0).then_some(t)
    };
    let by_strain = stop.end_axial_strain.and_then(strain_time);
    match (stop.end_time.filter(|t| *t > 0.0), by_strain) {
        (Some(t), Some(s)) => Some(t.min(s)),
        (Some(t), None) => Some(t),
        (None, Some(s)) => Some(s),
        (None, None) => strain_time(FALLBACK_STOP_STRAIN),
    }
}

/// The sample interval [s]: `requested` if positive, else the estimated stop time divided
/// by [`AUTO_SAMPLES`].
pub fn sample_interval(case: &Case, requested: f64) -> Result<f64, RunError> {
    if requested > 0.0 && requested.is_finite() {
        return Ok(requested);
    }
    if requested < 0.0 || requested.is_nan() {
        return Err(RunError::InvalidCase(format!(
            "series_interval must be >= 0, got {requested:e}"
        )));
    }
    let t = estimated_stop_time(case).ok_or_else(|| {
        RunError::InvalidCase(
            "no end_time and the platen velocity is not positive: the run would never stop".into(),
        )
    })?;
    Ok(t / AUTO_SAMPLES)
}

/// Progress of a run toward its stop rule in `[0, 1]`: the larger of time / end_time and
/// strain / end_axial_strain (strain / [`FALLBACK_STOP_STRAIN`] when neither is given).
pub fn progress_fraction(case: &Case, time: f64, strain: f64) -> f64 {
    let stop = &case.loading.stop;
    let mut f: f64 = 0.0;
    if let Some(te) = stop.end_time.filter(|t| *t > 0.0) {
        f = f.max(time / te);
    }
    if let Some(es) = stop.end_axial_strain.filter(|e| *e > 0.0) {
        f = f.max(strain / es);
    }
    if stop.end_time.is_none() && stop.end_axial_strain.is_none() {
        f = strain / FALLBACK_STOP_STRAIN;
    }
    if f.is_nan() {
        0.0
    } else {
        f.clamp(0.0, 1.0)
    }
}

/// Tracks the peak of a running series and decides when the post-peak rule is met.
///
/// The rule fires on a sample whose stress is below `fraction * peak`, but only once the
/// peak is meaningful: peak > 0, the peak is at least [`POST_PEAK_MIN_RATIO`] times the
/// stress of the first sample after the start, the current strain is past the peak's,
/// at least [`POST_PEAK_MIN_SAMPLES`] samples have passed since the peak, and either a joint
/// has broken or the stress has fallen for [`POST_PEAK_FALLING_SAMPLES`] consecutive samples.
/// Serialisable: the FMU keeps it in its FMU state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PostPeakDetector {
    fraction: Option<f64>,
    start_time: f64,
    first_stress: Option<f64>,
    peak: Option<Peak>,
    since_peak: usize,
    falling: usize,
    last_stress: Option<f64>,
    seen: usize,
}

impl PostPeakDetector {
    /// `fraction`: the case's `post_peak_fraction` (`None` = never fires); samples at or
    /// before `start_time` do not count as the first sample.
    pub fn new(fraction: Option<f64>, start_time: f64) -> PostPeakDetector {
        PostPeakDetector {
            fraction,
            start_time,
            first_stress: None,
            peak: None,
            since_peak: 0,
            falling: 0,
            last_stress: None,
            seen: 0,
        }
    }

    pub fn peak(&self) -> Option<Peak> {
        self.peak
    }

    /// Take one sample; returns true when the post-peak rule is met at it.
    pub fn observe(&mut self, row: &SeriesRow) -> bool {
        let index = self.seen;
        self.seen += 1;
        let s = row.axial_stress;
        if self.first_stress.is_none() && row.time > self.start_time {
            self.first_stress = Some(s);
        }
        match self.last_stress {
            Some(prev) if s < prev => self.falling += 1,
            _ => self.falling = 0,
        }
        self.last_stress = Some(s);
        if !s.is_nan() && self.peak.is_none_or(|p| s > p.stress) {
            self.peak = Some(Peak {
                index,
                stress: s,
                strain: row.axial_strain,
                time: row.time,
                force: row.axial_force,
            });
            self.since_peak = 0;
            return false;
        }
        self.since_peak += 1;
        let (Some(fraction), Some(peak), Some(first)) =
            (self.fraction, self.peak, self.first_stress)
        else {
            return false;
        };
        peak.stress > 0.0
            && peak.stress >= POST_PEAK_MIN_RATIO * first.abs()
            && row.axial_strain > peak.strain
            && self.since_peak >= POST_PEAK_MIN_SAMPLES
            && (row.broken_total() > 0 || self.falling >= POST_PEAK_FALLING_SAMPLES)
            && s < fraction * peak.stress
    }
}

/// Everything that goes into a [`Summary`] besides the series.
#[derive(Debug, Clone)]
pub struct SummaryInputs<'a> {
    pub case: &'a Case,
    pub model: &'a ModelInfo,
    pub reason: StopReason,
    pub final_energies: Energies,
    pub steps: u64,
    pub wall_time_s: f64,
}

/// Reduce a series to its summary.
pub fn summarize(series: &[SeriesRow], inp: &SummaryInputs<'_>) -> Summary {
    let peak = find_peak(series);
    let initiation = find_initiation(series);
    let last = series.last().copied().unwrap_or_default();
    let tsps = if inp.wall_time_s > 0.0 {
        inp.model.triangles as f64 * inp.steps as f64 / inp.wall_time_s
    } else {
        0.0
    };
    Summary {
        case: inp.case.title.clone(),
        stop_reason: inp.reason,
        peak_axial_stress_pa: peak.map_or(0.0, |p| p.stress),
        axial_strain_at_peak: peak.map_or(0.0, |p| p.strain),
        peak_time_s: peak.map_or(0.0, |p| p.time),
        youngs_modulus_pa: series_modulus(series),
        tensile_strength_pa: peak.and_then(|p| case_tensile_strength(inp.case, p.force)),
        initiation_axial_stress_pa: initiation.map(|p| p.stress),
        initiation_time_s: initiation.map(|p| p.time),
        initiation_tensile_strength_pa: initiation
            .and_then(|p| case_tensile_strength(inp.case, p.force)),
        broken_joints: BrokenCounts {
            tensile: last.broken_tensile,
            shear: last.broken_shear,
            mixed: last.broken_mixed,
        },
        damaged_joints: last.damaged_joints,
        energy_balance_error: inp.final_energies.balance_error(),
        energies: inp.final_energies,
        triangles: inp.model.triangles,
        joints: inp.model.joints,
        steps: inp.steps,
        dt_s: inp.model.dt,
        dt_eigenvalue_s: (inp.model.dt_eigenvalue > 0.0).then_some(inp.model.dt_eigenvalue),
        dt_gershgorin_s: inp.model.dt_gershgorin,
        end_time_s: last.time,
        element_size_m: inp.case.mesh.element_size,
        mesh_seed: inp.case.mesh.seed,
        wall_time_s: inp.wall_time_s,
        triangle_steps_per_second: tsps,
        threads: inp.model.threads,
        mesh: inp.model.mesh.clone(),
    }
}

/// Write `summary.json` (pretty).
pub fn write_summary_json(path: &Path, summary: &Summary) -> Result<(), RunError> {
    let text = serde_json::to_string_pretty(summary).map_err(|e| RunError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    })?;
    std::fs::write(path, text + "\n").map_err(|e| RunError::io(path, e))
}

/// What the run loop needs of a solver (implemented by [`Solver`]; a trait so the loop can
/// be tested with a synthetic model).
trait Model {
    fn set_inputs(&mut self, platen_velocity: f64, platen_friction: f64)
        -> Result<(), SolverError>;
    fn advance_to(&mut self, t: f64) -> Result<(), SolverError>;
    fn observables(&self) -> Observables;
    fn energies(&self) -> Energies;
}

impl Model for Solver {
    fn set_inputs(&mut self, v: f64, mu: f64) -> Result<(), SolverError> {
        Solver::set_inputs(self, v, mu)
    }
    fn advance_to(&mut self, t: f64) -> Result<(), SolverError> {
        Solver::advance_to(self, t)
    }
    fn observables(&self) -> Observables {
        Solver::observables(self)
    }
    fn energies(&self) -> Energies {
        Solver::energies(self)
    }
}

/// Run `solver` under `case`'s loading and stop rule.
///
/// Sets the platen inputs from the case, records a row at the current time and then one per
/// sample interval (advancing with `advance_to`, landing exactly on each sample time and on
/// the end time) and one at every `loading.schedule` change time that falls between two
/// sample times. Before each advance it sets the inputs in effect at the current time
/// ([`Loading::inputs_at`](crate::setup::case::Loading::inputs_at)), so a change at `T` acts on
/// the step that starts at `T` and the row at `T` still shows the inputs held before it.
/// The sample times are those of fmpy's co-simulation loop fed the same schedule as a
/// piecewise input: `start + (k + 1) * interval` after `k` regular samples, or a change
/// time strictly before that and not within 1e-9 relative of it
/// ([`isclose`](crate::setup::case::isclose)). It calls `on_sample` with the solver for every
/// row, and stops on the first of: end time reached, end axial strain reached, post-peak
/// drop (see [`PostPeakDetector`]), the stop flag, or more than `opts.max_steps` steps.
/// Must be called inside the rayon pool the solver should use.
///
/// On a solver error, returns [`RunError::Solver`] with the outcome up to the last good
/// sample; when `on_sample` returns an error (an output that cannot be written), returns
/// [`RunError::Output`] with the outcome up to that sample.
pub fn run(
    solver: &mut Solver,
    case: &Case,
    opts: &RunOptions,
    on_sample: &mut dyn FnMut(&Solver, &SeriesRow, &Observables) -> Result<(), String>,
) -> Result<RunOutcome, RunError> {
    let info = ModelInfo::of(solver);
    run_model(solver, &info, case, opts, on_sample)
}

fn run_model<M: Model>(
    model: &mut M,
    info: &ModelInfo,
    case: &Case,
    opts: &RunOptions,
    on_sample: &mut dyn FnMut(&M, &SeriesRow, &Observables) -> Result<(), String>,
) -> Result<RunOutcome, RunError> {
    run_from(model, info, case, opts, None, on_sample, &mut |_, _| Ok(()))
}

/// The run loop's own state at a sample. With the solver's saved state at the same
/// sample, it is everything a stopped run needs to go on as if it had not stopped
/// ([`resume`]): the series so far, the post-peak detector, the communication points
/// reached, the step count at the start, and the wall time of the parts run so far.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriverState {
    pub series: Vec<SeriesRow>,
    pub detector: PostPeakDetector,
    pub energies: Energies,
    /// solver steps since the start of the run
    pub steps: u64,
    /// the time of the last sample [s]
    pub now: f64,
    /// regular communication points reached
    pub regular_points: u64,
    /// time and solver step count at the start of the run
    pub start: f64,
    pub start_steps: u64,
    /// wall time of the parts of the run before this one [s]
    pub wall_before_s: f64,
}

/// Called with the solver and the loop's state at a sample when a checkpoint is due
/// ([`RunOptions::checkpoint_every`]); an error stops the run as an output error.
pub type CheckpointHook<'a, M> = dyn FnMut(&M, &DriverState) -> Result<(), String> + 'a;

/// [`run`] that also calls `checkpoint` at the first sample after every
/// [`RunOptions::checkpoint_every`] of wall time, and at the sample where the stop flag is
/// seen (a signal: the run then stops, resumable).
pub fn run_with_checkpoints(
    solver: &mut Solver,
    case: &Case,
    opts: &RunOptions,
    on_sample: &mut dyn FnMut(&Solver, &SeriesRow, &Observables) -> Result<(), String>,
    checkpoint: &mut CheckpointHook<'_, Solver>,
) -> Result<RunOutcome, RunError> {
    let info = ModelInfo::of(solver);
    run_from(solver, &info, case, opts, None, on_sample, checkpoint)
}

/// Go on with a run from `state`, the loop's state of a checkpoint, with `solver` holding
/// the solver's state of the same checkpoint: the samples after it are those the run would
/// have taken had it not stopped, to the bit, and the outcome's series and summary are
/// those of the whole run (its wall time counts every part). `on_sample` is called for the
/// new samples only.
pub fn resume(
    solver: &mut Solver,
    case: &Case,
    opts: &RunOptions,
    state: DriverState,
    on_sample: &mut dyn FnMut(&Solver, &SeriesRow, &Observables) -> Result<(), String>,
    checkpoint: &mut CheckpointHook<'_, Solver>,
) -> Result<RunOutcome, RunError> {
    let info = ModelInfo::of(solver);
    run_from(
        solver,
        &info,
        case,
        opts,
        Some(state),
        on_sample,
        checkpoint,
    )
}

/// The run loop, from the start or from a checkpoint's `resume` state.
fn run_from<M: Model>(
    model: &mut M,
    info: &ModelInfo,
    case: &Case,
    opts: &RunOptions,
    resume: Option<DriverState>,
    on_sample: &mut dyn FnMut(&M, &SeriesRow, &Observables) -> Result<(), String>,
    checkpoint: &mut CheckpointHook<'_, M>,
) -> Result<RunOutcome, RunError> {
    let interval = sample_interval(case, opts.series_interval)?;
    let stop = &case.loading.stop;
    let end_time = stop.end_time;
    let wall = Instant::now();
    let loading = &case.loading;
    let resumed = resume.is_some();
    let mut st = match resume {
        Some(st) => st,
        None => {
            let obs0 = model.observables();
            DriverState {
                series: Vec::new(),
                detector: PostPeakDetector::new(stop.post_peak_fraction, obs0.time),
                energies: model.energies(),
                steps: 0,
                now: obs0.time,
                regular_points: 0,
                start: obs0.time,
                start_steps: obs0.steps,
                wall_before_s: 0.0,
            }
        }
    };
    let wall_before = st.wall_before_s;
    let finish = |series, reason, energies, steps| {
        outcome(
            series,
            reason,
            energies,
            steps,
            case,
            info,
            (wall, wall_before),
        )
    };
    // an output (a sample's or a checkpoint's) that cannot be written: the outcome so far
    let output_error = |st: DriverState, message: String| RunError::Output {
        message,
        partial: Box::new(finish(
            st.series,
            StopReason::OutputError,
            st.energies,
            st.steps,
        )),
    };

    if !resumed {
        let obs0 = model.observables();
        let (v0, mu0) = loading.inputs_at(st.start);
        if let Err(e) = model.set_inputs(v0, mu0) {
            return Err(RunError::Solver {
                source: e,
                partial: Box::new(finish(st.series, StopReason::SolverError, st.energies, 0)),
            });
        }
        let row0 = SeriesRow::new(&obs0, &st.energies);
        st.series.push(row0);
        if let Err(message) = on_sample(model, &row0, &obs0) {
            return Err(output_error(st, message));
        }
        st.detector.observe(&row0);
        // a start at or past the end time ends at once
        if end_time.is_some_and(|te| st.start >= te) {
            return Ok(finish(
                st.series,
                StopReason::EndTime,
                st.energies,
                st.steps,
            ));
        }
    }

    // Communication points as fmpy's co-simulation loop takes them: the next regular point
    // `start + (k + 1) * interval` (k = regular points reached so far), or a schedule
    // change strictly before it and not `isclose` to it; the inputs in effect at the
    // current point are set before each advance.
    let mut last_checkpoint = Instant::now();
    // a checkpoint of the current sample is written (none at the start of a resume: its
    // checkpoint is the one it resumed from)
    let mut checkpointed = resumed;
    let mut write_checkpoint = |model: &M, st: &mut DriverState| {
        st.wall_before_s = wall_before + wall.elapsed().as_secs_f64();
        let written = checkpoint(model, st);
        st.wall_before_s = wall_before;
        written
    };
    let reason = loop {
        if opts.stop.load(Ordering::SeqCst) {
            // a stop by the flag (a signal) is resumable from this sample
            if !checkpointed {
                if let Err(message) = write_checkpoint(model, &mut st) {
                    return Err(output_error(st, message));
                }
            }
            break StopReason::Interrupted;
        }
        let (t, on_regular, at_end) = next_point(
            loading,
            st.now,
            st.start + (st.regular_points + 1) as f64 * interval,
            end_time,
            interval,
        );
        let (v, mu) = loading.inputs_at(st.now);
        if let Err(e) = model.set_inputs(v, mu).and_then(|()| model.advance_to(t)) {
            return Err(RunError::Solver {
                source: e,
                partial: Box::new(finish(
                    st.series,
                    StopReason::SolverError,
                    st.energies,
                    st.steps,
                )),
            });
        }
        if on_regular {
            st.regular_points += 1;
        }
        st.now = t;
        let obs = model.observables();
        st.energies = model.energies();
        st.steps = obs.steps.saturating_sub(st.start_steps);
        let row = SeriesRow::new(&obs, &st.energies);
        st.series.push(row);
        if let Err(message) = on_sample(model, &row, &obs) {
            return Err(output_error(st, message));
        }
        let post_peak = st.detector.observe(&row);
        if let Some(reason) = stop_after(&row, &obs, at_end, post_peak, stop, opts) {
            break reason;
        }
        checkpointed = false;
        if opts
            .checkpoint_every
            .is_some_and(|d| last_checkpoint.elapsed() >= d)
        {
            if let Err(message) = write_checkpoint(model, &mut st) {
                return Err(output_error(st, message));
            }
            checkpointed = true;
            last_checkpoint = Instant::now();
        }
    };
    Ok(finish(st.series, reason, st.energies, st.steps))
}

/// The outcome of a run that ended for `reason`: its series and their summary.
fn outcome(
    series: Vec<SeriesRow>,
    reason: StopReason,
    energies: Energies,
    steps: u64,
    case: &Case,
    info: &ModelInfo,
    (wall, wall_before_s): (Instant, f64),
) -> RunOutcome {
    let summary = summarize(
        &series,
        &SummaryInputs {
            case,
            model: info,
            reason,
            final_energies: energies,
            steps,
            wall_time_s: wall_before_s + wall.elapsed().as_secs_f64(),
        },
    );
    RunOutcome {
        series,
        reason,
        summary,
    }
}

/// The next communication point after `now`: the next regular point `regular`, or a
/// schedule change strictly before it and not `isclose` to it, landing exactly on the
/// end time (a last sliver shorter than 1e-9 interval absorbed). Returns the point,
/// whether it is the regular one, and whether it is the end.
fn next_point(
    loading: &Loading,
    now: f64,
    regular: f64,
    end_time: Option<f64>,
    interval: f64,
) -> (f64, bool, bool) {
    let (t, on_regular) = match loading.next_change_after(now) {
        Some(c) if c < regular && !isclose(c, regular) => (c, false),
        _ => (regular, true),
    };
    match end_time {
        Some(te) if t >= te - 1e-9 * interval => (te, on_regular, true),
        _ => (t, on_regular, false),
    }
}

/// Why the run stops after the sample `row` (`None`: it goes on), in the order the rules
/// are checked: the end time, the end strain, the post-peak drop, the step bound.
fn stop_after(
    row: &SeriesRow,
    obs: &Observables,
    at_end: bool,
    post_peak: bool,
    stop: &StopRule,
    opts: &RunOptions,
) -> Option<StopReason> {
    if at_end {
        Some(StopReason::EndTime)
    } else if stop
        .end_axial_strain
        .is_some_and(|es| row.axial_strain >= es)
    {
        Some(StopReason::EndAxialStrain)
    } else if post_peak {
        Some(StopReason::PostPeak)
    } else if obs.steps > opts.max_steps {
        Some(StopReason::StepLimit)
    } else {
        None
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

/// Read a series written by [`write_series_csv`] / [`SeriesWriter`].
pub fn read_series_csv(path: &Path) -> Result<Vec<SeriesRow>, RunError> {
    let file = File::open(path).map_err(|e| RunError::io(path, e))?;
    let perr = |line: usize, message: String| RunError::Parse {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut rows = Vec::new();
    for (i, line) in BufReader::new(file).lines().enumerate() {
        let line = line.map_err(|e| RunError::io(path, e))?;
        let n = i + 1;
        if n == 1 {
            if line.trim() != SERIES_HEADER {
                return Err(perr(n, "not a series.csv header".into()));
            }
            continue;
        }
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != SERIES_COLUMNS {
            return Err(perr(
                n,
                format!("expected {SERIES_COLUMNS} fields, got {}", fields.len()),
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
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::setup::case::StopRule;
    use crate::setup::case::{
        Geometry, Loading, Material, MeshSpec, OutputSpec, ScheduleEntry, Shape, SolverSpec,
    };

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
            geometry: Geometry {
                shape,
                width: Some(0.05),
                height: Some(0.1),
                radius: Some(0.025),
                flat_angle_deg: None,
                flaws: vec![],
            },
            mesh: MeshSpec {
                element_size: 1e-3,
                seed: 0,
            },
            loading: Loading {
                platen_velocity: 0.1,
                platen_friction: 0.1,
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

    #[test]
    fn linear_series_gives_exact_modulus() {
        let e = 50e9;
        let series: Vec<SeriesRow> = (0..=100)
            .map(|i| {
                let eps = i as f64 * 1e-5;
                row(eps, e * eps)
            })
            .collect();
        let m = series_modulus(&series).expect("modulus");
        assert!(close(m, 50e9, 1e-12), "{m}");
    }

    #[test]
    fn bilinear_series_modulus_hand_computed() {
        // sigma = 40e9 eps up to eps = 1e-4 (sigma = 4 MPa), then 10e9 eps slope up to the
        // peak at eps = 5e-4 (sigma = 8 MPa), then softening.
        // 20 % of peak = 1.6 MPa at eps = 4e-5; 50 % = 4 MPa at eps = 1e-4.
        // E = (4 - 1.6) MPa / (1e-4 - 4e-5) = 2.4e6 / 6e-5 = 40e9.
        // Off-grid crossing with the softer branch: use a sample spacing that does not hit
        // the crossings exactly.
        let sig = |eps: f64| {
            if eps <= 1e-4 {
                40e9 * eps
            } else if eps <= 5e-4 {
                4e6 + 10e9 * (eps - 1e-4)
            } else {
                8e6 - 20e9 * (eps - 5e-4)
            }
        };
        let series: Vec<SeriesRow> = (0..=70)
            .map(|i| {
                let eps = i as f64 * 1e-5;
                row(eps, sig(eps))
            })
            .collect();
        let p = find_peak(&series).expect("peak");
        assert_eq!(p.index, 50);
        assert!(close(p.stress, 8e6, 1e-12));
        let m = series_modulus(&series).expect("modulus");
        assert!(close(m, 40e9, 1e-9), "{m}");

        // Peak 10 MPa: 20 % = 2 MPa on the stiff branch at 5e-5; 50 % = 5 MPa on the soft
        // branch at 1e-4 + 1e6/10e9 = 2e-4. E = 3e6 / 1.5e-4 = 20e9.
        let sig2 = |eps: f64| {
            if eps <= 1e-4 {
                40e9 * eps
            } else {
                4e6 + 10e9 * (eps - 1e-4)
            }
        };
        let mut s2: Vec<SeriesRow> = (0..=70)
            .map(|i| row(i as f64 * 1e-5, sig2(i as f64 * 1e-5)))
            .collect();
        s2.push(row(7.1e-4, 1e6));
        let m2 = series_modulus(&s2).expect("modulus");
        assert!(close(m2, 20e9, 1e-9), "{m2}");
    }

    #[test]
    fn interpolates_between_coarse_samples() {
        // two samples straddle each level: (0, 0), (1, 10), peak 10 at index 1
        // 20 % = 2 at eps 0.2, 50 % = 5 at eps 0.5: E = 3 / 0.3 = 10
        let m = secant_modulus(&[0.0, 1.0], &[0.0, 10.0], 10.0).expect("modulus");
        assert!(close(m, 10.0, 1e-12));
    }

    #[test]
    fn modulus_not_computable() {
        assert_eq!(secant_modulus(&[], &[], 1.0), None);
        assert_eq!(secant_modulus(&[0.0, 1.0], &[0.0, 0.0], 0.0), None);
        // starts above 20 % of the peak: no crossing from below
        assert_eq!(secant_modulus(&[0.0, 1.0], &[5.0, 10.0], 10.0), None);
        assert_eq!(series_modulus(&[]), None);
        assert_eq!(series_modulus(&[row(0.0, 0.0)]), None);
    }

    #[test]
    fn first_peak_wins_ties() {
        let s = [row(0.0, 0.0), row(1.0, 5.0), row(2.0, 5.0), row(3.0, 1.0)];
        let p = find_peak(&s).expect("peak");
        assert_eq!(p.index, 1);
        assert_eq!(p.strain, 1.0);
        assert_eq!(p.force, 5.0 * 0.05);
    }

    #[test]
    fn initiation_is_the_first_drop_after_a_break() {
        // a 2 % dip at 4 MPa before any joint broke does not count; the first break at
        // 8 MPa; 10 -> 9.95 (0.5 %) is no drop; 10.0 -> 9.89 (1.1 %) is: initiation at 10
        // MPa (index 5), though the global peak (12 MPa) comes later
        let s = [
            row(0.0, 0.0),
            row(1.0, 4e6),
            row(2.0, 3.92e6),
            broken(row(3.0, 8e6), 1),
            broken(row(4.0, 9.95e6), 2),
            broken(row(5.0, 10e6), 3),
            broken(row(6.0, 9.95e6), 3),
            broken(row(7.0, 9.89e6), 5),
            broken(row(8.0, 12e6), 9),
            broken(row(9.0, 3e6), 40),
        ];
        let p = find_initiation(&s).expect("initiation");
        assert_eq!((p.index, p.stress, p.time), (5, 10e6, 5.0));
        assert_eq!(find_peak(&s).expect("peak").index, 8);
        // no break: no initiation, however large the drop; a break but no drop: none
        let unbroken: Vec<SeriesRow> = s.iter().map(|r| broken(*r, 0)).collect();
        assert!(find_initiation(&unbroken).is_none());
        assert!(find_initiation(&s[..7]).is_none());
    }

    #[test]
    fn brazilian_strength() {
        // P = 1e5 N/m on D = 0.05 m: 2e5 / (pi 0.05) = 1.2732395447351628e6 Pa
        let t = brazilian_tensile_strength(1e5, 0.05);
        assert!(close(t, 1.273_239_544_735_162_8e6, 1e-14), "{t}");
        let disc = test_case(Shape::Disc, StopRule::default());
        let t2 = case_tensile_strength(&disc, 1e5).expect("disc");
        assert!(close(t2, t, 1e-15));
        let rect = test_case(Shape::Rectangle, StopRule::default());
        assert_eq!(case_tensile_strength(&rect, 1e5), None);
    }

    #[test]
    fn stop_time_estimates_and_interval() {
        // H = 0.1, v = 0.1: strain eps takes eps s
        let by_strain = test_case(
            Shape::Rectangle,
            StopRule {
                end_axial_strain: Some(0.004),
                ..StopRule::default()
            },
        );
        assert!(close(
            estimated_stop_time(&by_strain).expect("t"),
            0.004,
            1e-12
        ));
        let by_time = test_case(
            Shape::Rectangle,
            StopRule {
                end_time: Some(0.5),
                ..StopRule::default()
            },
        );
        assert_eq!(estimated_stop_time(&by_time), Some(0.5));
        let both = test_case(
            Shape::Rectangle,
            StopRule {
                end_time: Some(0.5),
                end_axial_strain: Some(0.004),
                post_peak_fraction: None,
            },
        );
        assert!(close(estimated_stop_time(&both).expect("t"), 0.004, 1e-12));
        let fallback = test_case(
            Shape::Rectangle,
            StopRule {
                post_peak_fraction: Some(0.5),
                ..StopRule::default()
            },
        );
        assert!(close(
            estimated_stop_time(&fallback).expect("t"),
            0.01,
            1e-12
        ));
        assert!(close(
            sample_interval(&fallback, 0.0).expect("dt"),
            0.01 / 10000.0,
            1e-12
        ));
        assert_eq!(sample_interval(&fallback, 1e-6).expect("dt"), 1e-6);
        assert!(sample_interval(&fallback, -1.0).is_err());
        let mut never = fallback.clone();
        never.loading.platen_velocity = 0.0;
        assert!(matches!(
            sample_interval(&never, 0.0),
            Err(RunError::InvalidCase(_))
        ));
        // disc: height 2R = 0.05
        let disc = test_case(
            Shape::Disc,
            StopRule {
                end_axial_strain: Some(0.01),
                ..StopRule::default()
            },
        );
        assert!(close(estimated_stop_time(&disc).expect("t"), 0.005, 1e-12));
    }

    #[test]
    fn progress() {
        let c = test_case(
            Shape::Rectangle,
            StopRule {
                end_time: Some(2.0),
                end_axial_strain: Some(0.01),
                post_peak_fraction: None,
            },
        );
        assert_eq!(progress_fraction(&c, 1.0, 0.001), 0.5);
        assert_eq!(progress_fraction(&c, 0.1, 0.008), 0.8);
        assert_eq!(progress_fraction(&c, 5.0, 0.0), 1.0);
        let f = test_case(Shape::Rectangle, StopRule::default());
        assert_eq!(progress_fraction(&f, 0.0, 0.005), 0.5);
    }

    fn broken(mut r: SeriesRow, n: usize) -> SeriesRow {
        r.broken_tensile = n;
        r
    }

    #[test]
    fn post_peak_detector_fires_after_real_peak() {
        let mut d = PostPeakDetector::new(Some(0.5), 0.0);
        // start row, then a rise, a peak at 10 MPa and a drop with broken joints
        let stresses = [0.0, 0.5e6, 2e6, 5e6, 10e6, 9e6, 7e6, 4.9e6, 4.0e6];
        let mut fired = None;
        for (i, s) in stresses.iter().enumerate() {
            let r = broken(row(i as f64, *s), if i >= 5 { 3 } else { 0 });
            if d.observe(&r) {
                fired = Some(i);
                break;
            }
        }
        // index 7 is the first below 5 MPa, 3 samples after the peak at index 4
        assert_eq!(fired, Some(7));
        assert_eq!(d.peak().expect("peak").index, 4);
    }

    #[test]
    fn post_peak_detector_waits_for_samples_since_peak() {
        let mut d = PostPeakDetector::new(Some(0.5), 0.0);
        let stresses = [0.0, 0.1e6, 10e6, 1e6, 1e6, 1e6];
        let fired: Vec<bool> = stresses
            .iter()
            .enumerate()
            .map(|(i, s)| d.observe(&broken(row(i as f64, *s), 1)))
            .collect();
        assert_eq!(fired, [false, false, false, false, false, true]);
    }

    #[test]
    fn post_peak_detector_ignores_start_transient() {
        // first sample after the start is a 2 MPa spike; the "peak" of 5 MPa is < 10 x 2 MPa
        let mut d = PostPeakDetector::new(Some(0.9), 0.0);
        let stresses = [0.0, 2e6, 5e6, 1e6, 0.5e6, 0.2e6, 0.1e6, 0.05e6];
        for (i, s) in stresses.iter().enumerate() {
            assert!(!d.observe(&broken(row(i as f64, *s), 1)), "fired at {i}");
        }
    }

    #[test]
    fn post_peak_detector_without_breakage_needs_sustained_fall() {
        let mut d = PostPeakDetector::new(Some(0.5), 0.0);
        // peak at index 2; then falling every sample, no broken joints
        let stresses = [0.0, 0.1e6, 10e6, 8e6, 6e6, 4e6, 3e6, 2e6, 1e6];
        let mut fired = None;
        for (i, s) in stresses.iter().enumerate() {
            if d.observe(&row(i as f64, *s)) {
                fired = Some(i);
                break;
            }
        }
        // below 5 MPa from index 5, but falling for 5 samples only at index 7
        assert_eq!(fired, Some(7));
        // never without a fraction
        let mut n = PostPeakDetector::new(None, 0.0);
        assert!(stresses
            .iter()
            .enumerate()
            .all(|(i, s)| !n.observe(&broken(row(i as f64, *s), 9))));
    }

    #[test]
    fn csv_round_trip() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("series.csv");
        let rows: Vec<SeriesRow> = (0..7)
            .map(|i| {
                let x = i as f64;
                SeriesRow {
                    time: 1.0 / 3.0 * x * 1e-7,
                    platen_displacement: std::f64::consts::PI * 1e-9 * x,
                    axial_force: -1.234_567_890_123_456_7e5 * x,
                    axial_stress: 0.1 + x,
                    axial_strain: 1e-300 * x,
                    broken_tensile: i,
                    broken_shear: 2 * i,
                    broken_mixed: 3 * i,
                    damaged_joints: 100 * i,
                    kinetic: 1e-20 / (x + 1.0),
                    elastic: 7.0 / 9.0 * x,
                    fracture: 1e300,
                    joint_coupling: -2.5e-7 * x,
                    contact_residual: 3.5e-9 * x,
                    friction: f64::MIN_POSITIVE,
                    damping: 0.0,
                    external_work: -0.0,
                    crack_length_tensile: 1e-3 * x,
                    crack_length_shear: 2.5e-17 * x,
                    crack_length_mixed: 1.0 / 7.0,
                    fragments: 1 + i,
                    platen_velocity: 0.1,
                    platen_friction: 0.5 * x,
                    steps: u64::MAX - i as u64,
                }
            })
            .collect();
        write_series_csv(&path, &rows).expect("write");
        let text = std::fs::read_to_string(&path).expect("read");
        assert_eq!(text.lines().next(), Some(SERIES_HEADER));
        assert_eq!(text.lines().count(), rows.len() + 1);
        let back = read_series_csv(&path).expect("parse");
        assert_eq!(back, rows);
    }

    #[test]
    fn series_writer_flushes_each_row() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("series.csv");
        let mut w = SeriesWriter::create(&path).expect("create");
        w.write_row(&row(1.0, 2.0)).expect("row");
        // read while the writer is still open: the row must already be on disk
        let back = read_series_csv(&path).expect("parse");
        assert_eq!(back, vec![row(1.0, 2.0)]);
        w.write_row(&row(2.0, 3.0)).expect("row");
        assert_eq!(read_series_csv(&path).expect("parse").len(), 2);
    }

    #[test]
    fn unwritable_path_names_the_path() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("no_such_dir").join("series.csv");
        let err = SeriesWriter::create(&path).expect_err("must fail");
        assert!(err.to_string().contains("no_such_dir"), "{err}");
    }

    #[test]
    fn flattened_disc_factor_by_hand() {
        assert_eq!(flattened_disc_factor(0.0), 1.0);
        // 2 alpha = 20 deg: cos a = 0.984808, cos^3 a = 0.955112, sin a / a = 0.994931:
        // 3.889963^2 / (8 * 1.979739) / 0.994931 = 15.131812 / 15.837912 / 0.994931
        // = 0.960285
        let k = flattened_disc_factor(10f64.to_radians());
        assert!((k - 0.960285).abs() < 1e-5, "k = {k}");
        // wider flats spread the load: k falls with the angle
        let k30 = flattened_disc_factor(15f64.to_radians());
        assert!(k30 < k && k30 > 0.9, "k(30 deg) = {k30}");
    }

    #[test]
    fn summary_json_keys() {
        let case = test_case(Shape::Disc, StopRule::default());
        let model = ModelInfo {
            triangles: 1000,
            joints: 1400,
            dt: 1e-8,
            dt_gershgorin: 0.8e-8,
            dt_eigenvalue: 1.25e-8,
            mesh: MeshStats::default(),
            threads: 2,
        };
        let series: Vec<SeriesRow> = (0..=10)
            .map(|i| row(i as f64 * 1e-4, i as f64 * 1e6))
            .collect();
        let s = summarize(
            &series,
            &SummaryInputs {
                case: &case,
                model: &model,
                reason: StopReason::Interrupted,
                final_energies: Energies {
                    external_work: 1.0,
                    kinetic: 0.5,
                    elastic_triangles: 0.4,
                    ..Energies::default()
                },
                steps: 500,
                wall_time_s: 2.0,
            },
        );
        assert_eq!(s.triangle_steps_per_second, 250_000.0);
        assert!(close(s.youngs_modulus_pa.expect("E"), 1e10, 1e-12));
        // peak force 10e6 * 0.05 = 5e5 on D = 0.05
        assert!(close(
            s.tensile_strength_pa.expect("ft"),
            2.0 * 5e5 / (std::f64::consts::PI * 0.05),
            1e-12
        ));
        assert!(close(s.energy_balance_error, 0.1, 1e-12));
        let v = serde_json::to_value(&s).expect("json");
        for key in [
            "peak_axial_stress_pa",
            "axial_strain_at_peak",
            "youngs_modulus_pa",
            "tensile_strength_pa",
            "broken_joints",
            "energy_balance_error",
            "triangles",
            "joints",
            "steps",
            "dt_s",
            "dt_eigenvalue_s",
            "dt_gershgorin_s",
            "wall_time_s",
            "triangle_steps_per_second",
            "case",
            "element_size_m",
            "mesh_seed",
            "stop_reason",
            "end_time_s",
            "peak_time_s",
            "threads",
            "mesh",
            "energies",
            "damaged_joints",
        ] {
            assert!(v.get(key).is_some(), "missing {key}");
        }
        assert_eq!(v["stop_reason"], "interrupted");
        assert!(v["broken_joints"].get("tensile").is_some());
        assert!(v["broken_joints"].get("shear").is_some());
        assert!(v["broken_joints"].get("mixed").is_some());
        // rectangle: null tensile strength
        let rect = test_case(Shape::Rectangle, StopRule::default());
        let s2 = summarize(
            &series,
            &SummaryInputs {
                case: &rect,
                model: &model,
                reason: StopReason::EndTime,
                final_energies: Energies::default(),
                steps: 0,
                wall_time_s: 0.0,
            },
        );
        let v2 = serde_json::to_value(&s2).expect("json");
        assert!(v2["tensile_strength_pa"].is_null());
        assert_eq!(v2["stop_reason"], "end_time");
    }

    /// A synthetic model: strain = v t / H; stress rises linearly with E to a peak strain,
    /// then softens linearly; joints break after the peak. Steps of `dt`, landing exactly.
    #[derive(Clone)]
    struct Fake {
        t: f64,
        steps: u64,
        dt: f64,
        v: f64,
        h: f64,
        e: f64,
        eps_peak: f64,
        fail_after: Option<f64>,
        /// platen friction last set
        mu: f64,
        /// every advance: (velocity, friction, target time)
        log: Vec<(f64, f64, f64)>,
    }

    impl Fake {
        fn new() -> Fake {
            Fake {
                t: 0.0,
                steps: 0,
                dt: 1e-6,
                v: 0.1,
                h: 0.1,
                e: 50e9,
                eps_peak: 2e-3,
                fail_after: None,
                mu: 0.0,
                log: Vec::new(),
            }
        }
        fn strain(&self) -> f64 {
            self.v * self.t / self.h
        }
        fn stress(&self) -> f64 {
            let eps = self.strain();
            if eps <= self.eps_peak {
                self.e * eps
            } else {
                (self.e * self.eps_peak - 2.0 * self.e * (eps - self.eps_peak)).max(0.0)
            }
        }
    }

    impl Model for Fake {
        fn set_inputs(&mut self, v: f64, mu: f64) -> Result<(), SolverError> {
            if !mu.is_finite() {
                return Err(SolverError::InvalidInput(format!("friction {mu}")));
            }
            self.v = v;
            self.mu = mu;
            Ok(())
        }
        fn advance_to(&mut self, t: f64) -> Result<(), SolverError> {
            if self.fail_after.is_some_and(|tf| t > tf) {
                return Err(SolverError::NonFinite {
                    time: t,
                    steps: self.steps,
                    what: "synthetic".into(),
                });
            }
            let n = ((t - self.t) / self.dt).ceil().max(1.0) as u64;
            self.steps += n;
            self.t = t;
            self.log.push((self.v, self.mu, t));
            Ok(())
        }
        fn observables(&self) -> Observables {
            let eps = self.strain();
            let s = self.stress();
            let mut o = Observables {
                time: self.t,
                steps: self.steps,
                platen_displacement: eps * self.h,
                axial_force: s * 0.05,
                axial_stress: s,
                axial_strain: eps,
                platen_velocity: self.v,
                platen_friction: self.mu,
                ..Observables::default()
            };
            if eps > self.eps_peak {
                o.broken.tensile = 1 + ((eps - self.eps_peak) * 1e5) as usize;
            }
            o
        }
        fn energies(&self) -> Energies {
            Energies {
                external_work: self.t,
                kinetic: self.t,
                ..Energies::default()
            }
        }
    }

    fn info() -> ModelInfo {
        ModelInfo {
            triangles: 10,
            joints: 12,
            dt: 1e-6,
            dt_gershgorin: 1e-6,
            dt_eigenvalue: 0.0,
            mesh: MeshStats::default(),
            threads: 1,
        }
    }

    #[test]
    fn run_stops_at_end_time_exactly() {
        let case = test_case(
            Shape::Rectangle,
            StopRule {
                end_time: Some(1e-3),
                ..StopRule::default()
            },
        );
        let opts = RunOptions {
            series_interval: 3e-4,
            ..RunOptions::default()
        };
        let mut fake = Fake::new();
        let mut seen = 0;
        let out = run_model(&mut fake, &info(), &case, &opts, &mut |_, _, _| {
            seen += 1;
            Ok(())
        })
        .expect("run");
        assert_eq!(out.reason, StopReason::EndTime);
        let times: Vec<f64> = out.series.iter().map(|r| r.time).collect();
        assert_eq!(times.len(), 5);
        assert_eq!(seen, 5);
        assert_eq!(times[0], 0.0);
        assert!(close(times[3], 9e-4, 1e-12));
        assert_eq!(times[4], 1e-3);
        assert_eq!(out.summary.end_time_s, 1e-3);
        assert_eq!(out.summary.steps, fake.steps);
        assert!(close(out.summary.youngs_modulus_pa.expect("E"), 50e9, 1e-9));
    }

    #[test]
    fn run_stops_on_strain_and_auto_interval() {
        let case = test_case(
            Shape::Rectangle,
            StopRule {
                end_axial_strain: Some(1e-3),
                ..StopRule::default()
            },
        );
        let mut fake = Fake::new();
        let out = run_model(
            &mut fake,
            &info(),
            &case,
            &RunOptions::default(),
            &mut |_, _, _| Ok(()),
        )
        .expect("run");
        assert_eq!(out.reason, StopReason::EndAxialStrain);
        // AUTO_SAMPLES samples + the initial row (one more for rounding at most)
        let n = out.series.len();
        assert!((10001..=10002).contains(&n), "{n}");
        assert!(out.series.last().expect("row").axial_strain >= 1e-3);
    }

    /// The summary without what depends on the wall clock.
    fn timeless(s: &Summary) -> serde_json::Value {
        let mut v = serde_json::to_value(s).expect("json");
        let m = v.as_object_mut().expect("object");
        m.remove("wall_time_s");
        m.remove("triangle_steps_per_second");
        v
    }

    fn post_peak_case() -> Case {
        test_case(
            Shape::Rectangle,
            StopRule {
                end_axial_strain: Some(0.05),
                post_peak_fraction: Some(0.5),
                ..StopRule::default()
            },
        )
    }

    #[test]
    fn a_run_resumed_from_any_checkpoint_ends_as_the_run_in_one_go() {
        let case = post_peak_case();
        let opts = RunOptions {
            series_interval: 1e-4,
            checkpoint_every: Some(std::time::Duration::ZERO),
            ..RunOptions::default()
        };
        let mut fake = Fake::new();
        let mut snaps: Vec<(Fake, DriverState)> = Vec::new();
        let whole = run_from(
            &mut fake,
            &info(),
            &case,
            &opts,
            None,
            &mut |_, _, _| Ok(()),
            &mut |m, st| {
                snaps.push((m.clone(), st.clone()));
                Ok(())
            },
        )
        .expect("run");
        assert_eq!(whole.reason, StopReason::PostPeak);
        // a checkpoint at every sample but the first and the last
        assert_eq!(snaps.len(), whole.series.len() - 2);
        for (m, st) in snaps {
            let taken = st.series.len();
            assert_eq!(st.series[..], whole.series[..taken]);
            let mut m = m;
            let mut new_rows = Vec::new();
            let mut later = 0;
            let out = run_from(
                &mut m,
                &info(),
                &case,
                &opts,
                Some(st),
                &mut |_, row, _| {
                    new_rows.push(*row);
                    Ok(())
                },
                &mut |_, _| {
                    later += 1;
                    Ok(())
                },
            )
            .expect("resume");
            assert_eq!(out.reason, whole.reason);
            assert_eq!(out.series, whole.series, "resumed after {taken} samples");
            assert_eq!(new_rows[..], whole.series[taken..]);
            assert_eq!(timeless(&out.summary), timeless(&whole.summary));
            assert_eq!(later, whole.series.len() - 1 - taken);
            assert_eq!(m.log.last(), fake.log.last());
        }
    }

    #[test]
    fn the_stop_flag_checkpoints_the_sample_it_stops_at_and_the_run_resumes_from_it() {
        let case = post_peak_case();
        let opts = RunOptions {
            series_interval: 1e-4,
            ..RunOptions::default()
        };
        let whole = run_model(&mut Fake::new(), &info(), &case, &opts, &mut |_, _, _| {
            Ok(())
        })
        .expect("run");
        let flag = opts.stop.clone();
        let mut fake = Fake::new();
        let mut n = 0;
        let mut saved = None;
        let stopped = run_from(
            &mut fake,
            &info(),
            &case,
            &opts,
            None,
            &mut |_, _, _| {
                n += 1;
                if n == 7 {
                    flag.store(true, Ordering::SeqCst);
                }
                Ok(())
            },
            &mut |m, st| {
                saved = Some((m.clone(), st.clone()));
                Ok(())
            },
        )
        .expect("run");
        assert_eq!(stopped.reason, StopReason::Interrupted);
        let (mut m, st) = saved.expect("a checkpoint at the signal");
        assert_eq!(st.series.len(), 7);
        assert!(st.wall_before_s >= 0.0);
        let go_on = RunOptions {
            series_interval: 1e-4,
            ..RunOptions::default()
        };
        let out = run_from(
            &mut m,
            &info(),
            &case,
            &go_on,
            Some(st),
            &mut |_, _, _| Ok(()),
            &mut |_, _| Ok(()),
        )
        .expect("resume");
        assert_eq!(out.series, whole.series);
        assert_eq!(timeless(&out.summary), timeless(&whole.summary));
        // a checkpoint that cannot be written stops the run as an output error, with the
        // samples so far
        let failing = RunOptions {
            series_interval: 1e-4,
            checkpoint_every: Some(std::time::Duration::ZERO),
            ..RunOptions::default()
        };
        let err = run_from(
            &mut Fake::new(),
            &info(),
            &case,
            &failing,
            None,
            &mut |_, _, _| Ok(()),
            &mut |_, _| Err("disk full".into()),
        )
        .expect_err("fails");
        match err {
            RunError::Output { message, partial } => {
                assert_eq!(message, "disk full");
                assert_eq!(partial.series.len(), 2);
            }
            e => panic!("{e:?}"),
        }
    }

    #[test]
    fn run_stops_post_peak() {
        let case = test_case(
            Shape::Rectangle,
            StopRule {
                end_axial_strain: Some(0.05),
                post_peak_fraction: Some(0.5),
                ..StopRule::default()
            },
        );
        let opts = RunOptions {
            series_interval: 1e-4,
            ..RunOptions::default()
        };
        let mut fake = Fake::new();
        let out = run_model(&mut fake, &info(), &case, &opts, &mut |_, _, _| Ok(())).expect("run");
        assert_eq!(out.reason, StopReason::PostPeak);
        let s = &out.summary;
        // peak 100 MPa at strain 2e-3 (t = 2e-3 s); half of it at strain 2.5e-3
        assert!(close(s.peak_axial_stress_pa, 100e6, 1e-9));
        assert!(close(s.axial_strain_at_peak, 2e-3, 1e-9));
        let last = out.series.last().expect("row");
        assert!(last.axial_stress < 50e6);
        assert!(last.axial_strain < 2.7e-3, "{}", last.axial_strain);
        assert!(s.broken_joints.tensile > 0);
    }

    #[test]
    fn run_interrupted_keeps_rows() {
        let case = test_case(
            Shape::Rectangle,
            StopRule {
                end_axial_strain: Some(1e-2),
                ..StopRule::default()
            },
        );
        let opts = RunOptions::default();
        let flag = opts.stop.clone();
        let mut fake = Fake::new();
        let mut n = 0;
        let out = run_model(&mut fake, &info(), &case, &opts, &mut |_, _, _| {
            n += 1;
            if n == 10 {
                flag.store(true, Ordering::SeqCst);
            }
            Ok(())
        })
        .expect("run");
        assert_eq!(out.reason, StopReason::Interrupted);
        assert_eq!(out.series.len(), 10);
        assert_eq!(out.summary.stop_reason, StopReason::Interrupted);
    }

    #[test]
    fn run_step_limit() {
        let case = test_case(
            Shape::Rectangle,
            StopRule {
                end_axial_strain: Some(1e-2),
                ..StopRule::default()
            },
        );
        let opts = RunOptions {
            max_steps: 100,
            ..RunOptions::default()
        };
        let mut fake = Fake::new();
        let out = run_model(&mut fake, &info(), &case, &opts, &mut |_, _, _| Ok(())).expect("run");
        assert_eq!(out.reason, StopReason::StepLimit);
        assert!(fake.steps > 100);
    }

    #[test]
    fn run_solver_error_keeps_partial() {
        let case = test_case(
            Shape::Rectangle,
            StopRule {
                end_time: Some(1e-3),
                ..StopRule::default()
            },
        );
        let opts = RunOptions {
            series_interval: 1e-4,
            ..RunOptions::default()
        };
        let mut fake = Fake::new();
        fake.fail_after = Some(5.5e-4);
        let err = run_model(&mut fake, &info(), &case, &opts, &mut |_, _, _| Ok(()))
            .expect_err("must fail");
        let msg = err.to_string();
        assert!(msg.contains("non-finite"), "{msg}");
        match err {
            RunError::Solver { partial, .. } => {
                assert_eq!(partial.reason, StopReason::SolverError);
                assert_eq!(partial.series.len(), 6);
                assert_eq!(partial.summary.stop_reason, StopReason::SolverError);
            }
            other => panic!("unexpected {other}"),
        }
    }

    fn entry(time: f64, v: Option<f64>, mu: Option<f64>) -> ScheduleEntry {
        ScheduleEntry {
            time,
            platen_velocity: v,
            platen_friction: mu,
        }
    }

    fn end_time_case(end: f64) -> Case {
        test_case(
            Shape::Rectangle,
            StopRule {
                end_time: Some(end),
                ..StopRule::default()
            },
        )
    }

    #[test]
    fn run_without_schedule_advances_on_k_times_interval() {
        let case = end_time_case(1e-3);
        let opts = RunOptions {
            series_interval: 3e-4,
            ..RunOptions::default()
        };
        let mut fake = Fake::new();
        run_model(&mut fake, &info(), &case, &opts, &mut |_, _, _| Ok(())).expect("run");
        let want: Vec<(f64, f64, f64)> = [1.0 * 3e-4, 2.0 * 3e-4, 3.0 * 3e-4, 1e-3]
            .iter()
            .map(|&t| (0.1, 0.1, t))
            .collect();
        assert_eq!(fake.log, want);
    }

    /// The communication points of fmpy's loop with interval 1e-4, end 6e-4 and changes at
    /// 1.5e-4 (between regular points), 2e-4 (= 2 * 1e-4 exactly) and 3e-4 (isclose to
    /// 3 * 1e-4 = 3.0000000000000003e-4 but not equal), worked out by hand.
    #[test]
    fn run_follows_the_schedule_like_fmpy() {
        assert_ne!(3.0 * 1e-4, 3e-4, "the test needs an inexact grid point");
        let mut case = end_time_case(6e-4);
        case.loading.schedule = vec![
            entry(1.5e-4, Some(0.2), None),
            entry(2e-4, Some(0.05), None),
            entry(3e-4, None, Some(0.3)),
        ];
        let opts = RunOptions {
            series_interval: 1e-4,
            ..RunOptions::default()
        };
        let mut fake = Fake::new();
        let mut sampled = Vec::new();
        let out = run_model(&mut fake, &info(), &case, &opts, &mut |_, row, _| {
            sampled.push(row.time);
            Ok(())
        })
        .expect("run");
        assert_eq!(out.reason, StopReason::EndTime);
        assert_eq!(
            fake.log,
            vec![
                (0.1, 0.1, 1e-4),
                (0.1, 0.1, 1.5e-4),
                (0.2, 0.1, 2e-4),
                (0.05, 0.1, 3.0 * 1e-4),
                (0.05, 0.3, 4e-4),
                (0.05, 0.3, 5e-4),
                (0.05, 0.3, 6e-4),
            ]
        );
        let times: Vec<f64> = out.series.iter().map(|r| r.time).collect();
        assert_eq!(
            times,
            [0.0, 1e-4, 1.5e-4, 2e-4, 3.0 * 1e-4, 4e-4, 5e-4, 6e-4]
        );
        assert_eq!(sampled, times);
        // each row shows the inputs held over the step that ended there (row 0: Fake's
        // initial inputs, read before the first set_inputs)
        let v: Vec<f64> = out.series.iter().map(|r| r.platen_velocity).collect();
        assert_eq!(v, [0.1, 0.1, 0.1, 0.2, 0.05, 0.05, 0.05, 0.05]);
        let mu: Vec<f64> = out.series.iter().map(|r| r.platen_friction).collect();
        assert_eq!(mu, [0.0, 0.1, 0.1, 0.1, 0.1, 0.3, 0.3, 0.3]);
    }

    #[test]
    fn run_change_at_the_start_and_after_the_end() {
        let mut case = end_time_case(5e-4);
        case.loading.schedule = vec![
            entry(1e-4 * (1.0 + 1e-12), None, Some(0.7)),
            entry(2e-3, Some(1.0), None),
        ];
        let opts = RunOptions {
            series_interval: 1e-4,
            ..RunOptions::default()
        };
        let mut fake = Fake::new();
        run_model(&mut fake, &info(), &case, &opts, &mut |_, _, _| Ok(())).expect("run");
        // the first change isclose to the first regular point: no extra point, and it
        // acts from that point on; the second lies past the end
        let want: Vec<(f64, f64, f64)> = (1..=5)
            .map(|k| (0.1, if k == 1 { 0.1 } else { 0.7 }, k as f64 * 1e-4))
            .collect();
        assert_eq!(fake.log, want);
    }

    #[test]
    fn run_refused_scheduled_input_is_a_solver_error() {
        let mut case = end_time_case(1e-3);
        case.loading.schedule = vec![entry(2.5e-4, None, Some(f64::NAN))];
        let opts = RunOptions {
            series_interval: 1e-4,
            ..RunOptions::default()
        };
        let mut fake = Fake::new();
        let err = run_model(&mut fake, &info(), &case, &opts, &mut |_, _, _| Ok(()))
            .expect_err("refused input");
        match err {
            RunError::Solver { partial, .. } => {
                assert_eq!(partial.reason, StopReason::SolverError);
                let times: Vec<f64> = partial.series.iter().map(|r| r.time).collect();
                assert_eq!(times, [0.0, 1e-4, 2e-4, 2.5e-4]);
            }
            other => panic!("unexpected {other}"),
        }
    }
}
