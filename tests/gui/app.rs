//! The desktop app driven headless by egui_kittest: simulator source, a policy, the overlay
//! moving, the emergency stop (button and Space) and that no action follows it, a LeRobot ACT
//! checkpoint folder as the policy, and the camera calibration tool driven by clicks on the live
//! image.
#![allow(clippy::unwrap_used)]

use crate::steps::step_until;

use eframe::egui;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;
use pfp_deploy::RunState;
use pfp_gui::calibration::{
    CALIBRATE_LABEL, CLUTTER_LABEL, CLUTTER_RANGE, CUBE_EDGE_LABEL, MAKE_DOMAIN_LABEL,
};
use pfp_gui::overlay::{Mark, MarkKind};
use pfp_gui::view::CAMERA_IMAGE_LABEL;
use pfp_gui::{ESTOP_LABEL, POLICY_LABEL, PfpApp, Settings};

fn harness(policy: &str) -> Harness<'static, PfpApp> {
    let settings = Settings {
        policy: policy.to_string(),
        frame_side: 96,
        ..Settings::default()
    };
    Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_eframe(move |_cc| PfpApp::new(settings))
}

fn mark(marks: &[Mark], kind: MarkKind) -> Mark {
    *marks.iter().find(|m| m.kind == kind).unwrap()
}

/// After the emergency stop took effect, time passes and no further action is applied.
fn assert_no_action_after_estop(h: &mut Harness<'_, PfpApp>) {
    step_until(h, "the emergency stop", |a| {
        a.snapshot().state == RunState::EmergencyStopped
    });
    let at_stop = h.state().snapshot().estop_actions.unwrap();
    let tick = h.state().snapshot().tick;
    step_until(h, "ten more control ticks", |a| {
        a.snapshot().tick >= tick + 10
    });
    let s = h.state().snapshot();
    assert_eq!(s.state, RunState::EmergencyStopped);
    assert_eq!(
        s.actions_applied, at_stop,
        "an action was applied after the e-stop"
    );
}

#[test]
fn oracle_on_the_simulator_moves_the_overlay_and_the_button_stops_it() {
    let mut h = harness(&Settings::default().policy);
    h.get_by_label(POLICY_LABEL)
        .set_text_value_accesskit("oracle");
    h.run_ok();
    assert_eq!(h.state().settings.policy, "oracle");
    h.get_by_label("Start").click();
    h.run_ok();
    step_until(&mut h, "a few actions", |a| {
        a.snapshot().actions_applied >= 3
    });
    let first = h.state().marks();
    for kind in [
        MarkKind::TrueCube,
        MarkKind::TrueTarget,
        MarkKind::PredictedCube,
    ] {
        let m = mark(&first, kind);
        assert!(
            m.at_px.iter().all(|v| (0.0..96.0).contains(v)),
            "{m:?} is off the frame"
        );
    }
    let steps = h.state().snapshot().actions_applied;
    step_until(&mut h, "the arm to move", |a| {
        a.snapshot().actions_applied >= steps + 20
    });
    let later = h.state().marks();
    let (a, b) = (
        mark(&first, MarkKind::EeToCube),
        mark(&later, MarkKind::EeToCube),
    );
    let moved = (a.to_px.unwrap()[0] - b.to_px.unwrap()[0])
        .hypot(a.to_px.unwrap()[1] - b.to_px.unwrap()[1]);
    assert!(moved > 1.0, "the gripper mark moved only {moved:.2} px");

    h.get_by_label(ESTOP_LABEL).click();
    h.run_ok();
    assert_no_action_after_estop(&mut h);
    // Start does not clear an emergency stop; Reset does.
    h.get_by_label("Start").click();
    h.run_ok();
    step_until(&mut h, "the refusal", |a| a.error().is_some());
    assert!(h.state().error().unwrap().contains("Reset"));
    assert_eq!(h.state().snapshot().state, RunState::EmergencyStopped);
    // Nor does a Start with changed settings (which would otherwise open a new loop).
    h.state_mut().settings.seed = 7;
    h.get_by_label("Start").click();
    h.run_ok();
    assert_no_action_after_estop(&mut h);
    h.get_by_label("Reset").click();
    h.run_ok();
    step_until(&mut h, "the reset", |a| {
        a.snapshot().state == RunState::Stopped
    });
    assert_eq!(h.state().snapshot().estop_actions, None);
}

#[test]
fn space_is_an_emergency_stop_for_a_learned_model() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("random.onnx");
    let net = pfp_net::Model {
        params: pfp_net::Params::init(pfp_net::Arch::Pfp, 0),
        norm: pfp_net::Normalizer::identity(),
        info: String::new(),
    };
    std::fs::write(&model, pfp_onnx::export(&net)).unwrap();
    let mut h = harness(model.to_str().unwrap());
    h.get_by_label("Start").click();
    h.run_ok();
    assert_eq!(h.state().error(), None);
    step_until(&mut h, "a few actions", |a| {
        a.snapshot().actions_applied >= 3
    });
    let s = h.state().snapshot();
    assert!(s.predicted.is_some() && s.inference_ms.is_some());
    assert!(
        h.state()
            .marks()
            .iter()
            .any(|m| m.kind == MarkKind::PredictedCube)
    );
    h.key_press(egui::Key::Space);
    h.run_ok();
    assert_no_action_after_estop(&mut h);
}

/// A LeRobot ACT checkpoint folder typed as the policy runs, shows no predicted state (it has
/// none), and stops on Space like any policy.
#[test]
fn a_lerobot_act_folder_runs_without_a_state_overlay_and_stops_on_space() {
    let dir = tempfile::tempdir().unwrap();
    let mut f = pfp_act::fixture::Fixture::tiny();
    f.action_mean = vec![10.0, 0.0, 0.0, 0.0, 0.0, 100.0];
    f.write(dir.path()).unwrap();
    // Goals within ±100 fit LeRobot's degrees and its range units alike: say which.
    pfp_act::fixture::Fixture::write_units(dir.path(), "degrees", "percent").unwrap();
    let mut h = harness(dir.path().to_str().unwrap());
    h.get_by_label("Start").click();
    h.run_ok();
    assert_eq!(h.state().error(), None);
    step_until(&mut h, "a few actions", |a| {
        a.snapshot().actions_applied >= 5
    });
    assert!(h.state().snapshot().predicted.is_none());
    assert!(
        !h.state()
            .marks()
            .iter()
            .any(|m| m.kind == MarkKind::PredictedCube),
        "ACT predicts no cube"
    );
    h.key_press(egui::Key::Space);
    h.run_ok();
    assert_no_action_after_estop(&mut h);
}

#[test]
fn a_missing_model_is_shown_with_what_to_do() {
    let mut h = harness("no/such/model.onnx");
    h.get_by_label("Start").click();
    h.run_ok();
    let err = h.state().error().unwrap().to_string();
    assert!(
        err.contains("not found") && err.contains("pfp export"),
        "{err}"
    );
    h.get_by_label_contains("Error: model file");
}

/// Presses and releases the primary button at a screen position.
fn click_at(h: &mut Harness<'_, PfpApp>, pos: egui::Pos2) {
    h.event(egui::Event::PointerMoved(pos));
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: egui::Modifiers::NONE,
        });
        h.run_ok();
    }
}

#[test]
fn the_camera_is_calibrated_by_clicking_known_points_on_the_live_image() {
    let mut h = harness("oracle");
    h.get_by_label("Start").click();
    h.run_ok();
    step_until(&mut h, "a frame", |a| a.snapshot().camera.is_some());
    h.get_by_label("Pause").click();
    h.get_by_label(CALIBRATE_LABEL).click();
    h.run_ok();
    let snap = h.state().snapshot().clone();
    let (camera, frame) = (snap.camera.unwrap(), snap.frame.unwrap());
    let rect = h.get_by_label(CAMERA_IMAGE_LABEL).rect();
    let points = h.state().calibration.as_ref().unwrap().points.clone();
    // Click where the simulator's own camera sees each point of the shipped target.
    for p in &points {
        let [u, v] = camera.project(p.world, frame.width, frame.height).unwrap();
        let pos = rect.min
            + egui::vec2(
                (u / f64::from(frame.width)) as f32 * rect.width(),
                (v / f64::from(frame.height)) as f32 * rect.height(),
            );
        click_at(&mut h, pos);
    }
    let tool = h.state().calibration.clone().unwrap();
    assert_eq!(tool.pairs().len(), points.len(), "not every click landed");
    h.get_by_label("Solve").click();
    h.run_ok();
    let fit = h.state().calibration.as_ref().unwrap().fit.clone().unwrap();
    // Clicks are screen points on a magnified 96-pixel frame: well under a frame pixel off.
    assert!(fit.rms_px < 0.5, "rms {} px", fit.rms_px);
    let held_out = [0.22, 0.0, 0.02];
    let [a, b] = [fit.camera, camera].map(|c| c.project(held_out, 96, 96).unwrap());
    assert!((a[0] - b[0]).hypot(a[1] - b[1]) < 1.0, "{a:?} vs {b:?}");
    let dir = tempfile::tempdir().unwrap();
    let pose = dir.path().join("camera.toml");
    h.state_mut().settings.hardware.camera_pose = pose.display().to_string();
    h.get_by_label("Save").click();
    h.run_ok();
    let saved = pfp_deploy::CameraPoseFile::load(&pose).unwrap();
    assert_eq!(saved.points.len(), points.len());

    // Saved: the tool offers a training domain from this view, written beside the pose,
    // with the cube's edge as measured (the check box starts at 30 mm, so 29–31 mm) and
    // distractors on its table.
    h.get_by_label(CUBE_EDGE_LABEL).click();
    h.get_by_label(CLUTTER_LABEL).click();
    h.run_ok();
    h.get_by_label(MAKE_DOMAIN_LABEL).click();
    h.run_ok();
    let tool = h.state().calibration.clone().unwrap();
    let made = tool.made.as_ref().expect("a domain was made");
    assert_eq!(made.file, dir.path().join("camera_domain.toml"));
    let domain = pfp_sim::Domain::load_file(&made.file).unwrap();
    assert_eq!(domain.camera.pos_m, made.desk.domain.camera.pos_m);
    assert!(
        (domain.camera.pos_m[2] - 0.46).abs() < 0.05,
        "{:?}",
        domain.camera
    );
    let half = domain.cube_half_size_m;
    assert!(
        (half[0] - 0.0145).abs() < 1e-9 && (half[1] - 0.0155).abs() < 1e-9,
        "{half:?}"
    );
    let realism = domain
        .realism
        .expect("the clutter check box sets the realism table");
    assert_eq!(realism.distractors, CLUTTER_RANGE);
    assert_eq!(made.desk.surfaces.len(), 3);
    assert_eq!(
        made.masks_rgb.len(),
        (made.width * made.height * 3) as usize
    );
    h.get_by_label_contains("table:");
    h.get_by_label("cube edge 29.0–31.0 mm, mass 40–60 g");
}
