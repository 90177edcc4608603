//! The view of a scripted run, written to an `.rrd` file and read back with Rerun's decoder.
#![allow(clippy::unwrap_used)]

use std::io::BufReader;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use pfp_api::SceneState;
use pfp_deploy::{Frame, Snapshot};
use rerun::external::re_log_encoding::rrd::DecoderApp;
use rerun::log::{Chunk, LogMsg};

use super::*;

#[test]
fn targets_parse_and_bad_ones_are_named() {
    assert_eq!(Target::parse("rerun").unwrap(), Target::Connect(None));
    assert_eq!(
        Target::parse("rerun=rerun+http://10.0.0.2:9876/proxy").unwrap(),
        Target::Connect(Some("rerun+http://10.0.0.2:9876/proxy".into()))
    );
    assert_eq!(
        Target::parse("rerun=run.rrd").unwrap(),
        Target::Save("run.rrd".into())
    );
    assert_eq!(
        Target::parse("rerun-save=runs/monday").unwrap(),
        Target::Save("runs/monday".into())
    );
    for bad in ["rerunx", "rviz", "rerun=", "rerun-save=", "rerun-save"] {
        assert!(Target::parse(bad).is_err(), "{bad}");
    }
}

/// Entity paths and the rows logged to each, from an `.rrd` file.
fn rows_by_entity(path: &std::path::Path) -> std::collections::BTreeMap<String, usize> {
    let file = std::fs::File::open(path).unwrap();
    let mut rows = std::collections::BTreeMap::new();
    for msg in DecoderApp::decode_lazy(BufReader::new(file)) {
        if let LogMsg::ArrowMsg(_, arrow) = msg.unwrap() {
            let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
            *rows.entry(chunk.entity_path().to_string()).or_default() += chunk.num_rows();
        }
    }
    rows
}

#[test]
fn a_run_is_logged_tick_by_tick_and_reads_back_from_its_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("view.rrd");
    let latest = Arc::new(Mutex::new(Arc::new(Snapshot::default())));
    let feed = Arc::clone(&latest);
    let view = LiveView::spawn(&Target::Save(path.clone()), 30.0, move || {
        Arc::clone(&feed.lock().unwrap())
    })
    .unwrap();
    let ticks = 20u64;
    for tick in 1..=ticks {
        let state = SceneState::from_positions([0.1, 0.0, 0.015], [0.2, 0.1, 0.0], [0.0; 3], false);
        let snap = Snapshot {
            tick,
            frame: Some(Frame {
                rgb: Arc::new(vec![tick as u8; 8 * 6 * 3]),
                width: 8,
                height: 6,
                captured_at: Instant::now(),
            }),
            predicted: Some(state),
            truth: Some(state),
            ..Snapshot::default()
        };
        *latest.lock().unwrap() = Arc::new(snap);
        // A little longer than the view's polling, so that it sees every tick.
        std::thread::sleep(Duration::from_millis(30));
    }
    let stats = view.finish();
    assert_eq!(stats.logged + stats.skipped, ticks, "{stats:?}");
    assert!(stats.logged >= ticks - 2, "{stats:?}");
    assert_eq!(stats.failed, 0);
    let rows = rows_by_entity(&path);
    assert_eq!(
        rows.get("/camera").copied(),
        Some(stats.logged as usize),
        "{rows:?}"
    );
    for entity in [
        "/table/predicted",
        "/table/truth",
        "/joints/gripper/goal",
        "/loop/operator",
    ] {
        assert_eq!(
            rows.get(entity).copied(),
            Some(stats.logged as usize),
            "{entity}: {rows:?}"
        );
    }
}

#[test]
fn a_teleop_session_is_logged_cycle_by_cycle() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("teleop.rrd");
    let mut view = CycleView::spawn(&Target::Save(path.clone()), "teleop").unwrap();
    for k in 0..30 {
        view.cycle(Cycle {
            series: [
                ("leader", Some([f64::from(k); 6])),
                ("follower", (k % 2 == 0).then_some([0.0; 6])),
                ("goal", Some([2048.0; 6])),
            ],
        });
        std::thread::sleep(Duration::from_millis(2));
    }
    let stats = view.finish();
    assert_eq!(stats.logged + stats.skipped, 30, "{stats:?}");
    assert_eq!(stats.failed, 0);
    let rows = rows_by_entity(&path);
    assert_eq!(
        rows.get("/teleop/leader/gripper").copied(),
        Some(stats.logged as usize)
    );
    assert_eq!(
        rows.get("/teleop/goal/shoulder_pan").copied(),
        Some(stats.logged as usize)
    );
    assert!(
        rows.get("/teleop/follower/gripper").copied().unwrap_or(0) <= 15,
        "{rows:?}"
    );
}
