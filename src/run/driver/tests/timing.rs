//! The estimated stop time, the sample interval and the progress.

use super::*;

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
