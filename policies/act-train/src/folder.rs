//! A trained ACT as a LeRobot checkpoint folder (`config.json`, the processors with their
//! statistics, `model.safetensors` with the whole state dict), and its weights read back.

use std::path::Path;

use pfp_act::fixture::{Fixture, Size, Weights};

use crate::params::ParamSet;
use crate::spec::ActSpec;

/// The camera key the trainer's checkpoints use (the benchmark's one overview camera).
pub const CAMERA_KEY: &str = "observation.images.overview";

/// ImageNet's per-channel statistics, which LeRobot's data sets use for cameras by default.
pub const IMAGENET_MEAN: [f32; 3] = [0.485, 0.456, 0.406];
pub const IMAGENET_STD: [f32; 3] = [0.229, 0.224, 0.225];

/// The normalisation statistics of the state and the action.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stats {
    pub state_mean: Vec<f32>,
    pub state_std: Vec<f32>,
    pub action_mean: Vec<f32>,
    pub action_std: Vec<f32>,
}

/// The folder's description of `spec` with `stats`.
pub fn fixture(spec: &ActSpec, stats: &Stats) -> Fixture {
    Fixture {
        size: Size {
            dim_model: spec.dim_model,
            n_heads: spec.n_heads,
            dim_feedforward: spec.dim_feedforward,
            n_encoder_layers: spec.n_encoder_layers,
            n_decoder_layers: spec.n_decoder_layers,
            latent_dim: spec.latent_dim,
        },
        cameras: vec![(CAMERA_KEY.into(), spec.image)],
        state_dim: Some(spec.state_dim),
        action_mean: stats.action_mean.clone(),
        action_std: stats.action_std.clone(),
        chunk_size: spec.chunk_size,
        n_action_steps: spec.chunk_size,
        temporal_ensemble_coeff: None,
        weights: Weights::Zero,
        vision_backbone: spec.backbone_name().unwrap_or("resnet18").into(),
        n_vae_encoder_layers: spec.n_vae_encoder_layers,
        // Through their decimal text, so that config.json says 0.1, not 0.10000000149.
        dropout: short(spec.dropout),
        kl_weight: short(spec.kl_weight),
        state_mean: stats.state_mean.clone(),
        state_std: stats.state_std.clone(),
        image_mean: IMAGENET_MEAN,
        image_std: IMAGENET_STD,
    }
}

fn short(v: f32) -> f64 {
    v.to_string().parse().unwrap_or(f64::from(v))
}

/// Writes the checkpoint folder `dir`.
pub fn save(
    dir: &Path,
    spec: &ActSpec,
    stats: &Stats,
    p: &ParamSet,
) -> Result<(), pfp_act::ActError> {
    let tensors: Vec<(String, Vec<usize>, Vec<f32>)> = p
        .entries
        .iter()
        .map(|e| {
            (
                e.name.clone(),
                e.shape.clone(),
                p.data[e.range.clone()].to_vec(),
            )
        })
        .collect();
    fixture(spec, stats).write_tensors(dir, &tensors)?;
    // The goals are in LeRobot's degrees, the gripper in percent: said beside the files, since
    // LeRobot's config does not say which units a checkpoint was trained in.
    Fixture::write_units(dir, "degrees", "percent")
}

/// Reads every tensor of `p` from a `model.safetensors` (names and shapes must match).
pub fn load_weights(path: &Path, p: &mut ParamSet) -> Result<(), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let st = safetensors::SafeTensors::deserialize(&bytes)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    for e in p.entries.clone() {
        let view = st
            .tensor(&e.name)
            .map_err(|_| format!("{} lacks `{}`", path.display(), e.name))?;
        if view.shape() != e.shape.as_slice() || view.dtype() != safetensors::Dtype::F32 {
            return Err(format!(
                "{}: `{}` is {:?} {:?}, expected float32 {:?}",
                path.display(),
                e.name,
                view.dtype(),
                view.shape(),
                e.shape
            ));
        }
        for (d, b) in p.data[e.range.clone()]
            .iter_mut()
            .zip(view.data().chunks_exact(4))
        {
            *d = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        }
    }
    Ok(())
}

/// The state's and the action's statistics of a checkpoint folder (its processor files
/// only; [`load_weights`] reads the weights).
pub fn read_stats(dir: &Path) -> Result<Stats, crate::ActTrainError> {
    let inputs =
        pfp_act::Normalizer::load(dir, "policy_preprocessor.json", "normalizer_processor")?;
    let outputs =
        pfp_act::Normalizer::load(dir, "policy_postprocessor.json", "unnormalizer_processor")?;
    let get = |n: &pfp_act::Normalizer, key: &str, s: &str| {
        n.features
            .get(key)
            .and_then(|f| f.stats.get(s))
            .cloned()
            .ok_or_else(|| crate::ActTrainError::Invalid {
                path: dir.to_path_buf(),
                what: format!("no `{s}` statistics for `{key}` (MEAN_STD normalisation is needed)"),
            })
    };
    Ok(Stats {
        state_mean: get(&inputs, "observation.state", "mean")?,
        state_std: get(&inputs, "observation.state", "std")?,
        action_mean: get(&outputs, "action", "mean")?,
        action_std: get(&outputs, "action", "std")?,
    })
}
