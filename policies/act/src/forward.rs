//! ACT's inference pass, as LeRobot's `ACT.forward` computes it without the CVAE encoder
//! (the latent is zero): the ResNet's last feature map per camera projected to tokens with a
//! 2-D sine position embedding, the robot/environment state and latent tokens with learned
//! positions, the transformer encoder over all of them, the decoder over `chunk_size` zero
//! queries with learned positions, and the action head. Inputs and outputs are normalised as
//! the checkpoint's processors say. Post-norm or pre-norm layers, ReLU or GELU.

use std::collections::HashMap;

use crate::config::ActConfig;
use crate::error::ActError;

#[path = "forward_load.rs"]
mod load;

#[path = "forward_backbone.rs"]
mod backbone;

#[path = "forward_transformer.rs"]
mod transformer;

use transformer::{layer_norm, linear};

/// LayerNorm's and FrozenBatchNorm's epsilon in LeRobot's modules.
const NORM_EPS: f32 = 1e-5;

/// One observation: each camera's image (RGB bytes, `H × W × 3`, top row first, in the
/// checkpoint's camera order), the robot state and the environment state where the policy
/// takes them.
#[derive(Debug, Clone, Default)]
pub struct ActInput<'a> {
    pub images: Vec<&'a [u8]>,
    pub state: Option<&'a [f32]>,
    pub env_state: Option<&'a [f32]>,
}

/// What predicts ACT's chunks: the native pass ([`ActNet`]) or another engine (the app runs
/// an ONNX export in ONNX Runtime).
pub trait ChunkModel: Send {
    fn config(&self) -> &ActConfig;
    /// The action chunk for one observation, in the action's real units.
    fn predict_chunk(&mut self, input: &ActInput<'_>) -> Result<Vec<Vec<f32>>, ActError>;
}

impl ChunkModel for ActNet {
    fn config(&self) -> &ActConfig {
        &self.config
    }

    fn predict_chunk(&mut self, input: &ActInput<'_>) -> Result<Vec<Vec<f32>>, ActError> {
        ActNet::predict_chunk(self, input)
    }
}

/// The weights, by LeRobot's name.
#[derive(Debug, Clone)]
pub struct ActNet {
    config: ActConfig,
    w: HashMap<String, Vec<f32>>,
    /// The linear layers' weights transposed to `k × n_out` row-major (the layout the matrix
    /// kernels run fastest on, most of all for the encoder's few tokens), by LeRobot's name;
    /// a packed attention projection as `<name>.q`, `.k` and `.v`.
    wt: HashMap<String, Vec<f32>>,
    /// Per input feature key: `(scale, shift)` so that `normalised = x · scale + shift`.
    input_norm: HashMap<String, (Vec<f32>, Vec<f32>)>,
    /// The action's `(scale, shift)` back to real units: `a = n · scale + shift`.
    action_norm: (Vec<f32>, Vec<f32>),
}

impl ActNet {
    pub fn config(&self) -> &ActConfig {
        &self.config
    }

    /// A weight by LeRobot's name (those the inference pass reads).
    pub fn weight(&self, name: &str) -> Option<&[f32]> {
        self.w.get(name).map(Vec::as_slice)
    }

    /// An input feature's normalisation, `(scale, shift)`: `normalised = x · scale + shift`
    /// (per channel for a camera, on `[0, 1]` intensities).
    pub fn input_norm(&self, key: &str) -> Option<(&[f32], &[f32])> {
        self.input_norm
            .get(key)
            .map(|(a, b)| (a.as_slice(), b.as_slice()))
    }

    /// The action's way back to real units, `(scale, shift)`: `a = n · scale + shift`.
    pub fn action_norm(&self) -> (&[f32], &[f32]) {
        (&self.action_norm.0, &self.action_norm.1)
    }

    /// A linear layer `<prefix>.weight` / `.bias` on `n` rows of `x`.
    fn lin(&self, x: &[f32], n: usize, prefix: &str, n_out: usize) -> Vec<f32> {
        let wt = self
            .wt
            .get(&format!("{prefix}.weight"))
            .map_or(&[][..], Vec::as_slice);
        linear(x, n, wt, self.t(&format!("{prefix}.bias")), n_out)
    }

    fn t(&self, name: &str) -> &[f32] {
        // Every name asked for is in `expected_weights`, which `load` read in full.
        self.w.get(name).map_or(&[], Vec::as_slice)
    }

    /// The action chunk for one observation, in the action's real units: `chunk_size` rows.
    ///
    /// # Errors
    /// If the input does not match the checkpoint's features (count or size).
    pub fn predict_chunk(&self, input: &ActInput<'_>) -> Result<Vec<Vec<f32>>, ActError> {
        let c = &self.config;
        let d = c.dim_model;
        let bad = |what: String| crate::error::invalid(std::path::Path::new("input"), what);
        if input.images.len() != c.images.len() {
            return Err(bad(format!(
                "{} images for {} cameras",
                input.images.len(),
                c.images.len()
            )));
        }
        // Encoder tokens and their positions: latent, state, env state, then image cells.
        let mut tokens: Vec<f32> = Vec::new();
        let mut pos: Vec<f32> = Vec::new();
        let pos_1d = self.t("model.encoder_1d_feature_pos_embed.weight");
        tokens.extend_from_slice(self.t("model.encoder_latent_input_proj.bias"));
        let mut k1 = 1;
        for (feature, value, proj) in [
            (
                &c.state,
                input.state,
                "model.encoder_robot_state_input_proj",
            ),
            (
                &c.env_state,
                input.env_state,
                "model.encoder_env_state_input_proj",
            ),
        ] {
            let Some(f) = feature else { continue };
            let x = value.ok_or_else(|| bad(format!("`{}` is missing", f.key)))?;
            if x.len() != f.channels() {
                return Err(bad(format!(
                    "`{}` has {} values, not {}",
                    f.key,
                    x.len(),
                    f.channels()
                )));
            }
            let (scale, shift) = &self.input_norm[&f.key];
            let xn: Vec<f32> = x
                .iter()
                .zip(scale)
                .zip(shift)
                .map(|((v, s), b)| v * s + b)
                .collect();
            tokens.extend(self.lin(&xn, 1, proj, d));
            k1 += 1;
        }
        pos.extend_from_slice(&pos_1d[..k1 * d]);
        for (f, image) in c.images.iter().zip(&input.images) {
            let (h, w) = (f.shape[1], f.shape[2]);
            if image.len() != h * w * 3 {
                return Err(bad(format!(
                    "camera `{}` gives {} bytes, not {h}×{w}×3",
                    f.key,
                    image.len()
                )));
            }
            let (scale, shift) = &self.input_norm[&f.key];
            // (3, H, W) in [0, 1], normalised per channel.
            let mut x = vec![0.0f32; 3 * h * w];
            for (i, px) in image.chunks_exact(3).enumerate() {
                for ch in 0..3 {
                    x[ch * h * w + i] = f32::from(px[ch]) / 255.0 * scale[ch] + shift[ch];
                }
            }
            let (feat, fh, fw, fc) = self.backbone(x, h, w);
            // 1×1 projection to the model width, cells row-major.
            let cells = fh * fw;
            let mut cell_major = vec![0.0f32; cells * fc];
            for ch in 0..fc {
                for p in 0..cells {
                    cell_major[p * fc + ch] = feat[ch * cells + p];
                }
            }
            tokens.extend(self.lin(&cell_major, cells, "model.encoder_img_feat_input_proj", d));
            pos.extend(sine_2d(fh, fw, d));
        }
        let n = tokens.len() / d;
        let mut x = tokens;
        for i in 0..c.n_encoder_layers {
            x = self.encoder_layer(&format!("model.encoder.layers.{i}"), x, &pos, n);
        }
        if c.pre_norm {
            layer_norm(
                &mut x,
                self.t("model.encoder.norm.weight"),
                self.t("model.encoder.norm.bias"),
                d,
            );
        }
        let q = c.chunk_size;
        let dec_pos = self.t("model.decoder_pos_embed.weight").to_vec();
        let mut y = vec![0.0f32; q * d];
        for i in 0..c.n_decoder_layers {
            y = self.decoder_layer(
                &format!("model.decoder.layers.{i}"),
                y,
                &dec_pos,
                &x,
                &pos,
                q,
                n,
            );
        }
        layer_norm(
            &mut y,
            self.t("model.decoder.norm.weight"),
            self.t("model.decoder.norm.bias"),
            d,
        );
        let a_dim = c.action.channels();
        let out = self.lin(&y, q, "model.action_head", a_dim);
        let (scale, shift) = &self.action_norm;
        Ok(out
            .chunks_exact(a_dim)
            .map(|row| {
                row.iter()
                    .zip(scale)
                    .zip(shift)
                    .map(|((v, s), b)| v * s + b)
                    .collect()
            })
            .collect())
    }
}

/// ACT's 2-D sine position embedding of an `h × w` map, `d` channels, cell-major: the first
/// `d/2` channels from the row index, the rest from the column index, each interleaving sine
/// and cosine; indices run from 1, scaled so that the last is 2π.
pub fn sine_2d(h: usize, w: usize, d: usize) -> Vec<f32> {
    let half = d / 2;
    let two_pi = 2.0 * std::f32::consts::PI;
    let eps = 1e-6f32;
    let freq: Vec<f32> = (0..half)
        .map(|i| 10000f32.powf((2 * (i / 2)) as f32 / half as f32))
        .collect();
    let mut out = vec![0.0f32; h * w * d];
    for y in 0..h {
        for x in 0..w {
            let cell = &mut out[(y * w + x) * d..][..d];
            let ry = (y + 1) as f32 / (h as f32 + eps) * two_pi;
            let rx = (x + 1) as f32 / (w as f32 + eps) * two_pi;
            for i in 0..half {
                let (vy, vx) = (ry / freq[i], rx / freq[i]);
                cell[i] = if i % 2 == 0 { vy.sin() } else { vy.cos() };
                cell[half + i] = if i % 2 == 0 { vx.sin() } else { vx.cos() };
            }
        }
    }
    out
}
