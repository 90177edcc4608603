//! The emulator thread: reads instructions from the pty master, answers on wire time.

use std::os::fd::AsFd;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use nix::errno::Errno;
use nix::poll::{PollFd, PollFlags, PollTimeout, poll};
use pfp_feetech::protocol::{self, FrameError};

use crate::bus::{EmulatorStats, GoalLog, VirtualBus};
use crate::faults::Faults;
use crate::pty::Pty;
use crate::servo::{HandMotion, Servo};

/// Which arm to emulate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmKind {
    /// Stays where it is while torque is off (unless `hand_motion`).
    Follower,
    /// Moved by a scripted hand while torque is off.
    Leader,
    /// One factory-new servo (id 1), as during motor set-up.
    FactoryServo,
}

/// What to emulate.
#[derive(Debug, Clone)]
pub struct EmulatorConfig {
    pub arm: ArmKind,
    /// Scripted hand motion while torque is off (default: on for a leader).
    pub hand_motion: bool,
    pub faults: Faults,
}

impl EmulatorConfig {
    pub fn new(arm: ArmKind) -> Self {
        Self {
            arm,
            hand_motion: arm == ArmKind::Leader,
            faults: Faults::default(),
        }
    }
}

/// The emulator failed to start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EmulatorError {
    #[error("cannot open a pseudo-terminal: {0}")]
    Pty(nix::Error),
    #[error("cannot create the link {path}: {source}")]
    Link {
        path: String,
        source: std::io::Error,
    },
    #[error("cannot start the emulator thread: {0}")]
    Thread(std::io::Error),
}

/// Where mid-range sits on each shaft (assembly offsets), swings and periods of the hand.
const CENTERS: [f64; 6] = [2348.0, 1648.0, 2548.0, 1798.0, 2048.0, 2248.0];
/// A leader is assembled a little differently from a follower.
const LEADER_SHIFT: [f64; 6] = [120.0, -80.0, 60.0, -150.0, 40.0, -100.0];
const SWINGS: [f64; 6] = [900.0, 700.0, 800.0, 600.0, 1000.0, 500.0];
const PERIODS_S: [f64; 6] = [2.0, 1.7, 1.9, 1.6, 2.1, 1.5];

/// The hand motion each joint of `arm` follows while torque is off (shaft ticks).
pub fn hand_script(arm: ArmKind) -> [HandMotion; 6] {
    std::array::from_fn(|i| {
        let shift = if arm == ArmKind::Leader {
            LEADER_SHIFT[i]
        } else {
            0.0
        };
        HandMotion {
            center: CENTERS[i] + shift,
            amplitude: SWINGS[i],
            period_s: PERIODS_S[i],
        }
    })
}

/// The calibration a user would record on this emulated arm: mid-range reads 2047 (the
/// homing offset moves the script's centre there) and the range is the hand script's swing
/// (the whole turn for the wrist roll).
pub fn matching_calibration(arm: ArmKind) -> pfp_feetech::Calibration {
    let mut motors = std::collections::BTreeMap::new();
    for (i, (m, hand)) in pfp_feetech::MOTORS.iter().zip(hand_script(arm)).enumerate() {
        let swing = hand.amplitude as i32;
        let (range_min, range_max) = if m.name == pfp_feetech::so101::FULL_TURN_MOTOR {
            (0, 4095)
        } else {
            (2047 - swing, 2047 + swing)
        };
        motors.insert(
            m.name.to_owned(),
            pfp_feetech::MotorCalibration {
                id: i as u8 + 1,
                drive_mode: 0,
                homing_offset: hand.center as i32 - 2047,
                range_min,
                range_max,
            },
        );
    }
    pfp_feetech::Calibration { motors }
}

/// The six servos of an SO-101 (or one factory servo), shafts at the script's centres.
pub fn arm_servos(arm: ArmKind, hand_motion: bool) -> Vec<Servo> {
    if arm == ArmKind::FactoryServo {
        return vec![Servo::factory(1, 2048.0)];
    }
    hand_script(arm)
        .into_iter()
        .enumerate()
        .map(|(i, hand)| {
            Servo::factory(i as u8 + 1, hand.center).with_hand(hand_motion.then_some(hand))
        })
        .collect()
}

/// A running emulator. Dropping it stops the thread and removes the link.
#[derive(Debug)]
pub struct Emulator {
    state: Arc<Mutex<VirtualBus>>,
    stop: Arc<AtomicBool>,
    unplug: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    path: PathBuf,
    link: Option<PathBuf>,
}

impl Emulator {
    /// Opens a pty and serves the configured bus on it from a named thread.
    pub fn start(config: EmulatorConfig) -> Result<Self, EmulatorError> {
        let pty = Pty::open().map_err(EmulatorError::Pty)?;
        let path = pty.path.clone();
        let servos = arm_servos(config.arm, config.hand_motion);
        let state = Arc::new(Mutex::new(VirtualBus::new(servos, config.faults)));
        let stop = Arc::new(AtomicBool::new(false));
        let unplug = Arc::new(AtomicBool::new(false));
        let (s, st, un) = (state.clone(), stop.clone(), unplug.clone());
        let thread = std::thread::Builder::new()
            .name("servo-emulator".into())
            .spawn(move || serve(pty, &s, &st, &un))
            .map_err(EmulatorError::Thread)?;
        Ok(Self {
            state,
            stop,
            unplug,
            thread: Some(thread),
            path,
            link: None,
        })
    }

    /// Makes `link` a symlink to the pty (replacing an old link there).
    pub fn link(&mut self, link: &Path) -> Result<(), EmulatorError> {
        let err = |source| EmulatorError::Link {
            path: link.display().to_string(),
            source,
        };
        if link
            .symlink_metadata()
            .is_ok_and(|m| m.file_type().is_symlink())
        {
            std::fs::remove_file(link).map_err(err)?;
        }
        std::os::unix::fs::symlink(&self.path, link).map_err(err)?;
        self.link = Some(link.to_owned());
        Ok(())
    }

    /// The pty's device path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Where clients should open: the link if made, else the pty.
    pub fn port(&self) -> String {
        self.link
            .as_deref()
            .unwrap_or(&self.path)
            .display()
            .to_string()
    }

    /// Pulls the cable: the pty closes, the client's next read fails.
    pub fn unplug(&self) {
        self.unplug.store(true, Ordering::SeqCst);
    }

    /// Whether the bus is gone (unplugged by a call or by the `unplug_after` fault).
    pub fn is_unplugged(&self) -> bool {
        self.thread.as_ref().is_none_or(JoinHandle::is_finished)
    }

    pub fn stats(&self) -> EmulatorStats {
        self.bus().stats
    }

    pub fn goals(&self) -> GoalLog {
        self.bus().goals.clone()
    }

    /// Sets the faults from now on.
    pub fn set_faults(&self, faults: Faults) {
        self.bus().faults = faults;
    }

    /// Direct access to the servos (tests, set-up scenarios).
    pub fn bus(&self) -> MutexGuard<'_, VirtualBus> {
        // A panic while holding the lock leaves plain data behind; keep serving it.
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Runs until unplugged (blocks the caller).
    pub fn wait(mut self) {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        if let Some(link) = &self.link {
            let _ = std::fs::remove_file(link);
        }
    }
}

fn lock(state: &Mutex<VirtualBus>) -> MutexGuard<'_, VirtualBus> {
    state.lock().unwrap_or_else(PoisonError::into_inner)
}

fn serve(pty: Pty, state: &Mutex<VirtualBus>, stop: &AtomicBool, unplug: &AtomicBool) {
    let mut rx: Vec<u8> = Vec::new();
    let mut last_byte = Instant::now();
    let mut wire_free = Instant::now();
    let mut buf = [0u8; 512];
    while !stop.load(Ordering::SeqCst) && !unplug.load(Ordering::SeqCst) {
        let unplug_after = lock(state).faults.unplug_after;
        if unplug_after.is_some_and(|t| lock(state).elapsed() >= t) {
            break;
        }
        let mut fds = [PollFd::new(pty.master.as_fd(), PollFlags::POLLIN)];
        match poll(&mut fds, PollTimeout::from(2u8)) {
            Ok(0) | Err(Errno::EINTR) => continue,
            Ok(_) => {}
            Err(e) => {
                tracing::warn!("emulator poll failed: {e}");
                break;
            }
        }
        match nix::unistd::read(pty.master.as_fd(), &mut buf) {
            Ok(n) => {
                let now = Instant::now();
                if now.duration_since(last_byte) > Duration::from_millis(20) {
                    rx.clear(); // a half packet followed by silence is dropped, as a servo does
                }
                last_byte = now;
                rx.extend_from_slice(&buf[..n]);
            }
            Err(Errno::EAGAIN | Errno::EINTR | Errno::EIO) => continue,
            Err(e) => {
                tracing::warn!("emulator read failed: {e}");
                break;
            }
        }
        while let Some(start) = protocol::find_header(&rx) {
            rx.drain(..start);
            match protocol::parse_frame(&rx) {
                Ok((frame, used)) => {
                    rx.drain(..used);
                    let now = Instant::now();
                    let mut bus = lock(state);
                    let baud = bus.baud();
                    let replies = bus.handle(&frame, now);
                    let latency = Duration::from_millis(bus.faults.latency_ms);
                    drop(bus);
                    // The request ends on the wire after its own bytes (and any earlier traffic).
                    let mut t = wire_free.max(now) + wire_time(used, baud);
                    if !replies.is_empty() {
                        // The adapter hands the replies to the host this much later.
                        t += latency;
                    }
                    for reply in replies {
                        t += reply.return_delay
                            + wire_time(reply.bytes.len(), reply.baud)
                            + reply.late;
                        sleep_until(t);
                        write_all(&pty, &reply.bytes);
                    }
                    wire_free = t;
                }
                Err(FrameError::Incomplete { .. }) => break,
                Err(_) => {
                    lock(state).stats.bad_requests += 1;
                    rx.drain(..1);
                }
            }
        }
    }
    tracing::debug!("emulator on {} stopped", pty.path.display());
}

fn wire_time(bytes: usize, baud: u32) -> Duration {
    Duration::from_nanos(bytes as u64 * 10_000_000_000 / u64::from(baud.max(1)))
}

/// Sleeps most of the way, then spins the last stretch (thread::sleep overshoots ~60 µs).
fn sleep_until(t: Instant) {
    loop {
        let now = Instant::now();
        if now >= t {
            return;
        }
        let left = t - now;
        if left > Duration::from_micros(300) {
            std::thread::sleep(left - Duration::from_micros(200));
        } else {
            std::thread::yield_now();
        }
    }
}

fn write_all(pty: &Pty, mut bytes: &[u8]) {
    while !bytes.is_empty() {
        match nix::unistd::write(pty.master.as_fd(), bytes) {
            Ok(n) => bytes = &bytes[n..],
            // The client is not reading (or gone): the bytes are lost, as on a wire.
            Err(_) => return,
        }
    }
}
