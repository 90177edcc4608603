//! The fp32 ONNX graph of an ACT checkpoint ([`pfp_act::ActNet`]'s inference pass, batch 1):
//! each camera (`uint8 [1, H, W, 3]`, named by its feature key) normalised and through the
//! ResNet (frozen batch norms folded into the convolutions), projected to tokens; the state
//! (`float [1, S]`, real units) normalised and projected; the latent token at zero; the
//! transformer encoder and decoder (post- or pre-norm, as the checkpoint says); the action
//! head and the action's statistics, to `action` (`float [chunk, A]`, real units).

use pfp_act::{ActNet, FeatureKind};

use crate::builder::{Dim, GraphBuilder, attr_int, attr_ints};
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

    /// A convolution without bias followed by its frozen batch norm, folded; ReLU where asked.
    fn conv_bn(
        &mut self,
        x: &str,
        conv: &str,
        bn: &str,
        (c_out, c_in, k): (usize, usize, usize),
        (stride, pad): (i64, i64),
        relu: bool,
    ) -> Result<String, OnnxError> {
        let w = self.w(&format!("{conv}.weight"))?.to_vec();
        let get = |s: &str| self.w(&format!("{bn}.{s}")).map(<[f32]>::to_vec);
        let (g, b, m, v) = (
            get("weight")?,
            get("bias")?,
            get("running_mean")?,
            get("running_var")?,
        );
        let per = c_in * k * k;
        let mut folded = w;
        let mut bias = vec![0.0f32; c_out];
        for o in 0..c_out {
            let s = g[o] / (v[o] + EPS).sqrt();
            folded[o * per..(o + 1) * per]
                .iter_mut()
                .for_each(|x| *x *= s);
            bias[o] = b[o] - m[o] * s;
        }
        let dims = [c_out as i64, c_in as i64, k as i64, k as i64];
        let (w, bias) = (
            self.constant("conv_w", &dims, &folded),
            self.constant("conv_b", &[c_out as i64], &bias),
        );
        let y = self.op(
            "Conv",
            &[x, &w, &bias],
            vec![
                attr_ints("kernel_shape", &[k as i64, k as i64]),
                attr_ints("strides", &[stride, stride]),
                attr_ints("pads", &[pad, pad, pad, pad]),
            ],
        );
        Ok(if relu {
            self.op("Relu", &[&y], vec![])
        } else {
            y
        })
    }

    /// `nn.MultiheadAttention(query, key, value)`: `nq` and `nk` rows of `d`.
    fn attention(
        &mut self,
        p: &str,
        (q, k, v): (&str, &str, &str),
        nq: usize,
        nk: usize,
    ) -> Result<String, OnnxError> {
        let c = self.net.config();
        let (d, heads) = (c.dim_model, c.n_heads);
        let hd = d / heads;
        let w = self.w(&format!("{p}.in_proj_weight"))?.to_vec();
        let b = self.w(&format!("{p}.in_proj_bias"))?.to_vec();
        let proj = |g: &mut Self, x: &str, i: usize| {
            g.linear_with(x, &w[i * d * d..(i + 1) * d * d], &b[i * d..(i + 1) * d], d)
        };
        let (qp, kp, vp) = (proj(self, q, 0)?, proj(self, k, 1)?, proj(self, v, 2)?);
        let split = |g: &mut Self, x: &str, n: usize, perm: &[i64]| {
            let s = g.shape(&[n as i64, heads as i64, hd as i64]);
            let r = g.op("Reshape", &[x, &s], vec![]);
            g.op("Transpose", &[&r], vec![attr_ints("perm", perm)])
        };
        let qh = split(self, &qp, nq, &[1, 0, 2]);
        let kh = split(self, &kp, nk, &[1, 2, 0]);
        let vh = split(self, &vp, nk, &[1, 0, 2]);
        let scores = self.op("MatMul", &[&qh, &kh], vec![]);
        let scale = self.constant("scale", &[], &[1.0 / (hd as f32).sqrt()]);
        let scores = self.op("Mul", &[&scores, &scale], vec![]);
        let weights = self.op("Softmax", &[&scores], vec![attr_int("axis", -1)]);
        let o = self.op("MatMul", &[&weights, &vh], vec![]);
        let o = self.op("Transpose", &[&o], vec![attr_ints("perm", &[1, 0, 2])]);
        let s = self.shape(&[nq as i64, d as i64]);
        let o = self.op("Reshape", &[&o, &s], vec![]);
        self.linear(&o, &format!("{p}.out_proj"), d)
    }

    fn feed_forward(&mut self, p: &str, x: &str) -> Result<String, OnnxError> {
        let c = self.net.config();
        let (d, ff, gelu) = (
            c.dim_model,
            c.dim_feedforward,
            c.feedforward_activation == "gelu",
        );
        let h = self.linear(x, &format!("{p}.linear1"), ff)?;
        let h = if gelu {
            let root2 = self.constant("sqrt2", &[], &[std::f32::consts::SQRT_2]);
            let (one, half) = (
                self.constant("one", &[], &[1.0]),
                self.constant("half", &[], &[0.5]),
            );
            let e = self.op("Div", &[&h, &root2], vec![]);
            let e = self.op("Erf", &[&e], vec![]);
            let e = self.op("Add", &[&e, &one], vec![]);
            let e = self.op("Mul", &[&h, &e], vec![]);
            self.op("Mul", &[&e, &half], vec![])
        } else {
            self.op("Relu", &[&h], vec![])
        };
        self.linear(&h, &format!("{p}.linear2"), d)
    }

    fn encoder_layer(
        &mut self,
        p: &str,
        x: &str,
        pos: &str,
        n: usize,
    ) -> Result<String, OnnxError> {
        let pre = self.net.config().pre_norm;
        let h = if pre {
            self.layer_norm(x, &format!("{p}.norm1"))?
        } else {
            x.to_string()
        };
        let qk = self.op("Add", &[&h, pos], vec![]);
        let a = self.attention(&format!("{p}.self_attn"), (&qk, &qk, &h), n, n)?;
        let mut x = self.op("Add", &[x, &a], vec![]);
        let h = if pre {
            self.layer_norm(&x, &format!("{p}.norm2"))?
        } else {
            x = self.layer_norm(&x, &format!("{p}.norm1"))?;
            x.clone()
        };
        let f = self.feed_forward(p, &h)?;
        let x = self.op("Add", &[&x, &f], vec![]);
        if pre {
            Ok(x)
        } else {
            self.layer_norm(&x, &format!("{p}.norm2"))
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn decoder_layer(
        &mut self,
        p: &str,
        y: &str,
        y_pos: &str,
        memory: &str,
        keys: &str,
        (q, n): (usize, usize),
    ) -> Result<String, OnnxError> {
        let pre = self.net.config().pre_norm;
        let h = if pre {
            self.layer_norm(y, &format!("{p}.norm1"))?
        } else {
            y.to_string()
        };
        let qk = self.op("Add", &[&h, y_pos], vec![]);
        let a = self.attention(&format!("{p}.self_attn"), (&qk, &qk, &h), q, q)?;
        let mut y = self.op("Add", &[y, &a], vec![]);
        let h = if pre {
            self.layer_norm(&y, &format!("{p}.norm2"))?
        } else {
            y = self.layer_norm(&y, &format!("{p}.norm1"))?;
            y.clone()
        };
        let query = self.op("Add", &[&h, y_pos], vec![]);
        let a = self.attention(&format!("{p}.multihead_attn"), (&query, keys, memory), q, n)?;
        let mut y = self.op("Add", &[&y, &a], vec![]);
        let h = if pre {
            self.layer_norm(&y, &format!("{p}.norm3"))?
        } else {
            y = self.layer_norm(&y, &format!("{p}.norm2"))?;
            y.clone()
        };
        let f = self.feed_forward(p, &h)?;
        let y = self.op("Add", &[&y, &f], vec![]);
        if pre {
            Ok(y)
        } else {
            self.layer_norm(&y, &format!("{p}.norm3"))
        }
    }

    /// One camera's tokens (`cells × d`) and its feature map's `(h, w)`.
    fn camera(
        &mut self,
        key: &str,
        [h, w]: [usize; 2],
    ) -> Result<(String, usize, usize), OnnxError> {
        let (scale, shift) = self
            .net
            .input_norm(key)
            .map(|(a, b)| (a.to_vec(), b.to_vec()))
            .ok_or_else(|| OnnxError::Invalid(format!("no statistics for `{key}`")))?;
        self.b.input(
            key,
            data_type::UINT8,
            &[
                Dim::Fixed(1),
                Dim::Fixed(h as i64),
                Dim::Fixed(w as i64),
                Dim::Fixed(3),
            ],
        );
        let x = self.op(
            "Cast",
            &[key],
            vec![attr_int("to", i64::from(data_type::FLOAT))],
        );
        let s: Vec<f32> = scale.iter().map(|s| s / 255.0).collect();
        let (s, t) = (
            self.constant("img_scale", &[3], &s),
            self.constant("img_shift", &[3], &shift),
        );
        let x = self.op("Mul", &[&x, &s], vec![]);
        let x = self.op("Add", &[&x, &t], vec![]);
        let x = self.op("Transpose", &[&x], vec![attr_ints("perm", &[0, 3, 1, 2])]);
        let bb = "model.backbone";
        let mut x = self.conv_bn(
            &x,
            &format!("{bb}.conv1"),
            &format!("{bb}.bn1"),
            (64, 3, 7),
            (2, 3),
            true,
        )?;
        x = self.op(
            "MaxPool",
            &[&x],
            vec![
                attr_ints("kernel_shape", &[3, 3]),
                attr_ints("strides", &[2, 2]),
                attr_ints("pads", &[1, 1, 1, 1]),
            ],
        );
        let side = |s: usize| {
            let mut s = (s + 6 - 7) / 2 + 1;
            s = (s + 2 - 3) / 2 + 1;
            s
        };
        let (mut fh, mut fw) = (side(h), side(w));
        let mut c = 64;
        for (stage, blocks) in self.net.config().backbone_blocks().into_iter().enumerate() {
            let out = 64 << stage;
            for k in 0..blocks {
                let p = format!("{bb}.layer{}.{k}", stage + 1);
                let stride = if k == 0 && stage > 0 { 2 } else { 1 };
                let y = self.conv_bn(
                    &x,
                    &format!("{p}.conv1"),
                    &format!("{p}.bn1"),
                    (out, c, 3),
                    (stride, 1),
                    true,
                )?;
                let y = self.conv_bn(
                    &y,
                    &format!("{p}.conv2"),
                    &format!("{p}.bn2"),
                    (out, out, 3),
                    (1, 1),
                    false,
                )?;
                let skip = if stride == 2 {
                    fh = (fh + 2 - 3) / 2 + 1;
                    fw = (fw + 2 - 3) / 2 + 1;
                    self.conv_bn(
                        &x,
                        &format!("{p}.downsample.0"),
                        &format!("{p}.downsample.1"),
                        (out, c, 1),
                        (2, 0),
                        false,
                    )?
                } else {
                    x.clone()
                };
                let y = self.op("Add", &[&y, &skip], vec![]);
                x = self.op("Relu", &[&y], vec![]);
                c = out;
            }
        }
        let d = self.net.config().dim_model;
        let pw = self.w("model.encoder_img_feat_input_proj.weight")?.to_vec();
        let pb = self.w("model.encoder_img_feat_input_proj.bias")?.to_vec();
        let cells = fh * fw;
        let s = self.shape(&[c as i64, cells as i64]);
        let x = self.op("Reshape", &[&x, &s], vec![]);
        let x = self.op("Transpose", &[&x], vec![attr_ints("perm", &[1, 0])]);
        Ok((self.linear_with(&x, &pw, &pb, d)?, fh, fw))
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
