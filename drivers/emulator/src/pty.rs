//! The pseudo-terminal the virtual bus is served on (safe `nix` calls only).

use std::os::fd::{AsFd, OwnedFd};
use std::path::PathBuf;

use nix::fcntl::{FcntlArg, OFlag, fcntl};
use nix::sys::termios::{SetArg, cfmakeraw, tcgetattr, tcsetattr};

/// A raw pty: the emulator keeps the master and holds the slave open, so the master never
/// reads EIO while no client has the port open.
#[derive(Debug)]
pub struct Pty {
    pub master: OwnedFd,
    /// Kept open for the pty's lifetime.
    _slave: OwnedFd,
    pub path: PathBuf,
}

impl Pty {
    pub fn open() -> nix::Result<Self> {
        let pair = nix::pty::openpty(None, None)?;
        let mut termios = tcgetattr(pair.slave.as_fd())?;
        cfmakeraw(&mut termios);
        tcsetattr(pair.slave.as_fd(), SetArg::TCSANOW, &termios)?;
        let flags = OFlag::from_bits_truncate(fcntl(pair.master.as_fd(), FcntlArg::F_GETFL)?);
        fcntl(
            pair.master.as_fd(),
            FcntlArg::F_SETFL(flags | OFlag::O_NONBLOCK),
        )?;
        let path = nix::unistd::ttyname(pair.slave.as_fd())?;
        Ok(Self {
            master: pair.master,
            _slave: pair.slave,
            path,
        })
    }
}
