//! The new config keys: `[[bogie]]`, `[road] grade_profile`, `[[road.friction]]`,
//! `[vehicle] road_load_epa` / `road_load_wltp` and `[driver] pedal_profile` — what they
//! resolve to, and that every error names its key.

use hilrig_config::{BUILTIN_RIGS, ConfigErrors, CycleSpec, Rig, parse};
use hilrig_model::{RoadLoad, TandemBogie, Vehicle, ZoneFriction};
use std::path::PathBuf;

fn builtin(name: &str) -> String {
    BUILTIN_RIGS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| t.to_string())
        .unwrap()
}

fn car() -> String {
    builtin("awd-car")
}

fn truck() -> String {
    builtin("truck-6x6")
}

/// The car on a cycle without grade (so a grade profile is allowed).
fn flat_car() -> String {
    car().replace("builtin:hilrig-default", "builtin:accel-brake")
}

/// The car with its physical road-load keys removed.
fn car_without_road_load() -> String {
    car()
        .replace(
            "cd_a_m2 = 0.62           # drag coefficient × frontal area\n",
            "",
        )
        .replace("air_density_kgpm3 = 1.2\n", "")
        .replace("rolling_coeff = 0.009\n", "")
}

fn ok(text: &str) -> Rig {
    parse(text, "test.toml", None).unwrap_or_else(|e| panic!("{e}"))
}

fn err(text: &str) -> ConfigErrors {
    parse(text, "test.toml", None).expect_err("must be refused")
}

fn err_in(text: &str, dir: &std::path::Path) -> ConfigErrors {
    parse(text, "test.toml", Some(dir)).expect_err("must be refused")
}

/// Asserts one of the errors has `key` and mentions every word of `words`.
fn assert_key(errors: &ConfigErrors, key: &str, words: &[&str]) {
    let hit = errors
        .0
        .iter()
        .any(|e| e.key == key && words.iter().all(|w| e.reason.contains(w)));
    assert!(hit, "no error at {key} mentioning {words:?}: {errors}");
    assert!(errors.to_string().contains("test.toml: "), "names the file");
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hilrig-config-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Inserts `extra` (TOML tables) before the `[driver]` section.
fn with_tables(base: &str, extra: &str) -> String {
    base.replace("[driver]", &format!("{extra}\n[driver]"))
}

#[test]
fn bogie_joins_two_axles_and_splits_their_load() {
    let rig = ok(&with_tables(
        &truck(),
        "[[bogie]]\naxles = [\"middle\", \"rear\"]\n",
    ));
    assert_eq!(rig.vehicle.bogies, vec![TandemBogie { axles: [1, 2] }]);
    let v = Vehicle::new(rig.vehicle.clone(), 0.0).unwrap();
    let mut loads = [0.0; 3];
    v.normal_loads(1.0, 0.0, 0.1, &mut loads);
    assert_eq!(loads[1], loads[2]);
    // Without the key the truck has no bogie.
    assert!(ok(&truck()).vehicle.bogies.is_empty());
}

#[test]
fn bogie_errors_name_the_key() {
    let e = err(&with_tables(&truck(), "[[bogie]]\naxles = [\"middle\"]\n"));
    assert_key(&e, "bogie[0].axles", &["exactly 2"]);
    let e = err(&with_tables(
        &truck(),
        "[[bogie]]\naxles = [\"middle\", \"reer\"]\n",
    ));
    assert_key(&e, "bogie[0].axles", &["reer"]);
    let e = err(&with_tables(
        &truck(),
        "[[bogie]]\naxles = [\"rear\", \"rear\"]\n",
    ));
    assert_key(&e, "bogie[0].axles", &["twice"]);
    let e = err(&with_tables(
        &truck(),
        "[[bogie]]\naxles = [\"front\", \"rear\"]\n",
    ));
    assert_key(&e, "bogie[0].axles", &["neighbours"]);
    let e = err(&with_tables(
        &car(),
        "[[bogie]]\naxles = [\"front\", \"rear\"]\n",
    ));
    assert_key(&e, "bogie[0].axles", &["3 or more"]);
    let e = err(&with_tables(
        &truck(),
        "[[bogie]]\naxels = [\"middle\", \"rear\"]\n",
    ));
    assert!(e.to_string().contains("axels"), "{e}");
}

#[test]
fn epa_and_wltp_road_load_convert_exactly() {
    let text = car_without_road_load().replace(
        "cg_height_m = 0.55\n",
        "cg_height_m = 0.55\nroad_load_epa = { a_lbf = 30.0, b_lbf_per_mph = 0.25, c_lbf_per_mph2 = 0.019 }\n",
    );
    let rig = ok(&text);
    let RoadLoad::Coastdown {
        a_n,
        b_n_per_mps,
        c_n_per_mps2,
    } = rig.vehicle.road_load
    else {
        panic!("{:?}", rig.vehicle.road_load)
    };
    assert_eq!(a_n, 30.0 * 4.4482216152605);
    assert!((b_n_per_mps - 0.25 * 4.4482216152605 / 0.44704).abs() < 1e-12);
    assert!((c_n_per_mps2 - 0.019 * 4.4482216152605 / (0.44704 * 0.44704)).abs() < 1e-12);
    // The driver's feed-forward uses the same road load.
    assert_eq!(rig.driver.params.road_load, rig.vehicle.road_load);

    let text = car_without_road_load().replace(
        "cg_height_m = 0.55\n",
        "cg_height_m = 0.55\nroad_load_wltp = { f0_n = 140, f1_n_per_kmh = 0.9, f2_n_per_kmh2 = 0.032 }\n",
    );
    assert_eq!(
        ok(&text).vehicle.road_load,
        RoadLoad::from_wltp(140.0, 0.9, 0.032)
    );
}

#[test]
fn road_load_errors_name_the_key() {
    let epa = "road_load_epa = { a_lbf = 30.0, b_lbf_per_mph = 0.25, c_lbf_per_mph2 = 0.019 }\n";
    let wltp = "road_load_wltp = { f0_n = 140, f1_n_per_kmh = 0.9, f2_n_per_kmh2 = 0.032 }\n";
    let si = "road_load = { a_n = 140, b_n_per_mps = 2, c_n_per_mps2 = 0.4 }\n";
    let vehicle = |keys: &str| {
        car_without_road_load().replace(
            "cg_height_m = 0.55\n",
            &format!("cg_height_m = 0.55\n{keys}"),
        )
    };
    let e = err(&vehicle(&format!("{si}{epa}")));
    assert_key(&e, "vehicle.road_load_epa", &["once"]);
    let e = err(&vehicle(&format!("{epa}{wltp}")));
    assert_key(&e, "vehicle.road_load_wltp", &["once"]);
    // With the physical keys still there.
    let e = err(&car().replace(
        "cg_height_m = 0.55\n",
        &format!("cg_height_m = 0.55\n{epa}"),
    ));
    assert_key(&e, "vehicle.road_load_epa", &["cd_a_m2"]);
    let e = err(&vehicle(&epa.replace("a_lbf = 30.0", "a_lbf = -3.0")));
    assert_key(&e, "vehicle.road_load_epa.a_lbf", &["-3"]);
    let e = err(&vehicle(&wltp.replace("f2_n_per_kmh2", "f2_n_per_kmh")));
    assert!(e.to_string().contains("f2_n_per_kmh"), "{e}");
}

#[test]
fn friction_zones_resolve_into_the_route() {
    let rig = ok(&with_tables(
        &car(),
        "[[road.friction]]\nfrom_m = 100\nto_m = 150\nscale = 0.2\n\n\
         [[road.friction]]\nfrom_m = 20\nto_m = 40.5\nsurface = \"ice\"\n",
    ));
    let zones = rig.route.zones();
    assert_eq!(zones.len(), 2);
    assert_eq!((zones[0].from_m, zones[0].to_m), (20.0, 40.5)); // sorted
    assert_eq!(zones[0].friction, ZoneFriction::surface("ice").unwrap());
    assert_eq!(zones[1].friction, ZoneFriction::Scale(0.2));
    assert_eq!(rig.route.friction_scale_at(120.0, 1.17), 0.2);
    assert_eq!(rig.route.friction_scale_at(99.0, 1.17), 1.0);
    assert!(!rig.route.has_grade_profile());
    // No [road]: a flat route.
    assert_eq!(ok(&car()).route, hilrig_model::Route::flat());
}

#[test]
fn friction_zone_errors_name_the_key() {
    let zone = |body: &str| with_tables(&car(), &format!("[[road.friction]]\n{body}\n"));
    let e = err(&zone(
        "from_m = 0\nto_m = 10\nscale = 0.2\nsurface = \"ice\"",
    ));
    assert_key(&e, "road.friction[0]", &["exactly one of scale"]);
    let e = err(&zone("from_m = 0\nto_m = 10"));
    assert_key(&e, "road.friction[0]", &["exactly one of scale"]);
    let e = err(&zone("from_m = 0\nto_m = 10\nsurface = \"gravel\""));
    assert_key(&e, "road.friction[0].surface", &["gravel", "ice"]);
    let e = err(&zone("from_m = 10\nto_m = 5\nscale = 0.2"));
    assert_key(&e, "road.friction[0].to_m", &["greater than from_m"]);
    let e = err(&zone("from_m = 0\nto_m = 10\nscale = 5"));
    assert_key(&e, "road.friction[0].scale", &["[0, 2]"]);
    let e = err(&with_tables(
        &car(),
        "[[road.friction]]\nfrom_m = 0\nto_m = 10\nscale = 0.2\n\
         [[road.friction]]\nfrom_m = 5\nto_m = 20\nscale = 0.5\n",
    ));
    assert_key(&e, "road.friction[1].from_m", &["overlap"]);
    let e = err(&zone("from = 0\nto_m = 10\nscale = 0.2"));
    assert!(
        e.to_string().contains("unknown field") && e.to_string().contains("from"),
        "{e}"
    );
}

#[test]
fn grade_profile_inline_and_csv() {
    let rig = ok(&with_tables(
        &flat_car(),
        "[road]\ngrade_profile = [[0, 0], [100, 0.05], [200, 0.05], [300, 0]]\n",
    ));
    assert!(rig.route.has_grade_profile());
    assert_eq!(rig.route.grade_at(50.0), Some(0.025));
    assert_eq!(rig.route.grade_at(250.0), Some(0.025));

    let dir = temp_dir("grade");
    std::fs::write(dir.join("hill.csv"), "distance_m,grade [%]\n0,0\n100,18\n").unwrap();
    let rig = parse(
        &with_tables(&flat_car(), "[road]\ngrade_profile = \"hill.csv\"\n"),
        "test.toml",
        Some(&dir),
    )
    .unwrap();
    assert!((rig.route.grade_at(50.0).unwrap() - 0.09).abs() < 1e-12);
    std::fs::write(dir.join("bad.csv"), "distance_m,grade\n0,0\n10,steep\n").unwrap();
    let e = err_in(
        &with_tables(&flat_car(), "[road]\ngrade_profile = \"bad.csv\"\n"),
        &dir,
    );
    assert_key(&e, "road.grade_profile", &["line 3"]);
    let e = err_in(
        &with_tables(&flat_car(), "[road]\ngrade_profile = \"missing.csv\"\n"),
        &dir,
    );
    assert_key(&e, "road.grade_profile", &["cannot read", "missing.csv"]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn grade_profile_errors_name_the_key() {
    let road =
        |profile: &str| with_tables(&flat_car(), &format!("[road]\ngrade_profile = {profile}\n"));
    let e = err(&road("[[0, 0], [100]]"));
    assert_key(&e, "road.grade_profile[1]", &["[distance_m, grade]"]);
    let e = err(&road("[[0, 0], [0, 0.1]]"));
    assert_key(&e, "road.grade_profile[1]", &["increasing"]);
    let e = err(&road("[[0, 3.0]]"));
    assert_key(&e, "road.grade_profile[0]", &["±1"]);
    let e = err(&road("[]"));
    assert_key(&e, "road.grade_profile", &["at least one"]);
    let e = err(&road("0.05"));
    assert_key(&e, "road.grade_profile", &["CSV path or a table"]);
    // The default cycle has its own grade: two grade sources are refused.
    let e = err(&with_tables(&car(), "[road]\ngrade_profile = [[0, 0.1]]\n"));
    assert_key(&e, "road.grade_profile", &["builtin:hilrig-default", "own"]);
}

#[test]
fn pedal_profile_inline_and_csv() {
    let text = car().replace(
        "cycle = \"builtin:hilrig-default\"",
        "pedal_profile = [[0, 0, 0], [2, 1, 0], [10, 1, 0], [12, 0, 1], [15, 0, 1]]",
    );
    let rig = ok(&text);
    assert_eq!(rig.driver.cycle, CycleSpec::Coast);
    let mut spec = rig.driver.pedal_profile.clone().unwrap();
    assert_eq!(spec.label, "inline");
    assert_eq!(spec.profile.sample(1.0).accel, 0.5);
    assert_eq!(spec.profile.sample(13.0).brake, 1.0);
    assert_eq!(rig.run.duration_s, 15.0);

    let dir = temp_dir("pedal");
    std::fs::write(
        dir.join("launch.csv"),
        "time_s,pedal,brake\n0,0,0\n0.5,1,0\n8,1,0\n",
    )
    .unwrap();
    let text = car().replace(
        "cycle = \"builtin:hilrig-default\"",
        "pedal_profile = \"launch.csv\"",
    );
    let rig = parse(&text, "test.toml", Some(&dir)).unwrap();
    let spec = rig.driver.pedal_profile.unwrap();
    assert!(spec.label.ends_with("launch.csv"));
    assert_eq!(spec.profile.duration_s(), 8.0);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn pedal_profile_errors_name_the_key() {
    let driver = |line: &str| car().replace("cycle = \"builtin:hilrig-default\"", line);
    let e = err(&car().replace(
        "cycle = \"builtin:hilrig-default\"",
        "cycle = \"builtin:hilrig-default\"\npedal_profile = [[0, 0, 0], [1, 1, 0]]",
    ));
    assert_key(&e, "driver.pedal_profile", &["not both"]);
    let e = err(&driver("pedal_profile = [[0, 0, 0], [1, 1]]"));
    assert_key(&e, "driver.pedal_profile[1]", &["[time_s, pedal, brake]"]);
    let e = err(&driver("pedal_profile = [[0, 0, 0], [1, 0.5, 0.5]]"));
    assert_key(&e, "driver.pedal_profile", &["both pressed"]);
    let e = err(&driver("pedal_profile = [[0, 0, 0], [1, 1.5, 0]]"));
    assert_key(&e, "driver.pedal_profile", &["outside 0..1"]);
    let e = err(&driver("pedal_profile = \"nowhere.csv\""));
    assert_key(&e, "driver.pedal_profile", &["cannot read"]);
    let e = err(&driver("pedal_profile = 1"));
    assert_key(&e, "driver.pedal_profile", &["CSV path or a table"]);
}
