//! The servo bus: one transaction at a time, per-packet timeouts from the baud rate, bounded
//! retries, and a count of every failure.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::error::{Error, Result};
use crate::protocol::{self, BROADCAST_ID, OVERHEAD};
use crate::registers::Register;
use crate::transport::{SerialTransport, Transport};

#[path = "bus_latency.rs"]
mod latency;
#[path = "bus_resync.rs"]
mod resync;
#[path = "bus_transaction.rs"]
mod transaction;

pub use latency::{Latency, LatencyFit, MAX_RETURN_DELAY, UNMEASURED_SLACK};

/// Knobs of the bus.
#[derive(Debug, Clone, Copy)]
pub struct BusConfig {
    /// Extra attempts after a failed read or write (LeRobot: `num_retry`, 0 by default). Four:
    /// with reply windows fitted to the adapter an attempt costs a few milliseconds, and a
    /// SYNC_READ's retry asks only the servos still missing.
    pub retries: u8,
    /// The reply window's slack over the wire time and the servos' return delay: the USB
    /// adapter's latency and the host's scheduling.
    pub latency: Latency,
}

impl Default for BusConfig {
    fn default() -> Self {
        Self {
            retries: 4,
            latency: Latency::Measured,
        }
    }
}

/// Counters of what happened on the bus. Every failed attempt is counted once by kind;
/// `failures` counts transactions that failed after all retries.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct BusStats {
    pub transactions: u64,
    pub retries: u64,
    pub timeouts: u64,
    pub corrupt: u64,
    pub wrong_id: u64,
    pub wrong_length: u64,
    pub servo_errors: u64,
    /// Writes, pings and resets acknowledged by a status packet with error bits: the servo
    /// did what was asked and reported a fault (overheat, overload, …) beside it.
    pub flagged_acks: u64,
    pub failures: u64,
    /// Timeouts after which the bus was brought back in step by a marker read, and the late
    /// replies dropped on the way (each would have answered a later request).
    pub resyncs: u64,
    pub stale_replies: u64,
}

impl BusStats {
    /// Failed attempts of any kind.
    pub fn failed_attempts(&self) -> u64 {
        self.timeouts + self.corrupt + self.wrong_id + self.wrong_length + self.servo_errors
    }
}

/// Aborts the bus's transaction in progress from another thread: its wait for a reply ends
/// within 2 ms with [`Error::Aborted`], and no retry follows, so a thread that needs the bus
/// to halt the arm (the watchdog) gets it at once instead of after every timeout and retry.
#[derive(Debug, Clone, Default)]
pub struct AbortHandle(Arc<AtomicBool>);

impl AbortHandle {
    /// Aborts the transaction in progress and every one after, until [`AbortHandle::clear`].
    pub fn abort(&self) {
        self.0.store(true, Ordering::Release);
    }

    pub fn clear(&self) {
        self.0.store(false, Ordering::Release);
    }

    pub fn is_aborted(&self) -> bool {
        self.0.load(Ordering::Acquire)
    }
}

/// A servo bus over any [`Transport`].
pub struct Bus {
    transport: Box<dyn Transport>,
    config: BusConfig,
    stats: BusStats,
    rx: Vec<u8>,
    tx: Vec<u8>,
    abort: AbortHandle,
    /// A reply timed out: the next attempt brings the bus back in step first.
    unsettled: bool,
    /// The servo of a resync that heard nothing, while nothing was heard since: it is not
    /// answering, so its timeouts leave nothing on the way.
    silent: Option<u8>,
    /// Resync markers sent so far: the next one's length follows on from the last one's; the
    /// markers sent since the last one answered.
    marker_turn: usize,
    pending_markers: Vec<resync::Marker>,
    /// The reply window's slack in use ([`BusConfig::latency`], or what was measured).
    slack: Duration,
    /// Each servo's return delay, as the reply window allows for it.
    return_delay: Duration,
    /// What the connect-time measurement found, where it ran.
    fit: Option<LatencyFit>,
    /// The slack fitted or given: a slack widened by late replies comes back to it.
    fitted_slack: Duration,
    /// When the last request went out, and when the last one that timed out did.
    sent_at: Instant,
    timed_out_at: Option<Instant>,
}

impl std::fmt::Debug for Bus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bus")
            .field("port", &self.transport.name())
            .field("stats", &self.stats)
            .finish()
    }
}

impl Bus {
    /// Opens a serial port at `baud` with the default configuration.
    pub fn open(path: &str, baud: u32) -> Result<Self> {
        Ok(Self::new(
            Box::new(SerialTransport::open(path, baud)?),
            BusConfig::default(),
        ))
    }

    pub fn new(transport: Box<dyn Transport>, config: BusConfig) -> Self {
        Self {
            transport,
            config,
            stats: BusStats::default(),
            rx: Vec::new(),
            tx: Vec::new(),
            abort: AbortHandle::default(),
            unsettled: false,
            silent: None,
            marker_turn: 0,
            pending_markers: Vec::new(),
            slack: config.latency.initial_slack(),
            return_delay: MAX_RETURN_DELAY,
            fit: None,
            fitted_slack: config.latency.initial_slack(),
            sent_at: Instant::now(),
            timed_out_at: None,
        }
    }

    /// The handle that aborts this bus's transactions from another thread.
    pub fn abort_handle(&self) -> AbortHandle {
        self.abort.clone()
    }

    pub fn port(&self) -> &str {
        self.transport.name()
    }

    pub fn baud_rate(&self) -> u32 {
        self.transport.baud_rate()
    }

    pub fn set_baud_rate(&mut self, baud: u32) -> Result<()> {
        self.transport
            .set_baud_rate(baud)
            .map_err(|e| self.io_error(e))
    }

    pub fn stats(&self) -> BusStats {
        self.stats
    }

    pub fn config(&self) -> BusConfig {
        self.config
    }

    /// Time of one byte on the wire (start, 8 data, stop bits).
    pub fn byte_time(&self) -> Duration {
        Duration::from_nanos(10_000_000_000 / u64::from(self.baud_rate().max(1)))
    }

    /// How long to wait for one status packet of `reply_bytes`: its wire time and three bytes
    /// more, the servo's return delay and the slack.
    pub fn packet_timeout(&self, reply_bytes: usize) -> Duration {
        self.reply_window(0, reply_bytes, 1)
    }

    /// How long to wait, from the end of sending, for `replies` status packets of
    /// `reply_bytes` in all after a request of `request_bytes`: the request's and the replies'
    /// wire time and three bytes more, each servo's return delay, and the slack (the adapter's
    /// latency, fitted at connect or given).
    pub fn reply_window(
        &self,
        request_bytes: usize,
        reply_bytes: usize,
        replies: usize,
    ) -> Duration {
        self.byte_time() * (request_bytes + reply_bytes + 3) as u32
            + self.return_delay * replies as u32
            + self.slack
    }

    /// The reply window's slack in use.
    pub fn slack(&self) -> Duration {
        self.slack
    }

    /// The servos answer after this return delay (the arm's connect-time settings write it).
    pub fn set_return_delay(&mut self, delay: Duration) {
        self.return_delay = delay;
    }

    /// What the connect-time measurement found, where it ran.
    pub fn latency_fit(&self) -> Option<LatencyFit> {
        self.fit
    }

    /// PING `id`; `Ok(())` when it answers.
    pub fn ping(&mut self, id: u8) -> Result<()> {
        self.with_retries(|bus| bus.transact(id, protocol::PING, &[], &[(id, 0)]).map(drop))
    }

    /// PING to every id; the ids that answered, in order.
    pub fn broadcast_ping(&mut self) -> Result<Vec<u8>> {
        self.send(BROADCAST_ID, protocol::PING, &[])?;
        let timeout = self.packet_timeout(OVERHEAD * usize::from(protocol::MAX_ID));
        let deadline = Instant::now() + timeout;
        let mut ids = Vec::new();
        loop {
            match self.next_frame(deadline, BROADCAST_ID, (protocol::PING, timeout)) {
                Ok(frame) => ids.push(frame.id),
                Err(Error::Timeout { .. }) => break,
                Err(e) if e.is_retryable() => {
                    tracing::debug!("broadcast ping: {e}");
                    self.stats.corrupt += 1;
                }
                Err(e) => return Err(e),
            }
        }
        ids.sort_unstable();
        ids.dedup();
        Ok(ids)
    }

    /// READ `len` bytes from `addr` of servo `id`.
    pub fn read_bytes(&mut self, id: u8, addr: u8, len: u8) -> Result<Vec<u8>> {
        let expect = [(id, usize::from(len))];
        let mut frames =
            self.with_retries(|bus| bus.transact(id, protocol::READ, &[addr, len], &expect))?;
        Ok(frames.pop().map(|f| f.params).unwrap_or_default())
    }

    /// READ one register, decoded (sign-magnitude where the register is signed).
    pub fn read_register(&mut self, id: u8, reg: Register) -> Result<i32> {
        let bytes = self.read_bytes(id, reg.addr, reg.len)?;
        Ok(decode_value(reg, &bytes))
    }

    /// WRITE bytes at `addr`; waits for the status packet unless `id` is the broadcast id.
    pub fn write_bytes(&mut self, id: u8, addr: u8, data: &[u8]) -> Result<()> {
        self.write_instruction(id, protocol::WRITE, addr, data)
    }

    /// WRITE one register, encoded (sign-magnitude where the register is signed).
    pub fn write_register(&mut self, id: u8, reg: Register, value: i32) -> Result<()> {
        let data = encode_value(reg, value)?;
        self.write_bytes(id, reg.addr, &data)
    }

    /// REG_WRITE: stored by the servo, applied on [`Bus::action`].
    pub fn reg_write(&mut self, id: u8, addr: u8, data: &[u8]) -> Result<()> {
        self.write_instruction(id, protocol::REG_WRITE, addr, data)
    }

    /// ACTION (broadcast, no reply): every servo applies its pending REG_WRITE.
    pub fn action(&mut self) -> Result<()> {
        self.send(BROADCAST_ID, protocol::ACTION, &[])
    }

    /// SYNC_READ `len` bytes at `addr` from each id; one data vector per id, in order. A retry
    /// asks only the servos whose answer is still missing: one lost or damaged reply costs
    /// one short read, not all six again.
    pub fn sync_read(&mut self, addr: u8, len: u8, ids: &[u8]) -> Result<Vec<Vec<u8>>> {
        let mut got: Vec<Option<Vec<u8>>> = vec![None; ids.len()];
        self.with_retries(|bus| {
            let missing: Vec<usize> = (0..ids.len()).filter(|&i| got[i].is_none()).collect();
            let mut params = vec![addr, len];
            params.extend(missing.iter().map(|&i| ids[i]));
            let expect: Vec<(u8, usize)> = missing
                .iter()
                .map(|&i| (ids[i], usize::from(len)))
                .collect();
            let mut slots = vec![None; expect.len()];
            let result = bus.transact_into(
                BROADCAST_ID,
                protocol::SYNC_READ,
                &params,
                &expect,
                &mut slots,
            );
            for (&i, slot) in missing.iter().zip(slots) {
                if let Some(frame) = slot {
                    got[i] = Some(frame.params);
                }
            }
            result
        })?;
        Ok(got.into_iter().map(Option::unwrap_or_default).collect())
    }

    /// SYNC_WRITE `len` bytes at `addr` to each `(id, data)`; no reply.
    pub fn sync_write(&mut self, addr: u8, len: u8, items: &[(u8, &[u8])]) -> Result<()> {
        let mut params = vec![addr, len];
        for (id, data) in items {
            if data.len() != usize::from(len) {
                return Err(Error::WrongLength {
                    id: *id,
                    expected: usize::from(len),
                    got: data.len(),
                });
            }
            params.push(*id);
            params.extend_from_slice(data);
        }
        self.send(BROADCAST_ID, protocol::SYNC_WRITE, &params)
    }

    fn write_instruction(&mut self, id: u8, code: u8, addr: u8, data: &[u8]) -> Result<()> {
        let mut params = Vec::with_capacity(data.len() + 1);
        params.push(addr);
        params.extend_from_slice(data);
        if id == BROADCAST_ID {
            return self.send(id, code, &params);
        }
        self.with_retries(|bus| bus.transact(id, code, &params, &[(id, 0)]).map(drop))
    }
}

/// Little-endian bytes of `value` for `reg`, sign-magnitude where the register is signed.
pub fn encode_value(reg: Register, value: i32) -> Result<Vec<u8>> {
    let out_of_range = || Error::OutOfRange {
        register: reg.name,
        value: i64::from(value),
        max: reg.max_magnitude(),
    };
    let raw: u32 = match reg.sign_bit {
        Some(bit) => {
            u32::from(protocol::encode_sign_magnitude(value, bit).ok_or_else(out_of_range)?)
        }
        None => u32::try_from(value)
            .ok()
            .filter(|v| *v <= reg.max_magnitude())
            .ok_or_else(out_of_range)?,
    };
    Ok(raw.to_le_bytes()[..usize::from(reg.len)].to_vec())
}

/// Decodes little-endian bytes of `reg`.
pub fn decode_value(reg: Register, bytes: &[u8]) -> i32 {
    let raw = bytes
        .iter()
        .take(4)
        .rev()
        .fold(0u32, |acc, b| (acc << 8) | u32::from(*b));
    match reg.sign_bit {
        // Registers are at most 2 bytes wide, so the raw value fits 16 bits.
        Some(bit) => protocol::decode_sign_magnitude(raw as u16, bit),
        None => raw as i32,
    }
}

#[cfg(test)]
#[path = "bus_tests.rs"]
mod tests;
