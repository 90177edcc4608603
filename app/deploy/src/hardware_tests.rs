//! The deployment loop on the hardware code path: the real driver over an emulated bus (a
//! pseudo-terminal) and a synthetic camera. Every safe state is checked on what the emulated
//! servos received: the joint convention of the gripper commands, Stop, a bus failure, a
//! stale camera, the app closing, the watchdog, and the e-stop during a slowed commit.
#![allow(clippy::unwrap_used)]

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use pfp_api::MODEL_RANGES_RAD;
use pfp_api::{Action, GRIPPER_CLOSED_RAD, GRIPPER_OPEN_RAD, Observation, Policy, SceneState};
use pfp_camera::CameraSpec;
use pfp_feetech::{Calibration, JointMap, MOTORS};
use pfp_servo_emulator::{ArmKind, Emulator, EmulatorConfig, Faults, matching_calibration};

use super::controller::Controller;
use super::tests::wait_for;
use super::*;

fn calibration() -> Calibration {
    matching_calibration(ArmKind::Follower)
}

pub(crate) struct Rig {
    pub emu: Emulator,
    pub dir: tempfile::TempDir,
    pub config: HardwareConfig,
}

/// The reply window's latency term in the tests' rigs: a USB adapter's default latency timer
/// (16 ms) and a little slack. The emulator answers on threads that share the machine with
/// every other test, and a 5 ms window let a busy machine time out three tries in a row.
pub(crate) const RIG_LATENCY_MS: u64 = 20;

pub(crate) fn rig(faults: Faults, camera: &str) -> Rig {
    let emu = Emulator::start(EmulatorConfig {
        faults,
        ..EmulatorConfig::new(ArmKind::Follower)
    })
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let cal = dir.path().join("follower.json");
    calibration().save(&cal).unwrap();
    let mut config = HardwareConfig::new(
        CameraSpec::parse(camera).unwrap(),
        ArmConfig {
            port: emu.port(),
            calibration: cal,
            latency_ms: Some(RIG_LATENCY_MS),
        },
    );
    // The emulated servos start with a factory EEPROM: the file is written to them.
    config.eeprom_writes = crate::arms::EepromWrites::Allow;
    Rig { emu, dir, config }
}

/// A policy that holds still (zero deltas, gripper open); call `stall_at` sleeps `stall`.
pub(crate) struct Still {
    calls: Arc<AtomicU64>,
    stall_at: u64,
    stall: Duration,
}

impl Policy for Still {
    type Error = std::io::Error;
    fn act(&mut self, _o: &Observation) -> Result<(Action, Option<SceneState>), Self::Error> {
        let n = self.calls.fetch_add(1, Ordering::SeqCst) + 1;
        if n == self.stall_at {
            std::thread::sleep(self.stall);
        }
        Ok((Action::default(), None))
    }
}

pub(crate) fn spawn(
    config: HardwareConfig,
    lc: LoopConfig,
    stall_at: u64,
) -> (LoopHandle, Arc<AtomicU64>) {
    spawn_stalling(config, lc, stall_at, Duration::from_millis(700))
}

/// [`spawn`] with a stall of `stall` at the policy's call `stall_at`.
pub(crate) fn spawn_stalling(
    config: HardwareConfig,
    lc: LoopConfig,
    stall_at: u64,
    stall: Duration,
) -> (LoopHandle, Arc<AtomicU64>) {
    let calls = Arc::new(AtomicU64::new(0));
    let policy = Still {
        calls: Arc::clone(&calls),
        stall_at,
        stall,
    };
    let handle = LoopHandle::spawn_controlled(
        move || SourceChoice::Hardware(Box::new(config)).open(),
        move |_| Ok(Controller::Learned(Box::new(policy))),
        LoopConfig {
            autostart: true,
            ..lc
        },
    )
    .unwrap();
    (handle, calls)
}

fn all_torque_off(emu: &Emulator) -> bool {
    let mut bus = emu.bus();
    bus.advance(Instant::now());
    bus.servos.iter().all(|s| !s.torque_on())
}

/// When every servo's torque went off at or after `since`, if all did.
pub(crate) fn torque_off_at(emu: &Emulator, since: Instant) -> Option<Instant> {
    let log = emu.goals();
    let mut latest = None;
    for id in 1..=6u8 {
        let off = log
            .torque
            .iter()
            .find(|t| t.at >= since && t.what.id == id && !t.what.on)?;
        latest = Some(latest.map_or(off.at, |l: Instant| l.max(off.at)));
    }
    latest
}

#[test]
fn the_joint_convention_matches_the_simulators_model_at_range_ends_and_zero() {
    let env = pfp_sim::Env::new(&pfp_sim::SimPaths::under(&crate::paths::repo_root())).unwrap();
    let ranges = env.joint_ranges_rad();
    let cal = calibration();
    let map = JointMap::new(&cal).unwrap();
    for (j, motor) in MOTORS.iter().enumerate() {
        for end in 0..2 {
            assert!(
                (ranges[j][end] - MODEL_RANGES_RAD[j][end]).abs() < 1e-6,
                "{}: the driver's range {:?} is not the MJCF's {:?}",
                motor.name,
                MODEL_RANGES_RAD[j],
                ranges[j]
            );
        }
        let c = cal.motors[motor.name];
        if j == 5 {
            // Range based: the calibrated ends are the model's ends.
            assert!((map.to_model_rad(j, c.range_min) - ranges[j][0]).abs() < 1e-9);
            assert!((map.to_model_rad(j, c.range_max) - ranges[j][1]).abs() < 1e-9);
            assert_eq!(map.from_model_rad(j, ranges[j][0]), c.range_min);
            assert_eq!(map.from_model_rad(j, ranges[j][1]), c.range_max);
        } else {
            let mid = (c.range_min + c.range_max) / 2;
            assert!(map.to_model_rad(j, mid).abs() < 2.0 * pfp_feetech::joints::ARM_RAD_PER_TICK);
            for end in ranges[j] {
                let ticks = map.from_model_rad(j, end);
                let back = map.to_model_rad(j, ticks);
                let inside = (c.range_min + 1..c.range_max).contains(&ticks);
                if inside {
                    assert!((back - end).abs() < 1.5 * pfp_feetech::joints::ARM_RAD_PER_TICK);
                } else {
                    // Beyond the calibrated travel: clamped to the calibrated end.
                    assert!(ticks == c.range_min || ticks == c.range_max);
                }
            }
        }
    }
}

#[test]
fn the_policys_open_and_close_commands_reach_the_grippers_goal_ticks() {
    let r = rig(Faults::default(), "pattern:64x48@60");
    let mut source = HardwareSource::open(r.config.clone()).unwrap();
    let map = JointMap::new(&calibration()).unwrap();
    for (close, rad) in [(true, GRIPPER_CLOSED_RAD), (false, GRIPPER_OPEN_RAD)] {
        for _ in 0..10 {
            source.observe().unwrap();
            source
                .apply(Action {
                    close_gripper: close,
                    ..Action::default()
                })
                .unwrap();
            std::thread::sleep(Duration::from_millis(30));
        }
        let goals = r.emu.goals().goals_of(6);
        let want = map.from_model_rad(5, rad);
        assert_eq!(goals.last().unwrap().what, want, "close {close}");
        let sample = source.observe().unwrap();
        assert!(
            (f64::from(sample.observation.gripper_rad()) - rad).abs() < 0.02,
            "the gripper reading fed to the policy is the model's angle: {} vs {rad}",
            sample.observation.gripper_rad()
        );
    }
    let closed = map.from_model_rad(5, GRIPPER_CLOSED_RAD);
    assert!(
        (closed - 1547).abs() <= 3,
        "closed is the calibrated closed end: {closed}"
    );
}

#[test]
fn stop_halts_the_follower_with_torque_off_and_hold_keeps_it_where_it_is() {
    for hold in [false, true] {
        let mut r = rig(Faults::default(), "pattern:64x48@60");
        if hold {
            r.config.halt = HaltMode::Hold;
        }
        let (handle, _) = spawn(r.config.clone(), LoopConfig::default(), 0);
        wait_for(&handle, "actions", |s| s.actions_applied > 5);
        assert!(!all_torque_off(&r.emu));
        handle.send(Command::Stop);
        wait_for(&handle, "the stop", |s| s.state == RunState::Stopped);
        std::thread::sleep(Duration::from_millis(100));
        if hold {
            let mut bus = r.emu.bus();
            bus.advance(Instant::now());
            for s in &bus.servos {
                assert!(s.torque_on());
                let (g, p) = (
                    s.get(pfp_feetech::registers::GOAL_POSITION),
                    s.get(pfp_feetech::registers::PRESENT_POSITION),
                );
                assert!((g - p).abs() <= 3, "hold: goal {g}, present {p}");
            }
        } else {
            assert!(all_torque_off(&r.emu), "stop: torque off");
        }
        drop(handle);
    }
}

/// When every one of `ids` had its torque go off at or after `since`, if all did.
fn torque_off_of(emu: &Emulator, ids: &[u8], since: Instant) -> Option<Instant> {
    let log = emu.goals();
    let mut latest = None;
    for id in ids {
        let off = log
            .torque
            .iter()
            .find(|t| t.at >= since && t.what.id == *id && !t.what.on)?;
        latest = Some(latest.map_or(off.at, |l: Instant| l.max(off.at)));
    }
    latest
}

/// A rig whose emulated adapter adds `usb_ms` to every reply, its reply window measured at
/// connect and no telemetry reads, its loop running (the policy called ten times).
pub(crate) fn running_through_adapter(usb_ms: u64) -> (Rig, LoopHandle) {
    let mut r = rig(
        Faults {
            latency_ms: usb_ms,
            ..Faults::default()
        },
        "pattern:64x48@60",
    );
    r.config.follower.latency_ms = None;
    r.config.telemetry = false;
    let (handle, calls) = spawn(r.config.clone(), LoopConfig::default(), 0);
    wait_for(&handle, "the loop running", |_| {
        calls.load(Ordering::SeqCst) >= 10
    });
    (r, handle)
}

#[test]
fn a_stalled_bus_is_torqued_off_within_300_ms_through_a_usb_adapters_latency() {
    for usb_ms in [16u64, 50] {
        let (r, handle) = running_through_adapter(usb_ms);
        // Servo 2 stops answering: the control thread's reads wait out every timeout and
        // retry while it holds the follower.
        let stalled_at = Instant::now();
        r.emu.set_faults(Faults {
            latency_ms: usb_ms,
            dead: Some(2),
            ..Faults::default()
        });
        wait_for(&handle, "the halt", |s| s.state != RunState::Running);
        let reachable = [1, 3, 4, 5, 6];
        let deadline = Instant::now() + Duration::from_secs(3);
        let off = loop {
            if let Some(t) = torque_off_of(&r.emu, &reachable, stalled_at) {
                break t;
            }
            assert!(Instant::now() < deadline, "{usb_ms} ms: torque stayed on");
            std::thread::sleep(Duration::from_millis(10));
        };
        let after = off - stalled_at;
        assert!(
            after < Duration::from_millis(300),
            "{usb_ms} ms adapter: torque off {after:?} after the stall"
        );
        drop(handle);
    }
}

#[test]
fn a_bus_failure_halts_the_reachable_servos() {
    let r = rig(Faults::default(), "pattern:64x48@60");
    let (handle, calls) = spawn(r.config.clone(), LoopConfig::default(), 0);
    // Servo 2 dies once the loop runs, not after a set time: opening the arm on a busy
    // machine can take longer than any fixed delay.
    wait_for(&handle, "the loop running", |_| {
        calls.load(Ordering::SeqCst) >= 10
    });
    r.emu.set_faults(Faults {
        dead: Some(2),
        ..Faults::default()
    });
    let s = wait_for(&handle, "the failure", |s| s.error.is_some());
    // The reads' timeouts and retries end the loop; on a busy machine they can outlast the
    // watchdog's limit, which then halts it first. Either way the follower stops acting.
    assert!(
        matches!(s.state, RunState::Stopped | RunState::EmergencyStopped),
        "{:?}: {:?}",
        s.state,
        s.error
    );
    std::thread::sleep(Duration::from_millis(100));
    let bus = r.emu.bus();
    for s in bus.servos.iter().filter(|s| s.id() != 2) {
        assert!(!s.torque_on(), "servo {} still has torque", s.id());
    }
}

/// The real hardware source whose camera freezes after `fresh` frames (every later frame is
/// the one captured then, growing old).
struct FreezingCamera {
    inner: HardwareSource,
    fresh: u32,
    frozen_at: Option<Instant>,
}

impl Source for FreezingCamera {
    fn describe(&self) -> String {
        self.inner.describe()
    }
    fn observe(&mut self) -> anyhow::Result<Sample> {
        let mut sample = self.inner.observe()?;
        if self.fresh == 0 {
            sample.frame.captured_at = *self.frozen_at.get_or_insert_with(Instant::now);
        } else {
            self.fresh -= 1;
        }
        Ok(sample)
    }
    fn apply(&mut self, action: Action) -> anyhow::Result<SourceStatus> {
        self.inner.apply(action)
    }
    fn status(&self) -> SourceStatus {
        self.inner.status()
    }
    fn joints(&self) -> JointState {
        self.inner.joints()
    }
    fn new_episode(&mut self) -> anyhow::Result<()> {
        self.inner.new_episode()
    }
    fn halt(&mut self) -> anyhow::Result<()> {
        self.inner.halt()
    }
    fn halter(&self) -> Option<Arc<dyn Halter>> {
        self.inner.halter()
    }
}

#[test]
fn a_stale_camera_halts_the_follower() {
    let r = rig(Faults::default(), "pattern:64x48@60");
    let config = r.config.clone();
    let handle = LoopHandle::spawn_controlled(
        move || {
            Ok(Box::new(FreezingCamera {
                inner: HardwareSource::open(config)?,
                fresh: 15,
                frozen_at: None,
            }) as Box<dyn Source>)
        },
        |_| Ok(Controller::Learned(Box::new(StillPolicy))),
        LoopConfig {
            autostart: true,
            ..LoopConfig::default()
        },
    )
    .unwrap();
    let s = wait_for(&handle, "the stale-camera halt", |s| s.error.is_some());
    assert!(
        s.error.as_deref().unwrap().contains("camera"),
        "{:?}",
        s.error
    );
    assert!(s.actions_applied > 5, "it acted on the fresh frames first");
    assert_eq!(s.state, RunState::Stopped);
    std::thread::sleep(Duration::from_millis(50));
    assert!(all_torque_off(&r.emu));
}

struct StillPolicy;

impl Policy for StillPolicy {
    type Error = std::io::Error;
    fn act(&mut self, _o: &Observation) -> Result<(Action, Option<SceneState>), Self::Error> {
        Ok((Action::default(), None))
    }
}

#[test]
fn closing_the_app_halts_the_follower() {
    let r = rig(Faults::default(), "pattern:64x48@60");
    let (handle, _) = spawn(r.config.clone(), LoopConfig::default(), 0);
    wait_for(&handle, "actions", |s| s.actions_applied > 5);
    assert!(!all_torque_off(&r.emu));
    drop(handle);
    assert!(all_torque_off(&r.emu));
}

#[test]
fn the_watchdog_halts_a_stalled_loop_and_no_late_action_follows() {
    let r = rig(Faults::default(), "pattern:64x48@60");
    let (handle, calls) = spawn(r.config.clone(), LoopConfig::default(), 30);
    wait_for(&handle, "the stall", |_| calls.load(Ordering::SeqCst) >= 30);
    let stalled_at = Instant::now();
    let s = wait_for(&handle, "the watchdog", |s| {
        s.state == RunState::EmergencyStopped
    });
    assert_eq!(s.watchdog_trips, 1);
    assert!(
        s.error.as_deref().unwrap().contains("watchdog"),
        "{:?}",
        s.error
    );
    let off = torque_off_at(&r.emu, stalled_at).expect("every servo's torque went off");
    let after = off - stalled_at;
    // One period (33 ms) plus the 150 ms limit, plus the safety thread's 5 ms poll and slack.
    assert!(
        after < Duration::from_millis(300),
        "halted {after:?} after the stall began"
    );
    assert!(
        off < stalled_at + Duration::from_millis(650),
        "before the stall ended"
    );
    // Counted from when the halt reached the bus, not from when the state said so.
    std::thread::sleep(Duration::from_millis(200));
    let late = r.emu.goals().recent.iter().filter(|g| g.at > off).count();
    assert_eq!(
        late, 0,
        "goals reached the bus after the halt (the stalled action)"
    );
}

#[test]
fn the_estop_during_a_slow_commit_reaches_the_bus_within_one_period() {
    let r = rig(Faults::default(), "pattern:64x48@60");
    let dir = tempfile::tempdir().unwrap();
    let mut record = RecordConfig::new(dir.path().join("ds"));
    record.commit_delay = Duration::from_secs(2);
    record.telemetry = true;
    let lc = LoopConfig {
        episode_time: Some(Duration::from_millis(500)),
        record: Some(record),
        ..LoopConfig::default()
    };
    let period = lc.period();
    let (handle, _) = spawn(r.config.clone(), lc, 0);
    wait_for(&handle, "a commit", |s| {
        s.recording.as_ref().is_some_and(|r| r.committing)
    });
    std::thread::sleep(Duration::from_millis(300));
    let pressed = Instant::now();
    handle.emergency_stop();
    let s = wait_for(&handle, "the e-stop", |s| {
        s.state == RunState::EmergencyStopped
    });
    assert!(
        s.recording.as_ref().unwrap().committing,
        "the commit was still running"
    );
    let off = torque_off_at(&r.emu, pressed).expect("every servo's torque went off");
    assert!(
        off - pressed <= period,
        "the halt reached the bus {:?} after the e-stop (period {period:?})",
        off - pressed
    );
    std::thread::sleep(Duration::from_millis(200));
    let late = r.emu.goals().recent.iter().filter(|g| g.at > off).count();
    assert_eq!(late, 0, "goals reached the bus after the e-stop's halt");
    let report = handle.shutdown().unwrap();
    assert_eq!(report.recorded.len(), 1, "the committed episode is kept");
    // The episode's frame/joint skew: the joints are read after the frame was captured.
    let e = &report.episodes[0];
    let (mean, max) = (e.skew_mean_ms.unwrap(), e.skew_max_ms.unwrap());
    assert!(
        mean > 0.0 && max < 100.0,
        "skew mean {mean} ms, max {max} ms"
    );
    assert!(report.held_ticks > 0);
    let info = std::fs::read_to_string(dir.path().join("ds/meta/info.json")).unwrap();
    assert!(info.contains("observation.temperature") && info.contains("gripper.load"));
    assert_eq!(
        report.watchdog_trips, 0,
        "the commit never stalled the loop"
    );
}
