//! ACT's training graph on the tape, as LeRobot's `ACT.forward` computes it: the ResNet's
//! feature map projected to tokens with the 2-D sine positions, the CVAE encoder over
//! `[CLS, state, action chunk]` (padded actions masked) giving the latent in training, the
//! transformer encoder over `[latent, state, image cells]`, the decoder over zero queries,
//! and the action head. Post-norm layers, ReLU feed-forward. The loss is LeRobot's: L1 over
//! the chunk with padded steps weighted 0, plus β·KL.

use rand_chacha::ChaCha8Rng;

use crate::ops::attention::AttnShape;
use crate::ops::conv::Map;
use crate::params::ParamSet;
use crate::spec::{ActSpec, normal};
use crate::tape::{Id, Tape};
use pfp_act::sine_2d;

#[path = "model_backbone.rs"]
mod backbone;

pub use backbone::calibrate_batch_norms;

/// One batch, normalised as the checkpoint's processors normalise.
#[derive(Debug, Clone, Default)]
pub struct Batch {
    pub n: usize,
    /// `(3, n, H, W)`.
    pub images: Vec<f32>,
    /// `n × state_dim`.
    pub state: Vec<f32>,
    /// `n × chunk × action_dim` (training only).
    pub actions: Vec<f32>,
    /// `n × chunk`: past the episode's end.
    pub pad: Vec<bool>,
}

/// The recorded outputs.
#[derive(Debug, Clone, Copy)]
pub struct Outputs {
    /// `n × chunk × action_dim`, normalised.
    pub actions: Id,
    /// L1 + β·KL, the L1 and the KL (training only).
    pub loss: Option<(Id, Id, Id)>,
    /// The CVAE encoder's `[μ, log σ²]` per sample (training only).
    pub latent_params: Option<Id>,
}

/// A training (`rng` given: dropout and the CVAE's sample) or inference pass.
pub struct Graph<'a, 'r> {
    pub spec: &'a ActSpec,
    pub p: &'a ParamSet,
    pub tape: Tape<'a>,
    rng: Option<&'r mut ChaCha8Rng>,
    /// In training, the CVAE's latent is drawn (`false`: its mean, for comparisons).
    sample_latent: bool,
}

impl<'a, 'r> Graph<'a, 'r> {
    pub fn new(spec: &'a ActSpec, p: &'a ParamSet, rng: Option<&'r mut ChaCha8Rng>) -> Self {
        Self {
            spec,
            p,
            tape: Tape::new(),
            rng,
            sample_latent: true,
        }
    }

    /// The same pass with the CVAE's latent at its mean (ε = 0): deterministic where the
    /// dropout is 0.
    pub fn mean_latent(mut self) -> Self {
        self.sample_latent = false;
        self
    }

    fn w(&mut self, name: &str) -> Id {
        self.p.node(&mut self.tape, name)
    }

    fn dropout(&mut self, x: Id) -> Id {
        let p = self.spec.dropout;
        match self.rng.as_deref_mut() {
            Some(rng) => self.tape.dropout(x, p, rng),
            None => x,
        }
    }

    fn linear(&mut self, x: Id, rows: usize, name: &str, n_out: usize) -> Id {
        let (w, b) = (
            self.w(&format!("{name}.weight")),
            self.w(&format!("{name}.bias")),
        );
        self.tape.linear(x, rows, w, Some(b), n_out)
    }

    fn norm(&mut self, x: Id, name: &str) -> Id {
        let (g, b) = (
            self.w(&format!("{name}.weight")),
            self.w(&format!("{name}.bias")),
        );
        self.tape.layer_norm(x, g, b, self.spec.dim_model)
    }

    /// `nn.MultiheadAttention` over `n` samples: `nq` query rows, `nk` key / value rows.
    fn mha(
        &mut self,
        name: &str,
        (q, k, v): (Id, Id, Id),
        n: usize,
        (nq, nk): (usize, usize),
        key_pad: Option<&[bool]>,
    ) -> Id {
        let d = self.spec.dim_model;
        let w = format!("{name}.in_proj_weight");
        let b = format!("{name}.in_proj_bias");
        let mut proj = |x: Id, rows: usize, i: usize| {
            let wi = self
                .p
                .node_part(&mut self.tape, &w, i * d * d..(i + 1) * d * d);
            let bi = self.p.node_part(&mut self.tape, &b, i * d..(i + 1) * d);
            self.tape.linear(x, rows, wi, Some(bi), d)
        };
        let (qp, kp, vp) = (proj(q, n * nq, 0), proj(k, n * nk, 1), proj(v, n * nk, 2));
        let shape = AttnShape {
            n,
            nq,
            nk,
            d,
            heads: self.spec.n_heads,
        };
        let p = self.spec.dropout;
        let y = match self.rng.as_deref_mut() {
            Some(rng) => self.tape.attention((qp, kp, vp), shape, key_pad, p, rng),
            None => {
                let mut unused = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
                self.tape
                    .attention((qp, kp, vp), shape, key_pad, 0.0, &mut unused)
            }
        };
        self.linear(y, n * nq, &format!("{name}.out_proj"), d)
    }

    fn feed_forward(&mut self, l: &str, x: Id, rows: usize) -> Id {
        let h = self.linear(x, rows, &format!("{l}.linear1"), self.spec.dim_feedforward);
        let h = self.tape.relu(h);
        let h = self.dropout(h);
        self.linear(h, rows, &format!("{l}.linear2"), self.spec.dim_model)
    }

    /// A post-norm encoder layer; `pos` (one sample's `t` rows) is added to queries and keys.
    fn encoder_layer(
        &mut self,
        l: &str,
        x: Id,
        pos: Id,
        (n, t): (usize, usize),
        key_pad: Option<&[bool]>,
    ) -> Id {
        let qk = self.tape.add_tiled(x, pos);
        let a = self.mha(&format!("{l}.self_attn"), (qk, qk, x), n, (t, t), key_pad);
        let a = self.dropout(a);
        let x = self.tape.add(x, a);
        let x = self.norm(x, &format!("{l}.norm1"));
        let f = self.feed_forward(l, x, n * t);
        let f = self.dropout(f);
        let x = self.tape.add(x, f);
        self.norm(x, &format!("{l}.norm2"))
    }

    #[allow(clippy::too_many_arguments)]
    fn decoder_layer(
        &mut self,
        l: &str,
        y: Id,
        y_pos: Id,
        memory: Id,
        memory_keys: Id,
        (n, q, t): (usize, usize, usize),
    ) -> Id {
        let qk = self.tape.add_tiled(y, y_pos);
        let a = self.mha(&format!("{l}.self_attn"), (qk, qk, y), n, (q, q), None);
        let a = self.dropout(a);
        let y = self.tape.add(y, a);
        let y = self.norm(y, &format!("{l}.norm1"));
        let query = self.tape.add_tiled(y, y_pos);
        let a = self.mha(
            &format!("{l}.multihead_attn"),
            (query, memory_keys, memory),
            n,
            (q, t),
            None,
        );
        let a = self.dropout(a);
        let y = self.tape.add(y, a);
        let y = self.norm(y, &format!("{l}.norm2"));
        let f = self.feed_forward(l, y, n * q);
        let f = self.dropout(f);
        let y = self.tape.add(y, f);
        self.norm(y, &format!("{l}.norm3"))
    }

    /// Records the whole pass; the loss where the graph trains.
    pub fn forward(&mut self, batch: &Batch) -> Outputs {
        self.forward_calibrating(batch, &mut |_, _, _| {})
    }

    pub(crate) fn forward_calibrating(
        &mut self,
        batch: &Batch,
        calibrate: &mut dyn FnMut(&str, &[f32], Map),
    ) -> Outputs {
        let s = self.spec;
        let (n, d, k, l) = (batch.n, s.dim_model, s.chunk_size, s.latent_dim);
        let m = "model";
        // The CVAE encoder, in training.
        let mut vae = None;
        let latent = if self.rng.is_some() {
            let zeros = self.tape.constant(vec![0.0; n * d]);
            let cls_w = self.w(&format!("{m}.vae_encoder_cls_embed.weight"));
            let cls = self.tape.add_tiled(zeros, cls_w);
            let state = self.tape.constant(batch.state.clone());
            let st = self.linear(
                state,
                n,
                &format!("{m}.vae_encoder_robot_state_input_proj"),
                d,
            );
            let actions = self.tape.constant(batch.actions.clone());
            let at = self.linear(
                actions,
                n * k,
                &format!("{m}.vae_encoder_action_input_proj"),
                d,
            );
            let mut x = self.tape.concat_tokens(&[(cls, 1), (st, 1), (at, k)], n, d);
            let pos = self.w(&format!("{m}.vae_encoder_pos_enc"));
            let mut pad = Vec::with_capacity(n * (k + 2));
            for b in 0..n {
                pad.extend([false, false]);
                pad.extend_from_slice(&batch.pad[b * k..(b + 1) * k]);
            }
            for i in 0..s.n_vae_encoder_layers {
                x = self.encoder_layer(
                    &format!("{m}.vae_encoder.layers.{i}"),
                    x,
                    pos,
                    (n, k + 2),
                    Some(&pad),
                );
            }
            let cls_out = self.tape.take_token(x, k + 2, 0, d);
            let params = self.linear(
                cls_out,
                n,
                &format!("{m}.vae_encoder_latent_output_proj"),
                2 * l,
            );
            let eps = match self.rng.as_deref_mut() {
                Some(r) if self.sample_latent => (0..n * l).map(|_| normal(r)).collect(),
                _ => vec![0.0; n * l],
            };
            vae = Some(params);
            self.tape.reparam(params, l, eps)
        } else {
            self.tape.constant(vec![0.0; n * l])
        };
        // Encoder tokens: latent, state, image cells.
        let lat = self.linear(latent, n, &format!("{m}.encoder_latent_input_proj"), d);
        let state = self.tape.constant(batch.state.clone());
        let st = self.linear(state, n, &format!("{m}.encoder_robot_state_input_proj"), d);
        let images = self.tape.constant(batch.images.clone());
        let (feat, fm) = self.backbone(images, n, calibrate);
        let cells = fm.h * fm.w;
        let rows = self.tape.to_rows(feat, fm);
        let proj_w = self.w(&format!("{m}.encoder_img_feat_input_proj.weight"));
        let proj_b = self.w(&format!("{m}.encoder_img_feat_input_proj.bias"));
        let img = self.tape.linear(rows, n * cells, proj_w, Some(proj_b), d);
        let t = cells + 2;
        let mut x = self
            .tape
            .concat_tokens(&[(lat, 1), (st, 1), (img, cells)], n, d);
        let pos_1d = self.w(&format!("{m}.encoder_1d_feature_pos_embed.weight"));
        let sine = self.tape.constant(sine_2d(fm.h, fm.w, d));
        let pos = self.tape.concat_tokens(&[(pos_1d, 2), (sine, cells)], 1, d);
        for i in 0..s.n_encoder_layers {
            x = self.encoder_layer(&format!("{m}.encoder.layers.{i}"), x, pos, (n, t), None);
        }
        let keys = self.tape.add_tiled(x, pos);
        let mut y = self.tape.constant(vec![0.0; n * k * d]);
        let dec_pos = self.w(&format!("{m}.decoder_pos_embed.weight"));
        for i in 0..s.n_decoder_layers {
            y = self.decoder_layer(
                &format!("{m}.decoder.layers.{i}"),
                y,
                dec_pos,
                x,
                keys,
                (n, k, t),
            );
        }
        let y = self.norm(y, &format!("{m}.decoder.norm"));
        let actions = self.linear(y, n * k, &format!("{m}.action_head"), s.action_dim);
        let loss = vae.map(|params| {
            let weight: Vec<f32> = batch
                .pad
                .iter()
                .flat_map(|&p| std::iter::repeat_n(if p { 0.0 } else { 1.0 }, s.action_dim))
                .collect();
            let l1 = self.tape.l1(actions, batch.actions.clone(), weight);
            let kl = self.tape.kl(params, l);
            let scaled = self.tape.scale(kl, s.kl_weight);
            (self.tape.add(l1, scaled), l1, kl)
        });
        Outputs {
            actions,
            loss,
            latent_params: vae,
        }
    }
}
