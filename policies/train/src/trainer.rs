//! The training loop.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use pfp_dataset::Dataset;
use pfp_net::backward::backward;
use pfp_net::loss::{LossSums, loss_and_grads};
use pfp_net::{AdamW, Model, Normalizer, Params, forward};
use rand::SeedableRng as _;
use rand::seq::SliceRandom as _;
use rand_chacha::ChaCha8Rng;

use crate::batch::Shard;
use crate::checkpoint::{self, RunState};
use crate::config::TrainConfig;
use crate::error::TrainError;
use crate::loader::{LoadJob, Loader};
use crate::report::{EpochReport, Progress, TrainReport};
use crate::stats::normalizer_from;
use crate::validate::validate;
use crate::worker::Worker;

/// Splits episodes into training and validation samples: every episode whose rank in a
/// seeded shuffle falls in the first `val_fraction` is held out.
fn split(ds: &Dataset, cfg: &TrainConfig) -> (Vec<usize>, Vec<usize>) {
    let n = ds.episodes().len();
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x7661_6c00));
    // At least one episode whenever validation is asked for and there are two.
    let wanted = (n as f32 * cfg.val_fraction).round() as usize;
    let n_val = if cfg.val_fraction > 0.0 {
        wanted.max(1)
    } else {
        0
    }
    .min(n.saturating_sub(1));
    let mut is_val = vec![false; n];
    for &e in &order[..n_val] {
        is_val[e] = true;
    }
    let (mut train, mut val) = (Vec::new(), Vec::new());
    for i in 0..ds.len() {
        if is_val[ds.sample(i).episode as usize] {
            val.push(i);
        } else {
            train.push(i);
        }
    }
    (train, val)
}

fn info_json(cfg: &TrainConfig, state: &RunState, ds: &Dataset, train: usize) -> String {
    serde_json::json!({
        "arch": cfg.arch,
        "parameters": cfg.arch.param_count(),
        "global_step": state.global_step,
        "epochs_done": state.epoch,
        "episodes": ds.episodes().len(),
        "train_samples": train,
        "config": cfg,
    })
    .to_string()
}

/// Trains on the episodes in `data` into `out`, resuming from a checkpoint there. `init`
/// starts from an existing model's weights and normalisation instead of a fresh
/// initialisation (DAgger fine-tuning). `stop` ends the run early with a checkpoint.
pub fn train(
    data: &[PathBuf],
    out: &Path,
    cfg: &TrainConfig,
    init: Option<&Model>,
    stop: &AtomicBool,
    progress: &dyn Progress,
) -> Result<TrainReport, TrainError> {
    cfg.validate().map_err(TrainError::Config)?;
    if let Some(m) = init
        && m.arch() != cfg.arch
    {
        return Err(TrainError::Config(format!(
            "the starting model is a `{}` network, the run asks for `{}`",
            m.arch(),
            cfg.arch
        )));
    }
    std::fs::create_dir_all(out).map_err(TrainError::io(out))?;
    let ds = Dataset::open(data)?;
    let (train_idx, val_idx) = split(&ds, cfg);
    if train_idx.len() < cfg.batch {
        return Err(TrainError::Config(format!(
            "{} training samples is fewer than one batch of {}",
            train_idx.len(),
            cfg.batch
        )));
    }

    let (mut model, mut opt, mut state) = match checkpoint::load(out, cfg.weight_decay)? {
        Some((model, opt, state)) => {
            let mut want = state.config.clone();
            want.epochs = cfg.epochs;
            want.checkpoint_minutes = cfg.checkpoint_minutes;
            if want != *cfg || state.data != data {
                return Err(TrainError::Checkpoint {
                    path: out.to_path_buf(),
                    reason: "it was made with other settings or data; use a new --out folder"
                        .into(),
                });
            }
            tracing::info!(epoch = state.epoch, step = state.step_in_epoch, "resuming");
            (model, opt, state)
        }
        None => {
            let (params, mut norm): (Params, Normalizer) = match init {
                Some(m) => (m.params.clone(), m.norm.clone()),
                None => (
                    Params::init(cfg.arch, cfg.seed),
                    normalizer_from(&ds, &train_idx)?,
                ),
            };
            norm.blind = cfg.blind;
            let model = Model {
                params,
                norm,
                info: String::new(),
            };
            let state = RunState {
                config: cfg.clone(),
                data: data.to_vec(),
                epoch: 0,
                step_in_epoch: 0,
                global_step: 0,
                history: Vec::new(),
            };
            (model, AdamW::new(cfg.arch, cfg.weight_decay), state)
        }
    };
    state.config.epochs = cfg.epochs;

    let steps_per_epoch = train_idx.len() / cfg.batch;
    let total_steps = steps_per_epoch * cfg.epochs;
    let per_shard = cfg.batch.div_ceil(cfg.shards);
    let mut workers: Vec<Worker> = (0..cfg.shards)
        .map(|_| Worker::new(cfg.arch, per_shard, cfg.recorded_action_weight))
        .collect();
    let mut interrupted = false;
    let mut last_ckpt = Instant::now();

    while state.epoch < cfg.epochs && !interrupted {
        let epoch = state.epoch;
        let mut order = train_idx.clone();
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(
            cfg.seed.wrapping_add(1 + epoch as u64),
        ));
        progress.epoch_started(epoch, cfg.epochs, steps_per_epoch);
        let started = Instant::now();
        let first_step = state.step_in_epoch;
        let mut sums = LossSums::default();
        std::thread::scope(|scope| -> Result<(), TrainError> {
            let loader = Loader::spawn(
                scope,
                LoadJob {
                    ds: &ds,
                    norm: model.norm.clone(),
                    order: &order,
                    batch: cfg.batch,
                    shards: cfg.shards,
                    first_step,
                    steps: steps_per_epoch,
                    first_global_step: state.global_step,
                    seed: cfg.seed,
                    aug: cfg.aug_strength(),
                    recorded_action_weight: cfg.recorded_action_weight,
                },
            );
            for step in first_step..steps_per_epoch {
                let shards = loader.next()?;
                let s = train_step(
                    &mut model,
                    &mut opt,
                    cfg,
                    &shards,
                    state.global_step,
                    total_steps,
                    &mut workers,
                )?;
                loader.recycle(shards);
                // The loss is checked every step; the weights now and then (a full pass over them).
                let check_weights = state.global_step % 200 == 0;
                if !s.total(cfg.lambda_priv).is_finite()
                    || (check_weights && !model.params.is_finite())
                {
                    return Err(TrainError::Diverged { epoch, step });
                }
                sums.add(&s);
                state.step_in_epoch = step + 1;
                state.global_step += 1;
                progress.step(state.global_step, step + 1, sums.total(cfg.lambda_priv));
                let due = last_ckpt.elapsed().as_secs_f32() > cfg.checkpoint_minutes * 60.0;
                interrupted = stop.load(Ordering::Relaxed);
                if (due || interrupted) && step + 1 < steps_per_epoch {
                    model.info = info_json(cfg, &state, &ds, train_idx.len());
                    checkpoint::save(out, &model, &opt, &state)?;
                    last_ckpt = Instant::now();
                }
                if interrupted {
                    break;
                }
            }
            Ok(())
        })?;
        if interrupted && state.step_in_epoch < steps_per_epoch {
            break;
        }
        let seconds = started.elapsed().as_secs_f64();
        let v = validate(
            &ds,
            &model.params,
            &model.norm,
            cfg.lambda_priv,
            &val_idx,
            &mut workers,
        )?;
        let n = sums.samples.max(1) as f64;
        let (val_state_mse, val_grasp_bce) = v.loss.state_means();
        let report = EpochReport {
            epoch: epoch + 1,
            train_loss: sums.total(cfg.lambda_priv),
            train_action_mse: sums.action_mse / n,
            train_state_mse: sums.state_means().0,
            val_loss: v.loss.total(cfg.lambda_priv),
            val_action_mse: v.loss.action_mse / v.loss.samples.max(1) as f64,
            val_gripper_bce: v.loss.gripper_bce / v.loss.samples.max(1) as f64,
            val_state_mse,
            val_grasp_bce,
            val_cube_error_mm: v.cube_error_mm,
            val_target_error_mm: v.target_error_mm,
            samples_per_s: sums.samples as f64 / seconds.max(1e-9),
            seconds,
        };
        progress.epoch_finished(&report);
        state.history.push(report);
        state.epoch += 1;
        state.step_in_epoch = 0;
        model.info = info_json(cfg, &state, &ds, train_idx.len());
        checkpoint::save(out, &model, &opt, &state)?;
        last_ckpt = Instant::now();
    }
    let done = state.epoch >= cfg.epochs;
    let model_path = if done {
        let p = out.join("model.safetensors");
        model.save(&p)?;
        Some(p)
    } else {
        None
    };
    Ok(TrainReport {
        history: state.history,
        train_samples: train_idx.len(),
        val_samples: val_idx.len(),
        episodes: ds.episodes().len(),
        interrupted: !done,
        model: model_path,
    })
}

/// One optimizer step on a batch already split into `shards`, one per worker.
fn train_step(
    model: &mut Model,
    opt: &mut AdamW,
    cfg: &TrainConfig,
    shards: &[Shard],
    global_step: usize,
    total_steps: usize,
    workers: &mut [Worker],
) -> Result<LossSums, TrainError> {
    let batch = cfg.batch;
    let (params, norm) = (&model.params, &model.norm);
    let results: Vec<Option<LossSums>> = std::thread::scope(|s| {
        let handles: Vec<_> = workers
            .iter_mut()
            .zip(shards)
            .filter(|(_, shard)| shard.len > 0)
            .map(|(w, shard)| {
                s.spawn(move || {
                    forward(params, norm, &shard.inputs(), &mut w.act);
                    let sums = loss_and_grads(
                        &w.act,
                        &shard.targets(),
                        cfg.lambda_priv,
                        batch,
                        &mut w.d_state,
                        &mut w.d_action,
                    );
                    backward(
                        params,
                        &w.act,
                        &w.d_state,
                        &w.d_action,
                        &mut w.grad,
                        &mut w.scratch,
                    );
                    sums
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().ok()).collect()
    });
    let used = results.len();
    let mut sums = LossSums::default();
    for r in &results {
        sums.add(
            r.as_ref()
                .ok_or_else(|| TrainError::Config("a training worker panicked".into()))?,
        );
    }
    // The shard gradients are summed inside the update, which runs on as many threads as
    // there are shards.
    let grads: Vec<&Params> = workers[..used].iter().map(|w| &w.grad).collect();
    let train_only = cfg.train_only;
    opt.update_layers(
        &mut model.params,
        &grads,
        cfg.lr_at(global_step, total_steps),
        workers.len(),
        |l| train_only.trains(l),
    );
    Ok(sums)
}
