//! `config.json` of a LeRobot ACT checkpoint: the features and the sizes.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use crate::error::{ActError, invalid, read};
use crate::ordered::Ordered;

/// What a feature is to ACT (LeRobot's `FeatureType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum FeatureKind {
    /// `STATE`: the robot state (`observation.state`).
    State,
    /// `ENV`: the environment state (`observation.environment_state`).
    EnvState,
    /// `VISUAL`: a camera (`observation.images.<name>`), shape `[3, H, W]`.
    Visual,
    /// `ACTION`.
    Action,
}

impl FeatureKind {
    fn parse(path: &Path, key: &str, text: &str) -> Result<Self, ActError> {
        Ok(match text {
            "STATE" => Self::State,
            "ENV" => Self::EnvState,
            "VISUAL" => Self::Visual,
            "ACTION" => Self::Action,
            other => {
                return Err(invalid(
                    path,
                    format!("feature `{key}` has unknown type `{other}`"),
                ));
            }
        })
    }

    /// The name LeRobot's `normalization_mapping` uses.
    pub fn lerobot_name(self) -> &'static str {
        match self {
            Self::State => "STATE",
            Self::EnvState => "ENV",
            Self::Visual => "VISUAL",
            Self::Action => "ACTION",
        }
    }
}

/// How a feature is normalised (LeRobot's `NormalizationMode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NormMode {
    MeanStd,
    MinMax,
    Identity,
}

impl NormMode {
    fn parse(path: &Path, text: &str) -> Result<Self, ActError> {
        Ok(match text {
            "MEAN_STD" => Self::MeanStd,
            "MIN_MAX" => Self::MinMax,
            "IDENTITY" => Self::Identity,
            other => {
                return Err(invalid(
                    path,
                    format!("unknown normalization mode `{other}`"),
                ));
            }
        })
    }

    /// The statistics this mode needs.
    pub fn stats(self) -> &'static [&'static str] {
        match self {
            Self::MeanStd => &["mean", "std"],
            Self::MinMax => &["min", "max"],
            Self::Identity => &[],
        }
    }
}

impl std::fmt::Display for NormMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::MeanStd => "MEAN_STD",
            Self::MinMax => "MIN_MAX",
            Self::Identity => "IDENTITY",
        })
    }
}

/// One input or output feature.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Feature {
    pub key: String,
    pub kind: FeatureKind,
    pub shape: Vec<usize>,
}

impl Feature {
    /// Values per statistic: a vector's length, an image's channels.
    pub fn channels(&self) -> usize {
        self.shape.first().copied().unwrap_or(0)
    }
}

#[derive(Debug, Deserialize)]
struct RawFeature {
    #[serde(rename = "type")]
    kind: String,
    shape: Vec<usize>,
}

/// The fields of LeRobot's `ACTConfig` that shape the network (others are ignored).
#[derive(Debug, Deserialize)]
struct Raw {
    #[serde(rename = "type")]
    kind: String,
    #[serde(default = "one")]
    n_obs_steps: usize,
    input_features: Ordered<RawFeature>,
    output_features: Ordered<RawFeature>,
    chunk_size: usize,
    n_action_steps: usize,
    normalization_mapping: BTreeMap<String, String>,
    vision_backbone: String,
    #[serde(default)]
    replace_final_stride_with_dilation: bool,
    #[serde(default)]
    pre_norm: bool,
    dim_model: usize,
    n_heads: usize,
    dim_feedforward: usize,
    feedforward_activation: String,
    n_encoder_layers: usize,
    n_decoder_layers: usize,
    use_vae: bool,
    latent_dim: usize,
    #[serde(default)]
    temporal_ensemble_coeff: Option<f64>,
}

fn one() -> usize {
    1
}

/// An ACT configuration, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct ActConfig {
    pub state: Option<Feature>,
    pub env_state: Option<Feature>,
    /// Cameras in the order `config.json` lists them, the order LeRobot stacks them in.
    pub images: Vec<Feature>,
    pub action: Feature,
    pub chunk_size: usize,
    pub n_action_steps: usize,
    pub normalization: BTreeMap<FeatureKind, NormMode>,
    /// `resnet18` or `resnet34`.
    pub vision_backbone: String,
    pub pre_norm: bool,
    pub dim_model: usize,
    pub n_heads: usize,
    pub dim_feedforward: usize,
    /// `relu` or `gelu`.
    pub feedforward_activation: String,
    pub n_encoder_layers: usize,
    pub n_decoder_layers: usize,
    pub use_vae: bool,
    pub latent_dim: usize,
    pub temporal_ensemble_coeff: Option<f64>,
}

impl ActConfig {
    /// Reads and checks `config.json`.
    pub fn load(path: &Path) -> Result<Self, ActError> {
        Self::parse(&String::from_utf8_lossy(&read(path)?), path)
    }

    /// Checks the text of a `config.json` (`path` names it in errors).
    pub fn parse(text: &str, path: &Path) -> Result<Self, ActError> {
        let bytes = text.as_bytes();
        let json_error = |e: serde_json::Error| ActError::Json {
            path: path.to_path_buf(),
            message: e.to_string(),
        };
        let value: serde_json::Value = serde_json::from_slice(bytes).map_err(json_error)?;
        let kind = value["type"].as_str().unwrap_or("(none)").to_string();
        if kind != "act" {
            return Err(ActError::NotAct {
                path: path.to_path_buf(),
                found: kind,
            });
        }
        // From the text, not the value: a value's map sorts its keys, and the cameras' order
        // matters.
        let raw: Raw = serde_json::from_slice(bytes).map_err(json_error)?;
        Self::check(path, raw)
    }

    fn check(path: &Path, raw: Raw) -> Result<Self, ActError> {
        debug_assert_eq!(raw.kind, "act");
        let bad = |what: String| Err(invalid(path, what));
        let mut features = Vec::new();
        for (key, f) in raw.input_features.0.iter().chain(&raw.output_features.0) {
            features.push(Feature {
                key: key.clone(),
                kind: FeatureKind::parse(path, key, &f.kind)?,
                shape: f.shape.clone(),
            });
        }
        let take = |kind: FeatureKind| -> Vec<Feature> {
            features
                .iter()
                .filter(|f| f.kind == kind)
                .cloned()
                .collect()
        };
        let (states, envs, images, actions) = (
            take(FeatureKind::State),
            take(FeatureKind::EnvState),
            take(FeatureKind::Visual),
            take(FeatureKind::Action),
        );
        if actions.len() != 1 || actions[0].shape.len() != 1 || actions[0].channels() == 0 {
            return bad(format!("needs one 1-D action feature, has {actions:?}"));
        }
        if states.len() > 1 || envs.len() > 1 {
            return bad("more than one robot or environment state feature".into());
        }
        for f in states.iter().chain(&envs) {
            if f.shape.len() != 1 || f.shape[0] == 0 {
                return bad(format!("`{}` must be a vector, is {:?}", f.key, f.shape));
            }
        }
        if images.is_empty() && envs.is_empty() {
            return bad("ACT needs at least one camera or the environment state".into());
        }
        for f in &images {
            if f.shape.len() != 3 || f.shape[0] != 3 || f.shape[1] == 0 || f.shape[2] == 0 {
                return bad(format!(
                    "camera `{}` must be [3, H, W], is {:?}",
                    f.key, f.shape
                ));
            }
        }
        if raw.n_obs_steps != 1 {
            return bad(format!(
                "ACT takes one observation step, not {}",
                raw.n_obs_steps
            ));
        }
        if !["resnet18", "resnet34"].contains(&raw.vision_backbone.as_str()) {
            return bad(format!(
                "backbone `{}`: resnet18 and resnet34 are supported",
                raw.vision_backbone
            ));
        }
        if raw.replace_final_stride_with_dilation {
            return bad("replace_final_stride_with_dilation is not supported".into());
        }
        if !["relu", "gelu"].contains(&raw.feedforward_activation.as_str()) {
            return bad(format!(
                "feedforward_activation `{}`: relu and gelu are supported",
                raw.feedforward_activation
            ));
        }
        if raw.dim_model == 0 || raw.n_heads == 0 || !raw.dim_model.is_multiple_of(raw.n_heads) {
            return bad(format!(
                "dim_model {} must split into n_heads {}",
                raw.dim_model, raw.n_heads
            ));
        }
        if raw.chunk_size == 0 || raw.n_action_steps == 0 || raw.n_action_steps > raw.chunk_size {
            return bad(format!(
                "n_action_steps {} must be within chunk_size {}",
                raw.n_action_steps, raw.chunk_size
            ));
        }
        if raw.temporal_ensemble_coeff.is_some() && raw.n_action_steps != 1 {
            return bad("temporal ensembling needs n_action_steps = 1".into());
        }
        if raw.n_encoder_layers == 0 || raw.n_decoder_layers == 0 || raw.latent_dim == 0 {
            return bad("the encoder, the decoder and the latent must not be empty".into());
        }
        let mut normalization = BTreeMap::new();
        for (kind, mode) in &raw.normalization_mapping {
            let kind = FeatureKind::parse(path, "normalization_mapping", kind)?;
            normalization.insert(kind, NormMode::parse(path, mode)?);
        }
        Ok(Self {
            state: states.into_iter().next(),
            env_state: envs.into_iter().next(),
            images,
            action: actions
                .into_iter()
                .next()
                .unwrap_or_else(|| unreachable!("checked above")),
            chunk_size: raw.chunk_size,
            n_action_steps: raw.n_action_steps,
            normalization,
            vision_backbone: raw.vision_backbone,
            pre_norm: raw.pre_norm,
            dim_model: raw.dim_model,
            n_heads: raw.n_heads,
            dim_feedforward: raw.dim_feedforward,
            feedforward_activation: raw.feedforward_activation,
            n_encoder_layers: raw.n_encoder_layers,
            n_decoder_layers: raw.n_decoder_layers,
            use_vae: raw.use_vae,
            latent_dim: raw.latent_dim,
            temporal_ensemble_coeff: raw.temporal_ensemble_coeff,
        })
    }

    /// How a feature of this kind is normalised (IDENTITY where the mapping is silent).
    pub fn norm(&self, kind: FeatureKind) -> NormMode {
        self.normalization
            .get(&kind)
            .copied()
            .unwrap_or(NormMode::Identity)
    }

    /// Every feature: state, environment state, cameras, action.
    pub fn features(&self) -> impl Iterator<Item = &Feature> {
        self.state
            .iter()
            .chain(&self.env_state)
            .chain(&self.images)
            .chain(std::iter::once(&self.action))
    }

    /// Tokens of the encoder's 1-D part: the latent, the robot state, the environment state.
    pub fn tokens_1d(&self) -> usize {
        1 + usize::from(self.state.is_some()) + usize::from(self.env_state.is_some())
    }

    /// The ResNet's blocks per stage.
    pub fn backbone_blocks(&self) -> [usize; 4] {
        if self.vision_backbone == "resnet34" {
            [3, 4, 6, 3]
        } else {
            [2, 2, 2, 2]
        }
    }
}
