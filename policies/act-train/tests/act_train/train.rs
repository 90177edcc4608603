//! Training on a small recorded data set: the loss falls, a resumed run equals an
//! uninterrupted one, the output folder is a checkpoint the inference path opens, and the
//! goals are rebuilt from the recorded deltas.

#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::sync::atomic::AtomicBool;

use pfp_act_train::{ActData, ActProgress, ActSpec, ActTrainConfig, Start, train};
use pfp_api::{GRIPPER_CLOSED_RAD, GRIPPER_OPEN_RAD, IMAGE_SIDE, MAX_ARM_DELTA_RAD};
use pfp_dataset::{Dataset, Episode, Step};

const GRIPPER: (f64, f64) = (-0.1745, 1.7453);
const RANGES: [[f64; 2]; 6] = [
    [-3.0, 3.0],
    [-3.0, 3.0],
    [-3.0, 3.0],
    [-3.0, 3.0],
    [-3.0, 3.0],
    [GRIPPER.0, GRIPPER.1],
];

struct Quiet;
impl ActProgress for Quiet {
    fn step(&self, _: usize, _: usize, _: f64) {}
}

/// Two episodes: a bright square whose position sets where the arm goes.
fn write_set(dir: &Path) {
    for (e, shift) in [(0usize, 10usize), (1, 50)] {
        let mut ep = Episode::default();
        for t in 0..12 {
            let mut image = vec![30u8; IMAGE_SIDE * IMAGE_SIDE * 3];
            for y in shift..shift + 20 {
                for x in shift..shift + 20 {
                    image[(y * IMAGE_SIDE + x) * 3] = 250;
                }
            }
            let mut proprio = [0.0f32; 11];
            proprio[0] = 0.01 * t as f32;
            proprio[6] = 0.1 * t as f32;
            proprio[10] = 0.7;
            let dir = if e == 0 { 1.0 } else { -1.0 };
            let action = [
                dir * 0.02,
                0.5,
                0.0,
                0.0,
                0.0,
                if t > 6 { 1.0 } else { 0.0 },
            ];
            ep.push(Step {
                image,
                proprio,
                action,
                state: [0.0; 15],
            })
            .unwrap();
        }
        ep.write(dir, e, true, false, e as u64, "train").unwrap();
    }
}

fn spec() -> ActSpec {
    ActSpec {
        image: [IMAGE_SIDE, IMAGE_SIDE],
        state_dim: 6,
        action_dim: 6,
        chunk_size: 3,
        backbone_blocks: [2, 2, 2, 2],
        dim_model: 16,
        n_heads: 2,
        dim_feedforward: 32,
        n_encoder_layers: 1,
        n_decoder_layers: 1,
        n_vae_encoder_layers: 1,
        latent_dim: 4,
        dropout: 0.1,
        kl_weight: 10.0,
    }
}

fn data(dir: &Path) -> ActData {
    ActData::new(
        Dataset::open(&[dir.to_path_buf()]).unwrap(),
        &RANGES,
        pfp_act_train::StateLayout::Joints,
    )
}

#[test]
fn the_proprio_layout_adds_the_arm_velocities_to_the_six_joints() {
    let dir = tempfile::tempdir().unwrap();
    write_set(dir.path());
    let joints = data(dir.path());
    let ds = Dataset::open(&[dir.path().to_path_buf()]).unwrap();
    let proprio = ActData::new(ds, &RANGES, pfp_act_train::StateLayout::Proprio);
    assert_eq!((joints.state_dim, proprio.state_dim), (6, 11));
    assert_eq!(proprio.goal, joints.goal);
    for i in 0..joints.ds.len() {
        let (j, p) = (&joints.state[i * 6..][..6], &proprio.state[i * 11..][..11]);
        assert_eq!(&p[..6], j);
        // Entry 6 + k is arm joint k's velocity in deg/s (joint 1 moves at 0.1·t rad/s).
        let t = (i % 12) as f32;
        assert!((p[7] - (0.1 * t).to_degrees()).abs() < 1e-3, "{p:?}");
        assert_eq!([p[6], p[8], p[9], p[10]], [0.0; 4]);
    }
    let stats = proprio.stats();
    assert_eq!((stats.state_mean.len(), stats.action_mean.len()), (11, 6));
    // A network whose state is the six joints does not train on it.
    let out = tempfile::tempdir().unwrap();
    let cfg = ActTrainConfig {
        steps: 1,
        batch: 2,
        shards: 1,
        ..ActTrainConfig::default()
    };
    let stop = AtomicBool::new(false);
    let e = train(
        &proprio,
        out.path(),
        &spec(),
        &cfg,
        Start::Scratch,
        &stop,
        &Quiet,
    )
    .unwrap_err();
    assert!(e.to_string().contains("11 entries"), "{e}");
    let wide = ActSpec {
        state_dim: 11,
        ..spec()
    };
    let report = train(
        &proprio,
        out.path(),
        &wide,
        &cfg,
        Start::Scratch,
        &stop,
        &Quiet,
    )
    .unwrap();
    assert_eq!(report.steps, 1);
}

#[test]
fn goals_are_rebuilt_from_clipped_deltas_and_the_gripper_is_in_percent() {
    let dir = tempfile::tempdir().unwrap();
    write_set(dir.path());
    let d = data(dir.path());
    // Episode 0, step 3: the goal started at the first position (0) and took four clipped
    // steps of +0.02 rad on joint 0 and four of +0.5 clipped to MAX_ARM_DELTA_RAD on joint 1
    // (within the lead limit of the joint positions, which start at 0).
    let g = &d.goal[3 * 6..4 * 6];
    assert!((g[0] - (4.0f32 * 0.02).to_degrees()).abs() < 1e-3, "{g:?}");
    assert!(
        (g[1] - (4.0 * MAX_ARM_DELTA_RAD).to_degrees()).abs() < 1e-3,
        "{g:?}"
    );
    let pct = |r: f64| ((r - GRIPPER.0) / (GRIPPER.1 - GRIPPER.0) * 100.0) as f32;
    assert!((g[5] - pct(GRIPPER_OPEN_RAD)).abs() < 1e-3);
    assert!((d.goal[8 * 6 + 5] - pct(GRIPPER_CLOSED_RAD)).abs() < 1e-3);
    assert!((d.state[3 * 6] - 0.03f32.to_degrees()).abs() < 1e-3);
    // Where the episode recorded the goals the arm held, the oracle's goal is the held goal
    // plus its delta (here 0.3 rad held on joint 2, the labels' delta 0 there).
    let held = tempfile::tempdir().unwrap();
    let mut ep = Episode::default();
    for _ in 0..3 {
        let mut s = Step {
            image: vec![0; IMAGE_SIDE * IMAGE_SIDE * 3],
            proprio: [0.0; 11],
            action: [0.0, 0.0, 0.0, 0.01, 0.0, 0.0],
            state: [0.0; 15],
        };
        s.proprio[2] = 0.25;
        ep.push(s).unwrap();
        ep.goals.push([0.0, 0.0, 0.3, 0.1, 0.0]);
    }
    ep.write(held.path(), 0, true, false, 0, "train").unwrap();
    let h = data(held.path());
    assert!(
        (h.goal[2] - 0.3f32.to_degrees()).abs() < 1e-3,
        "{:?}",
        &h.goal[..6]
    );
    assert!(
        (h.goal[6 + 3] - 0.11f32.to_degrees()).abs() < 1e-3,
        "{:?}",
        &h.goal[6..12]
    );
    // A chunk running past the episode's end repeats the last goal and is marked padded.
    let (goals, pad) = d.chunk(10, 3);
    assert_eq!(pad, [false, false, true]);
    assert_eq!(goals[6..12], goals[12..18]);
}

#[test]
fn the_loss_falls_and_a_resumed_run_equals_an_uninterrupted_one() {
    let set = tempfile::tempdir().unwrap();
    write_set(set.path());
    let d = data(set.path());
    let cfg = |steps| ActTrainConfig {
        steps,
        batch: 4,
        lr: 1e-3,
        ..ActTrainConfig::default()
    };
    let stop = AtomicBool::new(false);
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let first = train(
        &d,
        a.path(),
        &spec(),
        &cfg(3),
        Start::Scratch,
        &stop,
        &Quiet,
    )
    .unwrap();
    assert_eq!(first.steps, 3);
    let resumed = train(
        &d,
        a.path(),
        &spec(),
        &cfg(6),
        Start::Scratch,
        &stop,
        &Quiet,
    )
    .unwrap();
    assert_eq!((resumed.steps, resumed.steps_this_run), (6, 3));
    // The run's time adds up over its invocations.
    assert_eq!(first.total_seconds, first.seconds);
    assert!(
        (resumed.total_seconds - (first.seconds + resumed.seconds)).abs() < 1e-9,
        "{resumed:?} after {first:?}"
    );
    let straight = train(
        &d,
        b.path(),
        &spec(),
        &cfg(6),
        Start::Scratch,
        &stop,
        &Quiet,
    )
    .unwrap();
    let read = |p: &Path| std::fs::read(p.join("model.safetensors")).unwrap();
    assert!(
        read(a.path()) == read(b.path()),
        "resumed weights differ from an uninterrupted run's"
    );
    assert_eq!(straight.steps_this_run, 6);

    // The folder is a checkpoint that the inference path opens and runs.
    let ck = pfp_act::Checkpoint::open(a.path()).unwrap();
    let net = pfp_act::ActNet::load(&ck).unwrap();
    let image = vec![30u8; IMAGE_SIDE * IMAGE_SIDE * 3];
    let chunk = net
        .predict_chunk(&pfp_act::ActInput {
            images: vec![&image],
            state: Some(&[0.0; 6]),
            env_state: None,
        })
        .unwrap();
    assert_eq!(chunk.len(), 3);

    // A folder another run is training into is refused.
    let held = std::fs::File::create(a.path().join("act.lock")).unwrap();
    held.lock().unwrap();
    let err = train(
        &d,
        a.path(),
        &spec(),
        &cfg(7),
        Start::Scratch,
        &stop,
        &Quiet,
    )
    .unwrap_err();
    assert!(err.to_string().contains("another run"), "{err}");
    drop(held);

    // Other settings in the same folder are refused.
    let other = ActTrainConfig { lr: 5e-4, ..cfg(8) };
    let err = train(&d, a.path(), &spec(), &other, Start::Scratch, &stop, &Quiet).unwrap_err();
    assert!(err.to_string().contains("other settings"), "{err}");
}

#[test]
fn overfitting_two_episodes_lowers_the_l1() {
    let set = tempfile::tempdir().unwrap();
    write_set(set.path());
    let d = data(set.path());
    let stop = AtomicBool::new(false);
    let cfg = |steps| ActTrainConfig {
        steps,
        batch: 4,
        lr: 1e-3,
        ..ActTrainConfig::default()
    };
    // No dropout, and a light KL term, so that a few steps show the fit.
    let spec = ActSpec {
        dropout: 0.0,
        kl_weight: 0.1,
        ..spec()
    };
    let fresh = tempfile::tempdir().unwrap();
    let start = train(
        &d,
        fresh.path(),
        &spec,
        &cfg(1),
        Start::Scratch,
        &stop,
        &Quiet,
    )
    .unwrap();
    let out = tempfile::tempdir().unwrap();
    let end = train(
        &d,
        out.path(),
        &spec,
        &cfg(40),
        Start::Scratch,
        &stop,
        &Quiet,
    )
    .unwrap();
    assert!(
        end.l1 < 0.75 * start.l1,
        "L1 {} after training, {} at the start",
        end.l1,
        start.l1
    );
    let state: pfp_act_train::StateFile =
        serde_json::from_slice(&std::fs::read(out.path().join("act_state.json")).unwrap()).unwrap();
    assert_eq!(
        (state.step, state.history.last().map(|p| p.step)),
        (40, Some(40))
    );
    let run: pfp_act_train::RunFile =
        serde_json::from_slice(&std::fs::read(out.path().join("act_run.json")).unwrap()).unwrap();
    assert_eq!(run.spec, spec);
}
