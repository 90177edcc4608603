//! A LeRobot ACT checkpoint folder, opened and checked.

use std::path::{Path, PathBuf};

use crate::config::ActConfig;
use crate::error::{ActError, read};
use crate::stats::Normalizer;

/// The processor files LeRobot 0.4 writes beside the weights.
const PREPROCESSOR: &str = "policy_preprocessor.json";
const POSTPROCESSOR: &str = "policy_postprocessor.json";

/// An ACT checkpoint whose configuration, statistics and weights agree.
#[derive(Debug, Clone)]
pub struct Checkpoint {
    pub dir: PathBuf,
    pub config: ActConfig,
    /// Input statistics (state, environment state, cameras).
    pub inputs: Normalizer,
    /// Output statistics (the action).
    pub outputs: Normalizer,
    /// Weights the inference path uses, in [`expected_weights`] order, with their shapes.
    pub weights: Vec<(String, Vec<usize>)>,
    /// Parameters in `model.safetensors`, training-only parts (the CVAE encoder) included.
    pub parameters: usize,
}

impl Checkpoint {
    /// Opens `dir` as LeRobot's `save_pretrained` writes it (see the crate docs).
    pub fn open(dir: &Path) -> Result<Self, ActError> {
        let config_path = dir.join("config.json");
        let config = ActConfig::load(&config_path)?;
        let inputs = Normalizer::load(dir, PREPROCESSOR, "normalizer_processor")?;
        inputs.check(&dir.join(PREPROCESSOR), &config, false)?;
        let outputs = Normalizer::load(dir, POSTPROCESSOR, "unnormalizer_processor")?;
        outputs.check(&dir.join(POSTPROCESSOR), &config, true)?;
        let path = dir.join("model.safetensors");
        let bytes = read(&path)?;
        let tensors =
            safetensors::SafeTensors::deserialize(&bytes).map_err(|e| ActError::Safetensors {
                path: path.clone(),
                message: e.to_string(),
            })?;
        let parameters = tensors
            .tensors()
            .iter()
            .map(|(_, v)| v.shape().iter().product::<usize>())
            .sum();
        let mut weights = Vec::new();
        for (name, expected) in expected_weights(&config) {
            let view = tensors.tensor(&name).map_err(|_| ActError::MissingTensor {
                path: path.clone(),
                name: name.clone(),
            })?;
            if view.shape() != expected.as_slice() {
                return Err(ActError::Shape {
                    path: path.clone(),
                    name,
                    found: view.shape().to_vec(),
                    expected,
                });
            }
            weights.push((name, expected));
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            config,
            inputs,
            outputs,
            weights,
            parameters,
        })
    }
}

fn push(out: &mut Vec<(String, Vec<usize>)>, name: String, shape: &[usize]) {
    out.push((name, shape.to_vec()));
}

fn linear(out: &mut Vec<(String, Vec<usize>)>, name: &str, n_out: usize, n_in: usize) {
    push(out, format!("{name}.weight"), &[n_out, n_in]);
    push(out, format!("{name}.bias"), &[n_out]);
}

fn norm(out: &mut Vec<(String, Vec<usize>)>, name: &str, d: usize) {
    push(out, format!("{name}.weight"), &[d]);
    push(out, format!("{name}.bias"), &[d]);
}

/// A frozen batch norm: scale, shift and the running statistics.
fn batch_norm(out: &mut Vec<(String, Vec<usize>)>, name: &str, c: usize) {
    for p in ["weight", "bias", "running_mean", "running_var"] {
        push(out, format!("{name}.{p}"), &[c]);
    }
}

fn attention(out: &mut Vec<(String, Vec<usize>)>, name: &str, d: usize) {
    push(out, format!("{name}.in_proj_weight"), &[3 * d, d]);
    push(out, format!("{name}.in_proj_bias"), &[3 * d]);
    linear(out, &format!("{name}.out_proj"), d, d);
}

/// The weights ACT's inference path reads, with the shapes `config` implies (the CVAE
/// encoder, used only in training, is left out), as LeRobot names them.
pub fn expected_weights(config: &ActConfig) -> Vec<(String, Vec<usize>)> {
    let mut out = Vec::new();
    let (d, ff) = (config.dim_model, config.dim_feedforward);
    let b = "model.backbone";
    push(&mut out, format!("{b}.conv1.weight"), &[64, 3, 7, 7]);
    batch_norm(&mut out, &format!("{b}.bn1"), 64);
    let mut c_in = 64;
    for (stage, blocks) in config.backbone_blocks().into_iter().enumerate() {
        let c = 64 << stage;
        for k in 0..blocks {
            let block = format!("{b}.layer{}.{k}", stage + 1);
            let first_in = if k == 0 { c_in } else { c };
            push(
                &mut out,
                format!("{block}.conv1.weight"),
                &[c, first_in, 3, 3],
            );
            batch_norm(&mut out, &format!("{block}.bn1"), c);
            push(&mut out, format!("{block}.conv2.weight"), &[c, c, 3, 3]);
            batch_norm(&mut out, &format!("{block}.bn2"), c);
            if k == 0 && stage > 0 {
                push(
                    &mut out,
                    format!("{block}.downsample.0.weight"),
                    &[c, c_in, 1, 1],
                );
                batch_norm(&mut out, &format!("{block}.downsample.1"), c);
            }
        }
        c_in = c;
    }
    push(
        &mut out,
        "model.encoder_img_feat_input_proj.weight".into(),
        &[d, c_in, 1, 1],
    );
    push(
        &mut out,
        "model.encoder_img_feat_input_proj.bias".into(),
        &[d],
    );
    if let Some(s) = &config.state {
        linear(
            &mut out,
            "model.encoder_robot_state_input_proj",
            d,
            s.channels(),
        );
    }
    if let Some(e) = &config.env_state {
        linear(
            &mut out,
            "model.encoder_env_state_input_proj",
            d,
            e.channels(),
        );
    }
    linear(
        &mut out,
        "model.encoder_latent_input_proj",
        d,
        config.latent_dim,
    );
    push(
        &mut out,
        "model.encoder_1d_feature_pos_embed.weight".into(),
        &[config.tokens_1d(), d],
    );
    for i in 0..config.n_encoder_layers {
        let l = format!("model.encoder.layers.{i}");
        attention(&mut out, &format!("{l}.self_attn"), d);
        linear(&mut out, &format!("{l}.linear1"), ff, d);
        linear(&mut out, &format!("{l}.linear2"), d, ff);
        norm(&mut out, &format!("{l}.norm1"), d);
        norm(&mut out, &format!("{l}.norm2"), d);
    }
    if config.pre_norm {
        norm(&mut out, "model.encoder.norm", d);
    }
    for i in 0..config.n_decoder_layers {
        let l = format!("model.decoder.layers.{i}");
        attention(&mut out, &format!("{l}.self_attn"), d);
        attention(&mut out, &format!("{l}.multihead_attn"), d);
        linear(&mut out, &format!("{l}.linear1"), ff, d);
        linear(&mut out, &format!("{l}.linear2"), d, ff);
        for n in ["norm1", "norm2", "norm3"] {
            norm(&mut out, &format!("{l}.{n}"), d);
        }
    }
    norm(&mut out, "model.decoder.norm", d);
    push(
        &mut out,
        "model.decoder_pos_embed.weight".into(),
        &[config.chunk_size, d],
    );
    linear(&mut out, "model.action_head", config.action.channels(), d);
    out
}
