//! `pfp run --policy DIR` with a LeRobot-format ACT checkpoint folder (written by the test in
//! LeRobot 0.4's layout, zero weights: every chunk is the action mean), in the simulator and
//! on the emulated arm; and each kind of bad input stopping the run before the arm moves.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::{Command, Output, Stdio};

use pfp_act::fixture::Fixture;
use pfp_feetech::JointMap;
use pfp_servo_emulator::{ArmKind, Emulator, EmulatorConfig, matching_calibration};

fn pfp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pfp"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("run pfp")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Arm goals of the checkpoint's actions, degrees; the gripper at 100 % (open).
const GOAL_DEG: [f32; 5] = [20.0, -10.0, 15.0, 5.0, -30.0];

fn checkpoint(dir: &Path, cameras: &[(&str, [usize; 2])]) {
    let mut f = Fixture::tiny();
    f.cameras = cameras.iter().map(|(k, s)| (k.to_string(), *s)).collect();
    f.action_mean = GOAL_DEG.iter().copied().chain([100.0]).collect();
    f.write(dir).unwrap();
}

const FRONT: &str = "observation.images.front";

/// `pfp run --sim` of the checkpoint `ck` for one episode at 300 Hz, with `extra` flags.
fn run_sim(ck: &Path, extra: &[&str]) -> Output {
    let ck = ck.to_str().unwrap();
    let mut args = vec![
        "run",
        "--sim",
        "--policy",
        ck,
        "--episodes",
        "1",
        "--hz",
        "300",
        // The fixture's goals stay within ±100: LeRobot's degrees and range units both fit.
        "--units",
        "degrees",
    ];
    args.extend_from_slice(extra);
    pfp(&args)
}

#[test]
fn a_lerobot_act_folder_runs_in_the_simulator() {
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("act");
    checkpoint(&ck, &[(FRONT, [32, 32])]);
    let o = run_sim(&ck, &["--act-inference", "worker"]);
    assert!(o.status.success(), "{}", text(&o));
    // The arm goes to a fixed pose and never grasps: the episode runs to its step limit.
    assert!(
        text(&o).contains("episode 1: failure after"),
        "{}",
        text(&o)
    );
    assert!(text(&o).contains("0/1 episodes succeeded"), "{}", text(&o));
    assert!(
        text(&o).contains("on the pfp-act worker thread"),
        "{}",
        text(&o)
    );
}

/// `--act-temporal-ensemble` makes a queueing checkpoint (chunks of 5, all 5 executed)
/// predict a chunk every step.
#[test]
fn the_temporal_ensembling_override_predicts_a_chunk_every_step() {
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("act");
    checkpoint(&ck, &[(FRONT, [32, 32])]);
    let chunks_per_action = |extra: &[&str]| {
        let json = dir.path().join("run.json");
        let mut args = vec!["--act-inference", "control-thread", "--json"];
        args.push(json.to_str().unwrap());
        args.extend_from_slice(extra);
        let o = run_sim(&ck, &args);
        assert!(o.status.success(), "{}", text(&o));
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        let chunks = r["act"]["chunks"].as_u64().unwrap() as f64;
        chunks / r["actions_applied"].as_u64().unwrap() as f64
    };
    let queued = chunks_per_action(&[]);
    assert!((queued - 0.2).abs() < 0.02, "{queued}");
    let ensembled = chunks_per_action(&["--act-temporal-ensemble", "0.01"]);
    assert!((ensembled - 1.0).abs() < 0.02, "{ensembled}");
    let o = pfp(&[
        "run",
        "--sim",
        "--policy",
        ck.to_str().unwrap(),
        "--act-temporal-ensemble",
        "inf",
    ]);
    assert!(
        !o.status.success() && text(&o).contains("finite"),
        "{}",
        text(&o)
    );
}

struct Arm {
    emu: Emulator,
    calibration: std::path::PathBuf,
    _dir: tempfile::TempDir,
}

fn arm() -> Arm {
    arm_with(pfp_servo_emulator::Faults::default())
}

fn arm_with(faults: pfp_servo_emulator::Faults) -> Arm {
    let emu = Emulator::start(EmulatorConfig {
        faults,
        ..EmulatorConfig::new(ArmKind::Follower)
    })
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let calibration = dir.path().join("follower.json");
    matching_calibration(ArmKind::Follower)
        .save(&calibration)
        .unwrap();
    Arm {
        emu,
        calibration,
        _dir: dir,
    }
}

fn run_on_arm(arm: &Arm, ck: &Path, extra: &[&str]) -> Output {
    let port = arm.emu.port();
    let mut args = vec![
        "run",
        "--follower",
        &port,
        "--calibration",
        arm.calibration.to_str().unwrap(),
        "--policy",
        ck.to_str().unwrap(),
        "--camera",
        "pattern:64x48@60",
        "--hz",
        "60",
        "--episodes",
        "1",
        "--episode-time",
        "1.5",
        "--reset-time",
        "0",
        // The emulated servos start with a factory EEPROM, and nobody is at a terminal.
        "--yes",
    ];
    if !extra.contains(&"--units") {
        args.extend_from_slice(&["--units", "degrees"]);
    }
    args.extend_from_slice(extra);
    pfp(&args)
}

fn torque_went_on(emu: &Emulator) -> bool {
    emu.goals().torque.iter().any(|t| t.what.on)
}

#[test]
fn a_lerobot_act_folder_drives_the_emulated_arm_to_its_goals() {
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("act");
    // 4:3 like the camera's 64×48 frames, so they are resized to 32×24.
    checkpoint(&ck, &[(FRONT, [24, 32])]);
    let arm = arm();
    let o = run_on_arm(&arm, &ck, &["--camera-map", &format!("{FRONT}=pattern")]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("episode 1: ended"), "{}", text(&o));
    let map = JointMap::new(&matching_calibration(ArmKind::Follower)).unwrap();
    let log = arm.emu.goals();
    for (j, deg) in GOAL_DEG.iter().enumerate() {
        let want = map.from_model_rad(j, f64::from(*deg).to_radians());
        let got = log.goals_of(j as u8 + 1).last().expect("goals").what;
        assert!(
            (got - want).abs() <= 2,
            "joint {j}: last goal {got} ticks, ACT's goal is {want}"
        );
    }
    let open = map.from_model_rad(5, pfp_api::GRIPPER_OPEN_RAD);
    assert_eq!(log.goals_of(6).last().expect("goals").what, open);
    // The run ends in the configured halt: torque off.
    let mut bus = arm.emu.bus();
    bus.advance(std::time::Instant::now());
    assert!(bus.servos.iter().all(|s| !s.torque_on()));
}

#[test]
fn bad_act_input_stops_the_run_before_the_arm_moves() {
    let dir = tempfile::tempdir().unwrap();
    let square = dir.path().join("square");
    checkpoint(&square, &[(FRONT, [32, 32])]);
    let two = dir.path().join("two");
    checkpoint(
        &two,
        &[(FRONT, [24, 32]), ("observation.images.wrist", [24, 32])],
    );
    let other = dir.path().join("other");
    checkpoint(&other, &[(FRONT, [24, 32])]);
    let config = other.join("config.json");
    let text_of = std::fs::read_to_string(&config).unwrap();
    std::fs::write(
        &config,
        text_of.replace(r#""type":"act""#, r#""type":"diffusion""#),
    )
    .unwrap();
    let no_stats = dir.path().join("no_stats");
    checkpoint(&no_stats, &[(FRONT, [24, 32])]);
    std::fs::remove_file(
        no_stats.join("policy_postprocessor_step_0_unnormalizer_processor.safetensors"),
    )
    .unwrap();
    let cases: [(&Path, &[&str], &str); 5] = [
        (
            &square,
            &[],
            "takes 32×32 images, but `pattern` gives 64×48",
        ),
        (&two, &[], "`observation.images.front` is not mapped"),
        (&other, &[], "is a `diffusion` policy, not ACT"),
        (&no_stats, &[], "unnormalizer_processor.safetensors"),
        (
            &two,
            &[
                "--camera-map",
                "observation.images.front=usb:0",
                "--camera-map",
                "observation.images.wrist=usb:1",
            ],
            "only camera is `pattern`",
        ),
    ];
    for (ck, extra, want) in cases {
        let arm = arm();
        let o = run_on_arm(&arm, ck, extra);
        assert!(!o.status.success(), "{want}: {}", text(&o));
        assert!(text(&o).contains(want), "wanted `{want}` in:\n{}", text(&o));
        assert!(!text(&o).contains("panicked"), "{}", text(&o));
        assert!(
            !torque_went_on(&arm.emu),
            "{want}: the arm's torque went on"
        );
    }
}

#[test]
fn pfp_eval_runs_a_lerobot_act_folder_in_the_benchmark_alike_on_any_number_of_workers() {
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("act");
    checkpoint(&ck, &[(FRONT, [48, 48])]);
    let mut steps = Vec::new();
    for workers in ["1", "2"] {
        let json = dir.path().join(format!("eval{workers}.json"));
        let o = pfp(&[
            "eval",
            "--policy",
            ck.to_str().unwrap(),
            "--domain",
            "target",
            "--episodes",
            "2",
            "--workers",
            workers,
            "--json",
            json.to_str().unwrap(),
            "--units",
            "degrees",
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
        assert_eq!(v["episodes"], 2);
        // The fixed pose never picks the cube: every episode runs to the step limit.
        assert_eq!(v["successes"], 0);
        steps.push(v["results"].clone());
    }
    assert_eq!(
        steps[0], steps[1],
        "results depend on the number of workers"
    );
}

#[test]
fn pfp_train_arch_act_learns_the_simulators_goals_and_writes_a_folder_pfp_eval_runs() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let o = pfp(&[
        "collect",
        "--episodes",
        "2",
        "--seed",
        "5",
        "--action-noise",
        "0",
        "--out",
        data.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    // Without noise the labels are executed, so the oracle's goal at each step is the goal
    // the simulator holds at the next: recording and rebuilding agree with the physics.
    let ds = pfp_dataset::Dataset::open(std::slice::from_ref(&data)).unwrap();
    let act = pfp_act_train::ActData::new(
        ds,
        &pfp_api::MODEL_RANGES_RAD,
        pfp_act_train::StateLayout::Joints,
    );
    let mut checked = 0;
    for ep in act.ds.episodes() {
        assert!(ep.header.goals);
        for i in ep.first_sample..ep.first_sample + ep.header.steps - 1 {
            let held = act.ds.goal(i + 1).unwrap();
            for j in 0..5 {
                let want = held[j].to_degrees();
                assert!(
                    (act.goal[i * 6 + j] - want).abs() < 1e-3,
                    "sample {i} joint {j}"
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 100, "{checked} steps");

    let out = dir.path().join("act");
    let train_into = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "train",
            "--arch",
            "act",
            "--data",
            data.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--batch",
            "2",
            "--chunk-size",
            "5",
        ];
        args.extend_from_slice(extra);
        pfp(&args)
    };
    let train = |extra: &[&str]| train_into(&out, extra);
    let o = train(&["--steps", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("ACT: 2 steps (2 this run)"),
        "{}",
        text(&o)
    );
    let json = dir.path().join("eval.json");
    let o = pfp(&[
        "eval",
        "--policy",
        out.to_str().unwrap(),
        "--episodes",
        "1",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["episodes"], 1);
    // Flags of the other family are refused, not ignored.
    let o = train(&["--epochs", "2"]);
    assert!(
        !o.status.success()
            && text(&o).contains("--epochs (ACT counts --steps) is for the PFP family"),
        "{}",
        text(&o)
    );
    let o = pfp(&[
        "train",
        "--data",
        data.to_str().unwrap(),
        "--out",
        dir.path().join("pfp").to_str().unwrap(),
        "--steps",
        "5",
    ]);
    assert!(
        !o.status.success() && text(&o).contains("--steps is for --arch act"),
        "{}",
        text(&o)
    );
    // The folder exports to ONNX.
    let onnx = dir.path().join("act.onnx");
    let o = pfp(&[
        "export",
        "--model",
        out.to_str().unwrap(),
        "--out",
        onnx.to_str().unwrap(),
    ]);
    assert!(
        o.status.success() && text(&o).contains("exported the ACT"),
        "{}",
        text(&o)
    );
    assert!(std::fs::metadata(&onnx).unwrap().len() > 1_000_000);
    // A file is not an ACT starting point.
    let o = train(&["--steps", "3", "--init", "assets/models/pfp_int8.onnx"]);
    assert!(
        !o.status.success() && text(&o).contains("checkpoint folder"),
        "{}",
        text(&o)
    );

    // One filtered-DAgger round with the ACT as the student: its rollouts relabelled (with
    // the goals the arm held), then a fine-tuned folder that `pfp eval` runs.
    let dagger = dir.path().join("dagger");
    let o = pfp(&[
        "dagger",
        "--data",
        data.to_str().unwrap(),
        "--model",
        out.to_str().unwrap(),
        "--out",
        dagger.to_str().unwrap(),
        "--episodes",
        "1",
        "--act-steps",
        "2",
        "--act-engine",
        "onnx",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("round 1: student succeeded in"),
        "{}",
        text(&o)
    );
    let round = pfp_dataset::Dataset::open(&[dagger.join("round_1/data")]).unwrap();
    assert!(round.episodes()[0].header.dagger && round.episodes()[0].header.goals);
    let tuned = dagger.join("round_1/train");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tuned.join("train_report.json")).unwrap()).unwrap();
    assert_eq!(report["steps"], 2);
    let o = pfp(&[
        "eval",
        "--policy",
        tuned.to_str().unwrap(),
        "--episodes",
        "1",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    // The engine flag is the ACT student's only.
    let o = pfp(&[
        "dagger",
        "--data",
        data.to_str().unwrap(),
        "--model",
        "assets/models/pfp_int8.onnx",
        "--out",
        dir.path().join("dagger_pfp").to_str().unwrap(),
        "--act-engine",
        "onnx",
    ]);
    assert!(
        !o.status.success() && text(&o).contains("is for an ACT student"),
        "{}",
        text(&o)
    );

    // With the 11-D proprioception as its state (`--act-state proprio`): the folder's state
    // has 11 entries, `pfp eval` runs it on either engine, and a stage from it keeps them.
    let wide = dir.path().join("act_proprio");
    let wide_train = |out: &Path, extra: &[&str]| {
        let mut args = vec!["--steps", "2"];
        args.extend_from_slice(extra);
        train_into(out, &args)
    };
    let state_shape = |folder: &Path| {
        let config: serde_json::Value =
            serde_json::from_slice(&std::fs::read(folder.join("config.json")).unwrap()).unwrap();
        config["input_features"]["observation.state"]["shape"].clone()
    };
    let o = wide_train(&wide, &["--act-state", "proprio"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(state_shape(&wide), serde_json::json!([11]));
    for engine in ["native", "onnx"] {
        let o = pfp(&[
            "eval",
            "--policy",
            wide.to_str().unwrap(),
            "--episodes",
            "1",
            "--act-engine",
            engine,
        ]);
        assert!(o.status.success(), "{engine}: {}", text(&o));
    }
    let init = ["--init", wide.to_str().unwrap()];
    let second = dir.path().join("act_proprio_2");
    let o = wide_train(&second, &init);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(state_shape(&second), serde_json::json!([11]));
    let o = wide_train(
        &dir.path().join("act_proprio_3"),
        &[init[0], init[1], "--act-state", "joints"],
    );
    assert!(
        !o.status.success() && text(&o).contains("the --init folder's has 11"),
        "{}",
        text(&o)
    );
}

/// The goal ticks LeRobot's `MotorsBus._unnormalize` gives for `value` of a joint calibrated
/// as `c`: `DEGREES` or `RANGE_M100_100` (drive mode 0).
fn lerobot_goal_ticks(value: f64, c: &pfp_feetech::MotorCalibration, degrees: bool) -> f64 {
    let (min, max) = (f64::from(c.range_min), f64::from(c.range_max));
    if degrees {
        value * 4095.0 / 360.0 + (min + max) / 2.0
    } else {
        (value.clamp(-100.0, 100.0) + 100.0) / 200.0 * (max - min) + min
    }
}

#[test]
fn lerobot_checkpoints_in_either_unit_system_drive_the_arm_where_lerobot_would() {
    let cal = matching_calibration(ArmKind::Follower);
    for (units, goal) in [
        ("degrees", [20.0f32, -10.0, 15.0, 5.0, -30.0]),
        ("range_m100_100", [30.0, -15.0, 20.0, 10.0, -25.0]),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let ck = dir.path().join("act");
        let mut f = Fixture::tiny();
        f.cameras = vec![(FRONT.to_string(), [24, 32])];
        f.action_mean = goal.iter().copied().chain([100.0]).collect();
        f.write(&ck).unwrap();
        let arm = arm();
        let map = ["--camera-map", &format!("{FRONT}=pattern")];
        // Without the units the goals are ambiguous: refused before torque on.
        let o = run_on_arm(&arm, &ck, &[map[0], map[1], "--units", "auto"]);
        assert!(!o.status.success(), "{}", text(&o));
        assert!(text(&o).contains("--units"), "{}", text(&o));
        assert!(!torque_went_on(&arm.emu));
        let o = run_on_arm(&arm, &ck, &[map[0], map[1], "--units", units]);
        assert!(o.status.success(), "{units}: {}", text(&o));
        let log = arm.emu.goals();
        for (j, motor) in pfp_feetech::MOTORS.iter().take(5).enumerate() {
            let want = lerobot_goal_ticks(
                f64::from(goal[j]),
                &cal.motors[motor.name],
                units == "degrees",
            );
            let got = f64::from(log.goals_of(j as u8 + 1).last().expect("goals").what);
            let off_deg = (got - want).abs() * 360.0 / 4096.0;
            assert!(
                off_deg < 1.0,
                "{units}, {}: goal {got} ticks, LeRobot's {want:.1} ({off_deg:.2}° off)",
                motor.name
            );
        }
    }
}

#[test]
fn servos_holding_another_calibration_are_refused_and_the_arm_waits_for_a_yes_to_start() {
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("act");
    checkpoint(&ck, &[(FRONT, [24, 32])]);
    let arm = arm();
    let port = arm.emu.port();
    let cal = arm.calibration.to_str().unwrap().to_owned();
    let map = format!("{FRONT}=pattern");
    let without_yes = || {
        pfp(&[
            "run",
            "--follower",
            &port,
            "--calibration",
            &cal,
            "--policy",
            ck.to_str().unwrap(),
            "--camera",
            "pattern:64x48@60",
            "--camera-map",
            &map,
            "--units",
            "degrees",
            "--episodes",
            "1",
            "--episode-time",
            "1",
        ])
    };
    // The emulated servos hold the factory EEPROM, not the file: nothing is written to them.
    let o = without_yes();
    assert!(!o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("hold other offsets or limits"),
        "{}",
        text(&o)
    );
    assert_eq!(
        arm.emu.bus().servos[0].get(pfp_feetech::registers::HOMING_OFFSET),
        0,
        "the EEPROM was left as it was"
    );
    assert!(!torque_went_on(&arm.emu));
    // Written with --yes (one run), the next run without it does not start on its own.
    let o = run_on_arm(&arm, &ck, &["--camera-map", &map]);
    assert!(o.status.success(), "{}", text(&o));
    let before = arm.emu.goals().torque.len();
    let o = without_yes();
    assert!(!o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("not started"), "{}", text(&o));
    assert!(
        arm.emu
            .goals()
            .torque
            .iter()
            .skip(before)
            .all(|t| !t.what.on),
        "torque went on without the operator"
    );
}

/// `--halt hold` means something after a protection halt: the motor that tripped goes limp,
/// the others hold until the operator ends the program, and then every torque goes off.
#[test]
fn after_a_protection_halt_under_hold_the_other_motors_hold_until_the_operator_stops() {
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("act");
    checkpoint(&ck, &[(FRONT, [24, 32])]);
    let arm = arm_with(pfp_servo_emulator::Faults {
        hot: Some(3),
        hot_rate: 25.0,
        ..pfp_servo_emulator::Faults::default()
    });
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_pfp"))
        .args(["run", "--follower", &arm.emu.port()])
        .args(["--calibration", arm.calibration.to_str().unwrap()])
        .args(["--policy", ck.to_str().unwrap(), "--units", "degrees"])
        .args([
            "--camera",
            "pattern:64x48@60",
            "--camera-map",
            &format!("{FRONT}=pattern"),
        ])
        .args(["--halt", "hold", "--yes", "--episode-time", "60"])
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    let torque = |emu: &Emulator| -> Vec<bool> {
        let mut bus = emu.bus();
        bus.advance(std::time::Instant::now());
        bus.servos.iter().map(|s| s.torque_on()).collect()
    };
    // The elbow heats at 25 °C/s: protection halts it near 65 °C, a couple of seconds in.
    loop {
        let on = torque(&arm.emu);
        if torque_went_on(&arm.emu) && on == [true, true, false, true, true, true] {
            break;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "pfp run exited at the halt"
        );
        assert!(
            start.elapsed() < std::time::Duration::from_secs(30),
            "{on:?}"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    // Still holding a second later: the program waits for the operator.
    std::thread::sleep(std::time::Duration::from_secs(1));
    assert!(child.try_wait().unwrap().is_none());
    assert_eq!(torque(&arm.emu), [true, true, false, true, true, true]);
    let pid = child.id().to_string();
    assert!(
        std::process::Command::new("kill")
            .args(["-TERM", &pid])
            .status()
            .unwrap()
            .success()
    );
    let status = child.wait().unwrap();
    let mut err = String::new();
    use std::io::Read as _;
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(
        !status.success(),
        "the run ended on the protection halt: {err}"
    );
    assert!(err.contains("The other motors hold"), "{err}");
    assert!(
        torque(&arm.emu).iter().all(|on| !on),
        "torque off at the end"
    );
}
