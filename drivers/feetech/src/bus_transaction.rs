//! One transaction on the servo bus: the instruction sent, each status packet read back
//! within its deadline (noise skipped, the abort flag polled), a damaged reply drained, the
//! bus brought back in step after a timeout, and bounded retries with every failed attempt
//! counted in [`BusStats`](super::BusStats).

use std::time::{Duration, Instant};

use super::Bus;
use crate::error::{Error, Result};
use crate::protocol::{self, Frame, FrameError, OVERHEAD, StatusErrors};

/// How a resync ended.
enum Settled {
    /// The marker was answered: nothing older can come.
    Answered,
    /// Nothing came at all: the servo is silent.
    Silent,
    /// Late packets kept coming and the markers ran out: the next attempt tries again.
    Not,
}

/// How often a transaction waiting for its reply looks at the abort flag.
const ABORT_POLL: Duration = Duration::from_millis(2);
/// The resync marker after a timeout: a read from this read-only address (the firmware's
/// version bytes), of these lengths in turn, less those the next attempt expects (no register
/// of the bus is 3, 5 or 6 bytes long).
const MARKER_ADDR: u8 = 0;
const MARKER_LENGTHS: [usize; 3] = [3, 5, 6];
/// The first marker waits this many packet timeouts for its answer (late replies come first),
/// the ones after it this many.
const FIRST_PATIENCE: u32 = 4;
const PATIENCE: u32 = 2;
/// Markers sent at most before one attempt.
const MARKER_ATTEMPTS: usize = 4;

impl Bus {
    pub(super) fn with_retries<T>(
        &mut self,
        mut attempt: impl FnMut(&mut Self) -> Result<T>,
    ) -> Result<T> {
        self.stats.transactions += 1;
        let mut tries = 0;
        loop {
            match attempt(self) {
                Ok(v) => return Ok(v),
                Err(e) => {
                    self.count(&e);
                    if !e.is_retryable() || tries >= self.config.retries {
                        self.stats.failures += 1;
                        return Err(e);
                    }
                    tries += 1;
                    self.stats.retries += 1;
                    tracing::trace!("retry {tries} after: {e}");
                }
            }
        }
    }

    fn count(&mut self, e: &Error) {
        match e {
            Error::Timeout { .. } => self.stats.timeouts += 1,
            Error::Corrupt { .. } => self.stats.corrupt += 1,
            Error::WrongId { .. } => self.stats.wrong_id += 1,
            Error::WrongLength { .. } => self.stats.wrong_length += 1,
            Error::Servo { .. } => self.stats.servo_errors += 1,
            _ => {}
        }
    }

    /// One attempt: send, then receive one status packet per `(id, data length)`.
    pub(super) fn transact(
        &mut self,
        id: u8,
        code: u8,
        params: &[u8],
        expect: &[(u8, usize)],
    ) -> Result<Vec<Frame>> {
        if self.unsettled {
            let marker_id = match id {
                protocol::BROADCAST_ID => expect.first().map_or(id, |(i, _)| *i),
                _ => id,
            };
            match self.resync(marker_id, expect)? {
                Settled::Answered => (self.unsettled, self.silent) = (false, None),
                Settled::Silent => (self.unsettled, self.silent) = (false, Some(marker_id)),
                Settled::Not => {}
            }
        }
        self.send(id, code, params)?;
        let reply_bytes: usize = expect.iter().map(|(_, n)| OVERHEAD + n).sum();
        let timeout = self.packet_timeout(reply_bytes);
        let deadline = Instant::now() + timeout;
        let mut frames = Vec::with_capacity(expect.len());
        for &(want_id, want_len) in expect {
            let result = self
                .next_frame(deadline, want_id, (code, timeout))
                .and_then(|frame| {
                    if frame.id != want_id {
                        Err(Error::WrongId {
                            expected: want_id,
                            got: frame.id,
                        })
                    } else if frame.code != 0 && acknowledges(code) {
                        // The servo executed the write (or answered the ping) and reports a
                        // fault beside it: a torque-off to an overheated servo took effect.
                        tracing::debug!(
                            id = frame.id,
                            errors = %StatusErrors(frame.code),
                            "acknowledged with error bits"
                        );
                        Ok(frame)
                    } else if frame.code != 0 {
                        Err(Error::Servo {
                            id: frame.id,
                            errors: StatusErrors(frame.code),
                        })
                    } else if frame.params.len() != want_len {
                        Err(Error::WrongLength {
                            id: frame.id,
                            expected: want_len,
                            got: frame.params.len(),
                        })
                    } else {
                        Ok(frame)
                    }
                });
            match result {
                Ok(frame) if self.silent == Some(frame.id) => {
                    // A servo taken for silent answers. Its silence may have been a reply
                    // slower than the marker's wait, still on its way then: this packet may
                    // answer an older request. The next attempt brings the bus in step first.
                    self.stats.stale_replies += 1;
                    (self.silent, self.unsettled) = (None, true);
                    return Err(Error::Unmatched { id: frame.id });
                }
                Ok(frame) => {
                    if frame.code != 0 {
                        self.stats.flagged_acks += 1;
                    }
                    self.silent = None;
                    frames.push(frame);
                }
                Err(e) => {
                    match e {
                        // Its reply may still come: the next attempt settles the bus first,
                        // unless this servo has been silent since a marker heard nothing.
                        Error::Timeout { received, .. } => {
                            self.silent = self.silent.filter(|&s| s == want_id && received == 0);
                            self.unsettled |= self.silent.is_none();
                        }
                        _ => {
                            self.silent = None;
                            self.drain()?;
                            // A reply of another length answers another request of this
                            // servo: the bus is out of step, and the reply this attempt waited
                            // for may come after the line went quiet. The next attempt
                            // settles it first.
                            self.unsettled |= matches!(e, Error::WrongLength { .. });
                        }
                    }
                    return Err(e);
                }
            }
        }
        Ok(frames)
    }

    pub(super) fn send(&mut self, id: u8, code: u8, params: &[u8]) -> Result<()> {
        self.check_abort()?;
        self.tx.clear();
        protocol::encode_into(&mut self.tx, id, code, params);
        self.rx.clear();
        let result = self
            .transport
            .clear_input()
            .and_then(|()| self.transport.write_all(&self.tx));
        tracing::trace!(
            id,
            instruction = protocol::instruction_name(code),
            bytes = self.tx.len(),
            "sent"
        );
        result.map_err(|e| self.io_error(e))
    }

    /// Reads until one whole frame is in `rx`, skipping noise before a header.
    pub(super) fn next_frame(
        &mut self,
        deadline: Instant,
        want_id: u8,
        what: (u8, Duration),
    ) -> Result<Frame> {
        let mut buf = [0u8; 256];
        loop {
            if let Some(start) = protocol::find_header(&self.rx) {
                self.rx.drain(..start);
                match protocol::parse_frame(&self.rx) {
                    Ok((frame, used)) => {
                        self.rx.drain(..used);
                        return Ok(frame);
                    }
                    Err(FrameError::Incomplete { .. }) => {}
                    Err(e) => {
                        self.rx.drain(..1);
                        return Err(Error::Corrupt {
                            id: want_id,
                            reason: e.to_string(),
                        });
                    }
                }
            } else {
                // Keep a trailing FF: it may be the first half of a header.
                let keep = usize::from(self.rx.last() == Some(&0xFF));
                let cut = self.rx.len() - keep;
                self.rx.drain(..cut);
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(Error::Timeout {
                    id: want_id,
                    instruction: protocol::instruction_name(what.0),
                    timeout_ms: what.1.as_secs_f64() * 1e3,
                    received: self.rx.len(),
                });
            }
            self.check_abort()?;
            let n = self
                .transport
                .read(&mut buf, (deadline - now).min(ABORT_POLL))
                .map_err(|e| self.io_error(e))?;
            self.rx.extend_from_slice(&buf[..n]);
        }
    }

    /// Before the first attempt after a timeout. The timed-out reply may still be on its way,
    /// and a status packet names the servo but not the request it answers: taken by the next
    /// read of the same servo and length, it would give that read another register's value,
    /// and every read after it the one before its own. So a marker is sent to `id` (a read
    /// from the read-only address 0, of a length this attempt does not expect), and every
    /// packet before the marker's answer is dropped: replies come back in the order of their
    /// requests, so nothing older can follow it. A marker that times out while late packets
    /// were still coming in is followed by another of a different length; one that hears
    /// nothing at all ends it: the servo is silent, nothing is on its way, and until it is
    /// heard from again its timeouts need no marker. Unsettled, the attempt after this one
    /// tries again.
    fn resync(&mut self, id: u8, expect: &[(u8, usize)]) -> Result<Settled> {
        if id == protocol::BROADCAST_ID {
            return Ok(Settled::Not);
        }
        // The lengths go on from the last resync's, so that a late answer to its last
        // marker cannot pass for this one's.
        let usable: Vec<usize> = MARKER_LENGTHS
            .into_iter()
            .filter(|l| expect.iter().all(|(_, n)| n != l))
            .collect();
        for attempt in 0..MARKER_ATTEMPTS {
            let len = match usable.len() {
                0 => MARKER_LENGTHS[0],
                n => usable[self.marker_turn % n],
            };
            self.marker_turn = self.marker_turn.wrapping_add(1);
            self.send(id, protocol::READ, &[MARKER_ADDR, len as u8])?;
            let patience = if attempt == 0 {
                FIRST_PATIENCE
            } else {
                PATIENCE
            };
            let timeout = self.packet_timeout(OVERHEAD + len) * patience;
            let deadline = Instant::now() + timeout;
            let mut heard = false;
            loop {
                match self.next_frame(deadline, id, (protocol::READ, timeout)) {
                    Ok(frame) if frame.id == id && frame.params.len() == len => {
                        self.stats.resyncs += 1;
                        return Ok(Settled::Answered);
                    }
                    Ok(_) => {
                        self.stats.stale_replies += 1;
                        heard = true;
                    }
                    Err(Error::Corrupt { .. }) => heard = true,
                    Err(Error::Timeout { received, .. }) => {
                        heard |= received > 0;
                        break;
                    }
                    Err(e) => return Err(e),
                }
            }
            if !heard {
                return Ok(Settled::Silent);
            }
        }
        Ok(Settled::Not)
    }

    fn check_abort(&self) -> Result<()> {
        if self.abort.is_aborted() {
            return Err(Error::Aborted {
                port: self.transport.name().to_owned(),
            });
        }
        Ok(())
    }

    /// After a damaged reply: wait for the line to go quiet so the next attempt starts clean.
    fn drain(&mut self) -> Result<()> {
        let quiet = self.byte_time() * 20 + Duration::from_millis(2);
        let give_up = Instant::now() + self.packet_timeout(OVERHEAD * 8);
        let mut buf = [0u8; 256];
        while Instant::now() < give_up {
            let n = self
                .transport
                .read(&mut buf, quiet)
                .map_err(|e| self.io_error(e))?;
            if n == 0 {
                break;
            }
        }
        self.rx.clear();
        Ok(())
    }

    pub(super) fn io_error(&self, source: std::io::Error) -> Error {
        Error::Io {
            port: self.transport.name().to_owned(),
            source,
        }
    }
}

/// Whether a status packet with error bits still acknowledges the instruction: the servo
/// executes WRITE, REG_WRITE and RESET and answers PING whatever its error bits say; only a
/// read's data is held back as unreliable.
fn acknowledges(code: u8) -> bool {
    matches!(
        code,
        protocol::WRITE | protocol::REG_WRITE | protocol::PING | protocol::RESET
    )
}
