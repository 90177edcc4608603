//! The set-up's mesh decimation: budget, shape, determinism, and unchanged arm kinematics.

use std::path::{Path, PathBuf};

use mujoco_rs::prelude::*;
use pfp_sim::meshes::{MAX_FACES, decimate_file};

fn so101() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../third_party/so101")
}

#[test]
fn decimation_is_within_budget_keeps_the_shape_and_is_deterministic() {
    let dir = std::env::temp_dir().join(format!("pfp-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let input = so101().join("original/upper_arm_so101_v1.stl");
    let a = decimate_file(&input, &dir.join("a.stl")).expect("decimate");
    let b = decimate_file(&input, &dir.join("b.stl")).expect("decimate again");
    assert!(
        a.faces_before > 10 * MAX_FACES / 2 && a.faces_after <= MAX_FACES,
        "{a:?}"
    );
    for i in 0..3 {
        for k in 0..2 {
            assert!(
                (a.bbox_before[k][i] - a.bbox_after[k][i]).abs() < 0.002,
                "bounding box moved: {a:?}"
            );
        }
    }
    let bytes = |p: &str| std::fs::read(dir.join(p)).expect("read");
    assert_eq!(
        bytes("a.stl"),
        bytes("b.stl"),
        "same input, same output bytes"
    );
    assert_eq!(a, b);
    std::fs::remove_dir_all(&dir).ok();
}

fn fingertip_positions(meshdir: &str) -> Vec<[f64; 3]> {
    let file = so101().join(format!("fk-check-{meshdir}-{}.xml", std::process::id()));
    let xml = format!(
        r#"<mujoco><include file="so101_new_calib.xml"/><compiler meshdir="{meshdir}"/></mujoco>"#
    );
    std::fs::write(&file, xml).expect("write check model");
    let model = MjModel::from_xml(&file);
    std::fs::remove_file(&file).ok();
    let model = model.expect("load");
    let mut data = MjData::new(&model);
    let site = model.site("gripperframe").expect("site").id;
    let poses = [
        [0.0; 6],
        [0.5, -0.8, 0.9, 1.2, -1.0, 0.4],
        [-1.2, 1.0, -1.3, -0.7, 2.0, 1.5],
    ];
    poses
        .iter()
        .map(|q| {
            data.qpos_mut()[..6].copy_from_slice(q);
            data.forward();
            data.site_xpos()[site]
        })
        .collect()
}

#[test]
fn decimated_meshes_leave_the_kinematics_unchanged() {
    let original = fingertip_positions("original");
    let decimated = fingertip_positions("meshes");
    assert_eq!(original, decimated);
    assert!(original[0] != original[1], "the poses differ");
}
