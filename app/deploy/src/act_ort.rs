//! ACT's chunks from ONNX Runtime (`--act-engine onnx`): the checkpoint exported to ONNX at
//! load (`pfp_onnx::export_act`) and run with one intra-op thread.

use pfp_act::{ActConfig, ActError, ActInput, ActNet, ChunkModel};
use pfp_runtime::{OrtAct, RuntimeConfig};

/// An exported ACT in ONNX Runtime, with the checkpoint's configuration.
pub struct OrtChunks {
    config: ActConfig,
    session: OrtAct,
}

impl OrtChunks {
    /// Exports `net` and opens the graph in ONNX Runtime.
    pub fn new(net: ActNet) -> anyhow::Result<Self> {
        let bytes = pfp_onnx::encode(&pfp_onnx::export_act(&net)?);
        let runtime = RuntimeConfig::under(&crate::paths::repo_root());
        let session = OrtAct::from_bytes(&bytes, &runtime)?;
        Ok(Self {
            config: net.config().clone(),
            session,
        })
    }
}

impl ChunkModel for OrtChunks {
    fn config(&self) -> &ActConfig {
        &self.config
    }

    fn predict_chunk(&mut self, input: &ActInput<'_>) -> Result<Vec<Vec<f32>>, ActError> {
        // The graph takes the state, then the environment state, then the cameras.
        let vectors: Vec<&[f32]> = [input.state, input.env_state]
            .into_iter()
            .flatten()
            .collect();
        self.session
            .predict_chunk(&input.images, &vectors)
            .map_err(|e| ActError::Engine(e.to_string()))
    }
}
