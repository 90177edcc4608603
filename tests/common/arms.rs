//! Emulated SO-101 arms on pseudo-terminals, calibrated with the real `pfp calibrate`.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use pfp_servo_emulator::{ArmKind, Emulator, EmulatorConfig};

fn pfp(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_pfp"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

fn text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

pub fn emulator(arm: ArmKind, hand: bool) -> Emulator {
    let mut config = EmulatorConfig::new(arm);
    config.hand_motion |= hand;
    Emulator::start(config).unwrap()
}

pub fn calibrate(emu: &Emulator, arm: &str, out: &Path) {
    let o = pfp(&[
        "calibrate",
        "--port",
        &emu.port(),
        "--arm",
        arm,
        "--out",
        out.to_str().unwrap(),
        "--seconds",
        "2.3",
    ]);
    assert!(o.status.success(), "{}", text(&o));
}

/// A leader and a follower emulator (both with hand motion), each calibrated into `dir`.
pub fn calibrated_pair(dir: &Path) -> (Emulator, Emulator, PathBuf, PathBuf) {
    let (leader, follower) = (
        emulator(ArmKind::Leader, true),
        emulator(ArmKind::Follower, true),
    );
    let (lcal, fcal) = (dir.join("leader.json"), dir.join("follower.json"));
    calibrate(&leader, "leader", &lcal);
    calibrate(&follower, "follower", &fcal);
    (leader, follower, lcal, fcal)
}

/// An emulated arm (no hand motion) whose servos hold `kind`'s matching calibration, and the
/// file of it in `dir`.
pub fn arm_holding(kind: ArmKind, dir: &Path, name: &str) -> (Emulator, PathBuf) {
    let emu = Emulator::start(EmulatorConfig {
        hand_motion: false,
        ..EmulatorConfig::new(kind)
    })
    .unwrap();
    let cal = pfp_servo_emulator::matching_calibration(kind);
    let role = match kind {
        ArmKind::Leader => pfp_feetech::ArmRole::Leader,
        _ => pfp_feetech::ArmRole::Follower,
    };
    let bus = pfp_feetech::Bus::open(&emu.port(), 1_000_000).unwrap();
    let mut arm = pfp_feetech::So101Arm::connect(bus, role).unwrap();
    arm.set_calibration(cal.clone()).unwrap();
    drop(arm);
    let path = dir.join(format!("{name}.json"));
    cal.save(&path).unwrap();
    (emu, path)
}
