//! One virtual STS3215: its control table (EEPROM guarded by Lock), the homing offset applied
//! to Present_Position, limits on goals, motion toward the goal at a plausible speed, and a
//! thermal and electrical model for telemetry:
//!
//! * Load: the position error through the P gain (full torque at 200 ticks with P = 32),
//!   capped by `Torque_Limit` and `Max_Torque_Limit`; a little while moving.
//! * Temperature rises with load squared (3 °C/s at full load) plus any `hot` fault, and
//!   relaxes toward 30 °C with a 120 s time constant.
//! * The servo's own protection: at 70 °C the overheat bit, and a load at or above
//!   `Overload_Torque` for 2 s the overload bit; either turns torque off (the lock-out SO-101
//!   owners meet) until a RESET. Status packets carry the bits.
//! * Current follows the load (2 A at full torque); the bus sets the voltage (sag with load).
//! * Torque on keeps the goal the servo last held, as a real one does: a driver that does not
//!   set goal = present first sees the arm jump. The goal is clamped to the position limits
//!   as the shaft moves, so a shaft resting outside them jumps to the nearer end.
//! * `Torque_Limit` starts at `Max_Torque_Limit` and never exceeds it; `Goal_Velocity` caps
//!   the shaft's speed where it is set (0: top speed).
//! * The factory EEPROM as the STS3215 ships (Feetech's memory table): status replies to
//!   every instruction, 70 °C temperature limit, 4.0–14.0 V voltage window.
//! * Current is signed like the load (bit 15), as Feetech's SDK reads it.

use std::time::Duration;

use pfp_feetech::protocol::{decode_sign_magnitude, encode_sign_magnitude};
use pfp_feetech::registers::{self as reg, EEPROM_END, Register, STS3215_MODEL, TABLE_SIZE};
use pfp_feetech::telemetry::{STATUS_OVERHEAT, STATUS_OVERLOAD};

/// Top speed of an STS3215 at 12 V, ticks per second (about 0.22 s per 60°).
pub const MAX_SPEED_TICKS_PER_S: f64 = 3400.0;
/// Ambient temperature, °C.
pub const AMBIENT_C: f64 = 30.0;
/// Heating at full load, °C/s, and the cooling time constant, s.
const HEAT_FULL_LOAD_C_S: f64 = 3.0;
const COOLING_TAU_S: f64 = 120.0;
/// The servo's own overheat cut-out, °C, and how long an overload lasts before it trips, s.
pub const OVERHEAT_C: f64 = 70.0;
const OVERLOAD_AFTER_S: f64 = 2.0;
/// Current at full torque, mA; mA per `Present_Current` unit.
const FULL_LOAD_MA: f64 = 2000.0;
const MA_PER_UNIT: f64 = 6.5;

/// How the servo moves while torque is off: left alone, or moved by a hand (scripted).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandMotion {
    /// Centre of the motion, actual ticks.
    pub center: f64,
    /// Half the swing, ticks.
    pub amplitude: f64,
    pub period_s: f64,
}

/// A virtual servo.
#[derive(Debug, Clone)]
pub struct Servo {
    table: [u8; TABLE_SIZE],
    /// Shaft position in ticks before the homing offset (the "actual" position).
    actual: f64,
    velocity: f64,
    hand: Option<HandMotion>,
    pending: Option<(u8, Vec<u8>)>,
    /// Signed load, fraction of full torque.
    load: f64,
    temperature_c: f64,
    /// When the load reached the overload threshold (time since power-on, s).
    overload_since: Option<f64>,
    /// Error bits (`Status` and every status packet).
    status: u8,
    /// Fault: the shaft is blocked (a jam, or a gripper closed on an object).
    pub stalled: bool,
    /// Fault: extra heating, °C/s.
    pub extra_heat_c_s: f64,
}

/// Goals a servo received, for checks that no unsafe goal ever reached the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReceivedGoal {
    pub id: u8,
    pub goal: i32,
    /// The servo's position limits when it arrived.
    pub min: i32,
    pub max: i32,
}

impl Servo {
    /// A servo fresh from the factory, shaft at `actual` ticks: id 1 unless told, 1 Mbaud,
    /// return delay 500 µs, Lock on.
    pub fn factory(id: u8, actual: f64) -> Self {
        let mut s = Self {
            table: [0; TABLE_SIZE],
            actual,
            velocity: 0.0,
            hand: None,
            pending: None,
            load: 0.0,
            temperature_c: AMBIENT_C,
            overload_since: None,
            status: 0,
            stalled: false,
            extra_heat_c_s: 0.0,
        };
        let defaults: [(Register, i32); 22] = [
            (reg::FIRMWARE_MAJOR, 3),
            (reg::FIRMWARE_MINOR, 10),
            (reg::MODEL_NUMBER, i32::from(STS3215_MODEL)),
            (reg::ID, i32::from(id)),
            (reg::BAUD_RATE, 0),
            (reg::RETURN_DELAY_TIME, 250),
            (reg::RESPONSE_STATUS_LEVEL, 1),
            (reg::MAX_TEMPERATURE_LIMIT, 70),
            (reg::MAX_VOLTAGE_LIMIT, 140),
            (reg::MIN_VOLTAGE_LIMIT, 40),
            (reg::MIN_POSITION_LIMIT, 0),
            (reg::MAX_POSITION_LIMIT, 4095),
            (reg::MAX_TORQUE_LIMIT, 1000),
            (reg::PHASE, 0x1C),
            (reg::P_COEFFICIENT, 32),
            (reg::D_COEFFICIENT, 32),
            (reg::PROTECTION_CURRENT, 500),
            (reg::OVERLOAD_TORQUE, 80),
            (reg::TORQUE_LIMIT, 1000),
            (reg::LOCK, 1),
            (reg::PRESENT_VOLTAGE, 120),
            (reg::PRESENT_TEMPERATURE, 30),
        ];
        for (r, v) in defaults {
            s.set(r, v);
        }
        s.refresh();
        let present = s.get(reg::PRESENT_POSITION);
        s.set(reg::GOAL_POSITION, present);
        s
    }

    /// Moves the shaft to `actual` ticks (before the homing offset), as a hand would with
    /// torque off.
    pub fn move_shaft(&mut self, actual: f64) {
        self.actual = actual;
        self.refresh();
    }

    pub fn with_hand(mut self, hand: Option<HandMotion>) -> Self {
        self.hand = hand;
        self
    }

    pub fn id(&self) -> u8 {
        self.table[usize::from(reg::ID.addr)]
    }

    pub fn baud(&self) -> u32 {
        reg::baud_from_code(self.table[usize::from(reg::BAUD_RATE.addr)])
            .unwrap_or(reg::DEFAULT_BAUD)
    }

    /// Return delay: Return_Delay_Time × 2 µs.
    pub fn return_delay(&self) -> Duration {
        Duration::from_micros(2 * u64::from(self.table[usize::from(reg::RETURN_DELAY_TIME.addr)]))
    }

    pub fn torque_on(&self) -> bool {
        self.table[usize::from(reg::TORQUE_ENABLE.addr)] != 0
    }

    /// A register's value, decoded.
    pub fn get(&self, r: Register) -> i32 {
        let a = usize::from(r.addr);
        let raw = if r.len == 2 {
            u16::from_le_bytes([self.table[a], self.table[a + 1]])
        } else {
            u16::from(self.table[a])
        };
        match r.sign_bit {
            Some(bit) => decode_sign_magnitude(raw, bit),
            None => i32::from(raw),
        }
    }

    fn set(&mut self, r: Register, value: i32) {
        let raw = match r.sign_bit {
            Some(bit) => encode_sign_magnitude(value, bit).unwrap_or(0),
            None => value.clamp(0, 0xFFFF) as u16,
        };
        let a = usize::from(r.addr);
        let bytes = raw.to_le_bytes();
        self.table[a] = bytes[0];
        if r.len == 2 {
            self.table[a + 1] = bytes[1];
        }
    }

    /// Moves the shaft for `dt` (`t` is the time since power-on, for the hand script), and
    /// updates load, temperature and the protection bits.
    pub fn advance(&mut self, dt: f64, t: f64) {
        let before = self.actual;
        let mut load = 0.0;
        if self.torque_on() {
            let target = f64::from(self.clamped_goal() + self.get(reg::HOMING_OFFSET));
            // Goal_Velocity (ticks/s) caps the speed where set; 0 is the servo's top speed.
            let asked = f64::from(self.get(reg::GOAL_VELOCITY).unsigned_abs());
            let speed = if asked > 0.0 {
                asked.min(MAX_SPEED_TICKS_PER_S)
            } else {
                MAX_SPEED_TICKS_PER_S
            };
            let step = speed * dt;
            if !self.stalled {
                self.actual += (target - self.actual).clamp(-step, step);
            }
            let gain = f64::from(self.get(reg::P_COEFFICIENT)) / 32.0 / 200.0;
            let limit = f64::from(
                self.get(reg::TORQUE_LIMIT)
                    .min(self.get(reg::MAX_TORQUE_LIMIT)),
            ) / 1000.0;
            load = ((target - self.actual) * gain).clamp(-limit, limit);
        } else if let Some(h) = self.hand {
            self.actual = h.center + h.amplitude * (std::f64::consts::TAU * t / h.period_s).sin();
        }
        if dt > 0.0 {
            self.velocity = (self.actual - before) / dt;
            if self.velocity.abs() > 1.0 && load.abs() < 0.1 {
                load = 0.1 * self.velocity.signum();
            }
        }
        self.load = load;
        self.heat(dt, t);
        self.refresh();
    }

    fn heat(&mut self, dt: f64, t: f64) {
        let heating = HEAT_FULL_LOAD_C_S * self.load * self.load + self.extra_heat_c_s;
        self.temperature_c += dt * (heating - (self.temperature_c - AMBIENT_C) / COOLING_TAU_S);
        let overload = f64::from(self.get(reg::OVERLOAD_TORQUE)) / 100.0;
        if self.torque_on() && self.load.abs() >= overload.max(0.01) {
            let since = *self.overload_since.get_or_insert(t);
            if t - since >= OVERLOAD_AFTER_S {
                self.status |= STATUS_OVERLOAD;
            }
        } else {
            self.overload_since = None;
        }
        if self.temperature_c >= OVERHEAT_C {
            self.status |= STATUS_OVERHEAT;
        }
        if self.status & (STATUS_OVERLOAD | STATUS_OVERHEAT) != 0 {
            // The servo's own protection: torque off until a RESET.
            self.table[usize::from(reg::TORQUE_ENABLE.addr)] = 0;
            self.load = 0.0;
        }
    }

    /// Error bits the servo reports in its status packets.
    pub fn status(&self) -> u8 {
        self.status
    }

    /// Load, fraction of full torque (signed).
    pub fn load(&self) -> f64 {
        self.load
    }

    pub fn temperature_c(&self) -> f64 {
        self.temperature_c
    }

    /// Sets the supply voltage the servo reads, volts.
    pub fn set_voltage(&mut self, volts: f64) {
        self.set(reg::PRESENT_VOLTAGE, (volts * 10.0).round() as i32);
    }

    fn clamped_goal(&self) -> i32 {
        let (min, max) = (
            self.get(reg::MIN_POSITION_LIMIT),
            self.get(reg::MAX_POSITION_LIMIT),
        );
        let goal = self.get(reg::GOAL_POSITION);
        if min < max {
            goal.clamp(min, max)
        } else {
            goal
        }
    }

    /// Writes the Present_* registers from the shaft state.
    fn refresh(&mut self) {
        let present = (self.actual.round() as i32 - self.get(reg::HOMING_OFFSET)).rem_euclid(4096);
        self.set(reg::PRESENT_POSITION, present);
        self.set(
            reg::PRESENT_VELOCITY,
            (self.velocity.round() as i32).clamp(-32767, 32767),
        );
        self.table[usize::from(reg::MOVING.addr)] = u8::from(self.velocity.abs() > 1.0);
        let load = (self.load * 1000.0).round() as i32;
        self.set(reg::PRESENT_LOAD, load.clamp(-1023, 1023));
        self.set(
            reg::PRESENT_TEMPERATURE,
            self.temperature_c.round().clamp(0.0, 255.0) as i32,
        );
        self.set(
            reg::PRESENT_CURRENT,
            (self.load * FULL_LOAD_MA / MA_PER_UNIT).round() as i32,
        );
        self.table[usize::from(reg::STATUS.addr)] = self.status;
    }

    /// READ: `len` bytes from `addr` (zeros past the table).
    pub fn read(&self, addr: u8, len: u8) -> Vec<u8> {
        (usize::from(addr)..usize::from(addr) + usize::from(len))
            .map(|a| self.table.get(a).copied().unwrap_or(0))
            .collect()
    }

    /// WRITE: EEPROM bytes are ignored while Lock = 1; read-only bytes always. Returns the goal
    /// received if the write set Goal_Position.
    pub fn write(&mut self, addr: u8, data: &[u8]) -> Option<ReceivedGoal> {
        let locked = self.table[usize::from(reg::LOCK.addr)] != 0;
        for (i, byte) in data.iter().enumerate() {
            let a = usize::from(addr) + i;
            let read_only = a < usize::from(reg::ID.addr)
                || a >= usize::from(reg::PRESENT_POSITION.addr) && a < 80;
            let eeprom_locked = a < usize::from(EEPROM_END) && locked;
            if a < TABLE_SIZE && !read_only && !eeprom_locked {
                self.table[a] = *byte;
            }
        }
        if self.torque_on() && self.status & (STATUS_OVERLOAD | STATUS_OVERHEAT) != 0 {
            self.table[usize::from(reg::TORQUE_ENABLE.addr)] = 0;
        }
        let cap = self.get(reg::MAX_TORQUE_LIMIT);
        if self.get(reg::TORQUE_LIMIT) > cap {
            self.set(reg::TORQUE_LIMIT, cap);
        }
        let goal_addr = usize::from(reg::GOAL_POSITION.addr);
        let touched = usize::from(addr) <= goal_addr && goal_addr < usize::from(addr) + data.len();
        touched.then(|| ReceivedGoal {
            id: self.id(),
            goal: self.get(reg::GOAL_POSITION),
            min: self.get(reg::MIN_POSITION_LIMIT),
            max: self.get(reg::MAX_POSITION_LIMIT),
        })
    }

    pub fn reg_write(&mut self, addr: u8, data: &[u8]) {
        self.pending = Some((addr, data.to_vec()));
    }

    pub fn action(&mut self) -> Option<ReceivedGoal> {
        let (addr, data) = self.pending.take()?;
        self.write(addr, &data)
    }

    /// RESET: factory table, keeping the id, the shaft, its heat and the faults.
    pub fn reset(&mut self) {
        let mut fresh = Servo::factory(self.id(), self.actual).with_hand(self.hand);
        fresh.temperature_c = self.temperature_c;
        fresh.stalled = self.stalled;
        fresh.extra_heat_c_s = self.extra_heat_c_s;
        *self = fresh;
    }
}

#[cfg(test)]
#[path = "servo_tests.rs"]
mod tests;
