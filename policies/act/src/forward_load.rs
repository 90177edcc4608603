//! Loading an [`ActNet`] from an opened checkpoint: the weights read from
//! `model.safetensors`, the linear layers' weights transposed for the matrix kernels, and
//! each feature's normaliser turned into a `(scale, shift)` pair.

use std::collections::HashMap;

use super::ActNet;
use crate::checkpoint::Checkpoint;
use crate::config::{FeatureKind, NormMode};
use crate::error::ActError;

/// `(scale, shift)` of a normaliser: MEAN_STD `(x − mean) / (std + eps)`, MIN_MAX to
/// `[−1, 1]`, IDENTITY.
fn affine(
    mode: NormMode,
    stats: &crate::stats::FeatureStats,
    n: usize,
    eps: f64,
) -> (Vec<f32>, Vec<f32>) {
    let get = |s: &str| stats.stats.get(s).cloned().unwrap_or_else(|| vec![0.0; n]);
    let eps = eps as f32;
    match mode {
        NormMode::MeanStd => {
            let (mean, std) = (get("mean"), get("std"));
            let scale: Vec<f32> = std.iter().map(|s| 1.0 / (s + eps)).collect();
            let shift = mean.iter().zip(&scale).map(|(m, s)| -m * s).collect();
            (scale, shift)
        }
        NormMode::MinMax => {
            let (min, max) = (get("min"), get("max"));
            let scale: Vec<f32> = min
                .iter()
                .zip(&max)
                .map(|(lo, hi)| 2.0 / (hi - lo + eps))
                .collect();
            let shift = min
                .iter()
                .zip(&scale)
                .map(|(lo, s)| -lo * s - 1.0)
                .collect();
            (scale, shift)
        }
        NormMode::Identity => (vec![1.0; n], vec![0.0; n]),
    }
}

fn invert((scale, shift): (Vec<f32>, Vec<f32>)) -> (Vec<f32>, Vec<f32>) {
    let inv: Vec<f32> = scale.iter().map(|s| 1.0 / s).collect();
    let back = shift.iter().zip(&inv).map(|(b, i)| -b * i).collect();
    (inv, back)
}

impl ActNet {
    /// Loads the weights of an opened checkpoint.
    pub fn load(ck: &Checkpoint) -> Result<Self, ActError> {
        let path = ck.dir.join("model.safetensors");
        let bytes = crate::error::read(&path)?;
        let tensors =
            safetensors::SafeTensors::deserialize(&bytes).map_err(|e| ActError::Safetensors {
                path: path.clone(),
                message: e.to_string(),
            })?;
        let mut w = HashMap::new();
        for (name, _) in &ck.weights {
            let view = tensors.tensor(name).map_err(|_| ActError::MissingTensor {
                path: path.clone(),
                name: name.clone(),
            })?;
            if view.dtype() != safetensors::Dtype::F32 {
                return Err(crate::error::invalid(
                    &path,
                    format!("`{name}` is not float32"),
                ));
            }
            let values: Vec<f32> = view
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            w.insert(name.clone(), values);
        }
        let c = &ck.config;
        let mut input_norm = HashMap::new();
        for f in c.features().filter(|f| f.kind != FeatureKind::Action) {
            let stats = ck.inputs.features.get(&f.key).cloned().unwrap_or_default();
            input_norm.insert(
                f.key.clone(),
                affine(c.norm(f.kind), &stats, f.channels(), ck.inputs.eps),
            );
        }
        let stats = ck
            .outputs
            .features
            .get(&c.action.key)
            .cloned()
            .unwrap_or_default();
        let to_norm = affine(
            c.norm(FeatureKind::Action),
            &stats,
            c.action.channels(),
            ck.outputs.eps,
        );
        let mut wt = HashMap::new();
        for (name, shape) in &ck.weights {
            let Some(v) = w.get(name) else { continue };
            if name.ends_with("in_proj_weight") {
                let d = shape[1];
                for (i, part) in ["q", "k", "v"].iter().enumerate() {
                    wt.insert(
                        format!("{name}.{part}"),
                        transpose(&v[i * d * d..(i + 1) * d * d], d, d),
                    );
                }
            } else if name.ends_with(".weight")
                && !name.contains("pos_embed")
                && (shape.len() == 2 || name == "model.encoder_img_feat_input_proj.weight")
            {
                wt.insert(name.clone(), transpose(v, shape[0], shape[1]));
            }
        }
        Ok(Self {
            config: c.clone(),
            w,
            wt,
            input_norm,
            action_norm: invert(to_norm),
        })
    }
}

/// A row-major `rows × cols` matrix transposed.
fn transpose(m: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut t = vec![0.0f32; m.len()];
    for r in 0..rows {
        for c in 0..cols {
            t[c * rows + r] = m[r * cols + c];
        }
    }
    t
}
