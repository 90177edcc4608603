//! What the live Rerun view costs the deployment loop: the loop on the hardware code path (the
//! real driver over an emulated follower on a pty, a synthetic 640×480 camera, the shipped int8
//! PFP on ONNX Runtime, motor telemetry on), as `pfp-deploy`'s `loop_safety` bench runs it,
//! without and with `--display rerun=FILE.rrd`, alternating, 15 s each.
//! Run: `cargo bench -p pfp-rerun --bench view_cost --profile dev`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::time::Duration;

use pfp_camera::CameraSpec;
use pfp_deploy::policy::PolicyChoice;
use pfp_deploy::{ArmConfig, HardwareConfig, LoopConfig, LoopHandle, RunReport, SourceChoice};
use pfp_rerun::{LiveView, Target, ViewStats};
use pfp_servo_emulator::{ArmKind, Emulator, EmulatorConfig, matching_calibration};

fn run_for(
    emu: &Emulator,
    dir: &Path,
    view: Option<&Path>,
    seconds: f64,
) -> (RunReport, ViewStats) {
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
    config.eeprom_writes = pfp_deploy::arms::EepromWrites::Allow;
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/pfp_int8.onnx");
    let lc = LoopConfig {
        autostart: true,
        ..LoopConfig::default()
    };
    let hz = lc.hz;
    let handle = LoopHandle::spawn(
        SourceChoice::Hardware(Box::new(config)),
        PolicyChoice::Onnx(model),
        lc,
    )
    .unwrap();
    let live = view
        .map(|p| LiveView::spawn(&Target::Save(p.to_path_buf()), hz, handle.snapshots()).unwrap());
    std::thread::sleep(Duration::from_secs_f64(seconds));
    let report = handle.shutdown().unwrap();
    (report, live.map(LiveView::finish).unwrap_or_default())
}

fn main() {
    let dir = std::env::temp_dir().join(format!("pfp-view-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    println!("control loop at 30 Hz, 15 s each, alternating (view off, on, off, on, off, on):");
    for round in 0..3 {
        for on in [false, true] {
            let emu = Emulator::start(EmulatorConfig::new(ArmKind::Follower)).unwrap();
            let file = dir.join(format!("view-{round}.rrd"));
            let (r, v) = run_for(&emu, &dir, on.then_some(file.as_path()), 15.0);
            let p = |x: Option<pfp_deploy::Percentiles>| {
                x.map_or("-".into(), |p| {
                    format!("{:.2} / {:.2} / {:.2}", p.median, p.p99, p.max)
                })
            };
            let bytes = std::fs::metadata(&file).map_or(0, |m| m.len());
            println!(
                "view {} #{}: {:>6.2} Hz  period ms (median / p99 / max) {}  jitter ms {}  \
                 missed {}  ticks {}  view logged {} skipped {} ({:.1} MB)",
                if on { "on " } else { "off" },
                round + 1,
                r.achieved_hz,
                p(r.period_ms),
                p(r.jitter_ms),
                r.missed_deadlines,
                r.ticks,
                v.logged,
                v.skipped,
                bytes as f64 / 1e6
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
