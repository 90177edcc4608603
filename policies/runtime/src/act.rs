//! [`OrtAct`]: an ACT exported by `pfp_onnx::export_act`, run by ONNX Runtime (one chunk per
//! call, batch 1).

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use ndarray::{ArrayView2, ArrayView4};
use ort::session::{Session, SessionInputValue};
use ort::value::TensorRef;

use crate::error::RuntimeError;
use crate::policy::{RuntimeConfig, builder};

/// An ACT graph: its inputs (cameras `uint8 [1, H, W, 3]`, vectors `float [1, n]`, by
/// feature key) and the `action` chunk it outputs.
pub struct OrtAct {
    session: Session,
    path: PathBuf,
    /// Per input, its name and shape.
    inputs: Vec<(String, Vec<usize>)>,
}

impl OrtAct {
    pub fn load(path: &Path, config: &RuntimeConfig) -> Result<Self, RuntimeError> {
        if !path.is_file() {
            return Err(RuntimeError::ModelMissing {
                path: path.to_path_buf(),
            });
        }
        let session = builder(config, path)?.commit_from_file(path).map_err(|e| {
            RuntimeError::ModelInvalid {
                path: path.to_path_buf(),
                reason: e.to_string(),
            }
        })?;
        Ok(Self::with_session(session, path))
    }

    /// The graph from its bytes (an export made in memory).
    pub fn from_bytes(bytes: &[u8], config: &RuntimeConfig) -> Result<Self, RuntimeError> {
        let path = Path::new("(in memory)");
        let session = builder(config, path)?
            .commit_from_memory(bytes)
            .map_err(|e| RuntimeError::ModelInvalid {
                path: path.to_path_buf(),
                reason: e.to_string(),
            })?;
        Ok(Self::with_session(session, path))
    }

    fn with_session(session: Session, path: &Path) -> Self {
        let inputs = session
            .inputs()
            .iter()
            .map(|i| {
                let shape = i
                    .dtype()
                    .tensor_shape()
                    .map(|s| s.iter().map(|&d| d.max(0) as usize).collect())
                    .unwrap_or_default();
                (i.name().to_string(), shape)
            })
            .collect();
        Self {
            session,
            path: path.to_path_buf(),
            inputs,
        }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The chunk (rows of the action) for one observation: `images` in the graph's camera
    /// order (`H × W × 3` bytes each), then the vector inputs in order.
    pub fn predict_chunk(
        &mut self,
        images: &[&[u8]],
        vectors: &[&[f32]],
    ) -> Result<Vec<Vec<f32>>, RuntimeError> {
        let run = |e: ort::Error| RuntimeError::Run(e.to_string());
        let shape_err = |e: ndarray::ShapeError| RuntimeError::Run(e.to_string());
        let (mut img, mut vec) = (images.iter(), vectors.iter());
        let mut feed: Vec<(Cow<'_, str>, SessionInputValue<'_>)> = Vec::new();
        for (name, shape) in &self.inputs {
            let value: SessionInputValue<'_> = if shape.len() == 4 {
                let data = img
                    .next()
                    .ok_or_else(|| RuntimeError::Run(format!("no image for `{name}`")))?;
                let view =
                    ArrayView4::from_shape((1, shape[1], shape[2], 3), data).map_err(shape_err)?;
                TensorRef::from_array_view(view).map_err(run)?.into()
            } else {
                let data = vec
                    .next()
                    .ok_or_else(|| RuntimeError::Run(format!("no values for `{name}`")))?;
                let view = ArrayView2::from_shape((1, shape.get(1).copied().unwrap_or(0)), data)
                    .map_err(shape_err)?;
                TensorRef::from_array_view(view).map_err(run)?.into()
            };
            feed.push((Cow::Owned(name.clone()), value));
        }
        let outputs = self.session.run(feed).map_err(run)?;
        let value = outputs
            .get("action")
            .ok_or_else(|| RuntimeError::Run("no output `action`".into()))?;
        let (shape, data) = value.try_extract_tensor::<f32>().map_err(run)?;
        let width = shape.get(1).copied().unwrap_or(1).max(1) as usize;
        Ok(data.chunks_exact(width).map(<[f32]>::to_vec).collect())
    }
}
