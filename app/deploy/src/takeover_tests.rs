//! Taking over on the hardware code path: the emulated follower with an emulated leader
//! (the real driver over two pseudo-terminals), a policy holding still. The handover's steps
//! are checked on what the follower's servos received, and the e-stop during a takeover on
//! their torque.
#![allow(clippy::unwrap_used)]

use std::time::{Duration, Instant};

use pfp_feetech::limits::TICKS_PER_DEG;
use pfp_feetech::registers::GOAL_POSITION;
use pfp_servo_emulator::{ArmKind, Emulator, EmulatorConfig, Faults, matching_calibration};

use super::hardware_tests::{RIG_LATENCY_MS, rig, spawn, torque_off_at};
use super::takeover::{Driver, TakeoverConfig};
use super::tests::wait_for;
use super::*;

/// The leader's shoulder pan stands this far from the follower's when the operator takes over.
const MISMATCH_DEG: f64 = 40.0;

#[test]
fn a_takeover_follows_the_leader_within_the_speed_limit_and_the_estop_halts_it() {
    let mut r = rig(Faults::default(), "pattern:64x48@60");
    let leader = Emulator::start(EmulatorConfig {
        hand_motion: false,
        ..EmulatorConfig::new(ArmKind::Leader)
    })
    .unwrap();
    let cal = r.dir.path().join("leader.json");
    matching_calibration(ArmKind::Leader).save(&cal).unwrap();
    r.config.leader = Some(ArmConfig {
        port: leader.port(),
        calibration: cal,
        latency_ms: Some(RIG_LATENCY_MS),
    });
    {
        let mut bus = leader.bus();
        let pan = &mut bus.servos[0];
        let at = f64::from(pan.get(pfp_feetech::registers::PRESENT_POSITION));
        pan.move_shaft(at + MISMATCH_DEG * TICKS_PER_DEG);
    }
    let limits = r.config.limits;
    let lc = LoopConfig {
        takeover: Some(TakeoverConfig::default()),
        ..LoopConfig::default()
    };
    let hz = lc.hz;
    let (handle, _) = spawn(r.config.clone(), lc, 0);
    wait_for(&handle, "the policy's actions", |s| s.actions_applied > 10);
    let pan_goal = || {
        let mut bus = r.emu.bus();
        bus.advance(Instant::now());
        bus.servos[0].get(GOAL_POSITION)
    };
    let before = pan_goal();
    handle.send(Command::TakeOver);
    let s = wait_for(&handle, "the takeover", |s| s.driver == Driver::Operator);
    assert_eq!(s.takeovers, 1);
    // Long enough to approach 40° slowly and then follow.
    std::thread::sleep(Duration::from_millis(3000));
    let after = pan_goal();
    let moved_deg = f64::from(after - before) / TICKS_PER_DEG;
    assert!(
        (moved_deg - MISMATCH_DEG).abs() < 2.0,
        "the follower's pan moved {moved_deg:.1}° towards a leader {MISMATCH_DEG}° away"
    );
    // Every goal the pan received stepped no farther than the speed limit allows for the time
    // since the one before (up to the driver's longest interval; 5 ms for the two clocks).
    let goals = r.emu.goals().goals_of(1);
    for w in goals.windows(2) {
        let step = f64::from((w[1].what - w[0].what).abs()) / TICKS_PER_DEG;
        let dt = (w[1].at - w[0].at).min(pfp_feetech::limits::MAX_STEP_INTERVAL);
        let allowed = limits.max_speed_dps * (dt.as_secs_f64() + 0.005) + 1.0 / TICKS_PER_DEG;
        assert!(
            step <= allowed,
            "a goal step of {step:.2}° in {dt:?} (limit {} °/s)",
            limits.max_speed_dps
        );
    }
    // Handed back, the policy (holding still) goes on from the leader's pose: no jump back.
    handle.send(Command::HandBack);
    wait_for(&handle, "the handback", |s| s.driver == Driver::Policy);
    let handed = pan_goal();
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        (pan_goal() - handed).abs() <= 2 && (handed - after).abs() <= 2 * TICKS_PER_DEG as i32,
        "the pan went from {after} to {handed}, then {} after the handback",
        pan_goal()
    );
    handle.send(Command::TakeOver);
    let s = wait_for(&handle, "the second takeover", |s| {
        s.driver == Driver::Operator
    });
    assert_eq!(s.takeovers, 2);
    // The e-stop during the takeover halts the follower.
    let pressed = Instant::now();
    handle.emergency_stop();
    wait_for(&handle, "the e-stop", |s| {
        s.state == RunState::EmergencyStopped
    });
    let off = torque_off_at(&r.emu, pressed).expect("every servo's torque went off");
    assert!(
        off - pressed <= Duration::from_millis(100),
        "{:?}",
        off - pressed
    );
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(
        r.emu.goals().recent.iter().filter(|g| g.at > off).count(),
        0,
        "goals reached the bus after the e-stop"
    );
    let report = handle.shutdown().unwrap();
    let to: Vec<Driver> = report.handovers.iter().map(|h| h.to).collect();
    assert_eq!(to, [Driver::Operator, Driver::Policy, Driver::Operator]);
    let h = &report.handovers[0];
    assert!(h.largest_step_deg > 0.0, "{h:?}");
    assert!(
        h.largest_speed_dps <= limits.max_speed_dps * 1.1,
        "the handover's largest step {:.2}° at {:.0} °/s (limit {} °/s)",
        h.largest_step_deg,
        h.largest_speed_dps,
        limits.max_speed_dps
    );
    // At the loop's rate, that is within one tick's share of the limit.
    assert!(
        h.largest_step_deg <= limits.max_speed_dps / hz * 1.5,
        "{h:?}"
    );
}
