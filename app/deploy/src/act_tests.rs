//! A LeRobot-format ACT checkpoint (written by the test, zero weights: every chunk is the
//! action mean) drives the simulator through the deployment loop, on the control thread and
//! on the worker thread, natively and in ONNX Runtime, and each of its goals reaches the
//! simulator's joint goals.
#![allow(clippy::unwrap_used)]

use pfp_act::fixture::Fixture;

use super::tests::wait_for;
use super::*;
use crate::act_options::{ActChoice, ActEngine, ActInference, ActOptions, GripperUnits};
use crate::joint_units::UnitsFlag;
use crate::policy::PolicyChoice;

/// Arm goals the fixture's actions hold, degrees.
const GOAL_DEG: [f32; 5] = [20.0, -10.0, 15.0, 5.0, -30.0];

fn checkpoint(dir: &std::path::Path, ensemble: bool) {
    let mut f = Fixture::tiny();
    f.action_mean = GOAL_DEG.iter().copied().chain([100.0]).collect();
    if ensemble {
        f.n_action_steps = 1;
        f.temporal_ensemble_coeff = Some(0.01);
    }
    f.write(dir).unwrap();
}

fn run(
    dir: &std::path::Path,
    inference: ActInference,
    engine: ActEngine,
) -> std::sync::Arc<Snapshot> {
    let options = ActOptions {
        camera_map: vec![("observation.images.front".into(), OVERVIEW_CAMERA.into())],
        inference,
        gripper: GripperUnits::Percent,
        // The fixture's goals stay within ±100: either of LeRobot's units would fit.
        units: UnitsFlag::Degrees,
        engine,
        temporal_ensemble: None,
    };
    settle(dir, options).unwrap()
}

/// One simulator episode of the checkpoint in `dir`, until its goals settle (80 actions).
fn settle(dir: &std::path::Path, options: ActOptions) -> anyhow::Result<std::sync::Arc<Snapshot>> {
    let policy = PolicyChoice::Act(ActChoice {
        dir: dir.to_path_buf(),
        options,
    });
    let config = LoopConfig {
        hz: 100.0,
        autostart: true,
        episodes: Some(1),
        ..LoopConfig::default()
    };
    let handle = LoopHandle::spawn(
        SourceChoice::Sim(SimConfig::new("train", 0)),
        policy,
        config,
    )?;
    Ok(wait_for(&handle, "the goals to settle", |s| {
        s.error.is_some() || s.actions_applied >= 80
    }))
}

#[test]
fn an_act_checkpoint_moves_the_simulators_goals_to_its_actions() {
    for (ensemble, inference, engine) in [
        (false, ActInference::ControlThread, ActEngine::Native),
        (false, ActInference::Worker, ActEngine::Native),
        (true, ActInference::Worker, ActEngine::Native),
        // The same checkpoint exported at load and run by ONNX Runtime.
        (false, ActInference::ControlThread, ActEngine::Onnx),
    ] {
        let dir = tempfile::tempdir().unwrap();
        checkpoint(dir.path(), ensemble);
        let s = run(dir.path(), inference, engine);
        assert_eq!(s.error, None, "{inference:?}");
        for (j, want) in GOAL_DEG.iter().enumerate() {
            let got = s.joints.goal_rad[j].to_degrees();
            assert!(
                (got - f64::from(*want)).abs() < 0.5,
                "{inference:?}, ensemble {ensemble}: joint {j} goal {got:.2}° for {want}°"
            );
        }
        assert!(
            (s.joints.gripper_goal_rad - pfp_api::GRIPPER_OPEN_RAD).abs() < 1e-9,
            "100 % is open"
        );
    }
}

#[test]
fn a_camera_the_source_does_not_have_stops_the_loop_before_it_acts() {
    let dir = tempfile::tempdir().unwrap();
    checkpoint(dir.path(), false);
    let policy = PolicyChoice::Act(ActChoice {
        dir: dir.path().to_path_buf(),
        options: ActOptions {
            camera_map: vec![("observation.images.front".into(), "usb:0".into())],
            ..ActOptions::default()
        },
    });
    let err = LoopHandle::spawn(
        SourceChoice::Sim(SimConfig::new("train", 0)),
        policy,
        LoopConfig::default(),
    )
    .unwrap_err();
    assert!(
        format!("{err:#}").contains("only camera is `overview`"),
        "{err:#}"
    );
}

/// The simulator's goals for a checkpoint at `action` (six values) in `units`.
fn goals_for(action: &[f32], units: UnitsFlag, marker: Option<&str>) -> anyhow::Result<[f64; 5]> {
    let dir = tempfile::tempdir().unwrap();
    let mut f = Fixture::tiny();
    f.action_mean = action.to_vec();
    f.write(dir.path()).unwrap();
    if let Some(arm) = marker {
        Fixture::write_units(dir.path(), arm, "percent").unwrap();
    }
    let options = ActOptions {
        camera_map: vec![("observation.images.front".into(), OVERVIEW_CAMERA.into())],
        units,
        ..ActOptions::default()
    };
    let s = settle(dir.path(), options)?;
    if let Some(e) = &s.error {
        anyhow::bail!("{e}");
    }
    Ok(std::array::from_fn(|j| s.joints.goal_rad[j]))
}

#[test]
fn range_unit_checkpoints_are_read_over_each_joints_range_and_ambiguous_ones_refused() {
    // Range units: 40 % of shoulder_pan's half range, and so on (the simulator stands its
    // model's joint ranges in for a calibration).
    let norm = [40.0f32, -20.0, 30.0, 10.0, -50.0, 100.0];
    let goals = goals_for(&norm, UnitsFlag::RangeM100, None).unwrap();
    for j in 0..5 {
        let [lo, hi] = pfp_api::MODEL_RANGES_RAD[j];
        let want = f64::from(norm[j]) / 100.0 * (hi - lo) / 2.0;
        assert!(
            (goals[j] - want).abs() < 0.5f64.to_radians(),
            "joint {j}: {:.2}° for {:.2}°",
            goals[j].to_degrees(),
            want.to_degrees()
        );
    }
    // The same numbers without a word on their units: refused, naming the flag.
    let err = goals_for(&norm, UnitsFlag::Auto, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("--units"), "{err}");
    // A folder this project trained says degrees.
    let goals = goals_for(&norm, UnitsFlag::Auto, Some("degrees")).unwrap();
    assert!((goals[0].to_degrees() - 40.0).abs() < 0.5, "{goals:?}");
}
