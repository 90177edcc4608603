//! Motor telemetry (temperature, load, current, voltage, status) and the protection that acts
//! on it: warn, limit the gripper's grip, then halt.
//!
//! One block read of addresses 56..=70 (`Present_Position` .. `Present_Current`, 15 bytes)
//! gives a motor's whole state; [`crate::So101Arm::poll_telemetry`] reads one motor per call,
//! round-robin, so a 30 Hz loop samples each motor at 5 Hz.

use std::time::{Duration, Instant};

use crate::bus::decode_value;
use crate::registers as reg;

/// First address and length of the telemetry block.
pub const BLOCK_ADDR: u8 = reg::PRESENT_POSITION.addr;
pub const BLOCK_LEN: u8 = reg::PRESENT_CURRENT.addr + reg::PRESENT_CURRENT.len - BLOCK_ADDR;

/// Milliamperes per `Present_Current` unit (STS3215).
pub const MA_PER_CURRENT_UNIT: f64 = 6.5;

/// Status bits of the STS3215 (the `Status` register and every status packet).
pub const STATUS_VOLTAGE: u8 = 1;
pub const STATUS_OVERHEAT: u8 = 4;
pub const STATUS_OVERCURRENT: u8 = 8;
pub const STATUS_OVERLOAD: u8 = 32;

/// One motor's telemetry sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorTelemetry {
    pub temperature_c: f64,
    /// Signed load, percent of the maximum torque.
    pub load_pct: f64,
    pub current_ma: f64,
    pub voltage_v: f64,
    /// The `Status` register's error bits.
    pub status: u8,
    pub read_at: Instant,
}

impl MotorTelemetry {
    /// Decodes a block read at [`BLOCK_ADDR`] of [`BLOCK_LEN`] bytes.
    pub fn decode(block: &[u8], read_at: Instant) -> Option<Self> {
        if block.len() < usize::from(BLOCK_LEN) {
            return None;
        }
        let at = |r: reg::Register| {
            let a = usize::from(r.addr - BLOCK_ADDR);
            decode_value(r, &block[a..a + usize::from(r.len)])
        };
        Some(Self {
            temperature_c: f64::from(at(reg::PRESENT_TEMPERATURE)),
            load_pct: f64::from(at(reg::PRESENT_LOAD)) / 10.0,
            current_ma: f64::from(at(reg::PRESENT_CURRENT)) * MA_PER_CURRENT_UNIT,
            voltage_v: f64::from(at(reg::PRESENT_VOLTAGE)) / 10.0,
            status: at(reg::STATUS) as u8,
            read_at,
        })
    }
}

/// When telemetry warns, limits the grip and halts. Defaults for the STS3215 on an SO-101:
/// its own overheat cut-out is at 70 °C, so warn at 55 °C and halt at 65 °C; a sustained load
/// above 80 % (the servo's own overload point) for 2 s halts; the gripper's grip is limited to
/// 15 % torque once it has pushed above 30 % for 1.5 s (a sustained grip is what burns SO-101
/// grippers out); the supply sagging below 80 % of what it read first warns, below 65 % halts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thresholds {
    pub warn_temperature_c: f64,
    pub halt_temperature_c: f64,
    pub warn_load_pct: f64,
    pub halt_load_pct: f64,
    /// How long the load must stay above `halt_load_pct` to halt.
    pub halt_load_after: Duration,
    pub grip_load_pct: f64,
    pub grip_after: Duration,
    /// The gripper's torque limit once its grip is limited, percent.
    pub grip_torque_pct: f64,
    pub warn_voltage_fraction: f64,
    pub halt_voltage_fraction: f64,
    /// The arm's rated supply, volts (12 for a follower of 12 V motors, 5 for a leader or a
    /// 7.4 V-motor arm): the voltage fractions are of this. `None`: of the first reading,
    /// which cannot tell a 5 V supply on a 12 V arm.
    pub rated_supply_v: Option<f64>,
}

impl Default for Thresholds {
    fn default() -> Self {
        Self {
            warn_temperature_c: 55.0,
            halt_temperature_c: 65.0,
            warn_load_pct: 60.0,
            halt_load_pct: 80.0,
            halt_load_after: Duration::from_secs(2),
            grip_load_pct: 30.0,
            grip_after: Duration::from_millis(1500),
            grip_torque_pct: 15.0,
            warn_voltage_fraction: 0.80,
            halt_voltage_fraction: 0.65,
            rated_supply_v: None,
        }
    }
}

/// What the protection decided about one sample.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    Ok,
    Warn(String),
    /// Limit the gripper's torque to [`Thresholds::grip_torque_pct`].
    LimitGrip(String),
    Halt(String),
}

/// Per-motor protection state (sustained-load timers, the first voltage).
#[derive(Debug, Clone, Default)]
pub struct Monitor {
    pub thresholds: Thresholds,
    high_load_since: [Option<Instant>; 6],
    grip_since: Option<Instant>,
    first_voltage: Option<f64>,
}

impl Monitor {
    pub fn new(thresholds: Thresholds) -> Self {
        Self {
            thresholds,
            ..Self::default()
        }
    }

    /// Judges motor `index`'s sample (`name` for the messages); `gripper` marks the gripper.
    pub fn check(
        &mut self,
        index: usize,
        name: &str,
        t: &MotorTelemetry,
        gripper: bool,
    ) -> Verdict {
        let th = self.thresholds;
        let load = t.load_pct.abs();
        if t.status & (STATUS_OVERHEAT | STATUS_OVERLOAD | STATUS_OVERCURRENT) != 0 {
            return Verdict::Halt(format!(
                "{name} reports {} (status {:#04x})",
                status_text(t.status),
                t.status
            ));
        }
        if t.temperature_c >= th.halt_temperature_c {
            return Verdict::Halt(format!(
                "{name} is at {:.0} °C (halt at {:.0} °C)",
                t.temperature_c, th.halt_temperature_c
            ));
        }
        let since = &mut self.high_load_since[index.min(5)];
        if load >= th.halt_load_pct {
            let start = *since.get_or_insert(t.read_at);
            if t.read_at.saturating_duration_since(start) >= th.halt_load_after {
                return Verdict::Halt(format!(
                    "{name} has pushed at {load:.0} % load for {:.1} s (halt above {:.0} %)",
                    th.halt_load_after.as_secs_f64(),
                    th.halt_load_pct
                ));
            }
        } else {
            *since = None;
        }
        let first = th
            .rated_supply_v
            .unwrap_or_else(|| *self.first_voltage.get_or_insert(t.voltage_v));
        if first > 0.0 && t.voltage_v < th.halt_voltage_fraction * first {
            return Verdict::Halt(format!(
                "the supply sagged to {:.1} V at {name} (from {first:.1} V)",
                t.voltage_v
            ));
        }
        if gripper {
            if load >= th.grip_load_pct {
                let start = *self.grip_since.get_or_insert(t.read_at);
                if t.read_at.saturating_duration_since(start) >= th.grip_after {
                    self.grip_since = None;
                    return Verdict::LimitGrip(format!(
                        "the gripper has squeezed at {load:.0} % for {:.1} s: its torque is \
                         limited to {:.0} %",
                        th.grip_after.as_secs_f64(),
                        th.grip_torque_pct
                    ));
                }
            } else {
                self.grip_since = None;
            }
        }
        if t.temperature_c >= th.warn_temperature_c {
            return Verdict::Warn(format!("{name} is at {:.0} °C", t.temperature_c));
        }
        if load >= th.warn_load_pct {
            return Verdict::Warn(format!("{name} is at {load:.0} % load"));
        }
        if first > 0.0 && t.voltage_v < th.warn_voltage_fraction * first {
            return Verdict::Warn(format!("the supply sagged to {:.1} V", t.voltage_v));
        }
        Verdict::Ok
    }
}

/// The status bits in words.
pub fn status_text(status: u8) -> String {
    let names = [
        (STATUS_VOLTAGE, "input voltage error"),
        (2, "angle error"),
        (STATUS_OVERHEAT, "overheating"),
        (STATUS_OVERCURRENT, "over-current"),
        (STATUS_OVERLOAD, "overload"),
    ];
    let found: Vec<&str> = names
        .iter()
        .filter(|(bit, _)| status & bit != 0)
        .map(|(_, n)| *n)
        .collect();
    if found.is_empty() {
        "no error".into()
    } else {
        found.join(", ")
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn sample(temperature_c: f64, load_pct: f64, voltage_v: f64, at: Instant) -> MotorTelemetry {
        MotorTelemetry {
            temperature_c,
            load_pct,
            current_ma: 0.0,
            voltage_v,
            status: 0,
            read_at: at,
        }
    }

    #[test]
    fn the_block_decodes_every_field() {
        let mut block = vec![0u8; usize::from(BLOCK_LEN)];
        block[4..6].copy_from_slice(&(0x400u16 | 250).to_le_bytes()); // load −25 %
        block[6] = 118; // 11.8 V
        block[7] = 47;
        block[9] = STATUS_OVERLOAD;
        block[13..15].copy_from_slice(&100u16.to_le_bytes());
        let t = MotorTelemetry::decode(&block, Instant::now()).unwrap();
        assert_eq!(BLOCK_LEN, 15);
        assert_eq!(t.load_pct, -25.0);
        assert!((t.voltage_v - 11.8).abs() < 1e-9);
        assert_eq!(t.temperature_c, 47.0);
        assert_eq!(t.status, STATUS_OVERLOAD);
        assert_eq!(t.current_ma, 650.0);
        assert!(MotorTelemetry::decode(&block[..10], Instant::now()).is_none());
    }

    #[test]
    fn a_negative_current_reads_negative_not_as_two_hundred_amperes() {
        // 40 units flowing back, as the servo sends it: bit 15 set (Feetech's SDK).
        let mut block = vec![0u8; usize::from(BLOCK_LEN)];
        block[13..15].copy_from_slice(&(0x8000u16 | 40).to_le_bytes());
        let t = MotorTelemetry::decode(&block, Instant::now()).unwrap();
        assert_eq!(t.current_ma, -260.0);
    }

    #[test]
    fn heat_warns_then_halts_and_a_sustained_load_halts() {
        let mut m = Monitor::default();
        let t0 = Instant::now();
        assert_eq!(
            m.check(0, "a", &sample(40.0, 5.0, 12.0, t0), false),
            Verdict::Ok
        );
        assert!(matches!(
            m.check(0, "a", &sample(57.0, 5.0, 12.0, t0), false),
            Verdict::Warn(_)
        ));
        assert!(matches!(
            m.check(0, "a", &sample(66.0, 5.0, 12.0, t0), false),
            Verdict::Halt(_)
        ));
        let s = |dt: u64, load: f64| sample(40.0, load, 12.0, t0 + Duration::from_millis(dt));
        assert!(matches!(
            m.check(1, "b", &s(0, 85.0), false),
            Verdict::Warn(_)
        ));
        assert!(matches!(
            m.check(1, "b", &s(1000, 85.0), false),
            Verdict::Warn(_)
        ));
        assert!(matches!(
            m.check(1, "b", &s(2100, 85.0), false),
            Verdict::Halt(_)
        ));
        assert!(matches!(m.check(2, "c", &s(0, 10.0), false), Verdict::Ok));
        assert!(matches!(
            m.check(2, "c", &sample(40.0, 1.0, 7.0, t0), false),
            Verdict::Halt(_)
        ));
    }

    #[test]
    fn a_5_v_supply_on_a_12_v_arm_halts_once_the_rating_is_known() {
        let t0 = Instant::now();
        // Relative to the first reading, a 5 V supply looks steady.
        let mut m = Monitor::default();
        assert_eq!(
            m.check(0, "a", &sample(30.0, 5.0, 5.0, t0), false),
            Verdict::Ok
        );
        let mut m = Monitor::new(Thresholds {
            rated_supply_v: Some(12.0),
            ..Thresholds::default()
        });
        assert!(matches!(
            m.check(0, "a", &sample(30.0, 5.0, 5.0, t0), false),
            Verdict::Halt(_)
        ));
        assert_eq!(
            m.check(0, "a", &sample(30.0, 5.0, 11.8, t0), false),
            Verdict::Ok
        );
    }

    #[test]
    fn a_sustained_grip_is_limited_and_a_short_one_is_not() {
        let mut m = Monitor::default();
        let t0 = Instant::now();
        let s = |dt: u64, load: f64| sample(40.0, load, 12.0, t0 + Duration::from_millis(dt));
        assert_eq!(m.check(5, "gripper", &s(0, 45.0), true), Verdict::Ok);
        assert_eq!(m.check(5, "gripper", &s(1000, 45.0), true), Verdict::Ok);
        assert_eq!(m.check(5, "gripper", &s(1200, 5.0), true), Verdict::Ok);
        assert_eq!(m.check(5, "gripper", &s(2000, 45.0), true), Verdict::Ok);
        assert!(matches!(
            m.check(5, "gripper", &s(3600, 45.0), true),
            Verdict::LimitGrip(_)
        ));
    }
}
