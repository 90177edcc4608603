//! The fp32 ONNX graph of an ACT checkpoint ([`pfp_act::ActNet`]'s inference pass, batch 1):
//! each camera (`uint8 [1, H, W, 3]`, named by its feature key) normalised and through the
//! ResNet (frozen batch norms folded into the convolutions), projected to tokens; the state
//! (`float [1, S]`, real units) normalised and projected; the latent token at zero; the
//! transformer encoder and decoder (post- or pre-norm, as the checkpoint says); the action
//! head and the action's statistics, to `action` (`float [chunk, A]`, real units).

use pfp_act::{ActNet, FeatureKind};

use crate::builder::{Dim, GraphBuilder, attr_int};
use crate::error::OnnxError;
use crate::export::{IR_VERSION, OPSET, PRODUCER};
use crate::pb::{
    AttributeProto, ModelProto, OperatorSetIdProto, StringStringEntryProto, data_type,
};

/// Graph output: the action chunk, `float [chunk, A]`.
pub const ACT_ACTIONS: &str = "action";
/// Metadata key saying the graph is an ACT (its value: the chunk size).
pub const ACT_KEY: &str = "pfp.act.chunk_size";

const EPS: f32 = 1e-5;

#[path = "act_camera.rs"]
mod camera;

#[path = "act_transformer.rs"]
mod transformer;

struct G<'n> {
    b: GraphBuilder,
    net: &'n ActNet,
    next: usize,
}

fn attr_float(name: &str, v: f32) -> AttributeProto {
    AttributeProto {
        name: Some(name.into()),
        r#type: Some(crate::pb::attribute_type::FLOAT),
        f: Some(v),
        ..Default::default()
    }
}

impl G<'_> {
    fn name(&mut self, what: &str) -> String {
        self.next += 1;
        format!("{what}_{}", self.next)
    }

    fn w(&self, name: &str) -> Result<&[f32], OnnxError> {
        self.net
            .weight(name)
            .ok_or_else(|| OnnxError::Invalid(format!("the checkpoint lacks `{name}`")))
    }

    fn constant(&mut self, what: &str, dims: &[i64], data: &[f32]) -> String {
        let n = self.name(what);
        self.b.f32(&n, dims, data)
    }

    fn shape(&mut self, dims: &[i64]) -> String {
        let n = self.name("shape");
        self.b.i64(&n, &[dims.len() as i64], dims)
    }

    fn op(&mut self, op: &str, inputs: &[&str], attrs: Vec<AttributeProto>) -> String {
        let out = self.name(&op.to_lowercase());
        self.b.op(op, inputs, &out, attrs)
    }

    /// `x (rows × k) · wᵀ + b` for PyTorch's `w [n_out, k]`.
    fn linear(&mut self, x: &str, prefix: &str, n_out: usize) -> Result<String, OnnxError> {
        let (w, b) = (
            self.w(&format!("{prefix}.weight"))?,
            self.w(&format!("{prefix}.bias"))?,
        );
        let (w, b) = (w.to_vec(), b.to_vec());
        self.linear_with(x, &w, &b, n_out)
    }

    fn linear_with(
        &mut self,
        x: &str,
        w: &[f32],
        b: &[f32],
        n_out: usize,
    ) -> Result<String, OnnxError> {
        let k = w.len() / n_out;
        let mut wt = vec![0.0f32; w.len()];
        for o in 0..n_out {
            for i in 0..k {
                wt[i * n_out + o] = w[o * k + i];
            }
        }
        let wt = self.constant("w", &[k as i64, n_out as i64], &wt);
        let bias = self.constant("b", &[n_out as i64], b);
        let y = self.op("MatMul", &[x, &wt], vec![]);
        Ok(self.op("Add", &[&y, &bias], vec![]))
    }

    fn layer_norm(&mut self, x: &str, prefix: &str) -> Result<String, OnnxError> {
        let d = self.net.config().dim_model as i64;
        let g = self.w(&format!("{prefix}.weight"))?.to_vec();
        let b = self.w(&format!("{prefix}.bias"))?.to_vec();
        let (g, b) = (
            self.constant("ln_g", &[d], &g),
            self.constant("ln_b", &[d], &b),
        );
        Ok(self.op(
            "LayerNormalization",
            &[x, &g, &b],
            vec![attr_int("axis", -1), attr_float("epsilon", EPS)],
        ))
    }
}

/// The ONNX model of `net` (batch 1, fp32).
pub fn export_act(net: &ActNet) -> Result<ModelProto, OnnxError> {
    let c = net.config().clone();
    let d = c.dim_model;
    let mut g = G {
        b: GraphBuilder::new("act"),
        net,
        next: 0,
    };
    // Tokens: latent (zero: its projection's bias), robot state, environment state, cameras.
    let latent = g.w("model.encoder_latent_input_proj.bias")?.to_vec();
    let mut tokens = vec![g.constant("latent_token", &[1, d as i64], &latent)];
    let pos_1d = g.w("model.encoder_1d_feature_pos_embed.weight")?.to_vec();
    let mut pos: Vec<f32> = Vec::new();
    let mut k1 = 1;
    for (feature, proj) in [
        (&c.state, "model.encoder_robot_state_input_proj"),
        (&c.env_state, "model.encoder_env_state_input_proj"),
    ] {
        let Some(f) = feature else { continue };
        let n = f.channels();
        let (scale, shift) = net
            .input_norm(&f.key)
            .map(|(a, b)| (a.to_vec(), b.to_vec()))
            .ok_or_else(|| OnnxError::Invalid(format!("no statistics for `{}`", f.key)))?;
        g.b.input(
            &f.key,
            data_type::FLOAT,
            &[Dim::Fixed(1), Dim::Fixed(n as i64)],
        );
        let (s, t) = (
            g.constant("state_scale", &[n as i64], &scale),
            g.constant("state_shift", &[n as i64], &shift),
        );
        let x = g.op("Mul", &[f.key.as_str(), &s], vec![]);
        let x = g.op("Add", &[&x, &t], vec![]);
        tokens.push(g.linear(&x, proj, d)?);
        k1 += 1;
    }
    pos.extend_from_slice(&pos_1d[..k1 * d]);
    for f in c.images.iter().filter(|f| f.kind == FeatureKind::Visual) {
        let (t, fh, fw) = g.camera(&f.key, [f.shape[1], f.shape[2]])?;
        tokens.push(t);
        pos.extend(pfp_act::sine_2d(fh, fw, d));
    }
    let n = pos.len() / d;
    let refs: Vec<&str> = tokens.iter().map(String::as_str).collect();
    let mut x = g.op("Concat", &refs, vec![attr_int("axis", 0)]);
    let pos = g.constant("pos", &[n as i64, d as i64], &pos);
    for i in 0..c.n_encoder_layers {
        x = g.encoder_layer(&format!("model.encoder.layers.{i}"), &x, &pos, n)?;
    }
    if c.pre_norm {
        x = g.layer_norm(&x, "model.encoder.norm")?;
    }
    let q = c.chunk_size;
    let dec_pos = g.w("model.decoder_pos_embed.weight")?.to_vec();
    let dec_pos = g.constant("decoder_pos", &[q as i64, d as i64], &dec_pos);
    let keys = g.op("Add", &[&x, &pos], vec![]);
    let mut y = g.constant("decoder_in", &[q as i64, d as i64], &vec![0.0; q * d]);
    for i in 0..c.n_decoder_layers {
        y = g.decoder_layer(
            &format!("model.decoder.layers.{i}"),
            &y,
            &dec_pos,
            &x,
            &keys,
            (q, n),
        )?;
    }
    let y = g.layer_norm(&y, "model.decoder.norm")?;
    let a_dim = c.action.channels();
    let out = g.linear(&y, "model.action_head", a_dim)?;
    let (scale, shift) = net.action_norm();
    let (scale, shift) = (scale.to_vec(), shift.to_vec());
    let s = g.constant("action_scale", &[a_dim as i64], &scale);
    let t = g.constant("action_shift", &[a_dim as i64], &shift);
    let out = g.op("Mul", &[&out, &s], vec![]);
    g.b.op("Add", &[&out, &t], ACT_ACTIONS, vec![]);
    g.b.output(
        ACT_ACTIONS,
        data_type::FLOAT,
        &[Dim::Fixed(q as i64), Dim::Fixed(a_dim as i64)],
    );
    Ok(ModelProto {
        ir_version: Some(IR_VERSION),
        opset_import: vec![OperatorSetIdProto {
            domain: Some(String::new()),
            version: Some(OPSET),
        }],
        producer_name: Some(PRODUCER.into()),
        graph: Some(g.b.finish()),
        metadata_props: vec![StringStringEntryProto {
            key: Some(ACT_KEY.into()),
            value: Some(q.to_string()),
        }],
        ..Default::default()
    })
}
