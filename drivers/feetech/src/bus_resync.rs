//! Bringing the bus back in step after a timeout: marker reads whose answers can only be
//! their own, the late packets before them dropped, a silent servo told from a slow one.

use std::time::{Duration, Instant};

use super::Bus;
use crate::error::{Error, Result};
use crate::protocol::{self, OVERHEAD};

/// How a resync ended.
pub(super) enum Settled {
    /// The marker was answered: nothing older can come.
    Answered,
    /// Nothing came at all: the servo is silent.
    Silent,
    /// Late packets kept coming and the markers ran out: the next attempt tries again.
    Not,
}

/// The resync marker after a timeout: a read from this read-only address (the firmware's
/// version bytes onwards), of these lengths in turn, less those the next attempt expects and
/// those of markers whose answers are still on their way. No read of the driver's is of these
/// lengths (its reads are 1, 2, 4 and 15 bytes long).
const MARKER_ADDR: u8 = 0;
const MARKER_LENGTHS: [usize; 11] = [3, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14];
/// A marker unanswered for this long is taken as lost: no reply comes a second late.
const MARKER_MEMORY: Duration = Duration::from_secs(1);

/// A marker sent since the last one answered: its answer may still come.
#[derive(Debug, Clone, Copy)]
pub(super) struct Marker {
    id: u8,
    len: usize,
    sent: Instant,
}
/// The first marker waits this many reply windows for its answer (a late reply comes first),
/// the ones after it one. Correctness does not depend on it (replies come back in order, and
/// no two markers on their way share a length), only the cost does: a lost request costs the
/// marker's round trip, a marker that was itself lost the first wait and the next marker.
const FIRST_PATIENCE: u32 = 3;
/// Markers that heard nothing at all this many times in a row mean a silent servo.
const SILENT_AFTER: u32 = 2;
/// Markers sent at most before one attempt.
const MARKER_ATTEMPTS: usize = 3;

impl Bus {
    /// Before the first attempt after a timeout. The timed-out reply may still be on its way,
    /// and a status packet names the servo but not the request it answers: taken by the next
    /// read of the same servo and length, it would give that read another register's value,
    /// and every read after it the one before its own. So a marker is sent to `id` (a read
    /// from the read-only address 0, of a length this attempt does not expect), and every
    /// packet before the marker's answer is dropped: replies come back in the order of their
    /// requests, so nothing older can follow it. A marker that times out is followed by
    /// another of a different length (it may have been lost itself, or late packets were still
    /// coming); two in a row that hear nothing at all end it: the servo is silent, and until
    /// it is heard from again its timeouts need no marker (if it was only slow, its first
    /// packet brings the bus in step again). Unsettled, the attempt after this one tries
    /// again.
    pub(super) fn resync(&mut self, id: u8, expect: &[(u8, usize)]) -> Result<Settled> {
        if id == protocol::BROADCAST_ID {
            return Ok(Settled::Not);
        }
        let now = Instant::now();
        self.pending_markers
            .retain(|m| now.duration_since(m.sent) < MARKER_MEMORY);
        let mut unheard = 0;
        for attempt in 0..MARKER_ATTEMPTS {
            let Some(len) = self.free_marker_length(id, expect) else {
                tracing::debug!(id, "every marker length has an answer on its way");
                return Ok(Settled::Not);
            };
            self.send(id, protocol::READ, &[MARKER_ADDR, len as u8])?;
            self.pending_markers.push(Marker {
                id,
                len,
                sent: self.sent_at,
            });
            let patience = if attempt == 0 { FIRST_PATIENCE } else { 1 };
            let timeout = self.packet_timeout(OVERHEAD + len) * patience;
            let deadline = Instant::now() + timeout;
            let mut heard = false;
            loop {
                match self.next_frame(deadline, id, (protocol::READ, timeout)) {
                    Ok(frame) if frame.id == id && frame.params.len() == len => {
                        // Every request sent before this marker has been answered or lost.
                        self.pending_markers.clear();
                        self.stats.resyncs += 1;
                        return Ok(Settled::Answered);
                    }
                    Ok(frame) => {
                        self.stats.stale_replies += 1;
                        self.late_reply_seen();
                        let answered = (frame.id, frame.params.len());
                        self.pending_markers.retain(|m| (m.id, m.len) != answered);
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
            unheard = if heard { 0 } else { unheard + 1 };
            if unheard >= SILENT_AFTER {
                return Ok(Settled::Silent);
            }
        }
        Ok(Settled::Not)
    }

    /// A marker length for `id` that this attempt does not expect and that no marker on its
    /// way (sent since the last answered one) has: its answer can then only be its own. The
    /// lengths go on from the last marker's.
    fn free_marker_length(&mut self, id: u8, expect: &[(u8, usize)]) -> Option<usize> {
        let n = MARKER_LENGTHS.len();
        for k in 0..n {
            let len = MARKER_LENGTHS[(self.marker_turn + k) % n];
            let expected = expect.iter().any(|(_, l)| *l == len);
            let pending = self
                .pending_markers
                .iter()
                .any(|m| m.id == id && m.len == len);
            if !expected && !pending {
                self.marker_turn = (self.marker_turn + k + 1) % n;
                return Some(len);
            }
        }
        None
    }
}
