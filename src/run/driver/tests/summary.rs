//! The summary arithmetic on synthetic series: the modulus, the peak, the initiation, the
//! Brazilian strength, the post-peak rule, `summary.json`.

use super::*;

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
            hydrostatic_end: None,
            first_breaks: &[],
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
            hydrostatic_end: None,
            first_breaks: &[],
        },
    );
    let v2 = serde_json::to_value(&s2).expect("json");
    assert!(v2["tensile_strength_pa"].is_null());
    assert_eq!(v2["stop_reason"], "end_time");
}

/// A synthetic confined test: p_c = 10 MPa held, the deviatoric stress q rising 0.1 MPa a
/// sample to its peak at 100 MPa. Axial strain q / E; lateral strain -nu q / E - a (q -
/// q0)^2 past the crack onset q0 = 40 MPa (cracks opening), a = 2e-19 Pa^-2, with E =
/// 50 GPa and nu = 0.2. By hand:
/// - crack damage, where d(axial + lateral) / dq = (1 - nu) / E - 2 a (q - q0) = 0:
///   q = q0 + (1 - nu) / (2 a E) = 40 + 40 = 80 MPa;
/// - crack initiation by the lateral strain response: the chord from q = 0 to the
///   crack damage point has the slope l(80 MPa) / 80 MPa = (-3.2e-4 - 3.2e-4) / 8e7 =
///   -8e-12 Pa^-1, and the curve's slope -nu / E - 2 a (q - q0) meets it at
///   q - q0 = 4e-12 / 4e-19 = 10 MPa: q = 50 MPa (the method's tangent point lies above
///   the true onset at 40, as Nicksiar & Martin note of it).
#[test]
fn the_confined_reading_finds_crack_damage_and_initiation_by_hand() {
    let (e, nu, a, q0, p_c) = (50e9, 0.2, 2e-19, 40e6, 10e6);
    let series: Vec<SeriesRow> = (0..=1000)
        .map(|i| {
            let q = i as f64 * 1e5;
            let ax = q / e;
            let lat = -nu * q / e - a * (q - q0).max(0.0).powi(2);
            SeriesRow {
                time: i as f64 * 1e-6,
                // joints soften from the crack onset on
                damaged_joints: if q > q0 { i } else { 0 },
                axial_strain: ax,
                axial_stress: q + p_c,
                confining_pressure: p_c,
                lateral_strain: lat,
                volumetric_strain: ax + lat,
                ..SeriesRow::default()
            }
        })
        .collect();
    let c = confined_test(&series, Some(0.0), &[]);
    assert_eq!(c.confining_pressure_pa, p_c);
    assert_eq!(c.peak_deviatoric_stress_pa, 100e6);
    assert_eq!(c.axial_stress_at_deviatoric_peak_pa, 110e6);
    let cd = c.crack_damage_stress_pa.expect("crack damage");
    assert!((cd - 80e6).abs() <= 1e5, "{cd:e}");
    let ci = c.crack_initiation_stress_pa.expect("crack initiation");
    assert!((ci - 50e6).abs() <= 1e5, "{ci:e}");
    assert!(c.first_break_stress_pa.is_none() && c.first_breaks.is_empty());
    assert_eq!(c.first_damage_stress_pa, Some(40.1e6));
    // the same reversal with no joint damaged before it is no crack damage (a model
    // that breaks only at its peak), and then no crack initiation either
    let undamaged: Vec<SeriesRow> = series
        .iter()
        .map(|r| SeriesRow {
            damaged_joints: 0,
            ..*r
        })
        .collect();
    let c = confined_test(&undamaged, Some(0.0), &[]);
    assert!(c.crack_damage_stress_pa.is_none() && c.crack_initiation_stress_pa.is_none());
    assert!(c.first_damage_stress_pa.is_none());
    // joints damaged only from 60 MPa on: crack damage stays (80 MPa), but the lateral
    // strain response's point (50 MPa) lies before any damage: no crack initiation
    let late: Vec<SeriesRow> = series
        .iter()
        .map(|r| SeriesRow {
            damaged_joints: usize::from(r.deviatoric_stress() >= 60e6),
            ..*r
        })
        .collect();
    let c = confined_test(&late, Some(0.0), &[]);
    assert!(c.crack_damage_stress_pa.is_some() && c.crack_initiation_stress_pa.is_none());
    assert_eq!(c.first_damage_stress_pa, Some(60e6));
    // without a reversal before the peak (cracks that never open), neither is found
    let elastic: Vec<SeriesRow> = series
        .iter()
        .map(|r| SeriesRow {
            lateral_strain: -nu * r.axial_strain,
            volumetric_strain: (1.0 - nu) * r.axial_strain,
            ..*r
        })
        .collect();
    let c = confined_test(&elastic, Some(0.0), &[]);
    assert!(c.crack_damage_stress_pa.is_none() && c.crack_initiation_stress_pa.is_none());
    // nor with the strains not measured (a series from before the lateral gauge)
    let unmeasured: Vec<SeriesRow> = series
        .iter()
        .map(|r| SeriesRow {
            lateral_strain: f64::NAN,
            volumetric_strain: f64::NAN,
            ..*r
        })
        .collect();
    assert!(confined_test(&unmeasured, None, &[])
        .crack_damage_stress_pa
        .is_none());
}

/// The post-peak rule counts the deviatoric stress: a confined series whose axial stress
/// never falls below half its peak (it keeps p_c = 50 MPa) still stops once the
/// deviatoric stress has.
#[test]
fn the_post_peak_rule_counts_the_deviatoric_stress() {
    let p_c = 50e6;
    let mut d = PostPeakDetector::new(Some(0.5), 0.0);
    let mut fired = None;
    for i in 0..=300 {
        let q = if i <= 100 {
            i as f64 * 1e6
        } else {
            (200 - i).max(0) as f64 * 1e6
        };
        let r = SeriesRow {
            time: i as f64 * 1e-6,
            axial_strain: i as f64 * 1e-5,
            axial_stress: q + p_c,
            confining_pressure: p_c,
            broken_shear: usize::from(i > 100),
            ..SeriesRow::default()
        };
        if d.observe(&r) && fired.is_none() {
            fired = Some(i);
        }
    }
    // q = 100 MPa at i = 100; below 50 MPa from i = 151 on (axial stress 99 MPa there)
    assert_eq!(fired, Some(151));
    assert_eq!(d.peak().map(|p| p.stress), Some(100e6));
}
