//! The sizes of an ACT to train, and its state dict: every tensor LeRobot's `ACTPolicy`
//! saves, by name and shape, with PyTorch's and LeRobot's initialisation.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::params::ParamSet;

/// What is trained: one camera, a robot state, an action, and the network's sizes.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActSpec {
    /// The camera's `[height, width]`.
    pub image: [usize; 2],
    pub state_dim: usize,
    pub action_dim: usize,
    pub chunk_size: usize,
    /// Blocks per ResNet stage: `[2, 2, 2, 2]` is ResNet-18, `[3, 4, 6, 3]` ResNet-34.
    pub backbone_blocks: [usize; 4],
    pub dim_model: usize,
    pub n_heads: usize,
    pub dim_feedforward: usize,
    pub n_encoder_layers: usize,
    pub n_decoder_layers: usize,
    pub n_vae_encoder_layers: usize,
    pub latent_dim: usize,
    pub dropout: f32,
    pub kl_weight: f32,
}

impl ActSpec {
    /// LeRobot's ACT defaults (ResNet-18, dim 512, 8 heads, feed-forward 3200, 4 + 1 layers,
    /// latent 32, dropout 0.1, β = 10) with chunks of `chunk_size`.
    pub fn lerobot_default(
        image: [usize; 2],
        state_dim: usize,
        action_dim: usize,
        chunk_size: usize,
    ) -> Self {
        Self {
            image,
            state_dim,
            action_dim,
            chunk_size,
            backbone_blocks: [2, 2, 2, 2],
            dim_model: 512,
            n_heads: 8,
            dim_feedforward: 3200,
            n_encoder_layers: 4,
            n_decoder_layers: 1,
            n_vae_encoder_layers: 4,
            latent_dim: 32,
            dropout: 0.1,
            kl_weight: 10.0,
        }
    }

    /// The backbone's name in LeRobot's configuration.
    pub fn backbone_name(&self) -> Option<&'static str> {
        match self.backbone_blocks {
            [2, 2, 2, 2] => Some("resnet18"),
            [3, 4, 6, 3] => Some("resnet34"),
            _ => None,
        }
    }

    /// The feature map's cells (the backbone divides each side by 32, rounding up).
    pub fn cells(&self) -> usize {
        let side = |s: usize| {
            let mut s = (s + 2 * 3 - 7) / 2 + 1; // conv1 7×7 / 2
            s = (s + 2 - 3) / 2 + 1; // max pool 3×3 / 2
            for _ in 0..3 {
                s = (s + 2 - 3) / 2 + 1; // each later stage's first 3×3 / 2
            }
            s
        };
        side(self.image[0]) * side(self.image[1])
    }

    /// Every tensor of the state dict, zero (see [`init`]).
    pub fn param_set(&self) -> ParamSet {
        let mut p = ParamSet::default();
        let (d, ff) = (self.dim_model, self.dim_feedforward);
        let b = "model.backbone";
        p.add(format!("{b}.conv1.weight"), &[64, 3, 7, 7], true);
        batch_norm(&mut p, &format!("{b}.bn1"), 64);
        let mut c_in = 64;
        for (stage, &blocks) in self.backbone_blocks.iter().enumerate() {
            let c = 64 << stage;
            for k in 0..blocks {
                let block = format!("{b}.layer{}.{k}", stage + 1);
                let first_in = if k == 0 { c_in } else { c };
                p.add(format!("{block}.conv1.weight"), &[c, first_in, 3, 3], true);
                batch_norm(&mut p, &format!("{block}.bn1"), c);
                p.add(format!("{block}.conv2.weight"), &[c, c, 3, 3], true);
                batch_norm(&mut p, &format!("{block}.bn2"), c);
                if k == 0 && stage > 0 {
                    p.add(
                        format!("{block}.downsample.0.weight"),
                        &[c, c_in, 1, 1],
                        true,
                    );
                    batch_norm(&mut p, &format!("{block}.downsample.1"), c);
                }
            }
            c_in = c;
        }
        // The CVAE encoder.
        let m = "model";
        p.add(format!("{m}.vae_encoder_cls_embed.weight"), &[1, d], true);
        linear(
            &mut p,
            &format!("{m}.vae_encoder_robot_state_input_proj"),
            d,
            self.state_dim,
        );
        linear(
            &mut p,
            &format!("{m}.vae_encoder_action_input_proj"),
            d,
            self.action_dim,
        );
        linear(
            &mut p,
            &format!("{m}.vae_encoder_latent_output_proj"),
            2 * self.latent_dim,
            d,
        );
        p.add(
            format!("{m}.vae_encoder_pos_enc"),
            &[1, 2 + self.chunk_size, d],
            false,
        );
        for i in 0..self.n_vae_encoder_layers {
            encoder_layer(&mut p, &format!("{m}.vae_encoder.layers.{i}"), d, ff);
        }
        // The transformer.
        p.add(
            format!("{m}.encoder_img_feat_input_proj.weight"),
            &[d, c_in, 1, 1],
            true,
        );
        p.add(format!("{m}.encoder_img_feat_input_proj.bias"), &[d], true);
        linear(
            &mut p,
            &format!("{m}.encoder_robot_state_input_proj"),
            d,
            self.state_dim,
        );
        linear(
            &mut p,
            &format!("{m}.encoder_latent_input_proj"),
            d,
            self.latent_dim,
        );
        p.add(
            format!("{m}.encoder_1d_feature_pos_embed.weight"),
            &[2, d],
            true,
        );
        for i in 0..self.n_encoder_layers {
            encoder_layer(&mut p, &format!("{m}.encoder.layers.{i}"), d, ff);
        }
        for i in 0..self.n_decoder_layers {
            let l = format!("{m}.decoder.layers.{i}");
            attention(&mut p, &format!("{l}.self_attn"), d);
            attention(&mut p, &format!("{l}.multihead_attn"), d);
            linear(&mut p, &format!("{l}.linear1"), ff, d);
            linear(&mut p, &format!("{l}.linear2"), d, ff);
            for n in ["norm1", "norm2", "norm3"] {
                norm(&mut p, &format!("{l}.{n}"), d);
            }
        }
        norm(&mut p, &format!("{m}.decoder.norm"), d);
        p.add(
            format!("{m}.decoder_pos_embed.weight"),
            &[self.chunk_size, d],
            true,
        );
        linear(&mut p, &format!("{m}.action_head"), self.action_dim, d);
        p
    }
}

fn linear(p: &mut ParamSet, name: &str, n_out: usize, n_in: usize) {
    p.add(format!("{name}.weight"), &[n_out, n_in], true);
    p.add(format!("{name}.bias"), &[n_out], true);
}

fn norm(p: &mut ParamSet, name: &str, d: usize) {
    p.add(format!("{name}.weight"), &[d], true);
    p.add(format!("{name}.bias"), &[d], true);
}

/// torchvision's `FrozenBatchNorm2d`: four buffers.
fn batch_norm(p: &mut ParamSet, name: &str, c: usize) {
    for s in ["weight", "bias", "running_mean", "running_var"] {
        p.add(format!("{name}.{s}"), &[c], false);
    }
}

fn attention(p: &mut ParamSet, name: &str, d: usize) {
    p.add(format!("{name}.in_proj_weight"), &[3 * d, d], true);
    p.add(format!("{name}.in_proj_bias"), &[3 * d], true);
    linear(p, &format!("{name}.out_proj"), d, d);
}

fn encoder_layer(p: &mut ParamSet, l: &str, d: usize, ff: usize) {
    attention(p, &format!("{l}.self_attn"), d);
    linear(p, &format!("{l}.linear1"), ff, d);
    linear(p, &format!("{l}.linear2"), d, ff);
    norm(p, &format!("{l}.norm1"), d);
    norm(p, &format!("{l}.norm2"), d);
}

/// A standard normal draw (Box–Muller).
pub(crate) fn normal(rng: &mut ChaCha8Rng) -> f32 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random();
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

/// LeRobot's 1-D sine table: position `p`, channel `j` is `sin` (even `j`) or `cos` (odd)
/// of `p / 10000^(2⌊j/2⌋/d)`.
pub fn sine_1d(positions: usize, d: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; positions * d];
    for p in 0..positions {
        for j in 0..d {
            let angle = p as f64 / 10000f64.powf((2 * (j / 2)) as f64 / d as f64);
            out[p * d + j] = if j % 2 == 0 { angle.sin() } else { angle.cos() } as f32;
        }
    }
    out
}

/// Fills `p` as PyTorch and LeRobot initialise a fresh `ACTPolicy`:
/// - ResNet convolutions: Kaiming normal, fan out (torchvision); frozen batch norms the
///   identity (weight 1, bias 0, mean 0, variance 1) until [`crate::model`] calibrates them;
/// - linear layers and the 1×1 projection: uniform in `±1/√fan_in`, bias too (PyTorch);
/// - embeddings: standard normal (PyTorch);
/// - every matrix of the transformer's encoder and decoder: Xavier uniform, and the
///   attention's packed input bias and output bias zero (LeRobot's `_reset_parameters` and
///   `nn.MultiheadAttention`); layer norms weight 1, bias 0;
/// - the CVAE encoder's position table: [`sine_1d`].
pub fn init(p: &mut ParamSet, seed: u64) {
    let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
    let entries = p.entries.clone();
    for e in &entries {
        let v = &mut p.data[e.range.clone()];
        let name = e.name.as_str();
        let fan_in: usize = e.shape[1..].iter().product::<usize>().max(1);
        let in_transformer =
            name.starts_with("model.encoder.") || name.starts_with("model.decoder.");
        if name.ends_with("running_var") {
            v.fill(1.0);
        } else if name.contains("backbone") && e.shape.len() == 1 {
            // Other frozen batch-norm tensors.
            v.fill(if name.ends_with(".weight") { 1.0 } else { 0.0 });
        } else if name.contains("backbone") {
            let fan_out = e.shape[0] * e.shape[2] * e.shape[3];
            let std = (2.0 / fan_out as f32).sqrt();
            v.iter_mut().for_each(|x| *x = normal(&mut rng) * std);
        } else if name.ends_with("vae_encoder_pos_enc") {
            v.copy_from_slice(&sine_1d(e.shape[1], e.shape[2]));
        } else if name.contains("norm") && !name.contains("proj") {
            v.fill(if name.ends_with(".weight") { 1.0 } else { 0.0 });
        } else if name.ends_with("embed.weight") {
            v.iter_mut().for_each(|x| *x = normal(&mut rng));
        } else if name.ends_with("in_proj_bias") || name.ends_with("out_proj.bias") {
            v.fill(0.0);
        } else if in_transformer && e.shape.len() > 1 || name.ends_with("in_proj_weight") {
            let bound = (6.0 / (e.shape[0] + e.shape[1]) as f32).sqrt();
            v.iter_mut()
                .for_each(|x| *x = rng.random_range(-bound..bound));
        } else {
            // PyTorch's Linear / Conv2d default, weight and bias: ±1/√fan_in of the layer.
            let fan = if e.shape.len() == 1 {
                let w = name.trim_end_matches(".bias").to_owned() + ".weight";
                p_fan_in(&entries, &w)
            } else {
                fan_in
            };
            let bound = 1.0 / (fan as f32).sqrt();
            v.iter_mut()
                .for_each(|x| *x = rng.random_range(-bound..bound));
        }
    }
}

fn p_fan_in(entries: &[crate::params::Entry], weight: &str) -> usize {
    entries
        .iter()
        .find(|e| e.name == weight)
        .map_or(1, |e| e.shape[1..].iter().product::<usize>().max(1))
}
