//! The control loop against a scripted source: frame age, emergency stop, episode handling.
#![allow(clippy::unwrap_used)]

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use pfp_api::{Action, IMAGE_SIDE, Observation, PROPRIO_DIM, SceneState};

use super::*;
use crate::policy::PolicyChoice;

#[derive(Default)]
struct Counters {
    oracle_calls: AtomicU64,
    new_episodes: AtomicU64,
}

/// Frames `age` old; episodes of `episode_len` steps; the "oracle" counts its calls.
struct Scripted {
    age: Duration,
    episode_len: u32,
    steps: u32,
    applied: u64,
    counters: Arc<Counters>,
}

impl Source for Scripted {
    fn describe(&self) -> String {
        "scripted".into()
    }
    fn observe(&mut self) -> anyhow::Result<Sample> {
        let captured_at = Instant::now().checked_sub(self.age).unwrap();
        Ok(Sample {
            observation: Observation {
                image: vec![0; IMAGE_SIDE * IMAGE_SIDE * 3],
                proprio: [0.0; PROPRIO_DIM],
            },
            frame: Frame {
                rgb: Arc::new(vec![0; 12]),
                width: 2,
                height: 2,
                captured_at,
            },
            joints: JointState::default(),
            truth: None,
            camera: None,
            joints_read_at: captured_at,
            held: false,
            telemetry: None,
            sim_episode: None,
        })
    }
    fn apply(&mut self, _action: Action) -> anyhow::Result<SourceStatus> {
        self.steps += 1;
        self.applied += 1;
        Ok(self.status())
    }
    fn status(&self) -> SourceStatus {
        SourceStatus {
            episode_steps: self.steps,
            episode_done: self.steps >= self.episode_len,
            success: Some(true),
            actions_applied: self.applied,
        }
    }
    fn joints(&self) -> JointState {
        JointState::default()
    }
    fn new_episode(&mut self) -> anyhow::Result<()> {
        self.counters.new_episodes.fetch_add(1, Ordering::SeqCst);
        self.steps = 0;
        Ok(())
    }
    fn halt(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
    fn privileged_action(&self) -> Option<(Action, SceneState)> {
        self.counters.oracle_calls.fetch_add(1, Ordering::SeqCst);
        Some((Action::default(), SceneState::default()))
    }
}

fn spawn(age: Duration, episode_len: u32, episodes: Option<u64>) -> (LoopHandle, Arc<Counters>) {
    spawn_resetting(age, episode_len, episodes, Duration::ZERO)
}

/// As [`spawn`], with `reset_time` between episodes.
fn spawn_resetting(
    age: Duration,
    episode_len: u32,
    episodes: Option<u64>,
    reset_time: Duration,
) -> (LoopHandle, Arc<Counters>) {
    let counters = Arc::new(Counters::default());
    let c = Arc::clone(&counters);
    let open = move || -> anyhow::Result<Box<dyn Source>> {
        Ok(Box::new(Scripted {
            age,
            episode_len,
            steps: 0,
            applied: 0,
            counters: c,
        }))
    };
    let config = LoopConfig {
        hz: 200.0,
        episodes,
        autostart: true,
        reset_time,
        ..LoopConfig::default()
    };
    let handle = LoopHandle::spawn_with(open, PolicyChoice::Oracle, config).unwrap();
    (handle, counters)
}

/// Waits (up to 20 s) for a snapshot that `done` accepts; `what` names it in the failure.
pub(super) fn wait_for(
    handle: &LoopHandle,
    what: &str,
    done: impl Fn(&Snapshot) -> bool,
) -> Arc<Snapshot> {
    let start = Instant::now();
    loop {
        let s = handle.snapshot();
        if done(&s) {
            return s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "timed out waiting for {what}: {s:?}"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

#[test]
fn stale_frames_are_never_fed_to_the_policy() {
    let (handle, counters) = spawn(Duration::from_secs(1), 1000, None);
    let s = wait_for(&handle, "the condition", |s| s.tick >= 10);
    assert!(s.stale_frames >= 9, "{s:?}");
    assert_eq!(s.actions_applied, 0);
    assert_eq!(counters.oracle_calls.load(Ordering::SeqCst), 0);
}

#[test]
fn no_action_follows_the_emergency_stop_until_a_reset() {
    let (handle, _) = spawn(Duration::ZERO, 1_000_000, None);
    wait_for(&handle, "the condition", |s| s.actions_applied >= 5);
    handle.emergency_stop();
    let s = wait_for(&handle, "the condition", |s| {
        s.state == RunState::EmergencyStopped
    });
    let at_stop = s.estop_actions.unwrap();
    handle.send(Command::Start);
    let refused = wait_for(&handle, "the condition", |s| s.error.is_some());
    let later = wait_for(&handle, "the condition", |s| s.tick >= refused.tick + 10);
    assert_eq!(later.actions_applied, at_stop);
    assert_eq!(later.state, RunState::EmergencyStopped);
    handle.send(Command::Reset);
    wait_for(&handle, "the condition", |s| {
        s.state == RunState::Stopped && s.estop_actions.is_none()
    });
    handle.send(Command::Start);
    wait_for(&handle, "the condition", |s| s.actions_applied > at_stop);
}

#[test]
fn episodes_reset_automatically_until_the_requested_number() {
    let (handle, counters) = spawn(Duration::ZERO, 3, Some(2));
    let s = wait_for(&handle, "the condition", |s| s.state == RunState::Finished);
    assert_eq!((s.episodes_done, s.successes, s.actions_applied), (2, 2, 6));
    let report = handle.shutdown().unwrap();
    assert_eq!(report.episodes.len(), 2);
    assert!(report.episodes.iter().all(|e| e.steps == 3));
    // One reset between the two episodes; none after the last.
    assert_eq!(counters.new_episodes.load(Ordering::SeqCst), 1);
    assert!(report.period_ms.is_some() && report.inference_ms.is_some());
}

#[test]
fn a_bad_rate_is_refused() {
    let config = LoopConfig {
        hz: 0.0,
        ..LoopConfig::default()
    };
    let open = || -> anyhow::Result<Box<dyn Source>> { anyhow::bail!("not opened") };
    let err = LoopHandle::spawn_with(open, PolicyChoice::Oracle, config).unwrap_err();
    assert!(err.to_string().contains("control rate"), "{err}");
}

#[test]
fn no_policy_output_reaches_the_arm_while_the_scene_is_reset() {
    let (handle, counters) = spawn_resetting(Duration::ZERO, 3, None, Duration::from_millis(400));
    let first = wait_for(&handle, "the first episode", |s| s.episodes_done == 1);
    let calls = counters.oracle_calls.load(Ordering::SeqCst);
    // 400 ms at 200 Hz: a reset window of about 80 ticks, with a person's hands in the scene.
    let during = wait_for(&handle, "reset ticks", |s| s.reset_ticks >= 40);
    assert!(during.resetting, "{during:?}");
    assert_eq!(during.actions_applied, first.actions_applied);
    assert_eq!(during.actions_applied, 3);
    assert_eq!(counters.oracle_calls.load(Ordering::SeqCst), calls);
    // The next episode starts after it and acts again.
    wait_for(&handle, "the second episode", |s| s.actions_applied > 3);
}
