//! The virtual bus: which servos answer an instruction, with what, and the faults on top.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use pfp_feetech::protocol::{self, BROADCAST_ID, Frame, StatusErrors};

use crate::faults::{Dice, Faults};
use crate::servo::{ReceivedGoal, Servo};

/// One status packet on its way out.
#[derive(Debug, Clone)]
pub struct Reply {
    pub bytes: Vec<u8>,
    /// Baud rate and return delay of the servo that sends it.
    pub baud: u32,
    pub return_delay: Duration,
    /// Extra delay from a "late" fault.
    pub late: Duration,
}

/// Counters of the virtual bus.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EmulatorStats {
    pub requests: u64,
    pub bad_requests: u64,
    pub replies: u64,
    pub dropped: u64,
    pub corrupted: u64,
    pub late: u64,
    pub silent_dead: u64,
    /// Requests lost on the wire (`lose`), and SYNC_WRITE parts a servo missed (`miss_sync`).
    pub lost_requests: u64,
    pub missed_sync_writes: u64,
}

/// How many recent goals and torque changes the log keeps.
pub const LOG_RECENT: usize = 20_000;

/// A goal or torque change as it arrived, with its arrival time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timed<T> {
    pub at: Instant,
    pub what: T,
}

/// A servo's torque went on or off (by a write, or by its own protection).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TorqueChange {
    pub id: u8,
    pub on: bool,
}

/// Every Goal_Position the servos received, summarized (bounded memory for long runs), with
/// the most recent goals and torque changes in arrival order.
#[derive(Debug, Clone, Default)]
pub struct GoalLog {
    pub count: u64,
    /// Goals outside the servo's Min/Max_Position_Limit when they arrived.
    pub outside_limits: u64,
    /// Smallest and largest goal per id (index id − 1, ids 1..=6).
    pub min: [Option<i32>; 6],
    pub max: [Option<i32>; 6],
    pub recent: VecDeque<Timed<ReceivedGoal>>,
    pub torque: VecDeque<Timed<TorqueChange>>,
}

impl GoalLog {
    /// The recent goals of servo `id`, in order.
    pub fn goals_of(&self, id: u8) -> Vec<Timed<i32>> {
        self.recent
            .iter()
            .filter(|g| g.what.id == id)
            .map(|g| Timed {
                at: g.at,
                what: g.what.goal,
            })
            .collect()
    }

    fn torque_change(&mut self, at: Instant, id: u8, on: bool) {
        if self.torque.len() >= LOG_RECENT {
            self.torque.pop_front();
        }
        self.torque.push_back(Timed {
            at,
            what: TorqueChange { id, on },
        });
    }

    fn record(&mut self, g: ReceivedGoal) {
        if self.recent.len() >= LOG_RECENT {
            self.recent.pop_front();
        }
        self.recent.push_back(Timed {
            at: Instant::now(),
            what: g,
        });
        self.count += 1;
        if g.min < g.max && !(g.min..=g.max).contains(&g.goal) {
            self.outside_limits += 1;
        }
        if let Some(i) = usize::from(g.id).checked_sub(1).filter(|i| *i < 6) {
            self.min[i] = Some(self.min[i].map_or(g.goal, |m| m.min(g.goal)));
            self.max[i] = Some(self.max[i].map_or(g.goal, |m| m.max(g.goal)));
        }
    }
}

/// The servos on one bus plus the fault dice.
#[derive(Debug)]
pub struct VirtualBus {
    pub servos: Vec<Servo>,
    pub faults: Faults,
    pub stats: EmulatorStats,
    pub goals: GoalLog,
    dice: Dice,
    start: Instant,
    last: Instant,
    /// Requests still to be lost on purpose ([`VirtualBus::lose_next`]), and of which
    /// instruction (any where `None`).
    lose_next: u32,
    lose_code: Option<u8>,
}

impl VirtualBus {
    pub fn new(servos: Vec<Servo>, faults: Faults) -> Self {
        let now = Instant::now();
        let dice = Dice::new(faults.seed);
        Self {
            servos,
            faults,
            stats: EmulatorStats::default(),
            goals: GoalLog::default(),
            dice,
            start: now,
            last: now,
            lose_next: 0,
            lose_code: None,
        }
    }

    /// Loses the next `n` requests with instruction `code` (any instruction where `None`), as
    /// a wire would, whatever the dice say: a test's one lost packet at a chosen moment.
    pub fn lose_next(&mut self, code: Option<u8>, n: u32) {
        (self.lose_next, self.lose_code) = (n, code);
    }

    pub fn elapsed(&self) -> Duration {
        self.start.elapsed()
    }

    /// Bus speed: that of the first servo (all share one line).
    pub fn baud(&self) -> u32 {
        self.servos
            .first()
            .map_or(pfp_feetech::registers::DEFAULT_BAUD, Servo::baud)
    }

    /// Moves every shaft up to `now` (with the stall and heat faults), then sets the supply
    /// voltage from the total load.
    pub fn advance(&mut self, now: Instant) {
        let dt = now.saturating_duration_since(self.last).as_secs_f64();
        let t = now.saturating_duration_since(self.start).as_secs_f64();
        let mut total_load = 0.0;
        for s in &mut self.servos {
            let on = s.torque_on();
            s.stalled = self.faults.stall == Some(s.id());
            s.extra_heat_c_s = if self.faults.hot == Some(s.id()) {
                self.faults.hot_rate
            } else {
                0.0
            };
            s.advance(dt, t);
            total_load += s.load().abs();
            if on && !s.torque_on() {
                self.goals.torque_change(now, s.id(), false);
            }
        }
        let volts = self.faults.supply_v - 0.6 * total_load;
        for s in &mut self.servos {
            s.set_voltage(volts);
        }
        self.last = now;
    }

    /// Writes `data` at `addr` of servo `i`, logging a goal and a torque change.
    fn write(&mut self, i: usize, addr: u8, data: &[u8], now: Instant) {
        let on = self.servos[i].torque_on();
        if let Some(g) = self.servos[i].write(addr, data) {
            self.goals.record(g);
        }
        let after = self.servos[i].torque_on();
        if on != after {
            let id = self.servos[i].id();
            self.goals.torque_change(now, id, after);
        }
    }

    /// Handles one instruction; returns the status packets, faults applied.
    pub fn handle(&mut self, frame: &Frame, now: Instant) -> Vec<Reply> {
        self.stats.requests += 1;
        self.advance(now);
        let chosen = self.lose_next > 0 && self.lose_code.is_none_or(|c| c == frame.code);
        if chosen {
            self.lose_next -= 1;
        }
        if chosen || self.dice.roll(self.faults.lose) {
            self.stats.lost_requests += 1;
            return Vec::new();
        }
        let p = &frame.params;
        let mut answering: Vec<(usize, Vec<u8>)> = Vec::new();
        let targets: Vec<usize> = self.servo_indices(frame.id);
        match frame.code {
            protocol::PING => answering.extend(targets.iter().map(|i| (*i, Vec::new()))),
            protocol::READ if p.len() == 2 => {
                answering.extend(
                    targets
                        .iter()
                        .map(|i| (*i, self.servos[*i].read(p[0], p[1]))),
                );
            }
            protocol::WRITE | protocol::REG_WRITE if !p.is_empty() => {
                for i in &targets {
                    if frame.code == protocol::WRITE {
                        self.write(*i, p[0], &p[1..], now);
                    } else {
                        self.servos[*i].reg_write(p[0], &p[1..]);
                    }
                    answering.push((*i, Vec::new()));
                }
            }
            protocol::ACTION => {
                for i in &targets {
                    if let Some(g) = self.servos[*i].action() {
                        self.goals.record(g);
                    }
                }
            }
            protocol::RESET => {
                for i in &targets {
                    self.servos[*i].reset();
                    answering.push((*i, Vec::new()));
                }
            }
            protocol::SYNC_READ if p.len() >= 2 && frame.id == BROADCAST_ID => {
                for id in &p[2..] {
                    if let Some(i) = self.servos.iter().position(|s| s.id() == *id) {
                        answering.push((i, self.servos[i].read(p[0], p[1])));
                    }
                }
            }
            protocol::SYNC_WRITE if p.len() >= 2 && frame.id == BROADCAST_ID => {
                let len = usize::from(p[1]);
                for item in p[2..].chunks_exact(len + 1) {
                    if self.dice.roll(self.faults.miss_sync) {
                        self.stats.missed_sync_writes += 1;
                        continue;
                    }
                    if let Some(i) = self.servos.iter().position(|s| s.id() == item[0]) {
                        self.write(i, p[0], &item[1..], now);
                    }
                }
            }
            _ => self.stats.bad_requests += 1,
        }
        // Only PING and SYNC_READ answer a broadcast.
        if frame.id == BROADCAST_ID && !matches!(frame.code, protocol::PING | protocol::SYNC_READ) {
            answering.clear();
        }
        answering
            .into_iter()
            .filter_map(|(i, data)| self.reply(i, frame.id, data))
            .collect()
    }

    fn servo_indices(&self, id: u8) -> Vec<usize> {
        (0..self.servos.len())
            .filter(|i| id == BROADCAST_ID || self.servos[*i].id() == id)
            .collect()
    }

    fn reply(&mut self, index: usize, request_id: u8, data: Vec<u8>) -> Option<Reply> {
        let servo = &self.servos[index];
        // A servo answers with the id it was addressed by (an id change applies after).
        let id = if request_id == BROADCAST_ID {
            servo.id()
        } else {
            request_id
        };
        let (baud, return_delay, status) = (servo.baud(), servo.return_delay(), servo.status());
        if self.faults.dead == Some(servo.id()) && self.elapsed() >= self.faults.dead_after {
            self.stats.silent_dead += 1;
            return None;
        }
        if self.dice.roll(self.faults.drop) {
            self.stats.dropped += 1;
            return None;
        }
        let mut bytes = protocol::encode_status(id, StatusErrors(status), &data);
        if self.dice.roll(self.faults.corrupt) {
            let at = self.dice.below(bytes.len());
            bytes[at] ^= 1 << self.dice.below(8);
            self.stats.corrupted += 1;
        }
        let late = if self.dice.roll(self.faults.late) {
            self.stats.late += 1;
            Duration::from_millis(self.faults.late_ms)
        } else {
            Duration::ZERO
        };
        self.stats.replies += 1;
        Some(Reply {
            bytes,
            baud,
            return_delay,
            late,
        })
    }
}
