//! Validation: loss terms and position errors on held-out episodes, no augmentation.

use pfp_dataset::Dataset;
use pfp_net::loss::{LossSums, loss_and_grads};
use pfp_net::spec::STATE;
use pfp_net::{Normalizer, Params, forward};

use crate::error::TrainError;
use crate::worker::Worker;

/// Validation results.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Validation {
    pub loss: LossSums,
    /// Mean distance between predicted and true cube positions over the samples with state
    /// labels, mm.
    pub cube_error_mm: f64,
    /// The same for the target.
    pub target_error_mm: f64,
}

fn dist_mm(a: &[f32], b: &[f32]) -> f64 {
    let d2: f32 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    f64::from(d2.sqrt()) * 1000.0
}

/// Runs the model over `indices` on the workers' buffers.
pub fn validate(
    ds: &Dataset,
    params: &Params,
    norm: &Normalizer,
    lambda: f32,
    indices: &[usize],
    workers: &mut [Worker],
) -> Result<Validation, TrainError> {
    let mut total = Validation::default();
    let (mut cube, mut target) = (0.0, 0.0);
    let cap = workers[0].capacity();
    for chunk in indices.chunks(cap * workers.len()) {
        let parts: Vec<&[usize]> = chunk.chunks(cap).collect();
        let results = std::thread::scope(|s| {
            let handles: Vec<_> = workers
                .iter_mut()
                .zip(&parts)
                .map(|(w, idx)| {
                    s.spawn(move || -> Result<(LossSums, f64, f64), TrainError> {
                        w.shard.fill(ds, norm, idx, None)?;
                        forward(params, norm, &w.shard.inputs(), &mut w.act);
                        let sums = loss_and_grads(
                            &w.act,
                            &w.shard.targets(),
                            lambda,
                            idx.len(),
                            &mut w.d_state,
                            &mut w.d_action,
                        );
                        let (mut c, mut t) = (0.0, 0.0);
                        // Without a state head there is no perception error.
                        if let Some(states) = w.act.state_raw() {
                            for k in 0..idx.len() {
                                let raw = &states[k * STATE..(k + 1) * STATE];
                                let (_, pred) = pfp_net::decode(norm, Some(raw), &[0.0; 6]);
                                let Some(pred) = pred else { continue };
                                if !ds.labelled(idx[k]) {
                                    continue;
                                }
                                let label = w.shard.state_label(k, norm);
                                c += dist_mm(&pred[0..3], &label[0..3]);
                                t += dist_mm(&pred[3..6], &label[3..6]);
                            }
                        }
                        Ok((sums, c, t))
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join().unwrap_or_else(|_| {
                        Err(TrainError::Config("a validation worker panicked".into()))
                    })
                })
                .collect::<Vec<_>>()
        });
        for r in results {
            let (sums, c, t) = r?;
            total.loss.add(&sums);
            cube += c;
            target += t;
        }
    }
    // Over the samples with labels (none for a set recorded on a desk: 0).
    let n = total.loss.labelled.max(1) as f64;
    total.cube_error_mm = cube / n;
    total.target_error_mm = target / n;
    Ok(total)
}
