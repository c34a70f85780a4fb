//! Integration tests through the library: the shipped cases at coarse element sizes run
//! through the run driver (`fdem::run::run`), the checks of the solver's inputs, and the
//! non-finite safety of `advance_to`.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Instant;

use fdem::run::{self, RunOptions, RunOutcome, StopReason};
use fdem::setup::case::Case;
use fdem::{Solver, SolverError};

/// Measured (Brazilian) tensile strength of the granite (Table 1 of the seed paper), the
/// target of the calibrated cases [Pa].
const F_T: f64 = 9.2e6;

fn case_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("cases")
        .join(name)
}

fn load(name: &str) -> Case {
    Case::load(&case_path(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Build the case at element size `h` and run it to its stop rule.
fn run_case(case: &Case, h: f64) -> (Solver, RunOutcome, f64) {
    let case = case.with_element_size(h);
    let mut solver = Solver::new(&case).expect("model builds");
    let t0 = Instant::now();
    let out = run::run(
        &mut solver,
        &case,
        &RunOptions::for_case(&case),
        &mut |_, _, _| Ok(()),
    )
    .unwrap_or_else(|e| panic!("run of {}: {e}", case.title));
    (solver, out, t0.elapsed().as_secs_f64())
}

fn median(mut v: Vec<f64>) -> f64 {
    assert!(!v.is_empty());
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

// ---------------------------------------------------------------------------------------
// 1. Brazilian disc
// ---------------------------------------------------------------------------------------

/// The Brazilian disc (cases/brazilian.toml) at h = 2.5 mm, run once and shared.
fn brazilian_run() -> &'static (Solver, RunOutcome, f64) {
    static RUN: OnceLock<(Solver, RunOutcome, f64)> = OnceLock::new();
    RUN.get_or_init(|| {
        let (solver, out, wall) = run_case(&load("brazilian.toml"), 2.5e-3);
        let s = &out.summary;
        eprintln!(
            "brazilian h = 2.5 mm: {} triangles, stop {}, tensile strength {:.3} MPa, \
             peak stress {:.3} MPa, broken {:?}, {} steps, wall {:.1} s",
            s.triangles,
            s.stop_reason,
            s.tensile_strength_pa.unwrap_or(f64::NAN) * 1e-6,
            s.peak_axial_stress_pa * 1e-6,
            s.broken_joints,
            s.steps,
            wall
        );
        (solver, out, wall)
    })
}

/// The coarse (2.5 mm) Brazilian disc fails and splits along the loaded (vertical)
/// diameter in tension.
#[test]
fn brazilian_disc_splits_along_loaded_diameter_in_tension() {
    let (solver, out, _) = brazilian_run();
    let s = &out.summary;
    let radius = solver.case().geometry.radius.expect("disc radius");
    let events = solver.break_events();
    let n = events.len();
    let tensile = events.iter().filter(|e| e.damage_type >= 0.75).count();
    let frac_tensile = tensile as f64 / n.max(1) as f64;
    let med_x = if n > 0 {
        median(events.iter().map(|e| e.x.abs()).collect())
    } else {
        f64::NAN
    };
    eprintln!(
        "brazilian events: {n}, tensile fraction {frac_tensile:.3}, median |x|/R {:.3}",
        med_x / radius
    );

    assert_eq!(out.reason, StopReason::PostPeak, "the disc must fail");
    assert!(
        s.tensile_strength_pa.is_some(),
        "a disc has a tensile strength"
    );
    assert!(n > 0, "no break events");
    assert_eq!(n, s.broken_joints.total(), "one event per broken joint");
    for e in events {
        assert!(
            (0.0..=1.0).contains(&e.damage_type),
            "damage type {} out of [0, 1]",
            e.damage_type
        );
        assert!(
            e.time > 0.0 && e.time <= s.end_time_s,
            "event time {}",
            e.time
        );
        assert!(
            e.x.hypot(e.y) <= radius * 1.05,
            "event outside the disc: ({}, {})",
            e.x,
            e.y
        );
    }
    assert!(
        events.windows(2).all(|w| w[0].time <= w[1].time),
        "events in order of breakage"
    );
    assert!(
        frac_tensile > 0.5,
        "most break events must be tensile: {tensile} of {n}"
    );
    assert!(
        med_x < 0.25 * radius,
        "the split must follow the vertical diameter: median |x| = {:.3} R",
        med_x / radius
    );
    // the first events open near the centre line too (the crack starts on the diameter)
    let first: Vec<f64> = events.iter().take(10).map(|e| e.x.abs()).collect();
    assert!(
        median(first) < 0.25 * radius,
        "first breaks off the diameter"
    );
}

/// The Brazilian strength of the coarse flattened disc (h = 2.5 mm): the tensile strength
/// at crack initiation, `k 2 P_c / (pi D)` (Wang et al. 2004), and the peak's.
///
/// The material is calibrated at the seed's h = 1 mm (next test). At 2.5 mm the cohesive
/// zone spans only a few elements: cases/README.md gives the mesh convergence. Bound:
/// within 25 % of the measured 9.2 MPa, and the initiation no later than the peak.
#[test]
fn brazilian_tensile_strength_coarse() {
    let (_, out, _) = brazilian_run();
    let s = &out.summary;
    let ft = s
        .initiation_tensile_strength_pa
        .expect("a crack initiation");
    let peak = s.tensile_strength_pa.expect("disc tensile strength");
    eprintln!(
        "brazilian h = 2.5 mm: k 2P_c/(pi D) = {:.3} MPa at initiation, {:.3} MPa at the peak",
        ft * 1e-6,
        peak * 1e-6
    );
    assert!(ft <= peak);
    assert!(
        (ft - F_T).abs() <= 0.25 * F_T,
        "Brazilian tensile strength {:.3} MPa not within 25 % of 9.2 MPa",
        ft * 1e-6
    );
}

/// At the seed's h = 1 mm the flattened disc's tensile strength at crack initiation is
/// the measured 9.2 MPa within 3 %: the calibration (`python -m fdem_analysis
/// calibrate`, cases/README.md) measured 9.246 MPa with the shipped parameters. The run
/// ends at 0.1 % strain, past the initiation (0.07 %).
#[test]
fn brazilian_tensile_strength_1mm_calibrated() {
    let mut case = load("brazilian.toml");
    case.loading.stop.end_axial_strain = Some(0.001);
    let (_, out, _) = run_case(&case, 1e-3);
    let s = &out.summary;
    let ft = s
        .initiation_tensile_strength_pa
        .expect("a crack initiation");
    eprintln!(
        "brazilian h = 1 mm: k 2P_c/(pi D) = {:.3} MPa at initiation, broken {:?}",
        ft * 1e-6,
        s.broken_joints
    );
    assert!(
        (ft - F_T).abs() <= 0.03 * F_T,
        "Brazilian tensile strength {:.3} MPa not within 3 % of 9.2 MPa",
        ft * 1e-6
    );
    assert!(
        s.broken_joints.tensile > s.broken_joints.shear,
        "the disc splits in tension"
    );
}

// ---------------------------------------------------------------------------------------
// 2, 3. UCS
// ---------------------------------------------------------------------------------------

/// The UCS case on a 30 x 60 mm specimen at h = 2.5 mm (the full 60 x 120 mm at 2.5 mm
/// takes minutes), shared by the UCS tests.
fn ucs_run() -> &'static (Solver, RunOutcome, f64) {
    static RUN: OnceLock<(Solver, RunOutcome, f64)> = OnceLock::new();
    RUN.get_or_init(|| {
        let mut case = load("ucs.toml");
        case.geometry.width = Some(0.03);
        case.geometry.height = Some(0.06);
        run_case(&case, 2.5e-3)
    })
}

/// Mohr-Coulomb UCS of the joints, 2 c cos(phi) / (1 - sin(phi)) [Pa].
fn mohr_coulomb_ucs(case: &Case) -> f64 {
    let phi = case.material.friction_angle_deg.to_radians();
    2.0 * case.material.cohesion * phi.cos() / (1.0 - phi.sin())
}

#[test]
fn ucs_fails_with_plausible_peak_and_mixed_fracture() {
    let (solver, out, wall) = ucs_run();
    let s = &out.summary;
    let mc = mohr_coulomb_ucs(solver.case());
    eprintln!(
        "ucs 30 x 60 mm h = 2.5 mm: {} triangles, stop {}, peak {:.3} MPa (MC {:.1} MPa) at \
         strain {:.4e}, E {:.2} GPa, broken {:?}, {} steps, wall {:.1} s",
        s.triangles,
        s.stop_reason,
        s.peak_axial_stress_pa * 1e-6,
        mc * 1e-6,
        s.axial_strain_at_peak,
        s.youngs_modulus_pa.unwrap_or(f64::NAN) * 1e-9,
        s.broken_joints,
        s.steps,
        wall
    );
    // by hand, with the calibrated c = 53.6 MPa and phi = 35 deg:
    // 2 * 53.6 * 0.819152 / (1 - 0.573576) = 205.93 MPa
    assert!((mc - 205.93e6).abs() < 0.1e6, "MC UCS {mc}");
    assert_eq!(out.reason, StopReason::PostPeak, "the specimen must fail");
    assert_eq!(s.stop_reason, StopReason::PostPeak);
    assert!(
        (100e6..=300e6).contains(&s.peak_axial_stress_pa),
        "peak {:.3} MPa outside 100-300 MPa",
        s.peak_axial_stress_pa * 1e-6
    );
    assert!(
        s.broken_joints.shear > 0,
        "no shear breaks: {:?}",
        s.broken_joints
    );
    assert!(
        s.broken_joints.tensile > 0,
        "no tensile breaks: {:?}",
        s.broken_joints
    );
    // the summary's counts are the solver's
    assert_eq!(s.broken_joints, solver.observables().broken);
    // the peak is a real peak: the last sample is below half of it
    let last = out.series.last().expect("rows");
    assert!(last.axial_stress < 0.5 * s.peak_axial_stress_pa);
    assert!(s.axial_strain_at_peak > 0.0 && s.axial_strain_at_peak < last.axial_strain);
    let e = s.youngs_modulus_pa.expect("secant modulus");
    assert!(
        e > 0.5 * 55e9 && e < 1.1 * 55e9,
        "secant modulus {e:e} vs E = 55 GPa"
    );
}

/// Every term of a series row's energy account but the external work [J m-1].
fn stored_and_dissipated(r: &run::SeriesRow) -> f64 {
    r.kinetic
        + r.elastic
        + r.fracture
        + r.joint_coupling
        + r.contact_residual
        + r.friction
        + r.damping
}

#[test]
fn ucs_energy_balance_before_peak() {
    let (_, out, _) = ucs_run();
    let s = &out.summary;
    let peak_index = out
        .series
        .iter()
        .position(|r| r.time == s.peak_time_s)
        .expect("peak sample in the series");
    // the rows carry the energies: W_ext vs stored + dissipated
    let err = |r: &run::SeriesRow| {
        let rhs = stored_and_dissipated(r);
        let scale = r.external_work.abs().max(rhs.abs()).max(1e-300);
        (r.external_work - rhs).abs() / scale
    };
    let worst = out.series[1..=peak_index]
        .iter()
        // skip the first samples where the work is still tiny (relative error of ~0)
        .filter(|r| r.external_work > 1e-3 * out.series[peak_index].external_work)
        .map(err)
        .fold(0.0, f64::max);
    let at_peak = err(&out.series[peak_index]);
    eprintln!(
        "ucs energy balance: at peak {at_peak:.3e}, worst pre-peak {worst:.3e}, at end {:.3e}",
        s.energy_balance_error
    );
    assert!(out.series[peak_index].external_work > 0.0);
    assert!(
        at_peak < 1e-2,
        "energy balance error at the peak {at_peak:e}"
    );
    assert!(
        worst < 1e-2,
        "worst pre-peak energy balance error {worst:e}"
    );
    assert!(s.energy_balance_error.is_finite());
}

/// Through failure (the run goes on to its post-peak stop, fragments in contact): the
/// contact energy, now the potential of the overlapping pairs, is never negative, the
/// balance with every term (the joint coupling and the contacts' residual work included)
/// stays below 1e-3 of the external work, and the residual is what the integrated contact
/// work leaves beyond the potential, recomputed here from the state.
#[test]
fn ucs_contact_energy_and_balance_through_failure() {
    let (solver, out, _) = ucs_run();
    let peak = out.summary.peak_axial_stress_pa;
    let last = out.series.last().expect("rows");
    assert!(last.axial_stress < 0.6 * peak, "the run got past the peak");
    let e = solver.energies();
    assert!(e.contact >= 0.0, "contact energy {:e}", e.contact);
    let hand = solver.state().contact_work - e.contact + {
        // the platen springs are part of `contact` but not of `contact_work`
        let m = solver.model();
        let st = solver.state();
        let y_top = m.y_top0 - st.platen_travel;
        m.platen_nodes
            .iter()
            .enumerate()
            .map(|(i, &n)| {
                let y = st.x[n as usize][1];
                let d = (y - y_top).max(0.0) + (m.y_bottom0 - y).max(0.0);
                0.5 * m.platen_stiffness[i] * d * d
            })
            .sum::<f64>()
    };
    assert!(
        (e.contact_residual - hand).abs() <= 1e-9 * e.external_work,
        "residual {:e} vs {hand:e}",
        e.contact_residual
    );
    let w_peak = out
        .series
        .iter()
        .find(|r| r.axial_stress == peak)
        .map_or(0.0, |r| r.external_work);
    let mut worst: f64 = 0.0;
    for r in out
        .series
        .iter()
        .filter(|r| r.external_work > 1e-3 * w_peak)
    {
        let rhs = stored_and_dissipated(r);
        worst = worst.max((r.external_work - rhs).abs() / r.external_work);
    }
    eprintln!(
        "ucs through failure: contact {:.4e} J/m, residual {:.4e} J/m ({:.2e} of W), worst \
         balance {worst:.3e}",
        e.contact,
        e.contact_residual,
        e.contact_residual / e.external_work
    );
    assert!(
        worst < 1e-3,
        "worst balance error through failure {worst:e}"
    );
}

// ---------------------------------------------------------------------------------------
// 4, 5. Inputs and non-finite safety
// ---------------------------------------------------------------------------------------

/// A small UCS solver advanced a little (so the state is not the initial one).
fn small_solver() -> Solver {
    let mut case = load("ucs.toml");
    case.geometry.width = Some(0.02);
    case.geometry.height = Some(0.04);
    let case = case.with_element_size(4e-3);
    let mut s = Solver::new(&case).expect("model builds");
    s.set_inputs(0.1, 0.5).expect("valid inputs");
    s.advance_to(2e-5).expect("advance");
    s
}

#[test]
fn set_inputs_refuses_bad_values_and_keeps_state() {
    let mut s = small_solver();
    let before = s.state().clone();
    for (v, mu, name) in [
        (0.1, f64::NAN, "platen_friction"),
        (0.1, -0.2, "platen_friction"),
        (0.1, f64::INFINITY, "platen_friction"),
        (f64::NAN, 0.5, "platen_velocity"),
        (f64::INFINITY, 0.5, "platen_velocity"),
    ] {
        let err = s
            .set_inputs(v, mu)
            .expect_err(&format!("set_inputs({v}, {mu}) must fail"));
        assert!(
            matches!(err, SolverError::InvalidInput(_)),
            "set_inputs({v}, {mu}): {err:?}"
        );
        let msg = err.to_string();
        assert!(msg.contains(name), "message {msg:?} does not name {name}");
        assert!(
            *s.state() == before,
            "state changed by a refused set_inputs"
        );
    }
    // valid inputs mid-run are taken and held
    s.set_inputs(0.05, 0.0).expect("valid");
    assert_eq!(s.state().platen_velocity, 0.05);
    assert_eq!(s.state().platen_friction, 0.0);
    s.advance_to(3e-5).expect("advance after a change");
}

#[test]
fn advance_to_refuses_the_past_and_non_finite_targets() {
    let mut s = small_solver();
    let before = s.state().clone();
    let now = s.time();
    for t in [now - 1e-6, 0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = s
            .advance_to(t)
            .expect_err(&format!("advance_to({t}) from {now} must fail"));
        assert!(matches!(err, SolverError::InvalidInput(_)), "{err:?}");
        assert!(
            *s.state() == before,
            "state changed by a refused advance_to"
        );
    }
    // the present is a no-op
    s.advance_to(now).expect("advance to now");
    assert!(*s.state() == before);
}

fn state_bytes(s: &Solver) -> Vec<u8> {
    s.save_state().expect("serialise")
}

#[test]
fn non_finite_blow_up_is_reported_and_state_restored() {
    for bad in [f64::NAN, 1e300, f64::INFINITY] {
        let mut s = small_solver();
        let node = s.n_nodes() / 2;
        s.state_mut().v[node] = [bad, -bad];
        // NaN != NaN: compare the serialised bytes (bit-exact) as well as with ==
        let before = s.state().clone();
        let before_bytes = state_bytes(&s);
        let t0 = s.time();
        let err = s
            .advance_to(t0 + 100.0 * s.dt())
            .expect_err(&format!("v = {bad} must blow up"));
        assert!(
            matches!(err, SolverError::NonFinite { .. }),
            "v = {bad}: expected NonFinite, got {err:?}"
        );
        assert_eq!(
            state_bytes(&s),
            before_bytes,
            "v = {bad}: state not restored"
        );
        if !bad.is_nan() {
            assert!(*s.state() == before, "v = {bad}: state not restored");
        }
        assert_eq!(s.time(), t0);
        // repairing the state lets the run go on
        s.state_mut().v[node] = [0.0, 0.0];
        s.advance_to(t0 + 10.0 * s.dt())
            .expect("advance after repair");
    }
}

/// The fracture energy (joint work less the joints' stored energy) while no joint is damaged.
///
/// With phi = 0 the joint law is a potential and the term stays at the time-integration
/// error (< 1e-4 of the external work). With phi = 35 deg the shear strength
/// f_s = c - sigma tan(phi) makes the shear traction depend on the normal stress, so the
/// law is not a potential: the stored energy taken at the current (sigma, s) differs from
/// the work done along the loading path. Measured: -1.3e-3 W_ext just before the peak of
/// the 30 x 60 mm UCS; the bound is 2e-3 W_ext.
#[test]
fn ucs_fracture_energy_before_damage() {
    let (_, out, _) = ucs_run();
    // the energy released by damage never falls below zero (nor falls)
    let mut last = 0.0;
    for r in &out.series {
        assert!(
            r.fracture >= last,
            "fracture energy {} after {last}",
            r.fracture
        );
        last = r.fracture;
    }
    let undamaged_coupling = out
        .series
        .iter()
        .filter(|r| r.damaged_joints == 0 && r.external_work > 0.0)
        .map(|r| r.joint_coupling.abs() / r.external_work)
        .fold(0.0, f64::max);
    eprintln!(
        "ucs phi = 35: worst |joint coupling| / W_ext undamaged {undamaged_coupling:.3e}, \
         final fracture {:.4e} J/m, coupling {:.4e} J/m",
        last,
        out.series.last().map_or(0.0, |r| r.joint_coupling)
    );
    // the Mohr-Coulomb coupling's work before damage, reported as its own term
    assert!(
        undamaged_coupling < 2e-3,
        "joint coupling {undamaged_coupling:e} W_ext with no damaged joint"
    );

    // zero until a joint softens, exactly; phi = 0: a potential law, so only the
    // integration error remains in the coupling term
    let mut case = load("ucs.toml");
    case.geometry.width = Some(0.03);
    case.geometry.height = Some(0.06);
    case.material.friction_angle_deg = 0.0;
    let mut solver = Solver::with_element_size(&case, 2.5e-3).expect("solver");
    let mut worst0: f64 = 0.0;
    for i in 1..=10 {
        solver.advance_to(i as f64 * 1e-4).expect("advance");
        let any_damage = solver
            .state()
            .joint_damage
            .iter()
            .any(|d| d.iter().any(|&x| x > 0.0));
        let e = solver.energies();
        if any_damage {
            break;
        }
        assert_eq!(e.fracture, 0.0, "fracture energy before any damage");
        worst0 = worst0.max(e.joint_coupling.abs() / e.external_work);
    }
    eprintln!("ucs phi = 0: worst |joint coupling| / W_ext undamaged {worst0:.3e}");
    assert!(
        worst0 < 1e-4,
        "phi = 0: joint coupling {worst0:e} W_ext with no damage"
    );
}

/// Past the peak, where joints break nearly every step, the contact detection only adds
/// the pairs of the newly broken joints' triangles. A copy made to detect every pair anew
/// at every step (its travel bound forced over the limit) moves to the same bits, and each
/// of its pairs whose triangles' boxes overlap is in the incremental list.
#[test]
fn incremental_contact_detection_moves_like_a_full_one() {
    let (solver, _, _) = ucs_run();
    let mut inc = solver.clone();
    let mut full = solver.clone();
    let broken0 = inc.state().events.len();
    let mut incremental_steps = 0;
    for step in 0..300 {
        full.state_mut().contact_travel = f64::INFINITY;
        let rebuild = inc.state().contact_rebuild;
        let travel = inc.state().contact_travel;
        inc.step().expect("step");
        full.step().expect("step");
        if rebuild && inc.state().contact_travel >= travel {
            incremental_steps += 1;
        }
        let (a, b) = (inc.state(), full.state());
        assert!(
            a.x.iter()
                .zip(&b.x)
                .all(|(p, q)| p[0].to_bits() == q[0].to_bits() && p[1].to_bits() == q[1].to_bits()),
            "positions differ after step {step}"
        );
        assert!(
            a.v.iter()
                .zip(&b.v)
                .all(|(p, q)| p[0].to_bits() == q[0].to_bits() && p[1].to_bits() == q[1].to_bits()),
            "velocities differ after step {step}"
        );
        assert_eq!(a.events.len(), b.events.len(), "step {step}");
        // every pair of the full detection whose triangles' boxes overlap (the pairs that
        // can carry a force) is in the incremental list
        let bbox = |t: u32| {
            let n = (0..3).map(|k| a.x[3 * t as usize + k]);
            n.fold(
                [
                    f64::INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::NEG_INFINITY,
                ],
                |b, p| {
                    [
                        b[0].min(p[0]),
                        b[1].min(p[1]),
                        b[2].max(p[0]),
                        b[3].max(p[1]),
                    ]
                },
            )
        };
        for p in &b.contact_pairs {
            let (u, w) = (bbox(p[0]), bbox(p[1]));
            let touching = u[0] <= w[2] && w[0] <= u[2] && u[1] <= w[3] && w[1] <= u[3];
            assert!(
                !touching || a.contact_pairs.binary_search(p).is_ok(),
                "step {step}: pair {p:?} of the full detection missing"
            );
        }
    }
    assert!(
        inc.state().events.len() > broken0,
        "no joint broke in the test's steps"
    );
    assert!(incremental_steps > 0, "no incremental detection happened");
}
