//! The training loop: shards of each batch on worker threads, their gradients summed, the
//! global norm clipped, one AdamW step. Every step's samples, dropout and CVAE draws come
//! from generators seeded by `(seed, step, shard)`, so a resumed run continues exactly as
//! an uninterrupted one would. The run's state (weights and optimizer moments) is written
//! atomically every few minutes, on interruption and at the end, together with the
//! LeRobot checkpoint folder, so the output folder is always a loadable policy. A finished
//! run also writes `train_report.json`, which marks the folder as complete.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::batch;
use crate::config::ActTrainConfig;
use crate::data::ActData;
use crate::error::{ActTrainError, io};
use crate::folder;
use crate::model::{Graph, calibrate_batch_norms};
use crate::params::{AdamW, ParamSet};
use crate::spec::{ActSpec, init};
use crate::state::{self, RunFile};

/// Per-step progress.
pub trait ActProgress: Sync {
    fn step(&self, step: usize, steps: usize, loss: f64);
}

/// What a run did.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ActTrainReport {
    pub steps: usize,
    /// Steps this invocation took.
    pub steps_this_run: usize,
    /// Mean loss, L1 and KL over this invocation's last (up to) 20 steps.
    pub loss: f64,
    pub l1: f64,
    pub kl: f64,
    /// Samples per second over this invocation.
    pub samples_per_s: f64,
    /// This invocation's training time.
    pub seconds: f64,
    /// Training time over every invocation of the run, resumes included (a run killed
    /// between two saves loses the time since the last one).
    #[serde(default)]
    pub total_seconds: f64,
    pub trained_parameters: usize,
    pub parameters: usize,
    pub stopped_early: bool,
}

/// Where the run starts from.
pub enum Start<'a> {
    /// Fresh weights, the batch norms calibrated on the first batch.
    Scratch,
    /// The weights and statistics of a checkpoint folder this trainer (or LeRobot) wrote.
    From(&'a Path),
}

fn seeded(seed: u64, step: usize, shard: usize) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(
        seed ^ (step as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ ((shard as u64 + 1) << 56),
    )
}

/// Trains ACT on `data` into the folder `out`, resuming from its state if there is one. Sets
/// the process's malloc thresholds ([`crate::alloc`]).
#[allow(clippy::too_many_arguments)]
pub fn train(
    data: &ActData,
    out: &Path,
    spec: &ActSpec,
    cfg: &ActTrainConfig,
    start: Start<'_>,
    stop: &AtomicBool,
    progress: &dyn ActProgress,
) -> Result<ActTrainReport, ActTrainError> {
    if data.ds.is_empty() {
        return Err(ActTrainError::Empty);
    }
    if cfg.batch == 0 || cfg.shards == 0 || cfg.shards > cfg.batch {
        return Err(ActTrainError::Config(format!(
            "batch {} in {} shards: need 1 ≤ shards ≤ batch",
            cfg.batch, cfg.shards
        )));
    }
    if data.state_dim != spec.state_dim {
        return Err(ActTrainError::Config(format!(
            "the data's state has {} entries, the network's {}",
            data.state_dim, spec.state_dim
        )));
    }
    crate::alloc::keep_large_buffers();
    std::fs::create_dir_all(out).map_err(io(out))?;
    // One run per folder: a second one (a resumed command started twice) would interleave
    // its checkpoints with the first's. The lock goes with the process.
    let lock_path = out.join("act.lock");
    let lock = std::fs::File::create(&lock_path).map_err(io(&lock_path))?;
    if lock.try_lock().is_err() {
        return Err(ActTrainError::Config(format!(
            "{} is being trained by another run",
            out.display()
        )));
    }
    let mut p = spec.param_set();
    let trained = p.trained_ranges();
    let (stats, mut adam, mut step, mut history, earlier_seconds) =
        match state::read(out, spec, cfg, p.data.len())? {
            Some((run, st)) => {
                p.data.copy_from_slice(&st.params);
                let mut adam = AdamW::new(p.data.len(), cfg.weight_decay);
                adam.m = st.m;
                adam.v = st.v;
                adam.step = st.file.adam_step;
                tracing::info!(step = st.file.step, "resuming ACT training");
                (
                    run.stats,
                    adam,
                    st.file.step,
                    st.file.history,
                    st.file.seconds,
                )
            }
            None => {
                let stats = match start {
                    Start::Scratch => {
                        init(&mut p, cfg.seed);
                        let stats = data.stats();
                        let mut rng = seeded(cfg.seed, usize::MAX, 0);
                        let idx = draw(&mut rng, data.ds.len(), cfg.batch.max(16));
                        let b = batch::load(
                            data,
                            &stats,
                            &idx,
                            spec.chunk_size,
                            &ActTrainConfig::default(),
                            &mut rng,
                        )?;
                        calibrate_batch_norms(spec, &mut p, &b);
                        stats
                    }
                    Start::From(dir) => {
                        folder::load_weights(&dir.join("model.safetensors"), &mut p).map_err(
                            |what| ActTrainError::Invalid {
                                path: dir.to_path_buf(),
                                what,
                            },
                        )?;
                        folder::read_stats(dir)?
                    }
                };
                state::write_run(
                    out,
                    &RunFile {
                        spec: spec.clone(),
                        config: cfg.clone(),
                        stats: stats.clone(),
                    },
                )?;
                (
                    stats,
                    AdamW::new(p.data.len(), cfg.weight_decay),
                    0,
                    Vec::new(),
                    0.0,
                )
            }
        };
    let first_step = step;
    let t0 = Instant::now();
    let mut last_checkpoint = Instant::now();
    let mut grads: Vec<Vec<f32>> = (0..cfg.shards).map(|_| vec![0.0; p.data.len()]).collect();
    let mut recent: Vec<(f64, f64, f64)> = Vec::new();
    let save = |p: &ParamSet, adam: &AdamW, step: usize, history: &[state::Point], secs: f64| {
        state::write_state(out, p, adam, step, history, secs)?;
        folder::save(out, spec, &stats, p).map_err(ActTrainError::from)
    };
    while step < cfg.steps {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let mut rng = seeded(cfg.seed, step, 0);
        let indices = draw(&mut rng, data.ds.len(), cfg.batch);
        let per = cfg.batch.div_ceil(cfg.shards);
        let shards: Vec<&[usize]> = indices.chunks(per).collect();
        let results: Vec<Result<(f64, f64, f64, usize), ActTrainError>> = std::thread::scope(|s| {
            let handles: Vec<_> = shards
                .iter()
                .zip(grads.iter_mut())
                .enumerate()
                .map(|(k, (idx, g))| {
                    let (p, stats) = (&p, &stats);
                    std::thread::Builder::new()
                        .name(format!("pfp-act-train-{k}"))
                        .spawn_scoped(s, move || {
                            let mut rng = seeded(cfg.seed, step, k + 1);
                            let b = batch::load(data, stats, idx, spec.chunk_size, cfg, &mut rng)?;
                            g.fill(0.0);
                            let mut graph = Graph::new(spec, p, Some(&mut rng));
                            let outp = graph.forward(&b);
                            let Some((loss, l1, kl)) = outp.loss else {
                                return Err(ActTrainError::Config("no loss in training".into()));
                            };
                            graph.tape.backward(loss, g);
                            let v = |id| f64::from(graph.tape.value(id)[0]);
                            Ok((v(loss), v(l1), v(kl), idx.len()))
                        })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| match h {
                    Ok(h) => h.join().unwrap_or_else(|_| {
                        Err(ActTrainError::Config("a training thread panicked".into()))
                    }),
                    Err(e) => Err(ActTrainError::Io {
                        path: PathBuf::from("thread"),
                        source: e,
                    }),
                })
                .collect()
        });
        let (mut loss, mut l1, mut kl) = (0.0, 0.0, 0.0);
        let mut weighted = Vec::new();
        for (r, g) in results.into_iter().zip(&grads) {
            let (lo, a, b, n) = r?;
            let w = n as f64 / cfg.batch as f64;
            (loss, l1, kl) = (loss + w * lo, l1 + w * a, kl + w * b);
            weighted.push((g.as_slice(), w as f32));
        }
        if !loss.is_finite() {
            return Err(ActTrainError::Diverged { step });
        }
        adam.update(
            &mut p.data,
            &weighted,
            cfg.grad_clip_norm,
            &trained,
            cfg.lr,
            cfg.shards,
        );
        step += 1;
        recent.push((loss, l1, kl));
        if recent.len() > 100 {
            recent.remove(0);
        }
        if step % 100 == 0 || step == cfg.steps {
            let m = mean(&recent);
            history.push(state::Point {
                step,
                loss: m.0,
                l1: m.1,
                kl: m.2,
            });
        }
        progress.step(step, cfg.steps, loss);
        if last_checkpoint.elapsed().as_secs_f32() >= cfg.checkpoint_minutes * 60.0 {
            save(
                &p,
                &adam,
                step,
                &history,
                earlier_seconds + t0.elapsed().as_secs_f64(),
            )?;
            last_checkpoint = Instant::now();
        }
    }
    let seconds = t0.elapsed().as_secs_f64();
    save(&p, &adam, step, &history, earlier_seconds + seconds)?;
    let m = mean(&recent[recent.len().saturating_sub(20)..]);
    let done = step - first_step;
    let report = ActTrainReport {
        steps: step,
        steps_this_run: done,
        loss: m.0,
        l1: m.1,
        kl: m.2,
        samples_per_s: (done * cfg.batch) as f64 / seconds.max(1e-9),
        seconds,
        total_seconds: earlier_seconds + seconds,
        trained_parameters: p.trained_count(),
        parameters: p.data.len(),
        stopped_early: step < cfg.steps,
    };
    if !report.stopped_early {
        state::write_report(out, &report)?;
    }
    Ok(report)
}

fn draw(rng: &mut ChaCha8Rng, n: usize, k: usize) -> Vec<usize> {
    (0..k).map(|_| rng.random_range(0..n)).collect()
}

fn mean(v: &[(f64, f64, f64)]) -> (f64, f64, f64) {
    let n = v.len().max(1) as f64;
    v.iter().fold((0.0, 0.0, 0.0), |a, b| {
        (a.0 + b.0 / n, a.1 + b.1 / n, a.2 + b.2 / n)
    })
}
