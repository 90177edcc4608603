#![allow(clippy::unwrap_used)]

use super::*;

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
