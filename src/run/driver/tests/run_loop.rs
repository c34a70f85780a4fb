//! The run loop on a synthetic specimen (`Fake`): the stop rules, the schedule as
//! fmpy steps it, the checkpoints and the resume from them.

use super::*;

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

impl LoadedSpecimen for Fake {
    fn set_inputs(&mut self, v: f64, mu: f64) -> Result<(), SolverError> {
        if !mu.is_finite() {
            return Err(SolverError::InvalidInput(format!("friction {mu}")));
        }
        self.v = v;
        self.mu = mu;
        Ok(())
    }
    fn set_confining_pressure(&mut self, _p: f64) -> Result<(), SolverError> {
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
    let err =
        run_model(&mut fake, &info(), &case, &opts, &mut |_, _, _| Ok(())).expect_err("must fail");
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
        confining_pressure: None,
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
