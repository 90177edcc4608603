//! The resumable training state in the output folder:
//! `checkpoint.safetensors` (weights and normalisation, a loadable model),
//! `optimizer.safetensors` (AdamW moments and step) and `state.json` (configuration,
//! position in the run and the per-epoch history). Each is written to a temporary file and
//! renamed, and `state.json` last, so a crash between files leaves the previous checkpoint
//! consistent... except for the two weight files, which is why `state.json` records the
//! optimizer step and a mismatch is refused.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use pfp_net::{AdamW, Model, Params};
use safetensors::{Dtype, SafeTensors, tensor::TensorView};

use crate::config::TrainConfig;
use crate::error::TrainError;
use crate::report::EpochReport;

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunState {
    pub config: TrainConfig,
    pub data: Vec<PathBuf>,
    /// Epochs completed.
    pub epoch: usize,
    /// Optimizer steps taken within the current epoch.
    pub step_in_epoch: usize,
    pub global_step: usize,
    pub history: Vec<EpochReport>,
}

pub fn state_path(out: &Path) -> PathBuf {
    out.join("state.json")
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), TrainError> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).map_err(TrainError::io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(TrainError::io(path))
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

pub fn save(out: &Path, model: &Model, opt: &AdamW, state: &RunState) -> Result<(), TrainError> {
    model.save(&out.join("checkpoint.safetensors"))?;
    let (m, v) = (f32_bytes(&opt.m.data), f32_bytes(&opt.v.data));
    let views = [("m", &m), ("v", &v)].into_iter().filter_map(|(n, b)| {
        TensorView::new(Dtype::F32, vec![model.arch().param_count()], b)
            .ok()
            .map(|t| (n.to_string(), t))
    });
    let mut meta = HashMap::new();
    meta.insert("step".to_string(), opt.step.to_string());
    let bytes = safetensors::serialize(views, Some(meta)).map_err(|e| TrainError::Checkpoint {
        path: out.to_path_buf(),
        reason: e.to_string(),
    })?;
    write_atomic(&out.join("optimizer.safetensors"), &bytes)?;
    let json = serde_json::to_vec_pretty(state).map_err(|e| TrainError::Checkpoint {
        path: out.to_path_buf(),
        reason: e.to_string(),
    })?;
    write_atomic(&state_path(out), &json)
}

/// Loads the checkpoint in `out`, if there is one.
pub fn load(out: &Path, weight_decay: f32) -> Result<Option<(Model, AdamW, RunState)>, TrainError> {
    let sp = state_path(out);
    if !sp.exists() {
        return Ok(None);
    }
    let bad = |reason: String| TrainError::Checkpoint {
        path: out.to_path_buf(),
        reason,
    };
    let text = std::fs::read(&sp).map_err(TrainError::io(&sp))?;
    let state: RunState = serde_json::from_slice(&text).map_err(|e| bad(e.to_string()))?;
    let model = Model::load(&out.join("checkpoint.safetensors"))?;
    let model_step = serde_json::from_str::<serde_json::Value>(&model.info)
        .ok()
        .and_then(|v| v.get("global_step").and_then(serde_json::Value::as_u64));
    if model_step != Some(state.global_step as u64) {
        return Err(bad(format!(
            "weights are from step {model_step:?} but the run state is at {}",
            state.global_step
        )));
    }
    let op = out.join("optimizer.safetensors");
    let bytes = std::fs::read(&op).map_err(TrainError::io(&op))?;
    let (_, meta) = SafeTensors::read_metadata(&bytes).map_err(|e| bad(e.to_string()))?;
    let step: u64 = meta
        .metadata()
        .as_ref()
        .and_then(|m| m.get("step"))
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| bad("optimizer step missing".into()))?;
    if step != state.global_step as u64 {
        return Err(bad(format!(
            "optimizer is at step {step} but the run state at {}",
            state.global_step
        )));
    }
    let tensors = SafeTensors::deserialize(&bytes).map_err(|e| bad(e.to_string()))?;
    let arch = model.arch();
    let read = |name: &str| -> Result<Params, TrainError> {
        let t = tensors.tensor(name).map_err(|e| bad(e.to_string()))?;
        if t.shape() != [arch.param_count()] {
            return Err(bad(format!("optimizer `{name}` has the wrong size")));
        }
        Ok(Params {
            arch,
            data: t
                .data()
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect(),
        })
    };
    let mut opt = AdamW::new(arch, weight_decay);
    opt.m = read("m")?;
    opt.v = read("v")?;
    opt.step = step;
    Ok(Some((model, opt, state)))
}
