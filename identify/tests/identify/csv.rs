//! The CSV reader: units, BOM, CRLF, irregular steps, and every refusal naming its line.

use crate::common;

use hilrig_identify::{IdentifyError, IdentifyOptions, Record, identify};

fn parse(text: &str) -> Result<Record, IdentifyError> {
    Record::from_csv_str(text, "test.csv")
}

fn refused(text: &str) -> String {
    let e = parse(text).expect_err("should be refused").to_string();
    assert!(e.starts_with("test.csv: "), "{e}");
    e
}

#[test]
fn bom_crlf_kmh_rpm_and_irregular_steps() {
    let text = "\u{feff}# a comment\r\ntime [s];speed [km/h];shaft_speed_front [rpm];note\r\n\
                0;36;0;a\r\n0.1;37.8;95.5;b\r\n\r\n0.25;39.6;100;c\r\n0.3;41.4;-1;d\r\n";
    let r = parse(text).unwrap();
    assert_eq!(r.time_s, vec![0.0, 0.1, 0.25, 0.3]);
    for (v, kmh) in r.speed_mps.iter().zip([36.0, 37.8, 39.6, 41.4]) {
        assert!((v - kmh / 3.6).abs() < 1e-12);
    }
    let w = r.axle("front").unwrap().shaft_speed_radps.as_ref().unwrap();
    assert!((w[2] - 100.0 * std::f64::consts::PI / 30.0).abs() < 1e-12);
    assert!(r.axle("front").unwrap().shaft_torque_nm.is_none());
    assert!(r.grade.is_none());
    // Irregular steps resample linearly onto the model grid.
    let g = r.resample(0.05).unwrap();
    assert_eq!(g.len(), 7);
    assert!((g.speed_mps[3] - (10.5 + (11.0 - 10.5) * (0.05 / 0.15))).abs() < 1e-12);
}

#[test]
fn speed_units_by_name_and_by_bracket() {
    let cases = [
        ("t,mph", 0.447_04),
        ("time_s,speed_mph", 0.447_04),
        ("time,speed [mph]", 0.447_04),
        ("time,m/s", 1.0),
        ("time,speed_mps", 1.0),
        ("time,v (m/s)", 1.0),
        ("Time [s],Speed [KM/H]", 1.0 / 3.6),
        ("time,kmh", 1.0 / 3.6),
        ("time,speed_kmh", 1.0 / 3.6),
        ("cycSecs,cycMps", 1.0),
    ];
    for (header, factor) in cases {
        let r =
            parse(&format!("{header}\n0,0\n1,10\n")).unwrap_or_else(|e| panic!("{header}: {e}"));
        assert!((r.speed_mps[1] - 10.0 * factor).abs() < 1e-12, "{header}");
    }
    let r = parse(
        "time [ms],speed [m/s],grade [%],shaft_speed_rear_radps,shaft_torque_rear [N·m]\n\
                   0,1,5,3,100\n10,2,5,6,120\n",
    )
    .unwrap();
    assert_eq!(r.time_s, vec![0.0, 0.01]);
    assert_eq!(r.grade, Some(vec![0.05, 0.05]));
    let rear = r.axle("rear").unwrap();
    assert_eq!(rear.shaft_speed_radps, Some(vec![3.0, 6.0]));
    assert_eq!(rear.shaft_torque_nm, Some(vec![100.0, 120.0]));
}

#[test]
fn a_gap_is_refused_naming_its_line() {
    // Steps of 0.1 s, then 0.6 s (6× the median) between lines 5 and 6.
    let e = refused("time,speed_mps\n0,1\n0.1,1\n0.2,1\n0.3,1\n0.9,1\n1.0,1\n1.1,1\n");
    assert!(
        e.contains("line 6: after the data line 5, a gap of 0.6 s"),
        "{e}"
    );
    // More than 2 s is a gap whatever the median.
    let e = refused("time,speed_mps\n0,1\n2.5,1\n5,1\n7.5,1\n");
    assert!(e.contains("line 3:") && e.contains("gap"), "{e}");
}

#[test]
fn bad_lines_are_refused_naming_their_line() {
    let e = refused("time,speed_mps\n0,1\n0.1,1\n0.1,1\n");
    assert!(e.contains("line 4:") && e.contains("not after"), "{e}");
    let e = refused("time,speed_mps\n0,1\n0.2,1\n0.1,1\n");
    assert!(e.contains("line 4:") && e.contains("increase"), "{e}");
    let e = refused("time,speed_mps\n0,1\n0.1,fast\n");
    assert!(
        e.contains("line 3:") && e.contains("\"fast\"") && e.contains("speed_mps"),
        "{e}"
    );
    let e = refused("time,speed_mps\n0,1\n0.1,\n");
    assert!(e.contains("line 3:") && e.contains("not a number"), "{e}");
    let e = refused("time,speed_mps\n0,1\n0.1\n");
    assert!(e.contains("line 3:") && e.contains("fields"), "{e}");
    let e = refused("time,speed_mps\n0,1\n0.1,inf\n");
    assert!(e.contains("line 3:") && e.contains("not finite"), "{e}");
    let e = refused("time,speed [km/h]\n0,1\n0.1,-3\n");
    assert!(e.contains("line 3:") && e.contains("negative"), "{e}");
    let e = refused("time,speed_mps\n0,1\n");
    assert!(e.contains("at least 2 data lines"), "{e}");
    let e = refused("");
    assert!(e.contains("no header"), "{e}");
}

#[test]
fn bad_headers_are_refused_naming_the_column() {
    let e = refused("time,rpm\n0,1\n1,2\n");
    assert!(
        e.contains("line 1:") && e.contains("no speed column"),
        "{e}"
    );
    let e = refused("speed_mps\n1\n2\n");
    assert!(e.contains("no time column"), "{e}");
    let e = refused("# exported\ntime,speed [knots]\n0,1\n1,2\n");
    assert!(
        e.contains("line 2, column 2 (\"speed [knots]\")") && e.contains("unknown speed unit"),
        "{e}"
    );
    let e = refused("time,speed\n0,1\n1,2\n");
    assert!(e.contains("column 2") && e.contains("needs a unit"), "{e}");
    let e = refused("time [h],speed_mps\n0,1\n1,2\n");
    assert!(
        e.contains("column 1") && e.contains("unknown time unit"),
        "{e}"
    );
    let e = refused("time,speed_mps,shaft_speed_front [deg/s]\n0,1,1\n1,2,2\n");
    assert!(
        e.contains("column 3") && e.contains("unknown shaft speed unit"),
        "{e}"
    );
    let e = refused("time,speed_mps,shaft_speed_front\n0,1,1\n1,2,2\n");
    assert!(e.contains("column 3") && e.contains("needs a unit"), "{e}");
    let e = refused("time,speed_mps,shaft_torque_front [lbf·ft]\n0,1,1\n1,2,2\n");
    assert!(e.contains("unknown shaft torque unit"), "{e}");
    let e = refused("time,speed_mps,mph\n0,1,1\n1,2,2\n");
    assert!(
        e.contains("column 3") && e.contains("same signal as column 2"),
        "{e}"
    );
    let e = refused("time,speed_kmh [m/s]\n0,1\n1,2\n");
    assert!(e.contains("one speed unit and the brackets another"), "{e}");
}

#[test]
fn files_and_axles_are_named() {
    let missing = std::path::Path::new("/nonexistent/record.csv");
    let e = Record::from_csv_file(missing).unwrap_err().to_string();
    assert!(e.contains("/nonexistent/record.csv"), "{e}");
    // An axle the rig does not have is refused by the identification, naming it.
    let rig = common::awd_car();
    let r = parse("time,speed_mps,shaft_speed_middle [rad/s]\n0,10,272\n0.5,10,272\n1,10,272\n")
        .unwrap();
    let e = identify(&rig, &r, &IdentifyOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("middle") && e.contains("front, rear"), "{e}");
}

/// A simulated record written as CSV (km/h and rpm, 1 kHz, 10 s) and read back identifies as
/// the record in memory does (to the CSV's printed precision).
#[test]
fn a_written_record_reads_back_and_identifies_alike() {
    let rig = common::awd_car();
    let truth = common::simulate(&rig, 10.0, 8.0, common::peak_split);
    let mut text =
        String::from("time [s],speed [km/h],shaft_speed_front [rpm],shaft_speed_rear [rpm]\r\n");
    let f = truth
        .axle("front")
        .unwrap()
        .shaft_speed_radps
        .as_ref()
        .unwrap();
    let r = truth
        .axle("rear")
        .unwrap()
        .shaft_speed_radps
        .as_ref()
        .unwrap();
    let rpm = 30.0 / std::f64::consts::PI;
    for k in 0..truth.len() {
        text.push_str(&format!(
            "{},{},{},{}\r\n",
            truth.time_s[k],
            truth.speed_mps[k] * 3.6,
            f[k] * rpm,
            r[k] * rpm
        ));
    }
    let dir = std::env::temp_dir().join(format!("hilrig-identify-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("record.csv");
    std::fs::write(&path, text).unwrap();
    let read = Record::from_csv_file(&path).unwrap();
    let mut memory = truth.clone();
    for a in &mut memory.axles {
        a.shaft_torque_nm = None;
    }
    let a = identify(&rig, &read, &IdentifyOptions::default()).unwrap();
    let b = identify(&rig, &memory, &IdentifyOptions::default()).unwrap();
    for (x, y) in a.axles.iter().zip(&b.axles) {
        let d = x
            .shaft_torque_nm
            .iter()
            .zip(&y.shaft_torque_nm)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        assert!(d < 1e-6, "{}: {d}", x.id);
    }
    // And the writer: a header with units, one row per step.
    let out = a.write_csv(&dir).unwrap();
    let written = std::fs::read_to_string(&out).unwrap();
    let header = written.lines().next().unwrap();
    assert!(
        header
            .starts_with("time [s],record speed [m/s],model speed [m/s],front shaft_torque [N·m]"),
        "{header}"
    );
    assert!(
        header.contains("rear record shaft_speed [rad/s]") && header.contains("rear fz [N]"),
        "{header}"
    );
    assert_eq!(written.lines().count(), a.time_s.len() + 1);
    let _ = std::fs::remove_dir_all(&dir);
}
