//! [`OrtPolicy`]: an exported PFP model run by ONNX Runtime.

use std::path::{Path, PathBuf};

use ndarray::{ArrayView2, ArrayView4};
use ort::session::Session;
use ort::session::builder::SessionBuilder;
use ort::value::TensorRef;
use pfp_api::{Action, IMAGE_SIDE, Observation, PROPRIO_DIM, Policy, SceneState};

use crate::env::environment;
use crate::error::RuntimeError;
use crate::interface::{ACTION, IMAGE, Interface, PROPRIO, STATE, validate};

/// Bytes of one observation image.
pub const IMAGE_BYTES: usize = IMAGE_SIDE * IMAGE_SIDE * 3;

/// One sample's outputs: the action (5 arm deltas in rad, then the gripper-close probability)
/// and, for a network with a state head, the scene state (14 entries in m, then the grasp
/// probability).
pub type Output = ([f32; 6], Option<[f32; 15]>);

/// Metadata key of the architecture (written by `pfp-onnx`).
const ARCH_KEY: &str = "pfp.arch";

/// How to run models.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RuntimeConfig {
    /// The ONNX Runtime shared library (see [`crate::default_library`]).
    pub library: PathBuf,
    /// Intra-op threads per session (1: lowest single-step latency without contention).
    pub intra_threads: usize,
}

impl RuntimeConfig {
    /// The library under `repo_root`, one intra-op thread.
    pub fn under(repo_root: &Path) -> Self {
        Self {
            library: crate::default_library(repo_root),
            intra_threads: 1,
        }
    }
}

/// A loaded model whose interface has been validated.
pub struct OrtPolicy {
    session: Session,
    path: PathBuf,
    interface: Interface,
    arch: pfp_net::Arch,
}

impl std::fmt::Debug for OrtPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OrtPolicy")
            .field("path", &self.path)
            .field("dynamic_batch", &self.interface.dynamic_batch)
            .finish_non_exhaustive()
    }
}

pub(crate) fn builder(config: &RuntimeConfig, path: &Path) -> Result<SessionBuilder, RuntimeError> {
    let fail = |reason: String| RuntimeError::Session {
        path: path.to_path_buf(),
        reason,
    };
    let env = environment(&config.library)?;
    Session::builder(&env)
        .map_err(|e| fail(e.to_string()))?
        .with_intra_threads(config.intra_threads.max(1))
        .map_err(|e| fail(e.to_string()))?
        // Fold weight-only DequantizeLinear nodes into fp32 constants once, at load, instead of
        // dequantizing on every call.
        .with_config_entry("session.disable_quant_qdq", "1")
        .map_err(|e| fail(e.to_string()))
}

impl OrtPolicy {
    /// Loads `model_path` and checks that its inputs are exactly `image` (`uint8 [N, 96, 96,
    /// 3]`) and `proprio` (`float [N, 11]`), that its architecture (metadata `pfp.arch`; `pfp`
    /// where absent) is known, and that its outputs include `action` (`[N, 6]`) and, exactly
    /// for an architecture with a state head, `state` (`[N, 15]`).
    pub fn load(model_path: &Path, config: &RuntimeConfig) -> Result<Self, RuntimeError> {
        let path = model_path.to_path_buf();
        if !model_path.is_file() {
            return Err(RuntimeError::ModelMissing { path });
        }
        let session = builder(config, model_path)?
            .commit_from_file(model_path)
            .map_err(|e| RuntimeError::ModelInvalid {
                path: path.clone(),
                reason: e.to_string(),
            })?;
        let interface_err = |reason: String| RuntimeError::Interface {
            path: path.clone(),
            reason,
        };
        let arch = match session.metadata().ok().and_then(|m| m.custom(ARCH_KEY)) {
            None => pfp_net::Arch::Pfp,
            Some(name) => pfp_net::Arch::parse(&name).ok_or_else(|| {
                interface_err(format!(
                    "unknown architecture `{name}` (known: pfp, bypass, concat)"
                ))
            })?,
        };
        let interface =
            validate(session.inputs(), session.outputs(), arch).map_err(interface_err)?;
        tracing::info!(
            model = %path.display(),
            threads = config.intra_threads,
            dynamic_batch = interface.dynamic_batch,
            "loaded ONNX model"
        );
        Ok(Self {
            session,
            path,
            interface,
            arch,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The network's architecture.
    pub fn arch(&self) -> pfp_net::Arch {
        self.arch
    }

    /// One sample's outputs in world units.
    pub fn infer(&mut self, observation: &Observation) -> Result<Output, RuntimeError> {
        let out = self.infer_batch(&observation.image, &observation.proprio)?;
        out.into_iter()
            .next()
            .ok_or_else(|| RuntimeError::Run("no output rows".into()))
    }

    /// Outputs for `n` samples: `images` holds `n × 96 × 96 × 3` bytes, `proprio` `n × 11`
    /// values.
    pub fn infer_batch(
        &mut self,
        images: &[u8],
        proprio: &[f32],
    ) -> Result<Vec<Output>, RuntimeError> {
        if images.is_empty() || !images.len().is_multiple_of(IMAGE_BYTES) {
            return Err(RuntimeError::ImageSize {
                found: images.len(),
                expected: IMAGE_BYTES,
            });
        }
        let n = images.len() / IMAGE_BYTES;
        if proprio.len() != n * PROPRIO_DIM {
            return Err(RuntimeError::ProprioSize {
                found: proprio.len(),
                expected: n * PROPRIO_DIM,
            });
        }
        if n > 1 && !self.interface.dynamic_batch {
            return Err(RuntimeError::BatchSize {
                path: self.path.clone(),
                found: n,
            });
        }
        let run = |e: ort::Error| RuntimeError::Run(e.to_string());
        let shape_err = |e: ndarray::ShapeError| RuntimeError::Run(e.to_string());
        let image =
            ArrayView4::from_shape((n, IMAGE_SIDE, IMAGE_SIDE, 3), images).map_err(shape_err)?;
        let prop = ArrayView2::from_shape((n, PROPRIO_DIM), proprio).map_err(shape_err)?;
        let outputs = self
            .session
            .run(ort::inputs![
                IMAGE => TensorRef::from_array_view(image).map_err(run)?,
                PROPRIO => TensorRef::from_array_view(prop).map_err(run)?,
            ])
            .map_err(run)?;
        let column = |name: &str, width: usize| -> Result<Vec<f32>, RuntimeError> {
            let value = outputs
                .get(name)
                .ok_or_else(|| RuntimeError::Run(format!("no output `{name}`")))?;
            let (shape, data) = value.try_extract_tensor::<f32>().map_err(run)?;
            if **shape != [n as i64, width as i64] {
                return Err(RuntimeError::Run(format!(
                    "output `{name}` has shape {:?}, expected [{n}, {width}]",
                    &**shape
                )));
            }
            Ok(data.to_vec())
        };
        let action = column(ACTION, 6)?;
        let state = if self.interface.has_state {
            Some(column(STATE, 15)?)
        } else {
            None
        };
        Ok((0..n)
            .map(|i| {
                let a = std::array::from_fn(|j| action[i * 6 + j]);
                let s = state
                    .as_ref()
                    .map(|state| std::array::from_fn(|j| state[i * 15 + j]));
                (a, s)
            })
            .collect())
    }
}

impl Policy for OrtPolicy {
    type Error = RuntimeError;

    fn act(
        &mut self,
        observation: &Observation,
    ) -> Result<(Action, Option<SceneState>), Self::Error> {
        let (a, s) = self.infer(observation)?;
        Ok((pfp_net::action_from_output(&a), s.map(SceneState)))
    }

    fn is_stateless(&self) -> bool {
        true
    }

    /// One ONNX Runtime call for the whole batch (each row bit-identical to a single call on
    /// this graph; `pfp eval`'s batched test checks the outcomes).
    fn act_batch(
        &mut self,
        observations: &[Observation],
    ) -> Result<Vec<(Action, Option<SceneState>)>, Self::Error> {
        if observations.len() <= 1 || !self.interface.dynamic_batch {
            return observations.iter().map(|o| self.act(o)).collect();
        }
        let mut images = Vec::with_capacity(observations.len() * IMAGE_BYTES);
        let mut proprio = Vec::with_capacity(observations.len() * PROPRIO_DIM);
        for o in observations {
            images.extend_from_slice(&o.image);
            proprio.extend_from_slice(&o.proprio);
        }
        Ok(self
            .infer_batch(&images, &proprio)?
            .into_iter()
            .map(|(a, s)| (pfp_net::action_from_output(&a), s.map(SceneState)))
            .collect())
    }
}
