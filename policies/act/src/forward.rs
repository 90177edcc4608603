//! ACT's inference pass, as LeRobot's `ACT.forward` computes it without the CVAE encoder
//! (the latent is zero): the ResNet's last feature map per camera projected to tokens with a
//! 2-D sine position embedding, the robot/environment state and latent tokens with learned
//! positions, the transformer encoder over all of them, the decoder over `chunk_size` zero
//! queries with learned positions, and the action head. Inputs and outputs are normalised as
//! the checkpoint's processors say. Post-norm or pre-norm layers, ReLU or GELU.

use std::collections::HashMap;

use pfp_net::matmul::{MatRef, matmul};
use pfp_net::patches::{PatchGeom, im2col_rows};

use crate::checkpoint::Checkpoint;
use crate::config::{ActConfig, FeatureKind, NormMode};
use crate::error::ActError;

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

/// `(scale, shift)` of a normaliser: MEAN_STD `(x − mean) / (std + eps)`, MIN_MAX to
/// `[−1, 1]`, IDENTITY.
fn affine(
    mode: NormMode,
    stats: &crate::stats::FeatureStats,
    n: usize,
    eps: f64,
) -> (Vec<f32>, Vec<f32>) {
    let get = |s: &str| stats.stats.get(s).cloned().unwrap_or_else(|| vec![0.0; n]);
    let eps = eps as f32;
    match mode {
        NormMode::MeanStd => {
            let (mean, std) = (get("mean"), get("std"));
            let scale: Vec<f32> = std.iter().map(|s| 1.0 / (s + eps)).collect();
            let shift = mean.iter().zip(&scale).map(|(m, s)| -m * s).collect();
            (scale, shift)
        }
        NormMode::MinMax => {
            let (min, max) = (get("min"), get("max"));
            let scale: Vec<f32> = min
                .iter()
                .zip(&max)
                .map(|(lo, hi)| 2.0 / (hi - lo + eps))
                .collect();
            let shift = min
                .iter()
                .zip(&scale)
                .map(|(lo, s)| -lo * s - 1.0)
                .collect();
            (scale, shift)
        }
        NormMode::Identity => (vec![1.0; n], vec![0.0; n]),
    }
}

fn invert((scale, shift): (Vec<f32>, Vec<f32>)) -> (Vec<f32>, Vec<f32>) {
    let inv: Vec<f32> = scale.iter().map(|s| 1.0 / s).collect();
    let back = shift.iter().zip(&inv).map(|(b, i)| -b * i).collect();
    (inv, back)
}

impl ActNet {
    /// Loads the weights of an opened checkpoint.
    pub fn load(ck: &Checkpoint) -> Result<Self, ActError> {
        let path = ck.dir.join("model.safetensors");
        let bytes = crate::error::read(&path)?;
        let tensors =
            safetensors::SafeTensors::deserialize(&bytes).map_err(|e| ActError::Safetensors {
                path: path.clone(),
                message: e.to_string(),
            })?;
        let mut w = HashMap::new();
        for (name, _) in &ck.weights {
            let view = tensors.tensor(name).map_err(|_| ActError::MissingTensor {
                path: path.clone(),
                name: name.clone(),
            })?;
            if view.dtype() != safetensors::Dtype::F32 {
                return Err(crate::error::invalid(
                    &path,
                    format!("`{name}` is not float32"),
                ));
            }
            let values: Vec<f32> = view
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            w.insert(name.clone(), values);
        }
        let c = &ck.config;
        let mut input_norm = HashMap::new();
        for f in c.features().filter(|f| f.kind != FeatureKind::Action) {
            let stats = ck.inputs.features.get(&f.key).cloned().unwrap_or_default();
            input_norm.insert(
                f.key.clone(),
                affine(c.norm(f.kind), &stats, f.channels(), ck.inputs.eps),
            );
        }
        let stats = ck
            .outputs
            .features
            .get(&c.action.key)
            .cloned()
            .unwrap_or_default();
        let to_norm = affine(
            c.norm(FeatureKind::Action),
            &stats,
            c.action.channels(),
            ck.outputs.eps,
        );
        let mut wt = HashMap::new();
        for (name, shape) in &ck.weights {
            let Some(v) = w.get(name) else { continue };
            if name.ends_with("in_proj_weight") {
                let d = shape[1];
                for (i, part) in ["q", "k", "v"].iter().enumerate() {
                    wt.insert(
                        format!("{name}.{part}"),
                        transpose(&v[i * d * d..(i + 1) * d * d], d, d),
                    );
                }
            } else if name.ends_with(".weight")
                && !name.contains("pos_embed")
                && (shape.len() == 2 || name == "model.encoder_img_feat_input_proj.weight")
            {
                wt.insert(name.clone(), transpose(v, shape[0], shape[1]));
            }
        }
        Ok(Self {
            config: c.clone(),
            w,
            wt,
            input_norm,
            action_norm: invert(to_norm),
        })
    }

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

    /// The ResNet up to its last stage: `(features (C, h, w), h, w, C)`.
    fn backbone(&self, x: Vec<f32>, h: usize, w: usize) -> (Vec<f32>, usize, usize, usize) {
        let b = "model.backbone";
        let (mut x, mut h, mut w) = conv(
            &x,
            3,
            h,
            w,
            self.t(&format!("{b}.conv1.weight")),
            64,
            7,
            2,
            3,
        );
        self.batch_norm(&mut x, &format!("{b}.bn1"), 64, true);
        (x, h, w) = max_pool(&x, 64, h, w);
        let mut c = 64;
        for (stage, blocks) in self.config.backbone_blocks().into_iter().enumerate() {
            let out = 64 << stage;
            for k in 0..blocks {
                let p = format!("{b}.layer{}.{k}", stage + 1);
                let stride = if k == 0 && stage > 0 { 2 } else { 1 };
                let (mut y, oh, ow) = conv(
                    &x,
                    c,
                    h,
                    w,
                    self.t(&format!("{p}.conv1.weight")),
                    out,
                    3,
                    stride,
                    1,
                );
                self.batch_norm(&mut y, &format!("{p}.bn1"), out, true);
                let (mut y, _, _) = conv(
                    &y,
                    out,
                    oh,
                    ow,
                    self.t(&format!("{p}.conv2.weight")),
                    out,
                    3,
                    1,
                    1,
                );
                self.batch_norm(&mut y, &format!("{p}.bn2"), out, false);
                let skip = if k == 0 && stage > 0 {
                    let (mut s, _, _) = conv(
                        &x,
                        c,
                        h,
                        w,
                        self.t(&format!("{p}.downsample.0.weight")),
                        out,
                        1,
                        2,
                        0,
                    );
                    self.batch_norm(&mut s, &format!("{p}.downsample.1"), out, false);
                    s
                } else {
                    x
                };
                for (v, s) in y.iter_mut().zip(&skip) {
                    *v = (*v + s).max(0.0);
                }
                (x, h, w, c) = (y, oh, ow, out);
            }
        }
        (x, h, w, c)
    }

    /// A frozen batch norm over `(c, …)` planes, then ReLU where asked.
    fn batch_norm(&self, x: &mut [f32], name: &str, c: usize, relu: bool) {
        let (g, b) = (
            self.t(&format!("{name}.weight")),
            self.t(&format!("{name}.bias")),
        );
        let (m, v) = (
            self.t(&format!("{name}.running_mean")),
            self.t(&format!("{name}.running_var")),
        );
        let plane = x.len() / c;
        for (ch, values) in x.chunks_exact_mut(plane).enumerate() {
            let scale = g[ch] / (v[ch] + NORM_EPS).sqrt();
            let shift = b[ch] - m[ch] * scale;
            for value in values {
                let y = *value * scale + shift;
                *value = if relu { y.max(0.0) } else { y };
            }
        }
    }

    fn feed_forward(&self, p: &str, x: &[f32], n: usize) -> Vec<f32> {
        let (d, ff) = (self.config.dim_model, self.config.dim_feedforward);
        let mut h = self.lin(x, n, &format!("{p}.linear1"), ff);
        let gelu = self.config.feedforward_activation == "gelu";
        for v in &mut h {
            *v = if gelu { gelu_erf(*v) } else { v.max(0.0) };
        }
        self.lin(&h, n, &format!("{p}.linear2"), d)
    }

    fn norm(&self, x: &mut [f32], name: &str) {
        let d = self.config.dim_model;
        layer_norm(
            x,
            self.t(&format!("{name}.weight")),
            self.t(&format!("{name}.bias")),
            d,
        );
    }

    fn encoder_layer(&self, p: &str, x: Vec<f32>, pos: &[f32], n: usize) -> Vec<f32> {
        let pre = self.config.pre_norm;
        let mut h = x.clone();
        if pre {
            self.norm(&mut h, &format!("{p}.norm1"));
        }
        let qk = add(&h, pos);
        let a = self.attention(&format!("{p}.self_attn"), &qk, n, &qk, &h, n);
        let mut x = add(&x, &a);
        let mut h = x.clone();
        if pre {
            self.norm(&mut h, &format!("{p}.norm2"));
        } else {
            self.norm(&mut x, &format!("{p}.norm1"));
            h.clone_from(&x);
        }
        let f = self.feed_forward(p, &h, n);
        let mut x = add(&x, &f);
        if !pre {
            self.norm(&mut x, &format!("{p}.norm2"));
        }
        x
    }

    #[allow(clippy::too_many_arguments)]
    fn decoder_layer(
        &self,
        p: &str,
        y: Vec<f32>,
        y_pos: &[f32],
        memory: &[f32],
        memory_pos: &[f32],
        q: usize,
        n: usize,
    ) -> Vec<f32> {
        let pre = self.config.pre_norm;
        let mut h = y.clone();
        if pre {
            self.norm(&mut h, &format!("{p}.norm1"));
        }
        let qk = add(&h, y_pos);
        let a = self.attention(&format!("{p}.self_attn"), &qk, q, &qk, &h, q);
        let mut y = add(&y, &a);
        let mut h = y.clone();
        if pre {
            self.norm(&mut h, &format!("{p}.norm2"));
        } else {
            self.norm(&mut y, &format!("{p}.norm1"));
            h.clone_from(&y);
        }
        let keys = add(memory, memory_pos);
        let a = self.attention(
            &format!("{p}.multihead_attn"),
            &add(&h, y_pos),
            q,
            &keys,
            memory,
            n,
        );
        let mut y = add(&y, &a);
        let mut h = y.clone();
        if pre {
            self.norm(&mut h, &format!("{p}.norm3"));
        } else {
            self.norm(&mut y, &format!("{p}.norm2"));
            h.clone_from(&y);
        }
        let f = self.feed_forward(p, &h, q);
        let mut y = add(&y, &f);
        if !pre {
            self.norm(&mut y, &format!("{p}.norm3"));
        }
        y
    }

    /// `nn.MultiheadAttention(query, key, value)` on `nq` query rows and `nk` key rows.
    fn attention(
        &self,
        p: &str,
        query: &[f32],
        nq: usize,
        key: &[f32],
        value: &[f32],
        nk: usize,
    ) -> Vec<f32> {
        let d = self.config.dim_model;
        let heads = self.config.n_heads;
        let hd = d / heads;
        let b = self.t(&format!("{p}.in_proj_bias"));
        let part = |x: &str| {
            let key = format!("{p}.in_proj_weight.{x}");
            self.wt.get(&key).map_or(&[][..], Vec::as_slice)
        };
        let qp = linear(query, nq, part("q"), &b[..d], d);
        let kp = linear(key, nk, part("k"), &b[d..2 * d], d);
        let vp = linear(value, nk, part("v"), &b[2 * d..], d);
        let scale = 1.0 / (hd as f32).sqrt();
        // Per head, on contiguous blocks: S = Q·Kᵀ, softmax, O = S·V.
        let (qh, kh, vh) = (
            split_heads(&qp, nq, heads, hd, false),
            split_heads(&kp, nk, heads, hd, false),
            split_heads(&vp, nk, heads, hd, false),
        );
        let mut oh = vec![0.0f32; nq * d];
        let mut scores = vec![0.0f32; nq * nk];
        for h in 0..heads {
            let (qs, ks) = (h * nq * hd, h * nk * hd);
            matmul(
                &mut scores,
                MatRef::rows(&qh[qs..qs + nq * hd], nq, hd),
                MatRef::rows(&kh[ks..ks + nk * hd], nk, hd).t(),
                false,
            );
            for row in scores.chunks_exact_mut(nk) {
                let max = row.iter().fold(f32::NEG_INFINITY, |m, v| m.max(*v * scale));
                let mut total = 0.0;
                for v in row.iter_mut() {
                    *v = (*v * scale - max).exp();
                    total += *v;
                }
                row.iter_mut().for_each(|v| *v /= total);
            }
            matmul(
                &mut oh[qs..qs + nq * hd],
                MatRef::rows(&scores, nq, nk),
                MatRef::rows(&vh[ks..ks + nk * hd], nk, hd),
                false,
            );
        }
        let out = split_heads(&oh, nq, heads, hd, true);
        self.lin(&out, nq, &format!("{p}.out_proj"), d)
    }
}

fn add(a: &[f32], b: &[f32]) -> Vec<f32> {
    a.iter().zip(b).map(|(x, y)| x + y).collect()
}

/// `x (n × k) · wt + b` for `wt` row-major `k × n_out` (a PyTorch weight transposed).
fn linear(x: &[f32], n: usize, wt: &[f32], b: &[f32], n_out: usize) -> Vec<f32> {
    let k = x.len() / n.max(1);
    let mut y: Vec<f32> = b.iter().copied().cycle().take(n * n_out).collect();
    matmul(
        &mut y,
        MatRef::rows(x, n, k),
        MatRef::rows(wt, k, n_out),
        true,
    );
    y
}

/// `rows × (heads·hd)` rows to head-major blocks `[heads][rows][hd]`, or back (`merge`).
fn split_heads(x: &[f32], rows: usize, heads: usize, hd: usize, merge: bool) -> Vec<f32> {
    let d = heads * hd;
    let mut out = vec![0.0f32; x.len()];
    for i in 0..rows {
        for h in 0..heads {
            let (row, blk) = (i * d + h * hd, (h * rows + i) * hd);
            if merge {
                out[row..row + hd].copy_from_slice(&x[blk..blk + hd]);
            } else {
                out[blk..blk + hd].copy_from_slice(&x[row..row + hd]);
            }
        }
    }
    out
}

/// A row-major `rows × cols` matrix transposed.
fn transpose(m: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut t = vec![0.0f32; m.len()];
    for r in 0..rows {
        for c in 0..cols {
            t[c * rows + r] = m[r * cols + c];
        }
    }
    t
}

/// Row-wise LayerNorm over the last `d` values.
fn layer_norm(x: &mut [f32], g: &[f32], b: &[f32], d: usize) {
    for row in x.chunks_exact_mut(d) {
        let mean = row.iter().sum::<f32>() / d as f32;
        let var = row.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / d as f32;
        let inv = 1.0 / (var + NORM_EPS).sqrt();
        for ((v, g), b) in row.iter_mut().zip(g).zip(b) {
            *v = (*v - mean) * inv * g + b;
        }
    }
}

/// GELU with the exact error function (PyTorch's default).
fn gelu_erf(x: f32) -> f32 {
    0.5 * x * (1.0 + erf(x / std::f32::consts::SQRT_2))
}

/// The error function in f64: its Maclaurin series below 2.5, the asymptotic series of
/// `erfc` above (both far below f32's resolution there).
fn erf(x: f32) -> f32 {
    erf_f64(f64::from(x)) as f32
}

fn erf_f64(x: f64) -> f64 {
    let ax = x.abs();
    let r = if ax < 2.5 {
        let mut sum = ax;
        let mut term = ax;
        let x2 = ax * ax;
        for n in 1..60 {
            term *= -x2 / n as f64;
            sum += term / (2 * n + 1) as f64;
        }
        sum * 2.0 / std::f64::consts::PI.sqrt()
    } else {
        let x2 = ax * ax;
        let mut tail = 1.0;
        let mut term = 1.0;
        for n in 1..6 {
            term *= -((2 * n - 1) as f64) / (2.0 * x2);
            tail += term;
        }
        1.0 - (-x2).exp() / (ax * std::f64::consts::PI.sqrt()) * tail
    };
    r.copysign(x)
}

/// A convolution without bias, NCHW, square kernel: `(y, h_out, w_out)`.
#[allow(clippy::too_many_arguments)]
fn conv(
    x: &[f32],
    c_in: usize,
    h: usize,
    w: usize,
    weight: &[f32],
    c_out: usize,
    k: usize,
    stride: usize,
    pad: usize,
) -> (Vec<f32>, usize, usize) {
    let g = PatchGeom {
        c: c_in,
        n: 1,
        h,
        w,
        k,
        stride,
        pad,
    };
    let (ho, wo) = g.out();
    let patch = g.patch();
    // Output rows in blocks whose patch matrix stays small (about 1 MB), each block's
    // product copied into its columns of y (c_out × positions).
    let block = (256 * 1024 / (patch * wo).max(1)).clamp(1, ho.max(1));
    let mut cols = vec![0.0f32; patch * block * wo];
    let mut part = vec![0.0f32; c_out * block * wo];
    let mut y = vec![0.0f32; c_out * ho * wo];
    for oy in (0..ho).step_by(block) {
        let rows = oy..(oy + block).min(ho);
        let cells = rows.len() * wo;
        im2col_rows(x, &mut cols[..patch * cells], &g, rows);
        matmul(
            &mut part[..c_out * cells],
            MatRef::rows(weight, c_out, patch),
            MatRef::rows(&cols[..patch * cells], patch, cells),
            false,
        );
        for ch in 0..c_out {
            y[ch * ho * wo + oy * wo..][..cells].copy_from_slice(&part[ch * cells..][..cells]);
        }
    }
    (y, ho, wo)
}

/// 3×3 max pooling, stride 2, padding 1 (ResNet's stem).
fn max_pool(x: &[f32], c: usize, h: usize, w: usize) -> (Vec<f32>, usize, usize) {
    let (ho, wo) = ((h + 2 - 3) / 2 + 1, (w + 2 - 3) / 2 + 1);
    let mut y = vec![f32::NEG_INFINITY; c * ho * wo];
    for ch in 0..c {
        for oy in 0..ho {
            for ox in 0..wo {
                let mut m = f32::NEG_INFINITY;
                for ky in 0..3 {
                    for kx in 0..3 {
                        let (iy, ix) = ((oy * 2 + ky) as isize - 1, (ox * 2 + kx) as isize - 1);
                        if iy >= 0 && ix >= 0 && (iy as usize) < h && (ix as usize) < w {
                            m = m.max(x[(ch * h + iy as usize) * w + ix as usize]);
                        }
                    }
                }
                y[(ch * ho + oy) * wo + ox] = m;
            }
        }
    }
    (y, ho, wo)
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
