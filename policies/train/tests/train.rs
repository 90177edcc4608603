//! Short real training runs on a small synthetic data set whose images encode the state.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use pfp_dataset::{Episode, Step};
use pfp_net::Model;
use pfp_train::{Progress, TrainConfig, train};

struct Quiet;
impl Progress for Quiet {}

/// Episodes where a bright square's position in the image is the cube position and the
/// action is a fixed function of it (both also appear in the proprioception).
fn write_data(dir: &Path, episodes: usize, steps: usize) {
    for e in 0..episodes {
        let mut ep = Episode::default();
        for t in 0..steps {
            let u = ((e * 7 + t * 3) % 20) as f32 / 20.0;
            let v = ((e * 5 + t * 11) % 20) as f32 / 20.0;
            let mut image = vec![30u8; 96 * 96 * 3];
            let (cx, cy) = (10 + (u * 70.0) as usize, 10 + (v * 70.0) as usize);
            for y in cy..cy + 12 {
                for x in cx..cx + 12 {
                    image[(y * 96 + x) * 3] = 230;
                }
            }
            let mut state = [0.0f32; 15];
            state[0] = 0.1 + 0.2 * u;
            state[1] = -0.1 + 0.2 * v;
            state[14] = if u > 0.5 { 1.0 } else { 0.0 };
            let mut proprio = [0.0f32; 11];
            proprio[0] = t as f32 * 0.01;
            // Also in the proprioception, so a short run can learn it through the MLP.
            proprio[1] = u;
            proprio[2] = v;
            let mut action = [0.0f32; 6];
            action[0] = 0.05 * (u - 0.5);
            action[1] = 0.05 * (v - 0.5);
            action[5] = if v > 0.5 { 1.0 } else { 0.0 };
            ep.push(Step {
                image,
                proprio,
                action,
                state,
            })
            .unwrap();
        }
        ep.write(dir, e, true, false, e as u64, "train").unwrap();
    }
}

fn config(epochs: usize) -> TrainConfig {
    TrainConfig {
        epochs,
        batch: 16,
        warmup_steps: 4,
        lr: 1e-3,
        val_fraction: 0.2,
        shift_px: 1.0,
        color_jitter: 0.05,
        ..TrainConfig::default()
    }
}

#[test]
fn a_short_run_lowers_the_loss_and_writes_a_loadable_model() {
    let data = tempfile::tempdir().unwrap();
    write_data(data.path(), 10, 16);
    let out = tempfile::tempdir().unwrap();
    let dirs = [data.path().to_path_buf()];
    let report = train(
        &dirs,
        out.path(),
        &config(8),
        None,
        &AtomicBool::new(false),
        &Quiet,
    )
    .unwrap();
    assert_eq!(report.history.len(), 8);
    let (first, last) = (&report.history[0], &report.history[7]);
    assert!(
        last.train_loss < 0.8 * first.train_loss,
        "train loss {} → {}",
        first.train_loss,
        last.train_loss
    );
    assert!(
        last.val_loss < first.val_loss,
        "val loss {} → {}",
        first.val_loss,
        last.val_loss
    );
    let model = Model::load(&report.model.unwrap()).unwrap();
    assert!(model.info.contains("\"epochs_done\":8"), "{}", model.info);
}

/// Stops after `after` optimizer steps.
struct StopAfter<'a> {
    after: usize,
    steps: std::sync::atomic::AtomicUsize,
    stop: &'a AtomicBool,
}
impl Progress for StopAfter<'_> {
    fn step(&self, _global: usize, _done: usize, _loss: f64) {
        use std::sync::atomic::Ordering;
        if self.steps.fetch_add(1, Ordering::Relaxed) + 1 >= self.after {
            self.stop.store(true, Ordering::Relaxed);
        }
    }
}

#[test]
fn an_interrupted_run_resumes_to_the_same_weights() {
    let data = tempfile::tempdir().unwrap();
    write_data(data.path(), 8, 12);
    let dirs: Vec<PathBuf> = vec![data.path().to_path_buf()];
    let cfg = config(2);

    let whole = tempfile::tempdir().unwrap();
    let r = train(
        &dirs,
        whole.path(),
        &cfg,
        None,
        &AtomicBool::new(false),
        &Quiet,
    )
    .unwrap();
    let want = Model::load(&r.model.unwrap()).unwrap();

    let parts = tempfile::tempdir().unwrap();
    let stop = AtomicBool::new(false);
    let p = StopAfter {
        after: 3,
        steps: 0.into(),
        stop: &stop,
    };
    let r = train(&dirs, parts.path(), &cfg, None, &stop, &p).unwrap();
    assert!(r.interrupted && r.model.is_none());
    let r = train(
        &dirs,
        parts.path(),
        &cfg,
        None,
        &AtomicBool::new(false),
        &Quiet,
    )
    .unwrap();
    let got = Model::load(&r.model.unwrap()).unwrap();
    assert_eq!(got.params, want.params, "resumed weights differ");

    // Other settings on the same folder are refused rather than mixed in.
    let other = TrainConfig { lr: 5e-4, ..cfg };
    let err = train(
        &dirs,
        parts.path(),
        &other,
        None,
        &AtomicBool::new(false),
        &Quiet,
    )
    .unwrap_err();
    assert!(err.to_string().contains("other settings"), "{err}");
}

/// The model a run of `cfg` on `dirs` writes, in a fresh output folder.
fn trained_model(dirs: &[std::path::PathBuf], cfg: &TrainConfig) -> Model {
    let out = tempfile::tempdir().unwrap();
    let stop = AtomicBool::new(false);
    let report = train(dirs, out.path(), cfg, None, &stop, &Quiet).unwrap();
    Model::load(&report.model.unwrap()).unwrap()
}

#[test]
fn a_blind_run_stores_the_flag_in_its_model() {
    let data = tempfile::tempdir().unwrap();
    write_data(data.path(), 4, 16);
    let dirs = [data.path().to_path_buf()];
    let blind = TrainConfig {
        blind: true,
        ..config(1)
    };
    assert!(
        trained_model(&dirs, &blind).norm.blind,
        "the model zeroes its image"
    );
    // A seeing run on the same data does not.
    assert!(!trained_model(&dirs, &config(1)).norm.blind);
}

#[test]
fn bypass_and_concat_runs_learn_record_their_arch_and_export_without_the_bottleneck() {
    let data = tempfile::tempdir().unwrap();
    write_data(data.path(), 6, 16);
    let dirs = [data.path().to_path_buf()];
    for arch in pfp_net::Arch::ALL {
        let out = tempfile::tempdir().unwrap();
        let cfg = TrainConfig { arch, ..config(4) };
        let stop = AtomicBool::new(false);
        let report = train(&dirs, out.path(), &cfg, None, &stop, &Quiet).unwrap();
        let (first, last) = (&report.history[0], &report.history[3]);
        assert!(
            last.train_loss < first.train_loss,
            "{arch}: train loss {} → {}",
            first.train_loss,
            last.train_loss
        );
        let model = Model::load(&report.model.unwrap()).unwrap();
        assert_eq!(model.arch(), arch);
        assert!(
            model.info.contains(&format!("\"arch\":\"{arch}\"")),
            "{}",
            model.info
        );
        let graph = pfp_onnx::decode(&pfp_onnx::export(&model))
            .unwrap()
            .graph
            .unwrap();
        let check = pfp_onnx::graph::check_state_bottleneck(&graph);
        assert_eq!(
            check.is_ok(),
            arch == pfp_net::Arch::Pfp,
            "{arch}: {check:?}"
        );
        // Starting a run of another architecture from this model is refused.
        let other = TrainConfig {
            arch: if arch == pfp_net::Arch::Pfp {
                pfp_net::Arch::Concat
            } else {
                pfp_net::Arch::Pfp
            },
            ..cfg
        };
        let fresh = tempfile::tempdir().unwrap();
        let err = train(&dirs, fresh.path(), &other, Some(&model), &stop, &Quiet).unwrap_err();
        assert!(err.to_string().contains("network"), "{err}");
    }
}

/// Training only the perception from a model keeps its controller bit for bit and moves the
/// rest; on episodes without state labels (a recorded desk) it learns through the action alone.
#[test]
fn training_only_the_perception_keeps_the_controller_and_learns_without_labels() {
    use pfp_net::spec::{L_CTRL1, L_CTRL3, L_FC};
    let data = tempfile::tempdir().unwrap();
    write_data(data.path(), 6, 16);
    let dirs = [data.path().to_path_buf()];
    let start = trained_model(&dirs, &config(1));
    // The same episodes as a recording: no labels.
    let recorded = tempfile::tempdir().unwrap();
    let ds = pfp_dataset::Dataset::open(&[data.path().to_path_buf()]).unwrap();
    for (e, info) in ds.episodes().iter().enumerate() {
        let mut ep = Episode {
            unlabelled: true,
            ..Episode::default()
        };
        for i in info.first_sample..info.first_sample + info.header.steps {
            let mut image = vec![0u8; 96 * 96 * 3];
            ds.read_image(i, &mut image).unwrap();
            ep.push(Step {
                image,
                proprio: ds.proprio(i).try_into().unwrap(),
                action: ds.action(i).try_into().unwrap(),
                state: [0.0; 15],
            })
            .unwrap();
        }
        ep.write(recorded.path(), e, false, false, 0, "recorded")
            .unwrap();
    }
    let cfg = TrainConfig {
        train_only: pfp_train::TrainOnly::Perception,
        ..config(2)
    };
    let out = tempfile::tempdir().unwrap();
    let report = train(
        &[recorded.path().to_path_buf()],
        out.path(),
        &cfg,
        Some(&start),
        &AtomicBool::new(false),
        &Quiet,
    )
    .unwrap();
    let tuned = Model::load(&report.model.unwrap()).unwrap();
    for l in L_CTRL1..=L_CTRL3 {
        assert_eq!(tuned.params.weight(l), start.params.weight(l), "layer {l}");
        assert_eq!(tuned.params.bias(l), start.params.bias(l), "layer {l}");
    }
    assert_ne!(tuned.params.weight(L_FC), start.params.weight(L_FC));
    let last = report.history.last().unwrap();
    assert_eq!((last.val_state_mse, last.val_cube_error_mm), (0.0, 0.0));
    assert!(last.train_loss.is_finite() && last.val_loss.is_finite());

    // A network without the bottleneck has no perception to train alone.
    let concat = TrainConfig {
        arch: pfp_net::Arch::Concat,
        ..cfg
    };
    let err = train(
        &dirs,
        out.path(),
        &concat,
        None,
        &AtomicBool::new(false),
        &Quiet,
    );
    assert!(err.unwrap_err().to_string().contains("bottleneck"));
}
