//! Training throughput of the PFP network on this machine: optimizer steps of the default
//! configuration (batch 64 in 2 shards, augmentation on) over a synthetic data set of real
//! files, timed over whole epochs after a warm-up epoch. Prints samples per second.
//!
//! Run: `cargo bench -p pfp-train --bench throughput --profile dev` (the build profile of the
//! tests and the `pfp` binary, whose dependencies are fully optimised).

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use pfp_dataset::{Episode, Step};
use pfp_train::{Progress, TrainConfig, train};

struct Quiet;
impl Progress for Quiet {}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data = tempfile::tempdir()?;
    for e in 0..16 {
        let mut ep = Episode::default();
        for t in 0..128 {
            let k = ((e * 131 + t * 17) % 251) as u8;
            ep.push(Step {
                image: (0..96 * 96 * 3)
                    .map(|i| k.wrapping_add((i % 97) as u8))
                    .collect(),
                proprio: [f32::from(k) / 255.0; 11],
                action: [0.01, -0.01, 0.02, 0.0, 0.01, f32::from(k % 2)],
                state: [f32::from(k) / 1000.0; 15],
            })?;
        }
        ep.write(data.path(), e, true, false, e as u64, "train")?;
    }
    let dirs = [data.path().to_path_buf()];
    let mut cfg = TrainConfig {
        epochs: 1,
        val_fraction: 0.0,
        ..TrainConfig::default()
    };
    // Warm-up epoch (page cache, allocator), then the timed epochs.
    let warm = tempfile::tempdir()?;
    train(
        &dirs,
        warm.path(),
        &cfg,
        None,
        &AtomicBool::new(false),
        &Quiet,
    )?;
    cfg.epochs = 3;
    let out = tempfile::tempdir()?;
    let start = Instant::now();
    let report = train(
        &dirs,
        out.path(),
        &cfg,
        None,
        &AtomicBool::new(false),
        &Quiet,
    )?;
    let wall = start.elapsed().as_secs_f64();
    let samples = report.train_samples * cfg.epochs;
    println!(
        "training throughput: {:.0} samples/s over {samples} samples ({} steps of batch {}, {} shards; {:.1} s wall, incl. checkpoints)",
        samples as f64 / wall,
        samples / cfg.batch,
        cfg.batch,
        cfg.shards,
        wall
    );
    for r in &report.history {
        println!(
            "  epoch {}: {:.0} samples/s (optimizer steps only)",
            r.epoch, r.samples_per_s
        );
    }
    Ok(())
}
