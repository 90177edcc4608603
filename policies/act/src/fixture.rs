//! An ACT checkpoint folder in LeRobot 0.4's layout: written with chosen weights by the tests
//! of this crate and of the app (CI has no LeRobot), and with trained weights by the ACT
//! trainer ([`Fixture::write_tensors`]). With [`Weights::Zero`] every chunk is the action
//! statistics' mean, so a test knows where the policy sends the arm.

use std::path::Path;

use serde_json::json;

use crate::checkpoint::expected_weights;
use crate::config::ActConfig;
use crate::error::{ActError, invalid};

/// How the weights are filled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Weights {
    /// All zero: every action is the action's mean.
    Zero,
    /// Uniform in `±scale`, from a fixed seed.
    Random { seed: u64, scale: f32 },
}

/// The transformer's sizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Size {
    pub dim_model: usize,
    pub n_heads: usize,
    pub dim_feedforward: usize,
    pub n_encoder_layers: usize,
    pub n_decoder_layers: usize,
    pub latent_dim: usize,
}

impl Size {
    /// Dim 16, 2 heads, feed-forward 32, one encoder and one decoder layer, latent 8.
    pub const TINY: Self = Self {
        dim_model: 16,
        n_heads: 2,
        dim_feedforward: 32,
        n_encoder_layers: 1,
        n_decoder_layers: 1,
        latent_dim: 8,
    };
    /// LeRobot's `ACTConfig` defaults: dim 512, 8 heads, feed-forward 3200, 4 encoder layers
    /// and 1 decoder layer, latent 32.
    pub const LEROBOT_DEFAULT: Self = Self {
        dim_model: 512,
        n_heads: 8,
        dim_feedforward: 3200,
        n_encoder_layers: 4,
        n_decoder_layers: 1,
        latent_dim: 32,
    };
    /// The size `pfp train --arch act` trains by default (`--act-size small`, the study's):
    /// dim 256, 8 heads, feed-forward 1024, 4 encoder layers and 1 decoder layer, latent 32.
    pub const SMALL: Self = Self {
        dim_model: 256,
        dim_feedforward: 1024,
        ..Self::LEROBOT_DEFAULT
    };
}

/// What the folder holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Fixture {
    pub size: Size,
    /// Cameras, `(key, [height, width])`, in this order in `config.json`.
    pub cameras: Vec<(String, [usize; 2])>,
    /// `observation.state` entries (`None`: no robot state).
    pub state_dim: Option<usize>,
    /// The action's mean and standard deviation (their length is the action's).
    pub action_mean: Vec<f32>,
    pub action_std: Vec<f32>,
    pub chunk_size: usize,
    pub n_action_steps: usize,
    pub temporal_ensemble_coeff: Option<f64>,
    pub weights: Weights,
    /// `resnet18` or `resnet34`.
    pub vision_backbone: String,
    pub n_vae_encoder_layers: usize,
    pub dropout: f64,
    pub kl_weight: f64,
    /// The state's mean and standard deviation (empty: 0 and 1).
    pub state_mean: Vec<f32>,
    pub state_std: Vec<f32>,
    /// The cameras' per-channel mean and standard deviation of `[0, 1]` intensities.
    pub image_mean: [f32; 3],
    pub image_std: [f32; 3],
}

impl Fixture {
    /// One 32×32 camera `observation.images.front`, a 6-D state and action, chunks of 5.
    pub fn tiny() -> Self {
        Self {
            size: Size::TINY,
            cameras: vec![("observation.images.front".into(), [32, 32])],
            state_dim: Some(6),
            action_mean: vec![0.0; 6],
            action_std: vec![1.0; 6],
            chunk_size: 5,
            n_action_steps: 5,
            temporal_ensemble_coeff: None,
            weights: Weights::Zero,
            vision_backbone: "resnet18".into(),
            n_vae_encoder_layers: 1,
            dropout: 0.1,
            kl_weight: 10.0,
            state_mean: Vec::new(),
            state_std: Vec::new(),
            image_mean: [0.45; 3],
            image_std: [0.25; 3],
        }
    }

    /// LeRobot's default size (chunks of 100) with one `h × w` camera
    /// `observation.images.front` and small random weights: what the latency measurements run.
    pub fn lerobot_default(h: usize, w: usize) -> Self {
        Self {
            size: Size::LEROBOT_DEFAULT,
            cameras: vec![("observation.images.front".into(), [h, w])],
            chunk_size: 100,
            n_action_steps: 100,
            weights: Weights::Random {
                seed: 1,
                scale: 0.02,
            },
            ..Self::tiny()
        }
    }

    /// [`Size::SMALL`] with chunks of 20, all executed, one `h × w` camera and small random
    /// weights: the size the study's ACT rows train.
    pub fn small(h: usize, w: usize) -> Self {
        Self {
            size: Size::SMALL,
            chunk_size: 20,
            n_action_steps: 20,
            ..Self::lerobot_default(h, w)
        }
    }

    /// `config.json`'s fields (those this crate reads, and a few it ignores), input features
    /// aside: [`Self::config_text`] puts them in in order.
    fn config(&self) -> serde_json::Value {
        json!({
            "type": "act",
            "n_obs_steps": 1,
            "output_features": {"action": {"type": "ACTION", "shape": [self.action_mean.len()]}},
            "device": "cpu",
            "chunk_size": self.chunk_size,
            "n_action_steps": self.n_action_steps,
            "normalization_mapping": {"VISUAL": "MEAN_STD", "STATE": "MEAN_STD", "ACTION": "MEAN_STD"},
            "vision_backbone": self.vision_backbone,
            "pretrained_backbone_weights": null,
            "replace_final_stride_with_dilation": false,
            "pre_norm": false,
            "dim_model": self.size.dim_model,
            "n_heads": self.size.n_heads,
            "dim_feedforward": self.size.dim_feedforward,
            "feedforward_activation": "relu",
            "n_encoder_layers": self.size.n_encoder_layers,
            "n_decoder_layers": self.size.n_decoder_layers,
            "use_vae": true,
            "latent_dim": self.size.latent_dim,
            "n_vae_encoder_layers": self.n_vae_encoder_layers,
            "temporal_ensemble_coeff": self.temporal_ensemble_coeff,
            "dropout": self.dropout,
            "kl_weight": self.kl_weight
        })
    }

    /// Writes the folder: `config.json`, both processors with their statistics, and
    /// `model.safetensors` with every inference weight, filled as [`Self::weights`] says.
    pub fn write(&self, dir: &Path) -> Result<(), ActError> {
        let parsed = ActConfig::parse(&self.config_text(), &dir.join("config.json"))?;
        let mut rng = self.weights;
        let tensors: Vec<(String, Vec<usize>, Vec<f32>)> = expected_weights(&parsed)
            .into_iter()
            .map(|(name, shape)| {
                let len = shape.iter().product();
                let values = (0..len).map(|_| next(&mut rng)).collect();
                (name, shape, values)
            })
            .collect();
        self.write_tensors(dir, &tensors)
    }

    /// Writes [`crate::UNITS_FILE`] into `dir`: the arm joints in `arm` (`degrees` or
    /// `range_m100_100`), the gripper in `gripper` (`percent` or `degrees`).
    pub fn write_units(dir: &Path, arm: &str, gripper: &str) -> Result<(), ActError> {
        let text = format!("{{\"arm\": \"{arm}\", \"gripper\": \"{gripper}\"}}\n");
        write_atomic(&dir.join(crate::UNITS_FILE), text.as_bytes())
    }

    /// Writes the folder with the given state dict (`model.` names, shapes, values).
    pub fn write_tensors(
        &self,
        dir: &Path,
        tensors: &[(String, Vec<usize>, Vec<f32>)],
    ) -> Result<(), ActError> {
        std::fs::create_dir_all(dir).map_err(|source| io(dir, source))?;
        // serde_json's map sorts keys; the cameras' order is the text's, so build it by hand.
        let config = self.config_text();
        let config_path = dir.join("config.json");
        write_atomic(&config_path, config.as_bytes())?;
        ActConfig::load(&config_path)?;
        let n = self.action_mean.len();
        if self.action_std.len() != n {
            return Err(invalid(dir, "action mean and std differ in length"));
        }
        let mut stats: Vec<(String, Vec<usize>, Vec<f32>)> = Vec::new();
        let mut add = |key: &str, shape: Vec<usize>, mean: Vec<f32>, std: Vec<f32>| {
            let (min, max) = (
                mean.iter().zip(&std).map(|(m, s)| m - 2.0 * s).collect(),
                mean.iter().zip(&std).map(|(m, s)| m + 2.0 * s).collect(),
            );
            for (stat, v) in [("mean", mean), ("std", std), ("min", min), ("max", max)] {
                stats.push((format!("{key}.{stat}"), shape.clone(), v));
            }
        };
        if let Some(s) = self.state_dim {
            let (mean, std) = if self.state_mean.is_empty() {
                (vec![0.0; s], vec![1.0; s])
            } else {
                (self.state_mean.clone(), self.state_std.clone())
            };
            add("observation.state", vec![s], mean, std);
        }
        for (key, _) in &self.cameras {
            add(
                key,
                vec![3, 1, 1],
                self.image_mean.to_vec(),
                self.image_std.to_vec(),
            );
        }
        add(
            "action",
            vec![n],
            self.action_mean.clone(),
            self.action_std.clone(),
        );
        // The processors as LeRobot 0.4 writes them, so that LeRobot loads the folder too.
        let mut features = serde_json::Map::new();
        if let Some(s) = self.state_dim {
            features.insert(
                "observation.state".into(),
                json!({"type": "STATE", "shape": [s]}),
            );
        }
        for (key, [h, w]) in &self.cameras {
            features.insert(key.clone(), json!({"type": "VISUAL", "shape": [3, h, w]}));
        }
        let action = json!({"type": "ACTION", "shape": [n]});
        features.insert("action".into(), action.clone());
        let norm_map = json!({"VISUAL": "MEAN_STD", "STATE": "MEAN_STD", "ACTION": "MEAN_STD"});
        let device = json!({"registry_name": "device_processor", "config": {"device": "cpu", "float_dtype": null}});
        let pre_file = "policy_preprocessor_step_3_normalizer_processor.safetensors";
        let post_file = "policy_postprocessor_step_0_unnormalizer_processor.safetensors";
        let pre = json!({"name": "policy_preprocessor", "steps": [
            {"registry_name": "rename_observations_processor", "config": {"rename_map": {}}},
            {"registry_name": "to_batch_processor", "config": {}},
            device.clone(),
            {"registry_name": "normalizer_processor",
             "config": {"eps": 1e-8, "features": features, "norm_map": norm_map},
             "state_file": pre_file}
        ]});
        let post = json!({"name": "policy_postprocessor", "steps": [
            {"registry_name": "unnormalizer_processor",
             "config": {"eps": 1e-8, "features": {"action": action}, "norm_map": norm_map},
             "state_file": post_file},
            device
        ]});
        for (name, processor, file) in [
            ("policy_preprocessor", pre, pre_file),
            ("policy_postprocessor", post, post_file),
        ] {
            let path = dir.join(format!("{name}.json"));
            write_atomic(&path, processor.to_string().as_bytes())?;
            write_safetensors(&dir.join(file), &stats)?;
        }
        write_safetensors(&dir.join("model.safetensors"), tensors)
    }

    /// `config.json`'s text, with the input features in this fixture's order.
    pub fn config_text(&self) -> String {
        let mut value = self.config();
        let mut inputs = Vec::new();
        if let Some(n) = self.state_dim {
            inputs.push(format!(
                r#""observation.state": {{"type": "STATE", "shape": [{n}]}}"#
            ));
        }
        for (key, [h, w]) in &self.cameras {
            inputs.push(format!(
                r#"{}: {{"type": "VISUAL", "shape": [3, {h}, {w}]}}"#,
                serde_json::Value::String(key.clone())
            ));
        }
        value["input_features"] = json!("@inputs@");
        // A JSON string holds no unescaped quote, so the placeholder appears only here.
        value
            .to_string()
            .replace(r#""@inputs@""#, &format!("{{{}}}", inputs.join(", ")))
    }
}

fn io(path: &Path, source: std::io::Error) -> ActError {
    ActError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The next weight: zero, or a step of a xorshift generator mapped to `±scale`.
fn next(w: &mut Weights) -> f32 {
    match w {
        Weights::Zero => 0.0,
        Weights::Random { seed, scale } => {
            let mut x = *seed | 1;
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            *seed = x;
            let unit = (x >> 40) as f32 / (1u64 << 24) as f32;
            (2.0 * unit - 1.0) * *scale
        }
    }
}

fn write_safetensors(
    path: &Path,
    tensors: &[(String, Vec<usize>, Vec<f32>)],
) -> Result<(), ActError> {
    let bytes: Vec<Vec<u8>> = tensors
        .iter()
        .map(|(_, _, v)| v.iter().flat_map(|x| x.to_le_bytes()).collect())
        .collect();
    let mut views = Vec::new();
    for ((name, shape, _), data) in tensors.iter().zip(&bytes) {
        let view =
            safetensors::tensor::TensorView::new(safetensors::Dtype::F32, shape.clone(), data)
                .map_err(|e| ActError::Safetensors {
                    path: path.to_path_buf(),
                    message: e.to_string(),
                })?;
        views.push((name.clone(), view));
    }
    let bytes = safetensors::serialize(views, None).map_err(|e| ActError::Safetensors {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    write_atomic(path, &bytes)
}

/// Writes `path` through a temporary file renamed into place, so that a reader (an
/// evaluation of a checkpoint still training) never sees half a file.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ActError> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).map_err(|source| io(&tmp, source))?;
    std::fs::rename(&tmp, path).map_err(|source| io(path, source))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::{ActInput, ActNet, Checkpoint};

    /// The processor files carry what LeRobot 0.4's `NormalizerProcessorStep` needs to be
    /// built from them (its features and normalisation map), as LeRobot writes them.
    #[test]
    fn the_processor_files_are_lerobots() {
        let dir = tempfile::tempdir().unwrap();
        Fixture::tiny().write(dir.path()).unwrap();
        let read = |name: &str| -> serde_json::Value {
            serde_json::from_slice(&std::fs::read(dir.path().join(name)).unwrap()).unwrap()
        };
        let pre = read("policy_preprocessor.json");
        let steps: Vec<&str> = pre["steps"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["registry_name"].as_str().unwrap())
            .collect();
        assert_eq!(
            steps,
            [
                "rename_observations_processor",
                "to_batch_processor",
                "device_processor",
                "normalizer_processor"
            ]
        );
        let norm = &pre["steps"][3];
        let features = norm["config"]["features"].as_object().unwrap();
        for key in ["observation.state", "observation.images.front", "action"] {
            assert!(features.contains_key(key), "{key}");
        }
        assert_eq!(norm["config"]["norm_map"]["VISUAL"], "MEAN_STD");
        let file = norm["state_file"].as_str().unwrap();
        assert!(dir.path().join(file).exists(), "{file}");
        let post = read("policy_postprocessor.json");
        assert_eq!(post["steps"][0]["registry_name"], "unnormalizer_processor");
        assert!(
            post["steps"][0]["config"]["features"]["action"].is_object(),
            "{post}"
        );
    }

    #[test]
    fn a_zero_fixture_predicts_the_action_mean_and_keeps_the_camera_order() {
        let dir = tempfile::tempdir().unwrap();
        let mut f = Fixture::tiny();
        f.cameras = vec![
            ("observation.images.wrist".into(), [16, 16]),
            ("observation.images.front".into(), [16, 16]),
        ];
        f.action_mean = vec![10.0, -20.0, 30.0, 0.0, 5.0, 50.0];
        f.write(dir.path()).unwrap();
        let ck = Checkpoint::open(dir.path()).unwrap();
        let keys: Vec<&str> = ck.config.images.iter().map(|c| c.key.as_str()).collect();
        assert_eq!(
            keys,
            ["observation.images.wrist", "observation.images.front"]
        );
        let net = ActNet::load(&ck).unwrap();
        let image = vec![128u8; 16 * 16 * 3];
        let state = [0.0f32; 6];
        let chunk = net
            .predict_chunk(&ActInput {
                images: vec![&image, &image],
                state: Some(&state),
                env_state: None,
            })
            .unwrap();
        assert_eq!(chunk.len(), 5);
        for row in &chunk {
            for (a, m) in row.iter().zip(&f.action_mean) {
                assert!((a - m).abs() < 1e-4, "{row:?}");
            }
        }
    }
}
