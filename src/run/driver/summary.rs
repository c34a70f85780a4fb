//! The summary arithmetic: the peak, the crack initiation, the secant modulus, the
//! Brazilian tensile strength, the post-peak rule ([`PostPeakDetector`]), and the reduction
//! of a series to its [`Summary`] (`summary.json`). Small pure functions, tested on
//! synthetic series without a solver.

use super::{RunError, SeriesRow, StopReason};
use crate::setup::case::{Case, Outline};
use crate::setup::mesh::MeshStats;
use crate::solver::records::{BreakEvent, BrokenCounts, Energies};
use crate::solver::Solver;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The post-peak rule needs the peak to be at least this many times the stress of the first
/// sample (guards against stopping on the start-up transient).
pub const POST_PEAK_MIN_RATIO: f64 = 10.0;

/// The post-peak rule needs at least this many samples after the peak.
pub const POST_PEAK_MIN_SAMPLES: usize = 3;

/// Without any broken joint, the post-peak rule needs the stress to have fallen for this
/// many consecutive samples.
pub const POST_PEAK_FALLING_SAMPLES: usize = 5;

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
    /// the confined test ([`ConfinedTest`]): the deviatoric peak, the confinement, the
    /// crack damage and crack initiation thresholds, the first breaks
    pub confined: ConfinedTest,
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

/// How many of the first breaks `summary.json` lists ([`ConfinedTest::first_breaks`]).
pub const FIRST_BREAKS: usize = 10;

/// What a confined (or unconfined: then the confining pressure is 0 and the deviatoric
/// stress the axial one) compression test reads: the deviatoric peak q = sigma_axial -
/// p_c, the confining pressure p_c at it, the end of the hydrostatic stage, the crack
/// damage threshold (the volumetric-strain reversal) and the crack initiation threshold
/// (Nicksiar & Martin 2012's lateral strain response method), and where the first joints
/// broke.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct ConfinedTest {
    /// the confining pressure at the deviatoric peak [Pa] (0: an unconfined test)
    pub confining_pressure_pa: f64,
    /// the largest deviatoric stress [Pa], its axial strain [1] and time [s]
    pub peak_deviatoric_stress_pa: f64,
    pub axial_strain_at_deviatoric_peak: f64,
    pub deviatoric_peak_time_s: f64,
    /// the axial stress at the deviatoric peak: q + p_c [Pa]
    pub axial_stress_at_deviatoric_peak_pa: f64,
    /// when the hydrostatic stage ended (the confining pressure reached its value) [s];
    /// null without one
    pub hydrostatic_end_time_s: Option<f64>,
    /// the crack damage threshold ([`find_crack_damage`]): the deviatoric stress [Pa]
    /// and axial strain [1] at the largest volumetric strain before the peak; null
    /// without a reversal before the peak, or with one that comes before any joint is
    /// damaged (a reversal without cracks is no crack damage: the triangles alone
    /// cannot dilate)
    pub crack_damage_stress_pa: Option<f64>,
    pub crack_damage_axial_strain: Option<f64>,
    /// the crack initiation threshold ([`find_crack_initiation_lsr`]) [Pa], [1]; null
    /// without a crack damage threshold or where it lies before the first damaged joint
    /// (a departure from the elastic line without cracks is no crack initiation)
    pub crack_initiation_stress_pa: Option<f64>,
    pub crack_initiation_axial_strain: Option<f64>,
    /// the deviatoric stress at the first broken joint [Pa] (the first acoustic event of
    /// a lab test); null without one
    pub first_break_stress_pa: Option<f64>,
    /// the deviatoric stress at the first damaged (softening or broken) joint [Pa]: the
    /// onset of microcracking; null without one
    pub first_damage_stress_pa: Option<f64>,
    /// the first [`FIRST_BREAKS`] joints broken: time [s], joint midpoint x, y [m],
    /// damage type (0 shear, 1 tension)
    pub first_breaks: Vec<FirstBreak>,
}

/// One of the first breaks ([`ConfinedTest::first_breaks`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FirstBreak {
    pub time_s: f64,
    pub x_m: f64,
    pub y_m: f64,
    pub damage_type: f64,
}

/// The peak of the deviatoric stress (first occurrence; its `stress` is the deviatoric
/// one, `force` the axial force); `None` if empty or NaN throughout.
pub fn find_deviatoric_peak(series: &[SeriesRow]) -> Option<Peak> {
    let mut best: Option<Peak> = None;
    for (index, r) in series.iter().enumerate() {
        let q = r.deviatoric_stress();
        if q.is_nan() {
            continue;
        }
        if best.is_none_or(|p| q > p.stress) {
            best = Some(Peak {
                stress: q,
                ..Peak::at(index, r)
            });
        }
    }
    best
}

/// The crack damage threshold of a series: the sample with the largest volumetric strain
/// (compression positive) on the branch from `start` to the deviatoric `peak` (the
/// volumetric-strain reversal, where the specimen starts to dilate), if that maximum lies
/// strictly before the peak; `None` otherwise or with NaN strains (a series without the
/// lateral gauge). Returns the sample's index.
pub fn find_crack_damage(series: &[SeriesRow], start: usize, peak: usize) -> Option<usize> {
    let branch = series.get(start..=peak)?;
    let mut best: Option<(usize, f64)> = None;
    for (i, r) in branch.iter().enumerate() {
        let v = r.volumetric_strain;
        if !v.is_finite() {
            return None;
        }
        if best.is_none_or(|(_, b)| v > b) {
            best = Some((start + i, v));
        }
    }
    best.map(|(i, _)| i).filter(|&i| i < peak)
}

/// The crack initiation threshold by Nicksiar & Martin (2012)'s lateral strain response
/// method: on the branch from `start` (the deviatoric stage's start) to the crack damage
/// sample `cd`, the lateral strain against the deviatoric stress leaves the straight line
/// of the elastic response as cracks open; the threshold is the sample where the lateral
/// strain lies farthest above (less extensional than) the chord from the start to the
/// crack damage point, i.e. where the curve's slope d(lateral)/dq equals the chord's.
/// Only samples with a positive deviatoric stress count (the hydrostatic stage's tail
/// is no crack initiation), and the curve must lie above the chord somewhere.
/// `None` with fewer than 5 samples, a chord without stress, or NaN strains.
pub fn find_crack_initiation_lsr(series: &[SeriesRow], start: usize, cd: usize) -> Option<usize> {
    let branch = series.get(start..=cd)?;
    if branch.len() < 5 {
        return None;
    }
    let (a, b) = (branch[0], branch[branch.len() - 1]);
    let (qa, qb) = (a.deviatoric_stress(), b.deviatoric_stress());
    let rise = qb - qa;
    if rise.is_nan()
        || rise <= 0.0
        || !a.lateral_strain.is_finite()
        || !b.lateral_strain.is_finite()
    {
        return None;
    }
    let slope = (b.lateral_strain - a.lateral_strain) / (qb - qa);
    let mut best: Option<(usize, f64)> = None;
    for (i, r) in branch.iter().enumerate().skip(1).take(branch.len() - 2) {
        let chord = a.lateral_strain + slope * (r.deviatoric_stress() - qa);
        let d = r.lateral_strain - chord;
        if !d.is_finite() {
            return None;
        }
        if r.deviatoric_stress() > 0.0 && d > 0.0 && best.is_none_or(|(_, m)| d > m) {
            best = Some((start + i, d));
        }
    }
    best.map(|(i, _)| i)
}

/// The confined test's reading of a series ([`ConfinedTest`]), with the first breaks of
/// the run and the end of its hydrostatic stage.
pub fn confined_test(
    series: &[SeriesRow],
    hydrostatic_end: Option<f64>,
    breaks: &[BreakEvent],
) -> ConfinedTest {
    let Some(peak) = find_deviatoric_peak(series) else {
        return ConfinedTest::default();
    };
    let at_peak = series[peak.index];
    // the deviatoric stage starts at the hydrostatic stage's end (the first sample at or
    // after it), else at the first sample
    let start = hydrostatic_end
        .and_then(|t| series.iter().position(|r| r.time >= t))
        .unwrap_or(0)
        .min(peak.index);
    // the first sample with a damaged joint: a volumetric reversal before it is not
    // crack damage
    let first_damage = series
        .iter()
        .position(|r| r.damaged_joints > 0 || r.broken_total() > 0);
    let cd = find_crack_damage(series, start, peak.index)
        .filter(|&cd| first_damage.is_some_and(|d| d < cd));
    // nor is a departure from the elastic line before any joint softened crack
    // initiation
    let ci = cd
        .and_then(|cd| find_crack_initiation_lsr(series, start, cd))
        .filter(|&ci| first_damage.is_some_and(|d| d <= ci));
    let first_break_stress = series
        .iter()
        .find(|r| r.broken_total() > 0)
        .map(|r| r.deviatoric_stress());
    ConfinedTest {
        confining_pressure_pa: at_peak.confining_pressure,
        peak_deviatoric_stress_pa: peak.stress,
        axial_strain_at_deviatoric_peak: peak.strain,
        deviatoric_peak_time_s: peak.time,
        axial_stress_at_deviatoric_peak_pa: at_peak.axial_stress,
        hydrostatic_end_time_s: hydrostatic_end,
        crack_damage_stress_pa: cd.map(|i| series[i].deviatoric_stress()),
        crack_damage_axial_strain: cd.map(|i| series[i].axial_strain),
        crack_initiation_stress_pa: ci.map(|i| series[i].deviatoric_stress()),
        crack_initiation_axial_strain: ci.map(|i| series[i].axial_strain),
        first_break_stress_pa: first_break_stress,
        first_damage_stress_pa: first_damage.map(|i| series[i].deviatoric_stress()),
        first_breaks: breaks
            .iter()
            .take(FIRST_BREAKS)
            .map(|e| FirstBreak {
                time_s: e.time,
                x_m: e.x,
                y_m: e.y,
                damage_type: e.damage_type,
            })
            .collect(),
    }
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

/// Tracks the peak of a running series and decides when the post-peak rule is met.
///
/// It counts the deviatoric stress (the axial stress less the confining pressure: the
/// axial stress itself without confinement), so that a confined test stops on the drop of
/// its deviatoric stress; its [`Peak`]'s stress is the deviatoric one.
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
        let s = row.deviatoric_stress();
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
    /// when the hydrostatic stage ended ([`Confinement::hydrostatic_end`](super::Confinement))
    pub hydrostatic_end: Option<f64>,
    /// the first joints broken, in order
    pub first_breaks: &'a [BreakEvent],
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
        confined: confined_test(series, inp.hydrostatic_end, inp.first_breaks),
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
