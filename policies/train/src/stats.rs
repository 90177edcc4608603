//! Normalisation statistics from the training split.

use pfp_dataset::Dataset;
use pfp_net::spec::{ACTION_CONT, STATE_CONT};
use pfp_net::{ColumnStats, IMAGE_BYTES, Normalizer};

use crate::error::TrainError;

/// Images sampled (evenly over the split) for the per-channel image statistics.
const IMAGE_SAMPLES: usize = 512;

fn arr<const N: usize>(v: Vec<f32>) -> Result<[f32; N], TrainError> {
    v.try_into()
        .map_err(|_| TrainError::Config("statistics of the wrong width".into()))
}

/// Mean and standard deviation of every input and continuous target over `indices`.
pub fn normalizer_from(ds: &Dataset, indices: &[usize]) -> Result<Normalizer, TrainError> {
    let mut proprio = ColumnStats::new(11);
    let mut state = ColumnStats::new(STATE_CONT);
    let mut action = ColumnStats::new(ACTION_CONT);
    for &i in indices {
        proprio.push(ds.proprio(i));
        if ds.labelled(i) {
            state.push(&ds.state(i)[..STATE_CONT]);
        }
        action.push(&ds.action(i)[..ACTION_CONT]);
    }
    let mut image = ColumnStats::new(3);
    let mut buf = vec![0u8; IMAGE_BYTES];
    let stride = (indices.len() / IMAGE_SAMPLES).max(1);
    for &i in indices.iter().step_by(stride) {
        ds.read_image(i, &mut buf)?;
        for px in buf.chunks_exact(3) {
            image.push(&[
                f32::from(px[0]) / 255.0,
                f32::from(px[1]) / 255.0,
                f32::from(px[2]) / 255.0,
            ]);
        }
    }

    // A set without any state labels trains no state loss: any finite scaling will do.
    let (state_mean, state_std) = if state.count() == 0 {
        ([0.0; STATE_CONT], [1.0; STATE_CONT])
    } else {
        (arr(state.mean())?, arr(state.std())?)
    };
    Ok(Normalizer {
        image_mean: arr(image.mean())?,
        image_std: arr(image.std())?,
        proprio_mean: arr(proprio.mean())?,
        proprio_std: arr(proprio.std())?,
        state_mean,
        state_std,
        action_mean: arr(action.mean())?,
        action_std: arr(action.std())?,
        blind: false,
    })
}
