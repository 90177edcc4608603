//! A run's files in its output folder: `act_run.json` (the network's sizes, the settings and
//! the normalisation statistics, fixed at the start) and `act_state.safetensors` /
//! `act_state.json` (weights, optimizer moments, the step and the loss history), each
//! written to a temporary name and renamed into place.

use std::path::Path;

use crate::config::ActTrainConfig;
use crate::error::{ActTrainError, io};
use crate::folder::Stats;
use crate::params::{AdamW, ParamSet};
use crate::spec::ActSpec;

const RUN: &str = "act_run.json";
const STATE: &str = "act_state.safetensors";
const STATE_JSON: &str = "act_state.json";

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunFile {
    pub spec: ActSpec,
    pub config: ActTrainConfig,
    pub stats: Stats,
}

/// The mean loss of the 100 steps up to `step`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Point {
    pub step: usize,
    pub loss: f64,
    pub l1: f64,
    pub kl: f64,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StateFile {
    pub step: usize,
    pub adam_step: u64,
    /// Training time up to this save, over every invocation of the run.
    pub seconds: f64,
    pub history: Vec<Point>,
}

pub(crate) struct State {
    pub file: StateFile,
    pub params: Vec<f32>,
    pub m: Vec<f32>,
    pub v: Vec<f32>,
}

fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), ActTrainError> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

pub(crate) fn write_run(out: &Path, run: &RunFile) -> Result<(), ActTrainError> {
    let text =
        serde_json::to_string_pretty(run).map_err(|e| ActTrainError::Config(e.to_string()))?;
    atomic_write(&out.join(RUN), text.as_bytes())
}

pub(crate) fn write_state(
    out: &Path,
    p: &ParamSet,
    adam: &AdamW,
    step: usize,
    history: &[Point],
    seconds: f64,
) -> Result<(), ActTrainError> {
    let path = out.join(STATE);
    let bytes: Vec<Vec<u8>> = [&p.data, &adam.m, &adam.v]
        .iter()
        .map(|v| v.iter().flat_map(|x| x.to_le_bytes()).collect())
        .collect();
    let mut views = Vec::new();
    for (name, data) in ["params", "adam_m", "adam_v"].into_iter().zip(&bytes) {
        let view =
            safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![p.data.len()], data)
                .map_err(|e| ActTrainError::Invalid {
                    path: path.clone(),
                    what: e.to_string(),
                })?;
        views.push((name, view));
    }
    let encoded = safetensors::serialize(views, None).map_err(|e| ActTrainError::Invalid {
        path: path.clone(),
        what: e.to_string(),
    })?;
    // The weights first, then the step that names them: a crash between the two leaves a
    // state whose step is behind its weights, which only repeats a few steps.
    atomic_write(&path, &encoded)?;
    let file = StateFile {
        step,
        adam_step: adam.step,
        seconds,
        history: history.to_vec(),
    };
    let text =
        serde_json::to_string_pretty(&file).map_err(|e| ActTrainError::Config(e.to_string()))?;
    atomic_write(&out.join(STATE_JSON), text.as_bytes())
}

/// `train_report.json`: what a finished run did.
pub(crate) fn write_report(
    out: &Path,
    report: &crate::ActTrainReport,
) -> Result<(), ActTrainError> {
    let text =
        serde_json::to_string_pretty(report).map_err(|e| ActTrainError::Config(e.to_string()))?;
    atomic_write(&out.join("train_report.json"), text.as_bytes())
}

/// The run's saved state, checked against `spec` and `cfg` (the step count may change) and
/// against the network's `values` (the flat vector's length).
pub(crate) fn read(
    out: &Path,
    spec: &ActSpec,
    cfg: &ActTrainConfig,
    values: usize,
) -> Result<Option<(RunFile, State)>, ActTrainError> {
    let run_path = out.join(RUN);
    let (state_path, json_path) = (out.join(STATE), out.join(STATE_JSON));
    if !run_path.exists() || !state_path.exists() || !json_path.exists() {
        return Ok(None);
    }
    let bad = |path: &Path, what: String| ActTrainError::Invalid {
        path: path.to_path_buf(),
        what,
    };
    let run: RunFile = serde_json::from_slice(&std::fs::read(&run_path).map_err(io(&run_path))?)
        .map_err(|e| bad(&run_path, e.to_string()))?;
    if run.spec != *spec {
        return Err(bad(
            &run_path,
            "this folder trains a network of other sizes; use another --out".into(),
        ));
    }
    let same = ActTrainConfig {
        steps: cfg.steps,
        checkpoint_minutes: cfg.checkpoint_minutes,
        ..run.config.clone()
    };
    if same != *cfg {
        return Err(bad(&run_path, "this folder was started with other settings (only the step count may change); use another --out".into()));
    }
    let file: StateFile =
        serde_json::from_slice(&std::fs::read(&json_path).map_err(io(&json_path))?)
            .map_err(|e| bad(&json_path, e.to_string()))?;
    let bytes = std::fs::read(&state_path).map_err(io(&state_path))?;
    let st = safetensors::SafeTensors::deserialize(&bytes)
        .map_err(|e| bad(&state_path, e.to_string()))?;
    let n = values;
    let get = |name: &str| -> Result<Vec<f32>, ActTrainError> {
        let view = st
            .tensor(name)
            .map_err(|e| bad(&state_path, e.to_string()))?;
        let v: Vec<f32> = view
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        if v.len() != n {
            return Err(bad(
                &state_path,
                format!("`{name}` has {} values, the network {n}", v.len()),
            ));
        }
        Ok(v)
    };
    let (params, m, v) = (get("params")?, get("adam_m")?, get("adam_v")?);
    Ok(Some((run, State { file, params, m, v })))
}
