//! Which policy drives a loop, and loading it: the scripted oracle and blind probe, the
//! learned PFP family (ONNX Runtime, the native int8 engine, a training checkpoint), the
//! leader arm and a LeRobot ACT checkpoint.

use std::path::PathBuf;

use anyhow::Context as _;

use pfp_api::{Action, Observation, Policy, SceneState};

/// Which policy drives the rollouts.
#[derive(Debug, Clone, PartialEq)]
pub enum PolicyChoice {
    /// The privileged scripted oracle.
    Oracle,
    /// The blind probe: the oracle's script on the nominal cube and target positions
    /// (simulator evaluation only).
    Nominal,
    /// An ONNX model run by ONNX Runtime.
    Onnx(PathBuf),
    /// A quantized ONNX model run by ONNX Runtime's integer kernels (rewritten to integer
    /// operators at load: `--engine ort-integer`).
    OrtInteger(PathBuf),
    /// A `pfp-net` safetensors model run by the training-time forward pass.
    Net(PathBuf),
    /// A quantized ONNX model run by pfp-net's native int8 engine (`native:FILE.onnx`), on
    /// the kernel given (`None`: the fastest this CPU runs).
    Native(PathBuf, Option<pfp_net::Int8Kernel>),
    /// The leader arm (teleoperation; hardware deployment only).
    Leader,
    /// A LeRobot ACT checkpoint folder (deployment loop only).
    Act(crate::act_options::ActChoice),
}

impl PolicyChoice {
    /// The same choice with these ACT options, where it is an ACT checkpoint.
    pub fn with_act_options(mut self, options: crate::act_options::ActOptions) -> Self {
        if let Self::Act(a) = &mut self {
            a.options = options;
        }
        self
    }

    /// The model file of a learned policy.
    pub fn model_file(&self) -> Option<&std::path::Path> {
        match self {
            Self::Onnx(p) | Self::OrtInteger(p) | Self::Net(p) | Self::Native(p, _) => Some(p),
            Self::Oracle | Self::Nominal | Self::Leader | Self::Act(_) => None,
        }
    }

    /// `oracle`, `leader`, a `.onnx` file, `native:` and a quantized `.onnx` file, a
    /// `.safetensors` file, or a LeRobot ACT checkpoint folder.
    pub fn parse(text: &str) -> anyhow::Result<Self> {
        if let Some(file) = text.strip_prefix("native:") {
            let path = PathBuf::from(file);
            anyhow::ensure!(
                path.extension().and_then(|e| e.to_str()) == Some("onnx"),
                "`native:` takes a quantized ONNX model file (`native:assets/models/pfp_int8.onnx`), \
                 not `{file}`"
            );
            return Ok(Self::Native(path, None));
        }
        match text {
            "oracle" => return Ok(Self::Oracle),
            "nominal" => return Ok(Self::Nominal),
            "leader" => return Ok(Self::Leader),
            _ => {}
        }
        let path = PathBuf::from(text);
        if path.is_dir() {
            return Ok(Self::Act(crate::act_options::ActChoice::new(path)));
        }
        match path.extension().and_then(|e| e.to_str()) {
            Some("onnx") => Ok(Self::Onnx(path)),
            Some("safetensors") => Ok(Self::Net(path)),
            _ => anyhow::bail!(
                "unknown policy `{text}`: give `oracle`, `nominal` (the blind probe), `leader` \
                 (teleoperation), a model file ending in .onnx (`native:FILE.onnx` runs a \
                 quantized one on the native int8 engine), a training checkpoint ending in \
                 .safetensors, or a LeRobot ACT checkpoint folder"
            ),
        }
    }
}

/// One step's outputs: the action and the predicted scene state (if any).
pub type Output = (Action, Option<SceneState>);

/// A policy with its error type erased, so workers can hold any of them.
pub trait AnyPolicy {
    fn act(&mut self, observation: &Observation) -> anyhow::Result<Output>;
    fn reset(&mut self);
    /// See [`Policy::is_stateless`].
    fn is_stateless(&self) -> bool;
    /// See [`Policy::act_batch`].
    fn act_batch(&mut self, observations: &[Observation]) -> anyhow::Result<Vec<Output>>;
}

impl<P: Policy> AnyPolicy for P {
    fn act(&mut self, observation: &Observation) -> anyhow::Result<Output> {
        Ok(Policy::act(self, observation)?)
    }
    fn reset(&mut self) {
        Policy::reset(self);
    }
    fn is_stateless(&self) -> bool {
        Policy::is_stateless(self)
    }
    fn act_batch(&mut self, observations: &[Observation]) -> anyhow::Result<Vec<Output>> {
        Ok(Policy::act_batch(self, observations)?)
    }
}

/// A network to train from: a `pfp train` model (`.safetensors`) or an exported model
/// (`.onnx`, fp32 or quantized: its weights are dequantized), such as a shipped one.
pub fn load_model(path: &std::path::Path) -> anyhow::Result<pfp_net::Model> {
    if path.extension().and_then(|e| e.to_str()) == Some("onnx") {
        let bytes = std::fs::read(path)
            .with_context(|| format!("reading model file {}", path.display()))?;
        return pfp_onnx::import(&bytes)
            .with_context(|| format!("reading the network in {}", path.display()));
    }
    Ok(pfp_net::Model::load(path)?)
}

/// Loads a learned policy (`None` for the scripted oracle and probe).
pub fn load_policy(choice: &PolicyChoice) -> anyhow::Result<Option<Box<dyn AnyPolicy>>> {
    Ok(match choice {
        PolicyChoice::Oracle | PolicyChoice::Nominal => None,
        PolicyChoice::Leader => anyhow::bail!(
            "the leader arm drives only the hardware loop (`pfp run --follower … --leader …`)"
        ),
        PolicyChoice::Act(a) => anyhow::bail!(
            "{} is an ACT checkpoint folder: `pfp run`, `pfp gui` and `pfp eval` take one; \
             this command takes PFP-family models",
            a.dir.display()
        ),
        PolicyChoice::Onnx(path) => {
            let config = pfp_runtime::RuntimeConfig::under(&crate::paths::repo_root());
            Some(Box::new(pfp_runtime::OrtPolicy::load(path, &config)?))
        }
        PolicyChoice::Net(path) => Some(Box::new(pfp_net::NetPolicy::new(pfp_net::Model::load(
            path,
        )?))),
        PolicyChoice::OrtInteger(path) => {
            let bytes = std::fs::read(path)
                .with_context(|| format!("reading model file {}", path.display()))?;
            let (ops, _) = pfp_onnx::integer_ops(&bytes, pfp_onnx::MIN_INTEGER_WEIGHTS)
                .with_context(|| format!("rewriting {} to integer operators", path.display()))?;
            let dir = tempfile::tempdir()?;
            let file = dir.path().join("integer_ops.onnx");
            std::fs::write(&file, ops)?;
            let config = pfp_runtime::RuntimeConfig::under(&crate::paths::repo_root());
            Some(Box::new(pfp_runtime::OrtPolicy::load(&file, &config)?))
        }
        PolicyChoice::Native(path, kernel) => {
            let bytes = std::fs::read(path)
                .with_context(|| format!("reading model file {}", path.display()))?;
            let mut net = pfp_onnx::quant_net(&bytes)
                .with_context(|| format!("loading {} on the native int8 engine", path.display()))?;
            if let Some(k) = kernel {
                net.set_kernel(*k)?;
            }
            Some(Box::new(net))
        }
    })
}
