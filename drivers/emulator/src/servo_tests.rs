#![allow(clippy::unwrap_used)]

use super::*;
use pfp_feetech::telemetry::{STATUS_OVERHEAT, STATUS_OVERLOAD};

fn unlocked(id: u8) -> Servo {
    let mut s = Servo::factory(id, 2500.0);
    s.write(reg::LOCK.addr, &[0]);
    s
}

#[test]
fn factory_servo_is_an_sts3215() {
    let s = Servo::factory(1, 2048.0);
    assert_eq!(s.read(3, 2), vec![0x09, 0x03]);
    assert_eq!(s.get(reg::PRESENT_POSITION), 2048);
    assert_eq!(s.return_delay(), Duration::from_micros(500));
}

#[test]
fn eeprom_needs_lock_zero() {
    let mut s = Servo::factory(1, 2048.0);
    s.write(reg::ID.addr, &[6]);
    assert_eq!(s.id(), 1);
    s.write(reg::LOCK.addr, &[0]);
    s.write(reg::ID.addr, &[6]);
    assert_eq!(s.id(), 6);
    s.write(reg::MODEL_NUMBER.addr, &[0, 0]);
    assert_eq!(s.get(reg::MODEL_NUMBER), 777);
}

#[test]
fn homing_offset_shifts_present_position() {
    let mut s = unlocked(1);
    s.write(reg::HOMING_OFFSET.addr, &[0x35, 0x08]); // −53
    s.advance(0.0, 0.0);
    assert_eq!(s.get(reg::PRESENT_POSITION), 2553);
    s.write(reg::HOMING_OFFSET.addr, &[0xC4, 0x01]); // +452
    s.advance(0.0, 0.0);
    assert_eq!(s.get(reg::PRESENT_POSITION), 2048);
}

#[test]
fn torque_on_moves_toward_the_clamped_goal_at_top_speed() {
    let mut s = unlocked(1);
    s.write(reg::MAX_POSITION_LIMIT.addr, &[0xC4, 0x09]); // 2500
    s.write(reg::TORQUE_ENABLE.addr, &[1]);
    let goal = s.write(reg::GOAL_POSITION.addr, &[0x00, 0x0C]).unwrap(); // 3072
    assert_eq!((goal.goal, goal.max), (3072, 2500));
    s.write(reg::GOAL_POSITION.addr, &[0xD0, 0x07]); // 2000
    s.advance(0.1, 0.0);
    assert_eq!(s.get(reg::PRESENT_POSITION), 2160);
    s.advance(1.0, 0.0);
    assert_eq!(s.get(reg::PRESENT_POSITION), 2000);
    s.write(reg::GOAL_POSITION.addr, &[0x00, 0x0C]);
    s.advance(1.0, 0.0);
    assert_eq!(s.get(reg::PRESENT_POSITION), 2500);
}

#[test]
fn torque_off_stays_put_or_follows_the_hand() {
    let mut still = Servo::factory(1, 1000.0);
    still.advance(1.0, 1.0);
    assert_eq!(still.get(reg::PRESENT_POSITION), 1000);
    let hand = HandMotion {
        center: 2000.0,
        amplitude: 500.0,
        period_s: 4.0,
    };
    let mut moved = Servo::factory(1, 2000.0).with_hand(Some(hand));
    moved.advance(1.0, 1.0);
    assert_eq!(moved.get(reg::PRESENT_POSITION), 2500);
}

#[test]
fn reg_write_waits_for_action() {
    let mut s = unlocked(1);
    s.reg_write(reg::P_COEFFICIENT.addr, &[16]);
    assert_eq!(s.get(reg::P_COEFFICIENT), 32);
    s.action();
    assert_eq!(s.get(reg::P_COEFFICIENT), 16);
}

#[test]
fn torque_on_keeps_the_goal_the_servo_last_held() {
    let mut s = unlocked(1);
    s.write(reg::GOAL_POSITION.addr, &3000u16.to_le_bytes());
    s.write(reg::TORQUE_ENABLE.addr, &[1]);
    s.advance(1.0, 1.0);
    assert_eq!(
        s.get(reg::PRESENT_POSITION),
        3000,
        "a real servo jumps to a stale goal"
    );
}

#[test]
fn a_stalled_shaft_loads_up_heats_and_trips_the_overload_cut_out() {
    let mut s = unlocked(6);
    s.stalled = true;
    s.write(reg::OVERLOAD_TORQUE.addr, &[25]);
    s.write(reg::TORQUE_ENABLE.addr, &[1]);
    s.write(reg::GOAL_POSITION.addr, &1500u16.to_le_bytes());
    s.advance(0.1, 0.1);
    assert_eq!(s.get(reg::PRESENT_POSITION), 2500);
    assert_eq!(
        s.get(reg::PRESENT_LOAD),
        -1000,
        "full torque against the block"
    );
    assert!(
        s.get(reg::PRESENT_CURRENT) < -250,
        "current signed like the load (bit 15)"
    );
    for i in 2..=15 {
        s.advance(0.1, 0.1 * f64::from(i));
    }
    assert!(s.temperature_c() > AMBIENT_C + 3.0, "{}", s.temperature_c());
    assert!(s.torque_on(), "not yet 2 s");
    for i in 16..=25 {
        s.advance(0.1, 0.1 * f64::from(i));
    }
    assert_eq!(s.status() & STATUS_OVERLOAD, STATUS_OVERLOAD);
    assert!(!s.torque_on(), "the cut-out turns torque off");
    s.write(reg::TORQUE_ENABLE.addr, &[1]);
    assert!(!s.torque_on(), "and keeps it off until a reset");
}

#[test]
fn a_lower_torque_limit_lowers_the_load_and_a_hot_motor_overheats() {
    let mut s = unlocked(6);
    s.stalled = true;
    s.write(reg::TORQUE_ENABLE.addr, &[1]);
    s.write(reg::TORQUE_LIMIT.addr, &150u16.to_le_bytes());
    s.write(reg::GOAL_POSITION.addr, &1500u16.to_le_bytes());
    s.advance(0.1, 0.1);
    assert_eq!(s.get(reg::PRESENT_LOAD), -150);
    let mut hot = unlocked(3);
    hot.extra_heat_c_s = 20.0;
    for i in 1..=20 {
        hot.advance(0.1, 0.1 * f64::from(i));
    }
    assert!(
        (hot.temperature_c() - 70.0).abs() < 2.0,
        "{}",
        hot.temperature_c()
    );
    for i in 21..=25 {
        hot.advance(0.1, 0.1 * f64::from(i));
    }
    assert_eq!(hot.status() & STATUS_OVERHEAT, STATUS_OVERHEAT);
}
