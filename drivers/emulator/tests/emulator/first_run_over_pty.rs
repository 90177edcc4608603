//! What a first run on a real arm meets, shown on the emulator: lost goal packets at torque on,
//! a joint resting outside its range, goals at a high loop rate, a blocked joint, a torque off
//! that fails half-way, a hot motor under `hold`, the gripper's torque limit, and a USB
//! adapter's latency.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::{Duration, Instant};

use crate::common::*;
use pfp_feetech::limits::TICKS_PER_DEG;
use pfp_feetech::registers as reg;
use pfp_feetech::{
    ArmRole, Bus, BusConfig, Error, HaltMode, Latency, Safety, SerialTransport, So101Arm,
    SpeedLimits, Verdict,
};
use pfp_servo_emulator::{ArmKind, Emulator, EmulatorConfig, Faults};

fn with_faults(faults: Faults) -> Emulator {
    Emulator::start(EmulatorConfig {
        faults,
        ..EmulatorConfig::new(ArmKind::Follower)
    })
    .unwrap()
}

/// Leaves a goal far from where each servo is, as an earlier run would.
fn stale_goals(emu: &Emulator) {
    for s in &mut emu.bus().servos {
        s.write(reg::GOAL_POSITION.addr, &2600u16.to_le_bytes());
    }
}

#[test]
fn a_lost_goal_packet_never_makes_the_arm_jump_at_torque_on() {
    let emu = emulator(ArmKind::Follower);
    let mut arm = calibrated(&emu, ArmRole::Follower, ArmKind::Follower);
    let before = arm.read_state().unwrap().position;
    stale_goals(&emu);
    // Every servo misses its part of every SYNC_WRITE: goal = present never arrives.
    emu.set_faults(Faults {
        miss_sync: 1.0,
        ..Faults::default()
    });
    let err = arm.torque_on().unwrap_err();
    assert!(matches!(err, Error::GoalNotSet { .. }), "{err}");
    assert!(emu.bus().servos.iter().all(|s| !s.torque_on()));
    // Half the parts lost: the read-back finds them and writes again until all arrived.
    emu.set_faults(Faults {
        miss_sync: 0.3,
        seed: 11,
        ..Faults::default()
    });
    let mut on = false;
    for _ in 0..5 {
        if arm.torque_on().is_ok() {
            on = true;
            break;
        }
    }
    assert!(on, "torque on within five tries");
    assert!(emu.stats().missed_sync_writes > 0);
    std::thread::sleep(Duration::from_millis(300));
    emu.set_faults(Faults::default());
    let after = arm.read_state().unwrap().position;
    for i in 0..6 {
        assert!(
            (after[i] - before[i]).abs() <= 2,
            "motor {i}: {before:?} -> {after:?}"
        );
    }
}

#[test]
fn torque_on_is_refused_while_a_joint_rests_outside_its_range() {
    let emu = emulator(ArmKind::Follower);
    let mut arm = calibrated(&emu, ArmRole::Follower, ArmKind::Follower);
    let cal = calibration_for(ArmKind::Follower);
    let elbow = cal.motors["elbow_flex"];
    // The elbow pushed by hand 100 ticks below its calibrated minimum.
    let actual = f64::from(elbow.range_min - 100 + elbow.homing_offset);
    emu.bus().servos[2].move_shaft(actual);
    let err = arm.torque_on().unwrap_err();
    assert!(
        matches!(
            err,
            Error::JointOutOfRange {
                joint: "elbow_flex",
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("by hand"), "{err}");
    assert!(emu.bus().servos.iter().all(|s| !s.torque_on()));
    // Back in range, torque goes on.
    emu.bus().servos[2].move_shaft(f64::from(elbow.range_min + 50 + elbow.homing_offset));
    arm.torque_on().unwrap();
}

#[test]
fn goals_move_no_faster_than_the_speed_limit_at_any_loop_rate() {
    let emu = emulator(ArmKind::Follower);
    let mut arm = calibrated(&emu, ArmRole::Follower, ArmKind::Follower);
    arm.set_safety(Safety {
        limits: SpeedLimits {
            max_speed_dps: 90.0,
            max_lead_deg: 360.0,
            max_step_ticks: 4095,
            servo_slow: false,
        },
        ..Safety::default()
    });
    arm.torque_on().unwrap();
    // A loop at ~500 Hz asks for the far end of every range.
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(600) {
        arm.read_state().unwrap();
        arm.write_goals([4095; 6]).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
    let pan = emu.goals().goals_of(1);
    let (first, last) = (pan[1], pan[pan.len() - 1]);
    let dt = last.at.duration_since(first.at).as_secs_f64();
    let dps = f64::from(last.what - first.what) / TICKS_PER_DEG / dt;
    assert!(dps <= 95.0, "the goal moved at {dps:.0} °/s (limit 90)");
    assert!(dps >= 60.0, "the goal moved at {dps:.0} °/s");
}

#[test]
fn a_blocked_joint_is_never_pushed_further_than_the_lead() {
    let emu = with_faults(Faults {
        stall: Some(2),
        ..Faults::default()
    });
    let mut arm = calibrated(&emu, ArmRole::Follower, ArmKind::Follower);
    arm.torque_on().unwrap();
    let held = arm.read_state().unwrap().position;
    let mut goals = held;
    goals[1] = held[1] + 800; // the shoulder asked far into an obstacle
    let start = Instant::now();
    let mut max_load: f64 = 0.0;
    while start.elapsed() < Duration::from_millis(1500) {
        arm.write_goals(goals).unwrap();
        let mut bus = emu.bus();
        bus.advance(Instant::now());
        max_load = max_load.max(bus.servos[1].load().abs());
        drop(bus);
        std::thread::sleep(Duration::from_millis(10));
    }
    let lead = SpeedLimits::default().lead_ticks();
    let last = arm.last_goal().unwrap()[1];
    assert_eq!(last, held[1] + lead, "the goal stops at the lead");
    // 20° of position error at P = 16: well under the 80 % overload point.
    assert!(max_load < 0.6, "load {max_load:.2}");
    assert!(arm.protection().is_none());
}

#[test]
fn a_torque_off_that_fails_keeps_the_step_limit_and_the_torque_flag() {
    let emu = emulator(ArmKind::Follower);
    let mut arm = calibrated(&emu, ArmRole::Follower, ArmKind::Follower);
    arm.torque_on().unwrap();
    let held = arm.read_state().unwrap().position;
    emu.set_faults(Faults {
        dead: Some(4),
        ..Faults::default()
    });
    assert!(arm.torque_off().is_err(), "servo 4 never confirmed");
    assert!(arm.is_torque_on(), "torque may still be on");
    assert_eq!(arm.last_goal(), Some(held));
    emu.set_faults(Faults::default());
    // Servos 1-3 took the torque off, 4-6 hold: the next goal still starts from the last one.
    let written = arm.write_goals([4095; 6]).unwrap();
    for i in 0..6 {
        assert!(
            (written[i] - held[i]).abs() <= 204,
            "motor {i}: {} -> {}",
            held[i],
            written[i]
        );
    }
    arm.torque_off().unwrap();
    assert!(!arm.is_torque_on());
}

#[test]
fn protection_turns_the_hot_motor_off_even_under_hold() {
    let emu = with_faults(Faults {
        hot: Some(3),
        hot_rate: 20.0,
        ..Faults::default()
    });
    let mut arm = calibrated(&emu, ArmRole::Follower, ArmKind::Follower);
    arm.set_safety(Safety {
        halt: HaltMode::Hold,
        ..Safety::default()
    });
    arm.torque_on().unwrap();
    let start = Instant::now();
    loop {
        let poll = arm.poll_telemetry().unwrap();
        if matches!(poll.verdict, Verdict::Halt(_)) {
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(8), "never halted");
        std::thread::sleep(Duration::from_millis(20));
    }
    let reason = arm.protection().unwrap().to_owned();
    assert!(
        reason.contains("torque off on elbow_flex") && reason.contains("hold"),
        "{reason}"
    );
    let bus = emu.bus();
    let on: Vec<bool> = bus.servos.iter().map(|s| s.torque_on()).collect();
    assert_eq!(
        on,
        [true, true, false, true, true, true],
        "only the hot one off"
    );
}

#[test]
fn a_released_grip_never_gets_more_than_the_gripper_limit() {
    let emu = with_faults(Faults {
        stall: Some(6),
        ..Faults::default()
    });
    let mut arm = calibrated(&emu, ArmRole::Follower, ArmKind::Follower);
    // A gripper whose EEPROM allows full torque (set by another tool).
    arm.bus_mut()
        .write_register(6, reg::LOCK, 0)
        .and_then(|()| arm.bus_mut().write_register(6, reg::MAX_TORQUE_LIMIT, 1000))
        .and_then(|()| arm.bus_mut().write_register(6, reg::TORQUE_LIMIT, 1000))
        .unwrap();
    arm.torque_on().unwrap();
    let mut goals = arm.read_state().unwrap().position;
    goals[5] = 1547;
    let start = Instant::now();
    while !arm.is_grip_limited() {
        assert!(start.elapsed() < Duration::from_secs(6), "never limited");
        arm.write_goals(goals).unwrap();
        arm.poll_telemetry().unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    emu.set_faults(Faults::default());
    open_until_released(&mut arm, goals);
    assert_eq!(emu.bus().servos[5].get(reg::TORQUE_LIMIT), 500);
}

#[test]
fn the_factory_eeprom_reads_as_the_servo_ships() {
    let emu = emulator(ArmKind::Follower);
    let mut arm = connect(&emu, ArmRole::Follower);
    let bus = arm.bus_mut();
    assert_eq!(
        bus.read_register(1, reg::MAX_TEMPERATURE_LIMIT).unwrap(),
        70
    );
    assert_eq!(bus.read_register(1, reg::MAX_VOLTAGE_LIMIT).unwrap(), 140);
    assert_eq!(bus.read_register(1, reg::MIN_VOLTAGE_LIMIT).unwrap(), 40);
    assert_eq!(bus.read_register(1, reg::RESPONSE_STATUS_LEVEL).unwrap(), 1);
    // The gripper's torque limit in force follows its EEPROM cap at once.
    assert_eq!(bus.read_register(6, reg::TORQUE_LIMIT).unwrap(), 500);
}

/// Connects through a bus whose reply slack is `slack_ms`.
fn connect_with(emu: &Emulator, slack_ms: u64) -> Result<So101Arm, Error> {
    let transport = SerialTransport::open(&emu.port(), 1_000_000)?;
    let bus = Bus::new(
        Box::new(transport),
        BusConfig {
            latency: Latency::Fixed(Duration::from_millis(slack_ms)),
            ..BusConfig::default()
        },
    );
    So101Arm::connect(bus, ArmRole::Follower)
}

#[test]
fn a_usb_adapters_latency_needs_the_matching_slack() {
    for latency_ms in [16, 50] {
        let emu = with_faults(Faults {
            latency_ms,
            ..Faults::default()
        });
        // Slack well above the adapter's latency (room for a busy machine's scheduling of the
        // emulator's threads): every transaction answers in time.
        let mut arm = connect_with(&emu, 2 * latency_ms + 20).unwrap();
        let t0 = Instant::now();
        arm.read_state().unwrap();
        assert!(t0.elapsed() >= Duration::from_millis(latency_ms));
        assert_eq!(arm.bus().stats().timeouts, 0);
        drop(arm);
        // Slack below it: nothing answers in time, and the error says so.
        let err = connect_with(&emu, latency_ms / 4).unwrap_err();
        assert!(
            matches!(err, Error::NoServos { .. } | Error::Timeout { .. }),
            "{latency_ms} ms: {err}"
        );
    }
}

#[test]
fn the_reply_window_is_fitted_to_the_adapters_latency_at_connect() {
    for latency_ms in [0u64, 4, 16, 50] {
        let emu = with_faults(Faults {
            latency_ms,
            ..Faults::default()
        });
        let transport = SerialTransport::open(&emu.port(), 1_000_000).unwrap();
        let arm = So101Arm::connect(
            Bus::new(Box::new(transport), BusConfig::default()),
            ArmRole::Follower,
        );
        let mut arm = arm.unwrap();
        let fit = arm.bus().latency_fit().unwrap();
        let latency = Duration::from_millis(latency_ms);
        // The window covers the latency, and is not LeRobot's fixed 50 ms where the adapter
        // is fast (a 16 ms adapter's pings, beside this binary's other tests, can take 33 ms).
        assert!(
            fit.worst >= latency && fit.slack > latency,
            "{latency_ms} ms: {fit}"
        );
        if latency_ms <= 4 {
            assert!(
                fit.slack < Duration::from_millis(50),
                "{latency_ms} ms: {fit}"
            );
        }
        // In use: the fitted slack, or wider where a busy machine made a reply late since.
        assert!(arm.bus().slack() >= fit.slack);
        // Every read answers (a busy machine's scheduling may still cost one a retry).
        for _ in 0..20 {
            arm.read_state().unwrap();
        }
    }
}

#[test]
fn a_slow_first_run_sets_the_servos_own_limits_and_moves_gently() {
    let emu = emulator(ArmKind::Follower);
    let mut arm = calibrated(&emu, ArmRole::Follower, ArmKind::Follower);
    arm.set_safety(Safety {
        limits: SpeedLimits::slow(),
        ..Safety::default()
    });
    arm.torque_on().unwrap();
    for s in &emu.bus().servos {
        assert_eq!(s.get(reg::GOAL_VELOCITY), 512, "servo {}", s.id());
        assert_eq!(s.get(reg::ACCELERATION), 20);
        assert!(s.get(reg::TORQUE_LIMIT) <= 300);
    }
    let start = arm.read_state().unwrap().position;
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_millis(500) {
        arm.write_goals([4095; 6]).unwrap();
        std::thread::sleep(Duration::from_millis(10));
    }
    let moved = arm.read_state().unwrap().position[0] - start[0];
    let dps = f64::from(moved) / TICKS_PER_DEG / t0.elapsed().as_secs_f64();
    assert!(dps > 20.0 && dps <= 47.0, "shoulder_pan at {dps:.0} °/s");
}

#[test]
fn a_stalled_teleop_or_replay_cycle_trips_the_watchdog_and_ends_with_torque_off() {
    use pfp_feetech::replay::{ReplayConfig, replay};
    use pfp_feetech::teleop::{TeleopConfig, teleoperate};
    use std::sync::atomic::AtomicBool;
    let (_leader_emu, follower_emu, mut leader, mut follower) = calibrated_pair();
    let config = TeleopConfig {
        duration: Some(Duration::from_secs(5)),
        ..TeleopConfig::default()
    };
    let mut cycles = 0;
    // The 30th cycle stalls 400 ms (a slow disk, a stuck callback): far past 150 ms.
    let report = teleoperate(
        &mut leader,
        &mut follower,
        config,
        &AtomicBool::new(false),
        |_| {
            cycles += 1;
            if cycles == 30 {
                std::thread::sleep(Duration::from_millis(400));
            }
        },
    );
    let err = report.error.expect("the watchdog stopped it");
    assert!(matches!(err, Error::Watchdog { .. }), "{err}");
    assert!(
        report.elapsed < Duration::from_secs(3),
        "{:?}",
        report.elapsed
    );
    assert!(follower_emu.bus().servos.iter().all(|s| !s.torque_on()));

    let pose = arm_pose_rad(&mut follower);
    let goals: Vec<[f64; 6]> = (0..200).map(|_| pose).collect();
    let mut frames = 0;
    let report = replay(
        &mut follower,
        &goals,
        &ReplayConfig::default(),
        &AtomicBool::new(false),
        |_, _| {
            frames += 1;
            if frames == 20 {
                std::thread::sleep(Duration::from_millis(400));
            }
        },
    );
    let err = report.error.expect("the watchdog stopped the replay");
    assert!(
        matches!(err, Error::Watchdog { .. } | Error::Aborted { .. }),
        "{err}"
    );
    assert!(report.frames < 40, "{} frames", report.frames);
    assert!(follower_emu.bus().servos.iter().all(|s| !s.torque_on()));
}

/// Where the follower is, as model joint angles.
fn arm_pose_rad(arm: &mut So101Arm) -> [f64; 6] {
    arm.read_model_rad().unwrap()
}

#[test]
fn teleop_stops_after_ten_failed_telemetry_reads_in_a_row_and_the_broadcast_lets_go() {
    use pfp_feetech::teleop::{TeleopConfig, teleoperate};
    use std::sync::atomic::AtomicBool;
    let (_leader_emu, follower_emu, mut leader, mut follower) = calibrated_pair();
    // Without the watchdog, which would stop it first (each cycle now waits out the
    // follower's timeouts): the telemetry limit on its own.
    let config = TeleopConfig {
        duration: Some(Duration::from_secs(10)),
        watchdog: None,
        ..TeleopConfig::default()
    };
    let mut cycles = 0;
    // From the 20th cycle on the follower answers nothing: no telemetry, no protection.
    let report = teleoperate(
        &mut leader,
        &mut follower,
        config,
        &AtomicBool::new(false),
        |_| {
            cycles += 1;
            if cycles == 20 {
                follower_emu.set_faults(Faults {
                    drop: 1.0,
                    ..Faults::default()
                });
            }
        },
    );
    let err = report.error.expect("the loop stopped");
    assert!(matches!(err, Error::Timeout { .. }), "{err}");
    assert!(report.cycles < 40, "{} cycles", report.cycles);
    // The torque off at the end gets no replies either; its broadcast still reaches every servo.
    assert!(follower_emu.bus().servos.iter().all(|s| !s.torque_on()));
}

#[test]
fn a_reply_that_comes_after_its_timeout_is_never_taken_for_the_next_reads_answer() {
    // A third of the replies come 30 ms late, past the bus's 10 ms of slack: the read gives up
    // (and retries) before its reply arrives. A status packet names the servo but not the
    // register, so a reply still on its way must not answer a later read.
    let emu = with_faults(Faults {
        late: 0.33,
        late_ms: 30,
        seed: 7,
        ..Faults::default()
    });
    let transport = SerialTransport::open(&emu.port(), 1_000_000).unwrap();
    let mut bus = Bus::new(
        Box::new(transport),
        BusConfig {
            latency: Latency::Fixed(Duration::from_millis(10)),
            ..BusConfig::default()
        },
    );
    // Two registers of the same length that hold different values.
    let registers = [reg::MIN_POSITION_LIMIT, reg::MAX_POSITION_LIMIT];
    let held: Vec<i32> = registers
        .iter()
        .map(|&r| emu.bus().servos[0].get(r))
        .collect();
    assert_ne!(held[0], held[1]);
    let (mut answered, mut wrong) = (0, Vec::new());
    for i in 0..80 {
        let k = i % 2;
        if let Ok(v) = bus.read_register(1, registers[k]) {
            answered += 1;
            if v != held[k] {
                wrong.push((i, registers[k].name, v));
            }
        }
    }
    assert!(emu.stats().late > 5, "{:?}", emu.stats());
    assert!(answered > 20, "{answered} of 80 reads answered");
    assert!(
        wrong.is_empty(),
        "reads answered with another register's value: {wrong:?}"
    );
    // The late replies were dropped on the way back in step, and counted.
    let stats = bus.stats();
    assert!(stats.resyncs > 0 && stats.stale_replies > 0, "{stats:?}");
    eprintln!("{answered} of 80 answered; {stats:?}; {:?}", emu.stats());
}
