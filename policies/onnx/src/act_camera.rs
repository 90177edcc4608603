//! The cameras in the ACT graph: each `uint8` image cast, normalised and through the ResNet
//! (every convolution with its frozen batch norm folded in), then projected to tokens.

use super::{EPS, G};
use crate::builder::{Dim, attr_int, attr_ints};
use crate::error::OnnxError;
use crate::pb::data_type;

impl G<'_> {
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

    /// One camera's tokens (`cells × d`) and its feature map's `(h, w)`.
    pub(super) fn camera(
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
