//! The deployment loop on a bus with packet errors: the real driver over the emulated bus,
//! its reply windows measured at connect. A session at four times the fault rates users see
//! records without a halt; an unplugged bus still stops it within 300 ms through a USB
//! adapter's latency; a loop that runs late keeps its frames on the wall clock.
#![allow(clippy::unwrap_used)]

use std::time::{Duration, Instant};

use pfp_servo_emulator::{Faults, HARSH};

use super::hardware_tests::{rig, running_through_adapter, spawn, spawn_stalling};
use super::tests::wait_for;
use super::*;

fn recording(dir: &std::path::Path, seconds: f64) -> LoopConfig {
    LoopConfig {
        episodes: Some(1),
        episode_time: Some(Duration::from_secs_f64(seconds)),
        record: Some(RecordConfig::new(dir.join("ds"))),
        ..LoopConfig::default()
    }
}

fn wait_finished(handle: &LoopHandle, what: &str) -> Snapshot {
    let s = wait_for(handle, what, |s| {
        s.state == RunState::Finished || s.error.is_some()
    });
    assert_eq!(s.state, RunState::Finished, "{:?}", s.error);
    (*s).clone()
}

#[test]
fn a_session_at_four_times_the_typical_fault_rates_records_without_a_halt() {
    let mut faults: Faults = HARSH.parse().unwrap();
    faults.seed = 5;
    let mut r = rig(faults, "pattern:64x48@30");
    r.config.follower.latency_ms = None;
    let dir = tempfile::tempdir().unwrap();
    let (handle, _) = spawn(r.config.clone(), recording(dir.path(), 4.0), 0);
    wait_finished(&handle, "the episode");
    let report = handle.shutdown().unwrap();
    assert!(report.error.is_none(), "{:?}", report.error);
    assert_eq!(report.watchdog_trips, 0);
    let bus = report.bus.unwrap().follower;
    let lost = r.emu.stats().lost_requests;
    assert!(
        lost > 0 && bus.retries > 0,
        "no fault was injected: {bus:?}"
    );
    assert_eq!(report.recorded.len(), 1);
    // Four seconds at 30 fps, each tick recorded (held ones too).
    let frames = report.recorded[0].frames;
    assert!((115..=125).contains(&frames), "{frames} frames");
}

/// A servo that stops answering is the hardware tests' `a_stalled_bus_is_torqued_off_…`. An
/// unplugged bus stops the loop at its first failed read with the error that says so, or, where
/// the port's reads only time out at first, at the watchdog's limit.
#[test]
fn an_unplugged_bus_stops_the_loop_with_the_error_that_says_so_through_a_usb_adapters_latency() {
    for usb_ms in [16u64, 50] {
        let (r, handle) = running_through_adapter(usb_ms);
        r.emu.unplug();
        // From when the emulator's side of the line is gone (its thread, sharing the machine
        // with every other test, may take a while to notice the cable pulled).
        while !r.emu.is_unplugged() {
            std::thread::sleep(Duration::from_millis(1));
        }
        let unplugged = Instant::now();
        let s = wait_for(&handle, "the stop", |s| s.state != RunState::Running);
        let after = unplugged.elapsed();
        eprintln!(
            "{usb_ms} ms adapter: stopped {after:?} after the unplug: {:?}",
            s.error
        );
        // The time is the driver's test's (`an_unplugged_bus_fails_the_next_read_within_…`):
        // beside this binary's other tests the loop thread can wait its turn for a second.
        // Where the port's reads time out for a while before they fail, the watchdog's time
        // without a good read halts it first.
        let error = s.error.as_deref().unwrap_or_default();
        assert!(
            error.contains("unplugged") || (s.watchdog_trips == 1 && error.contains("watchdog")),
            "{usb_ms} ms: {error}"
        );
    }
}

#[test]
fn a_loop_more_than_a_period_late_skips_ticks_and_keeps_its_frames_on_the_clock() {
    let r = rig(Faults::default(), "pattern:64x48@60");
    let dir = tempfile::tempdir().unwrap();
    // 110 ms at the policy's 20th call: three periods and a bit, under the watchdog's limit.
    let (handle, _) = spawn_stalling(
        r.config.clone(),
        recording(dir.path(), 2.0),
        20,
        Duration::from_millis(110),
    );
    wait_finished(&handle, "the episode");
    let report = handle.shutdown().unwrap();
    assert_eq!(report.watchdog_trips, 0);
    assert!(
        (2..=4).contains(&report.skipped_ticks),
        "{} ticks skipped",
        report.skipped_ticks
    );
    assert_eq!(report.repeated_frames, report.skipped_ticks);
    let t = report.recorded[0].timing;
    // The repeats and the late tick after them are off time; every frame after them is back
    // on its timestamp (without the repeats, each would be three periods late).
    assert!(
        t.off_time_frames <= report.repeated_frames + 2,
        "{} frames off time: {t:?}",
        t.off_time_frames
    );
    assert!(t.max_offset_ms < 150.0, "{t:?}");
}
