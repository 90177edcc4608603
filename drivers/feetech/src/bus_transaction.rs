//! One transaction on the servo bus: the instruction sent, each status packet read back
//! within its deadline (noise skipped, the abort flag polled), a damaged reply drained, the
//! bus brought back in step after a timeout, and bounded retries with every failed attempt
//! counted in [`BusStats`](super::BusStats).

use std::time::{Duration, Instant};

use super::Bus;
use super::resync::Settled;
use crate::error::{Error, Result};
use crate::protocol::{self, Frame, FrameError, OVERHEAD, StatusErrors};

/// How often a transaction waiting for its reply looks at the abort flag.
const ABORT_POLL: Duration = Duration::from_millis(2);
impl Bus {
    pub(super) fn with_retries<T>(
        &mut self,
        mut attempt: impl FnMut(&mut Self) -> Result<T>,
    ) -> Result<T> {
        self.stats.transactions += 1;
        let mut tries = 0;
        loop {
            match attempt(self) {
                Ok(v) => {
                    self.settle_slack();
                    return Ok(v);
                }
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
        let mut slots = vec![None; expect.len()];
        self.transact_into(id, code, params, expect, &mut slots)?;
        Ok(slots.into_iter().flatten().collect())
    }

    /// [`Bus::transact`] into one slot per expected packet. Where the attempt fails, the slots
    /// it filled hold genuine answers (the servo, the length and the error bits checked, the
    /// bus in step): a SYNC_READ's retry asks only the servos whose slot is empty. A servo
    /// whose reply is missing while a later servo's comes (a SYNC_READ's servos answer in
    /// turn) has its slot left empty, and the later reply still counts.
    pub(super) fn transact_into(
        &mut self,
        id: u8,
        code: u8,
        params: &[u8],
        expect: &[(u8, usize)],
        slots: &mut [Option<Frame>],
    ) -> Result<()> {
        if self.unsettled {
            let marker_id = match id {
                protocol::BROADCAST_ID => expect.first().map_or(id, |(i, _)| *i),
                _ => id,
            };
            match self.resync(marker_id, expect)? {
                Settled::Answered => (self.unsettled, self.silent) = (false, None),
                Settled::Silent => (self.unsettled, self.silent) = (false, Some(marker_id)),
                // Not in step: no reply of this attempt could be trusted.
                Settled::Not if marker_id != protocol::BROADCAST_ID => {
                    return Err(Error::OutOfStep { id: marker_id });
                }
                Settled::Not => {}
            }
        }
        self.send(id, code, params)?;
        let reply_bytes: usize = expect.iter().map(|(_, n)| OVERHEAD + n).sum();
        let timeout = self.reply_window(self.tx.len(), reply_bytes, expect.len());
        let deadline = Instant::now() + timeout;
        let mut next = 0;
        while next < expect.len() {
            let (want_id, _) = expect[next];
            let result = self
                .next_frame(deadline, want_id, (code, timeout))
                .and_then(|frame| {
                    // This servo's reply, or a later one's where the servos between are silent.
                    let k = expect[next..]
                        .iter()
                        .position(|(i, _)| *i == frame.id)
                        .map(|k| next + k)
                        .ok_or(Error::WrongId {
                            expected: want_id,
                            got: frame.id,
                        })?;
                    check_status(code, frame, expect[k].1).map(|f| (k, f))
                });
            match result {
                Ok((_, frame)) if self.silent == Some(frame.id) => {
                    // A servo taken for silent answers. Its silence may have been a reply
                    // slower than the marker's wait, still on its way then: this packet may
                    // answer an older request. The next attempt brings the bus in step first.
                    self.stats.stale_replies += 1;
                    (self.silent, self.unsettled) = (None, true);
                    return Err(Error::Unmatched { id: frame.id });
                }
                Ok((k, frame)) => {
                    if frame.code != 0 {
                        self.stats.flagged_acks += 1;
                    }
                    self.silent = None;
                    slots[k] = Some(frame);
                    next = k + 1;
                }
                Err(e) => {
                    match e {
                        // Its reply may still come: the next attempt settles the bus first,
                        // unless this servo has been silent since a marker heard nothing.
                        Error::Timeout { received, .. } => {
                            self.timed_out_at = Some(self.sent_at);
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
        // A servo skipped over did not answer (its turn is past: nothing of it is on the way).
        match expect.iter().zip(slots.iter()).find(|(_, s)| s.is_none()) {
            Some(((missing, _), _)) => Err(Error::WrongId {
                expected: *missing,
                got: slots.iter().flatten().next().map_or(*missing, |f| f.id),
            }),
            None => Ok(()),
        }
    }

    pub(super) fn send(&mut self, id: u8, code: u8, params: &[u8]) -> Result<()> {
        self.check_abort()?;
        self.tx.clear();
        protocol::encode_into(&mut self.tx, id, code, params);
        self.rx.clear();
        self.sent_at = Instant::now();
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

    pub(super) fn check_abort(&self) -> Result<()> {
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

/// A status packet checked against the instruction and the data length expected: error bits
/// that hold back a read's data, a wrong length.
fn check_status(code: u8, frame: Frame, want_len: usize) -> Result<Frame> {
    if frame.code != 0 && acknowledges(code) {
        // The servo executed the write (or answered the ping) and reports a fault beside it:
        // a torque-off to an overheated servo took effect.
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
