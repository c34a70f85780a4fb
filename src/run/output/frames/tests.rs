//! Unit tests of the frames: the scheduler's regular, peak and post-peak frames, the
//! held frames' bound, principal stresses, and the face cracks of a hand-made strip.

use super::*;

fn sample(index: usize, stress: f64, broken: usize) -> SampleInfo {
    SampleInfo {
        time: index as f64,
        axial_stress: stress,
        broken,
    }
}

/// Feed a series; returns (sample index, flags) of every frame written, in order.
fn frames(interval: f64, stresses: &[f64], broken_from: usize) -> Vec<(usize, u32)> {
    let mut s = FrameScheduler::new(interval, 0.0);
    let mut out = Vec::new();
    for (i, &x) in stresses.iter().enumerate() {
        let b = usize::from(i >= broken_from);
        out.extend(s.observe(sample(i, x, b), || i));
    }
    out.extend(s.drain());
    out.into_iter().map(|(f, i)| (i, f)).collect()
}

#[test]
fn regular_frames_on_the_interval() {
    let f = frames(3.0, &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0], usize::MAX);
    let regular: Vec<usize> = f
        .iter()
        .filter(|(_, k)| k & FRAME_REGULAR != 0)
        .map(|(i, _)| *i)
        .collect();
    assert_eq!(regular, vec![0, 3, 6]);
    // rising stress: only the last sample is the peak candidate
    let peaks: Vec<usize> = f
        .iter()
        .filter(|(_, k)| k & FRAME_PEAK != 0)
        .map(|(i, _)| *i)
        .collect();
    assert_eq!(peaks, vec![7]);
    assert!(
        f.windows(2).all(|w| w[0].0 < w[1].0),
        "in time order: {f:?}"
    );
}

#[test]
fn peak_and_post_peak_frames_in_order() {
    // peak 10 at sample 4, 9.5 then 8.5 (< 90 %), 6.5 (< 70 %)
    let s = [0.0, 2.0, 5.0, 8.0, 10.0, 9.5, 9.2, 8.5, 7.5, 6.5, 5.0];
    let f = frames(4.0, &s, 5);
    let with = |bit: u32| -> Vec<usize> {
        f.iter()
            .filter(|(_, k)| k & bit != 0)
            .map(|(i, _)| *i)
            .collect()
    };
    assert_eq!(with(FRAME_PEAK), vec![4]);
    assert_eq!(with(FRAME_FIRST_BREAK), vec![5]);
    assert_eq!(with(FRAME_POST_PEAK_90), vec![7]);
    assert_eq!(with(FRAME_POST_PEAK_70), vec![9]);
    assert_eq!(with(FRAME_REGULAR), vec![0, 4, 8]);
    // sample 4 is both regular and the peak: one frame
    assert_eq!(f.iter().filter(|(i, _)| *i == 4).count(), 1);
    assert!(
        f.windows(2).all(|w| w[0].0 < w[1].0),
        "in time order: {f:?}"
    );
}

#[test]
fn superseded_peak_candidates_are_dropped() {
    // a local maximum at 2 (not below 90 % afterwards), then a higher one at 5
    let s = [0.0, 5.0, 6.0, 5.9, 5.8, 7.0, 6.0, 1.0];
    let f = frames(100.0, &s, 1);
    assert_eq!(
        f,
        vec![
            (0, FRAME_REGULAR),
            (1, FRAME_FIRST_BREAK),
            (5, FRAME_PEAK),
            (6, FRAME_POST_PEAK_90),
            (7, FRAME_POST_PEAK_70)
        ]
    );
}

#[test]
fn no_post_peak_frames_without_a_broken_joint() {
    // an elastic start-up transient: a drop, but nothing broke
    let s = [0.0, 5.0, 1.0, 2.0, 3.0];
    let f = frames(100.0, &s, usize::MAX);
    assert_eq!(f, vec![(0, FRAME_REGULAR), (1, FRAME_PEAK)]);
}

#[test]
fn held_frames_are_bounded() {
    // a plateau just below the peak: frames are released after MAX_HELD_FRAMES
    let mut s = FrameScheduler::new(1.0, 0.0);
    let mut released = 0;
    for i in 0..40 {
        let x = if i == 1 { 10.0 } else { 9.99 };
        released += s.observe(sample(i, x, 0), || i).len();
        if i == MAX_HELD_FRAMES + 2 {
            assert!(released >= MAX_HELD_FRAMES, "{released}");
        }
    }
    assert_eq!(released + s.drain().len(), 40);
}

#[test]
fn principal_stresses_of_known_states() {
    assert_eq!(principal_stresses([3.0, 1.0, 0.0]), (3.0, 1.0));
    let (a, b) = principal_stresses([0.0, 0.0, 2.0]);
    assert!((a - 2.0).abs() < 1e-15 && (b + 2.0).abs() < 1e-15);
}

#[test]
fn face_cracks_of_a_hand_made_strip() {
    // four faces in a row, joints 0-1, 1-2, 2-3 and a joint naming an unknown face
    let faces = [[0, 1], [1, 2], [2, 3], [3, 9]];
    let damage = [0.05, 1.0, 0.4, 0.4];
    let kind = [0.2, 0.9, 0.1, 0.7];
    let broken = [false, true, false, false];
    let c = face_cracks(4, &faces, &damage, &kind, &broken, 0.1);
    assert_eq!(c.damage, vec![0.05, 1.0, 1.0, 0.4]);
    // face 0: damage 0.05 is below the threshold, so no type
    assert!(c.damage_type[0].is_nan());
    assert_eq!(&c.damage_type[1..3], &[0.9, 0.9]);
    // face 3: joints 2 and 3 tie at 0.4, the first in joint order gives the type
    assert_eq!(c.damage_type[3], 0.1);
    assert_eq!(c.broken, vec![0, 1, 1, 0]);
    // a face with no joint at all
    let lone = face_cracks(1, &[], &[], &[], &[], 0.1);
    assert_eq!(lone.damage, vec![0.0]);
    assert!(lone.damage_type[0].is_nan());
    assert_eq!(lone.broken, vec![0]);
}
