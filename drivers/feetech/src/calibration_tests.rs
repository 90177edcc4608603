#![allow(clippy::unwrap_used)]

use super::*;

const LEROBOT_FILE: &str = r#"{
    "shoulder_pan": {"id": 1, "drive_mode": 0, "homing_offset": -1434, "range_min": 758, "range_max": 3292},
    "shoulder_lift": {"id": 2, "drive_mode": 0, "homing_offset": 1023, "range_min": 811, "range_max": 3240},
    "elbow_flex": {"id": 3, "drive_mode": 0, "homing_offset": 1172, "range_min": 873, "range_max": 3099},
    "wrist_flex": {"id": 4, "drive_mode": 0, "homing_offset": 1048, "range_min": 894, "range_max": 3330},
    "wrist_roll": {"id": 5, "drive_mode": 0, "homing_offset": -977, "range_min": 0, "range_max": 4095},
    "gripper": {"id": 6, "drive_mode": 0, "homing_offset": 1103, "range_min": 2016, "range_max": 3429}
}"#;

fn parse(text: &str) -> Calibration {
    serde_json::from_str(text).unwrap()
}

#[test]
fn a_lerobot_file_loads_validates_and_round_trips() {
    let c = parse(LEROBOT_FILE);
    c.validate().unwrap();
    assert_eq!(c.motors["gripper"].range_max, 3429);
    let dir = std::env::temp_dir().join(format!("pfp-cal-{}", std::process::id()));
    let path = dir.join("follower.json");
    c.save(&path).unwrap();
    assert_eq!(Calibration::load(&path).unwrap(), c);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn other_motors_or_bad_numbers_are_rejected_with_the_reason() {
    let renamed = LEROBOT_FILE.replace("shoulder_pan", "waist");
    assert!(
        parse(&renamed)
            .validate()
            .unwrap_err()
            .to_string()
            .contains("unknown motor `waist`")
    );
    let wrong_id = LEROBOT_FILE.replace("\"id\": 6", "\"id\": 7");
    assert!(
        parse(&wrong_id)
            .validate()
            .unwrap_err()
            .to_string()
            .contains("`gripper` has id 7")
    );
    let inverted = LEROBOT_FILE.replace("\"range_min\": 2016", "\"range_min\": 3500");
    assert!(parse(&inverted).validate().is_err());
    let big_offset = LEROBOT_FILE.replace("-977", "2073");
    assert!(
        parse(&big_offset)
            .validate()
            .unwrap_err()
            .to_string()
            .contains("2073")
    );
}

#[test]
fn malformed_json_is_a_calibration_error() {
    let path = std::env::temp_dir().join(format!("pfp-bad-{}.json", std::process::id()));
    std::fs::write(&path, "{ not json").unwrap();
    let err = Calibration::load(&path).unwrap_err();
    assert!(matches!(err, Error::Calibration { .. }), "{err}");
    std::fs::remove_file(path).unwrap();
}

fn motor() -> MotorCalibration {
    MotorCalibration {
        id: 1,
        drive_mode: 0,
        homing_offset: 0,
        range_min: 1000,
        range_max: 3000,
    }
}

#[test]
fn normalization_matches_lerobot_formulas() {
    let m = motor();
    assert_eq!(m.normalize(1000, NormMode::RangeM100To100), -100.0);
    assert_eq!(m.normalize(2000, NormMode::RangeM100To100), 0.0);
    assert_eq!(m.normalize(5000, NormMode::RangeM100To100), 100.0);
    assert_eq!(m.normalize(1500, NormMode::Range0To100), 25.0);
    assert!((m.normalize(3000, NormMode::Degrees) - 1000.0 * 360.0 / 4095.0).abs() < 1e-9);
    let inverted = MotorCalibration { drive_mode: 1, ..m };
    assert_eq!(inverted.normalize(1000, NormMode::RangeM100To100), 100.0);
}

#[test]
fn unnormalize_inverts_and_stays_in_range() {
    let m = motor();
    for raw in [1000, 1234, 2000, 2999, 3000] {
        for mode in [
            NormMode::RangeM100To100,
            NormMode::Range0To100,
            NormMode::Degrees,
        ] {
            assert_eq!(m.unnormalize(m.normalize(raw, mode), mode), raw);
        }
    }
    assert_eq!(m.unnormalize(500.0, NormMode::RangeM100To100), 3000);
    assert_eq!(m.unnormalize(f64::NAN, NormMode::Degrees), 2000);
    assert_eq!(m.unnormalize(1e6, NormMode::Degrees), 3000);
}

#[test]
fn a_joint_that_was_not_moved_during_calibration_is_refused() {
    let mut c = parse(LEROBOT_FILE);
    let elbow = c.motors.get_mut("elbow_flex").unwrap();
    elbow.range_min = 2040;
    elbow.range_max = 2060;
    let err = c.validate().unwrap_err().to_string();
    assert!(
        err.contains("elbow_flex") && err.contains("20 ticks"),
        "{err}"
    );
}

#[test]
fn saving_over_a_file_keeps_the_old_one_as_a_backup_and_leaves_no_temporary() {
    let dir = std::env::temp_dir().join(format!("pfp-cal-bak-{}", std::process::id()));
    let path = dir.join("follower.json");
    let old = parse(LEROBOT_FILE);
    old.save(&path).unwrap();
    assert!(!backup_path(&path).exists(), "nothing replaced yet");
    let mut new = old.clone();
    new.motors.get_mut("gripper").unwrap().range_max = 3400;
    new.save(&path).unwrap();
    assert_eq!(Calibration::load(&path).unwrap(), new);
    assert_eq!(Calibration::load(&backup_path(&path)).unwrap(), old);
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
    std::fs::remove_dir_all(dir).unwrap();
}
