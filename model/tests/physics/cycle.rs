//! Test 7: cycle CSV parsing (BOM, CRLF, header variants, units, errors with line numbers),
//! sampling, and the built-in cycles' promises.

use hilrig_model::{Cycle, CycleError};

fn speed_at(c: &mut Cycle, t: f64) -> f64 {
    c.sample(t).speed_mps
}

#[test]
fn fastsim_style_with_bom_and_crlf() {
    let text = "\u{feff}cycSecs,cycMps,cycGrade,cycRoadType\r\n0,0,0,0\r\n1,2.5,0.01,0\r\n3,2.5,0.02,0\r\n";
    let mut c = Cycle::from_csv_str(text).unwrap();
    assert_eq!(c.duration_s(), 3.0);
    let s = c.sample(0.5);
    assert!((s.speed_mps - 1.25).abs() < 1e-12);
    assert!((s.accel_mps2 - 2.5).abs() < 1e-12);
    assert!((s.grade - 0.005).abs() < 1e-12);
    assert!((c.sample(2.0).grade - 0.015).abs() < 1e-12);
}

#[test]
fn header_variants_and_units() {
    for (header, scale) in [
        ("time,speed_kmh", 1.0 / 3.6),
        ("Time_s,Speed_KPH", 1.0 / 3.6),
        ("t,kmh", 1.0 / 3.6),
        ("seconds,mps", 1.0),
        ("TIME [s],Speed [km/h]", 1.0 / 3.6),
        ("time (s),speed (m/s)", 1.0),
        ("time,speed [mph]", 0.44704),
        ("cycSecs,speed_mps", 1.0),
        ("\"time\",\"speed_kmh\"", 1.0 / 3.6),
    ] {
        let text = format!("{header}\n0,0\n10,36\n");
        let mut c = Cycle::from_csv_str(&text).unwrap_or_else(|e| panic!("{header}: {e}"));
        let v = speed_at(&mut c, 10.0);
        assert!((v - 36.0 * scale).abs() < 1e-12, "{header}: {v}");
    }
    // Semicolons, extra columns, grade in percent, comments and blank lines.
    let text = "# exported\nspeed [km/h];note;time;grade [%]\n0;a;0;0\n\n72;b;10;5\n";
    let mut c = Cycle::from_csv_str(text).unwrap();
    let s = c.sample(10.0);
    assert!((s.speed_mps - 20.0).abs() < 1e-12);
    assert!((s.grade - 0.05).abs() < 1e-12);
    // Tabs.
    let mut c = Cycle::from_csv_str("time\tspeed_mps\n0\t1\n2\t3\n").unwrap();
    assert!((speed_at(&mut c, 1.0) - 2.0).abs() < 1e-12);
}

#[test]
fn irregular_steps_and_sampling_edges() {
    let mut c = Cycle::from_points(vec![
        (0.0, 0.0, 0.0),
        (0.3, 3.0, 0.0),
        (5.0, 3.0, 0.1),
        (5.5, 0.0, 0.1),
    ])
    .unwrap();
    // At a point, the segment that starts there gives the accel (a launch is seen at once).
    assert!((c.sample(0.0).accel_mps2 - 10.0).abs() < 1e-12);
    assert!((c.sample(0.3).accel_mps2 - 0.0).abs() < 1e-12);
    assert!((c.sample(5.25).speed_mps - 1.5).abs() < 1e-12);
    // Past the end: last values, no acceleration; before the start: first values.
    let end = c.sample(100.0);
    assert_eq!((end.speed_mps, end.accel_mps2, end.grade), (0.0, 0.0, 0.1));
    assert_eq!(c.sample(-1.0).speed_mps, 0.0);
    // Going backwards in time works too (cursor moves back).
    assert!((c.sample(0.15).speed_mps - 1.5).abs() < 1e-12);
    assert!(c.sample(f64::NAN).speed_mps.is_finite());
}

#[test]
fn errors_name_the_line_and_reason() {
    let line_err = |text: &str| match Cycle::from_csv_str(text) {
        Err(CycleError::Line { line, reason }) => (line, reason),
        other => panic!("expected a line error, got {other:?}"),
    };
    let (line, reason) = line_err("time,speed_kmh\n0,0\n1,abc\n");
    assert_eq!(line, 3);
    assert!(reason.contains("not a number"), "{reason}");
    let (line, reason) = line_err("time,speed_kmh\n0,0\n1,5\n1,6\n");
    assert_eq!(line, 4);
    assert!(reason.contains("not increasing"), "{reason}");
    let (line, reason) = line_err("time,speed_kmh\n0,0\n\n2,-5\n");
    assert_eq!(line, 4);
    assert!(reason.contains("negative"), "{reason}");
    let (line, reason) = line_err("time,speed_kmh\n0,0\n1\n");
    assert_eq!(line, 3);
    assert!(reason.contains("fields"), "{reason}");
    let (line, _) = line_err("\u{feff}time,speed_kmh\r\n0,0\r\n1,NaN\r\n");
    assert_eq!(line, 3);
    match Cycle::from_csv_str("time,velocity\n0,0\n1,1\n") {
        Err(CycleError::MissingColumn {
            line: 1,
            column: "speed",
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    match Cycle::from_csv_str("speed_kmh,grade\n0,0\n") {
        Err(CycleError::MissingColumn { column: "time", .. }) => {}
        other => panic!("{other:?}"),
    }
    let e = Cycle::from_csv_str("time,speed_kmh\n0,0\n1,x\n").unwrap_err();
    assert!(e.to_string().starts_with("line 3:"), "{e}");
    assert_eq!(Cycle::from_csv_str(""), Err(CycleError::Empty));
    assert!(matches!(
        Cycle::from_csv_str("time,speed_kmh\n0,0\n"),
        Err(CycleError::TooFewPoints { count: 1 })
    ));
    assert!(matches!(
        Cycle::from_points(vec![(0.0, 0.0, 0.0), (1.0, -1.0, 0.0)]),
        Err(CycleError::Point { index: 1, .. })
    ));
}

#[test]
fn builtin_cycles_keep_their_promises() {
    for name in Cycle::BUILTIN_NAMES {
        let c = Cycle::builtin(name).unwrap();
        let pts: Vec<_> = c.points().collect();
        assert_eq!(pts[0], (0.0, 0.0, 0.0), "{name} starts at standstill");
        let last = pts[pts.len() - 1];
        assert_eq!(
            (last.1, last.2),
            (0.0, 0.0),
            "{name} ends stopped on the flat"
        );
        let vmax = pts.iter().map(|p| p.1).fold(0.0, f64::max);
        let gmax = pts.iter().map(|p| p.2.abs()).fold(0.0, f64::max);
        assert!(gmax <= 0.18 + 1e-12);
        // Grade ramps: never more than 3 %/s.
        for w in pts.windows(2) {
            assert!(
                (w[1].2 - w[0].2).abs() / (w[1].0 - w[0].0) <= 0.03 + 1e-12,
                "{name}"
            );
            // Accelerations a car can do: |a| ≤ 3 m/s².
            assert!((w[1].1 - w[0].1).abs() / (w[1].0 - w[0].0) <= 3.0, "{name}");
        }
        println!(
            "{name}: {:.0} s, vmax {:.1} km/h, max grade {gmax}",
            c.duration_s(),
            vmax * 3.6
        );
        match *name {
            "hilrig-default" => {
                assert!((vmax * 3.6 - 90.0).abs() < 1e-9);
                assert!((gmax - 0.18).abs() < 1e-12);
                assert!((150.0..=250.0).contains(&c.duration_s()));
                assert!(pts.iter().any(|p| p.2 > 0.17) && pts.iter().any(|p| p.2 < -0.17));
                // A few seconds of standstill at the end.
                let stop_t = pts.iter().rev().find(|p| p.1 > 0.0).unwrap().0;
                let stopped_at = pts.iter().find(|p| p.0 > stop_t).unwrap().0;
                assert!(c.duration_s() - stopped_at >= 3.0);
            }
            "accel-brake" => {
                assert!((vmax * 3.6 - 50.0).abs() < 1e-9);
                assert!((15.0..=25.0).contains(&c.duration_s()));
            }
            "hill-18" => {
                assert!((gmax - 0.18).abs() < 1e-12);
                assert!((30.0..=50.0).contains(&c.duration_s()));
            }
            "haul-18" => {
                assert!((gmax - 0.18).abs() < 1e-12);
                assert!(pts.iter().any(|p| p.2 < -0.17));
                assert!((vmax * 3.6 - 15.0).abs() < 1e-9);
                assert!((100.0..=130.0).contains(&c.duration_s()));
            }
            _ => unreachable!(),
        }
    }
    assert!(Cycle::builtin("nope").is_none());
}
