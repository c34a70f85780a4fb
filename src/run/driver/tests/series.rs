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
                confining_pressure: 1e7 * x,
                lateral_strain: -3e-4 / 7.0 * x,
                volumetric_strain: 2e-3 / 3.0 * x,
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

/// A series.csv written before the confinement's four columns still reads: no confining
/// pressure, the deviatoric stress the axial one, the strains NaN (not measured).
#[test]
fn a_series_before_the_confinement_columns_reads() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("series.csv");
    let r = SeriesRow {
        confining_pressure: 5e6,
        lateral_strain: 1e-4,
        volumetric_strain: 2e-4,
        ..row(1.0, 2.0)
    };
    write_series_csv(&path, &[r]).expect("write");
    let cut: String = std::fs::read_to_string(&path)
        .expect("read")
        .lines()
        .map(|l| {
            l.split(',')
                .take(SERIES_COLUMNS_BEFORE_CONFINEMENT)
                .collect::<Vec<_>>()
                .join(",")
                + "\n"
        })
        .collect();
    std::fs::write(&path, cut).expect("write");
    let back = read_series_csv(&path).expect("parse");
    assert_eq!(back.len(), 1);
    assert_eq!(back[0].confining_pressure, 0.0);
    assert_eq!(back[0].deviatoric_stress(), back[0].axial_stress);
    assert!(back[0].lateral_strain.is_nan() && back[0].volumetric_strain.is_nan());
    assert_eq!(back[0].time, r.time);
    // a line of the wrong length is refused by name
    std::fs::write(&path, format!("{SERIES_HEADER}\n1,2,3\n")).expect("write");
    let err = read_series_csv(&path).expect_err("short line");
    assert!(err.to_string().contains("expected 28 fields"), "{err}");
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
