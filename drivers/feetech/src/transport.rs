//! The byte pipe under the bus: a small trait and its `serialport` implementation.

use std::io::{self, Read as _, Write as _};
use std::time::Duration;

use crate::error::{Error, Result};

/// A half-duplex byte pipe to a servo bus. Synchronous and object safe, so a real port,
/// a pseudo-terminal or an in-memory fake all fit.
pub trait Transport: Send {
    /// Sends every byte.
    fn write_all(&mut self, bytes: &[u8]) -> io::Result<()>;
    /// Reads what is available within `timeout`; `Ok(0)` when nothing came.
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize>;
    /// Discards unread input (stale or late replies).
    fn clear_input(&mut self) -> io::Result<()>;
    /// Line speed in bits per second.
    fn baud_rate(&self) -> u32;
    /// Changes the line speed.
    fn set_baud_rate(&mut self, baud: u32) -> io::Result<()>;
    /// Name for messages (the port path).
    fn name(&self) -> &str;
}

/// A serial port (USB adapter or pseudo-terminal) opened with `serialport`.
pub struct SerialTransport {
    port: Box<dyn serialport::SerialPort>,
    name: String,
    baud: u32,
}

impl std::fmt::Debug for SerialTransport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SerialTransport")
            .field("name", &self.name)
            .field("baud", &self.baud)
            .finish()
    }
}

impl SerialTransport {
    /// Opens `path` at `baud`, 8N1, no flow control.
    pub fn open(path: &str, baud: u32) -> Result<Self> {
        let port = serialport::new(path, baud)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .timeout(Duration::from_millis(50))
            .open()
            .map_err(|source| Error::Open {
                port: path.to_owned(),
                source,
            })?;
        let mut transport = Self {
            port,
            name: path.to_owned(),
            baud,
        };
        transport.clear_input().map_err(|source| Error::Io {
            port: path.to_owned(),
            source,
        })?;
        Ok(transport)
    }
}

impl Transport for SerialTransport {
    fn write_all(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.port.write_all(bytes)?;
        // write_all already retries on EINTR; the drain after it does not.
        loop {
            match self.port.flush() {
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                other => return other,
            }
        }
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        // A zero timeout would block forever in some back ends; wait at least 1 µs.
        self.port
            .set_timeout(timeout.max(Duration::from_micros(1)))
            .map_err(io::Error::from)?;
        match self.port.read(buf) {
            Ok(n) => Ok(n),
            Err(e) if e.kind() == io::ErrorKind::TimedOut => Ok(0),
            // A signal (Ctrl-C, SIGTERM) arrived while waiting: nothing was read, and the
            // caller's deadline logic decides what comes next. It is not a lost port.
            Err(e) if e.kind() == io::ErrorKind::Interrupted => Ok(0),
            Err(e) => Err(e),
        }
    }

    fn clear_input(&mut self) -> io::Result<()> {
        self.port
            .clear(serialport::ClearBuffer::Input)
            .map_err(io::Error::from)
    }

    fn baud_rate(&self) -> u32 {
        self.baud
    }

    fn set_baud_rate(&mut self, baud: u32) -> io::Result<()> {
        self.port.set_baud_rate(baud).map_err(io::Error::from)?;
        self.baud = baud;
        Ok(())
    }

    fn name(&self) -> &str {
        &self.name
    }
}
