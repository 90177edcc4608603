//! Control-cycle timing against the emulator at 1 Mbaud: one SYNC_READ of 6 positions and
//! velocities plus one SYNC_WRITE of 6 goals; then the teleop loop rate.
//! Run: `cargo bench -p pfp-servo-emulator --bench control_cycle`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use pfp_feetech::teleop::{TeleopConfig, teleoperate};
use pfp_feetech::{ArmRole, Bus, Calibration, MOTORS, MotorCalibration, So101Arm};
use pfp_servo_emulator::{ArmKind, Emulator, EmulatorConfig, hand_script};

fn calibrated(arm: ArmKind, role: ArmRole) -> (Emulator, So101Arm) {
    let emu = Emulator::start(EmulatorConfig::new(arm)).unwrap();
    let mut a = So101Arm::connect(Bus::open(&emu.port(), 1_000_000).unwrap(), role).unwrap();
    let script = hand_script(arm);
    let motors = MOTORS
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let swing = script[i].amplitude as i32;
            let c = MotorCalibration {
                id: m.id,
                drive_mode: 0,
                homing_offset: script[i].center as i32 - 2047,
                range_min: 2047 - swing,
                range_max: 2047 + swing,
            };
            (m.name.to_owned(), c)
        })
        .collect::<BTreeMap<_, _>>();
    a.set_calibration(Calibration { motors }).unwrap();
    (emu, a)
}

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let (_emu, mut arm) = calibrated(ArmKind::Follower, ArmRole::Follower);
    arm.torque_on().unwrap();
    let n = 2000;
    let mut times = Vec::with_capacity(n);
    for k in 0..n {
        let start = Instant::now();
        let state = arm.read_state().unwrap();
        let wiggle = if k % 2 == 0 { 20 } else { -20 };
        arm.write_goals(state.position.map(|p| p + wiggle)).unwrap();
        times.push(start.elapsed());
    }
    times.sort();
    println!(
        "control cycle (sync read 6 pos+vel + sync write 6 goals, 1 Mbaud, {n} cycles): median {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        percentile(&times, 0.5).as_secs_f64() * 1e3,
        percentile(&times, 0.99).as_secs_f64() * 1e3,
        times[n - 1].as_secs_f64() * 1e3
    );
    arm.stop().unwrap();
    drop(arm);

    let (_l, mut leader) = calibrated(ArmKind::Leader, ArmRole::Leader);
    let (_f, mut follower) = calibrated(ArmKind::Follower, ArmRole::Follower);
    for fps in [60.0, 1000.0] {
        let config = TeleopConfig {
            fps,
            duration: Some(Duration::from_secs(3)),
            ..TeleopConfig::default()
        };
        let report = teleoperate(
            &mut leader,
            &mut follower,
            config,
            &AtomicBool::new(false),
            |_| {},
        );
        assert!(report.error.is_none(), "{:?}", report.error);
        println!(
            "teleop loop (leader read + follower read + follower write) at target {fps} Hz: {:.1} Hz over {} cycles, {} failed",
            report.rate_hz(),
            report.cycles,
            report.failed_cycles
        );
    }
}
