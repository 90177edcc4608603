//! Pure protocol layer: instruction and status packets, checksum, status error bits and
//! sign-magnitude values. No I/O here; everything is tested byte for byte.

use std::fmt;

/// Every packet starts with these two bytes.
pub const HEADER: [u8; 2] = [0xFF, 0xFF];
/// The id every servo listens to.
pub const BROADCAST_ID: u8 = 0xFE;
/// The highest id a servo can have.
pub const MAX_ID: u8 = 0xFC;
/// Bytes of a packet around its parameters: header (2), id, length, instruction/error, checksum.
pub const OVERHEAD: usize = 6;
/// Largest parameter count a packet may carry (LEN is one byte and counts itself plus two).
pub const MAX_PARAMS: usize = 253;

pub const PING: u8 = 0x01;
pub const READ: u8 = 0x02;
pub const WRITE: u8 = 0x03;
pub const REG_WRITE: u8 = 0x04;
pub const ACTION: u8 = 0x05;
pub const RESET: u8 = 0x0A;
pub const SYNC_READ: u8 = 0x82;
pub const SYNC_WRITE: u8 = 0x83;

/// Name of an instruction code, for messages.
pub fn instruction_name(code: u8) -> &'static str {
    match code {
        PING => "PING",
        READ => "READ",
        WRITE => "WRITE",
        REG_WRITE => "REG_WRITE",
        ACTION => "ACTION",
        RESET => "RESET",
        SYNC_READ => "SYNC_READ",
        SYNC_WRITE => "SYNC_WRITE",
        _ => "UNKNOWN",
    }
}

/// `!(id + len + code + sum(params)) & 0xFF`, over the bytes between header and checksum.
pub fn checksum(body: &[u8]) -> u8 {
    !body.iter().fold(0u8, |acc, b| acc.wrapping_add(*b))
}

/// One decoded packet. For an instruction `code` is the instruction; for a status packet it is
/// the error byte.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frame {
    pub id: u8,
    pub code: u8,
    pub params: Vec<u8>,
}

/// Appends `FF FF ID LEN CODE P.. CHK` to `out`. Panics never; `params` longer than
/// [`MAX_PARAMS`] is the caller's bug and is truncated (the bus never builds such a packet).
pub fn encode_into(out: &mut Vec<u8>, id: u8, code: u8, params: &[u8]) {
    let params = &params[..params.len().min(MAX_PARAMS)];
    let start = out.len();
    out.extend_from_slice(&HEADER);
    out.push(id);
    // Truncated above, so `params.len() + 2 <= 255`.
    out.push((params.len() + 2) as u8);
    out.push(code);
    out.extend_from_slice(params);
    let chk = checksum(&out[start + 2..]);
    out.push(chk);
}

/// Encodes an instruction packet.
pub fn encode_instruction(id: u8, instruction: u8, params: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(OVERHEAD + params.len());
    encode_into(&mut out, id, instruction, params);
    out
}

/// Encodes a status packet (what a servo sends back).
pub fn encode_status(id: u8, error: StatusErrors, params: &[u8]) -> Vec<u8> {
    encode_instruction(id, error.0, params)
}

/// Why bytes do not decode to a frame.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FrameError {
    #[error("packet incomplete: {needed} more bytes needed")]
    Incomplete { needed: usize },
    #[error("no FF FF header at the start of the packet")]
    NoHeader,
    #[error("invalid id 0x{id:02X}")]
    BadId { id: u8 },
    #[error("invalid length byte {len}")]
    BadLength { len: u8 },
    #[error("bad checksum from id {id}: computed 0x{computed:02X}, received 0x{received:02X}")]
    BadChecksum { id: u8, computed: u8, received: u8 },
}

/// Decodes one frame from the start of `buf`. Returns the frame and the bytes it used.
/// `buf` must start with the header; use [`find_header`] to skip noise first.
pub fn parse_frame(buf: &[u8]) -> Result<(Frame, usize), FrameError> {
    if buf.len() < 2 {
        if buf.iter().any(|b| *b != 0xFF) {
            return Err(FrameError::NoHeader);
        }
        return Err(FrameError::Incomplete {
            needed: 4 - buf.len(),
        });
    }
    if buf[..2] != HEADER {
        return Err(FrameError::NoHeader);
    }
    let Some(&id) = buf.get(2) else {
        return Err(FrameError::Incomplete { needed: 2 });
    };
    if id == 0xFF {
        return Err(FrameError::BadId { id });
    }
    let Some(&len) = buf.get(3) else {
        return Err(FrameError::Incomplete { needed: 1 });
    };
    if len < 2 {
        return Err(FrameError::BadLength { len });
    }
    let total = 4 + len as usize;
    if buf.len() < total {
        return Err(FrameError::Incomplete {
            needed: total - buf.len(),
        });
    }
    let computed = checksum(&buf[2..total - 1]);
    let received = buf[total - 1];
    if computed != received {
        return Err(FrameError::BadChecksum {
            id,
            computed,
            received,
        });
    }
    let frame = Frame {
        id,
        code: buf[4],
        params: buf[5..total - 1].to_vec(),
    };
    Ok((frame, total))
}

/// Position of the first `FF FF` that is followed by something other than `FF` (a run of
/// `FF` bytes is noise plus a header). `None` when `buf` holds no header yet.
pub fn find_header(buf: &[u8]) -> Option<usize> {
    let mut i = 0;
    while i + 1 < buf.len() {
        if buf[i] == 0xFF && buf[i + 1] == 0xFF {
            if buf.get(i + 2) == Some(&0xFF) {
                i += 1;
                continue;
            }
            return Some(i);
        }
        i += 1;
    }
    None
}

/// The error byte of a status packet.
#[derive(Clone, Copy, PartialEq, Eq, Default)]
pub struct StatusErrors(pub u8);

impl StatusErrors {
    pub const INPUT_VOLTAGE: u8 = 1;
    pub const ANGLE: u8 = 2;
    pub const OVERHEAT: u8 = 4;
    pub const OVERCURRENT: u8 = 8;
    pub const OVERLOAD: u8 = 32;

    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Meaning of each set bit.
    pub fn meanings(self) -> Vec<&'static str> {
        (0..8)
            .map(|bit| 1u8 << bit)
            .filter(|mask| self.0 & mask != 0)
            .map(|mask| match mask {
                Self::INPUT_VOLTAGE => "input voltage",
                Self::ANGLE => "angle limit",
                Self::OVERHEAT => "overheat",
                Self::OVERCURRENT => "over-current",
                Self::OVERLOAD => "overload",
                _ => "unknown error bit",
            })
            .collect()
    }
}

impl fmt::Debug for StatusErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "StatusErrors(0x{:02X}: {})", self.0, self)
    }
}

impl fmt::Display for StatusErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_empty() {
            return f.write_str("none");
        }
        f.write_str(&self.meanings().join(", "))
    }
}

/// Encodes `value` as sign-magnitude with the sign at `sign_bit`; `None` when the magnitude
/// does not fit below the sign bit.
pub fn encode_sign_magnitude(value: i32, sign_bit: u8) -> Option<u16> {
    let max = (1u32 << sign_bit) - 1;
    let magnitude = value.unsigned_abs();
    if magnitude > max || sign_bit > 15 {
        return None;
    }
    let sign = if value < 0 { 1u32 << sign_bit } else { 0 };
    // magnitude <= max < 2^15 and sign_bit <= 15, so the result fits 16 bits.
    Some((magnitude | sign) as u16)
}

/// Decodes a sign-magnitude value; bits above the sign bit are ignored.
pub fn decode_sign_magnitude(raw: u16, sign_bit: u8) -> i32 {
    let sign_bit = sign_bit.min(15);
    let magnitude = i32::from(raw) & ((1i32 << sign_bit) - 1);
    if raw & (1u16 << sign_bit) != 0 {
        -magnitude
    } else {
        magnitude
    }
}

#[cfg(test)]
#[path = "protocol_tests.rs"]
mod tests;
