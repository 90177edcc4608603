//! The deployment loop on the hardware code path (the real driver over an emulated follower
//! on a pty, a synthetic 640×480 camera, the shipped int8 PFP): the loop's rate and jitter
//! with motor telemetry off and on, side by side, then the e-stop-to-bus latency while an
//! episode is being committed (the writer thread holds the commit 2 s, so the e-stop always
//! lands during it).
//! Run: `cargo bench -p pfp-deploy --bench loop_safety --profile dev`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use pfp_camera::CameraSpec;
use pfp_deploy::policy::PolicyChoice;
use pfp_deploy::{
    ArmConfig, HardwareConfig, LoopConfig, LoopHandle, RecordConfig, RunReport, SourceChoice,
};
use pfp_servo_emulator::{ArmKind, Emulator, EmulatorConfig, matching_calibration};

fn model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/pfp_int8.onnx")
}

fn hardware(emu: &Emulator, dir: &Path, telemetry: bool) -> Box<HardwareConfig> {
    let cal = dir.join("follower.json");
    matching_calibration(ArmKind::Follower).save(&cal).unwrap();
    let mut config = HardwareConfig::new(
        CameraSpec::parse("pattern:640x480@30").unwrap(),
        ArmConfig {
            port: emu.port(),
            calibration: cal,
            latency_ms: Some(5),
        },
    );
    config.telemetry = telemetry;
    config.eeprom_writes = pfp_deploy::arms::EepromWrites::Allow;
    Box::new(config)
}

fn run_for(config: Box<HardwareConfig>, seconds: f64) -> RunReport {
    let handle = LoopHandle::spawn(
        SourceChoice::Hardware(config),
        PolicyChoice::Onnx(model()),
        LoopConfig {
            autostart: true,
            ..LoopConfig::default()
        },
    )
    .unwrap();
    std::thread::sleep(Duration::from_secs_f64(seconds));
    handle.shutdown().unwrap()
}

/// One e-stop during a commit: press-to-last-torque-off on the bus.
fn estop_during_commit(dir: &Path) -> Duration {
    let emu = Emulator::start(EmulatorConfig::new(ArmKind::Follower)).unwrap();
    let mut record = RecordConfig::new(dir.join(format!("ds-{}", rand_suffix())));
    record.commit_delay = Duration::from_secs(2);
    let handle = LoopHandle::spawn(
        SourceChoice::Hardware(hardware(&emu, dir, true)),
        PolicyChoice::Onnx(model()),
        LoopConfig {
            autostart: true,
            episode_time: Some(Duration::from_millis(700)),
            record: Some(record),
            ..LoopConfig::default()
        },
    )
    .unwrap();
    let start = Instant::now();
    while !handle
        .snapshot()
        .recording
        .as_ref()
        .is_some_and(|r| r.committing)
    {
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "no commit started"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
    std::thread::sleep(Duration::from_millis(250));
    let pressed = Instant::now();
    handle.emergency_stop();
    std::thread::sleep(Duration::from_millis(200));
    let log = emu.goals();
    let last_off = (1..=6u8)
        .map(|id| {
            log.torque
                .iter()
                .find(|t| t.at >= pressed && t.what.id == id && !t.what.on)
                .expect("torque went off")
                .at
        })
        .max()
        .unwrap();
    assert!(handle.snapshot().recording.as_ref().unwrap().committing);
    drop(handle);
    last_off - pressed
}

fn rand_suffix() -> u128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos()
}

fn line(label: &str, r: &RunReport) {
    let p = |x: Option<pfp_deploy::Percentiles>| {
        x.map_or("-".into(), |p| {
            format!("{:.2} / {:.2} / {:.2}", p.median, p.p99, p.max)
        })
    };
    println!(
        "{label:<14} {:>6.2} Hz  period ms (median / p99 / max) {}  jitter ms {}  inference ms {}  \
         missed {}  ticks {}",
        r.achieved_hz,
        p(r.period_ms),
        p(r.jitter_ms),
        p(r.inference_ms),
        r.missed_deadlines,
        r.ticks
    );
}

fn main() {
    let dir = std::env::temp_dir().join(format!("pfp-loop-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    println!("control loop at 30 Hz, 15 s each, alternating (telemetry off, on, off, on):");
    for round in 0..2 {
        for telemetry in [false, true] {
            let emu = Emulator::start(EmulatorConfig::new(ArmKind::Follower)).unwrap();
            let r = run_for(hardware(&emu, &dir, telemetry), 15.0);
            let label = format!(
                "telemetry {} #{}",
                if telemetry { "on " } else { "off" },
                round + 1
            );
            line(&label, &r);
        }
    }
    let mut latencies: Vec<Duration> = (0..8).map(|_| estop_during_commit(&dir)).collect();
    latencies.sort();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    println!(
        "e-stop to the last servo's torque off, during a commit, {} trials: median {:.2} ms, \
         max {:.2} ms (control period 33.3 ms)",
        latencies.len(),
        ms(latencies[latencies.len() / 2]),
        ms(latencies[latencies.len() - 1])
    );
    let _ = std::fs::remove_dir_all(&dir);
}
