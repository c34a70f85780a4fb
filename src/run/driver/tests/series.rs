//! `series.csv`: the round trip, the flush after each row, an unwritable path.

use super::*;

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
