//! The ResNet backbone of ACT's training graph, its frozen batch norms applied as fixed
//! affines, and the calibration that sets those norms' statistics from a batch before a
//! backbone trained from scratch starts.

use super::{Batch, Graph};
use crate::ops::conv::{Kernel, Map};
use crate::ops::dense::LN_EPS;
use crate::params::ParamSet;
use crate::spec::ActSpec;
use crate::tape::Id;

impl Graph<'_, '_> {
    /// A frozen batch norm (its buffers as a fixed affine), then ReLU where asked.
    fn frozen_bn(&mut self, x: Id, m: Map, name: &str, relu: bool) -> Id {
        let get = |s: &str| self.p.get(&format!("{name}.{s}"));
        let (g, b, mean, var) = (
            get("weight"),
            get("bias"),
            get("running_mean"),
            get("running_var"),
        );
        let scale: Vec<f32> = g
            .iter()
            .zip(var)
            .map(|(g, v)| g / (v + LN_EPS).sqrt())
            .collect();
        let shift: Vec<f32> = b
            .iter()
            .zip(mean)
            .zip(&scale)
            .map(|((b, m), s)| b - m * s)
            .collect();
        let y = self.tape.channel_affine(x, m, scale, &shift);
        if relu { self.tape.relu(y) } else { y }
    }

    /// The ResNet up to its last stage; `calibrate` receives each batch norm's name and
    /// its input before it is applied (see [`calibrate_batch_norms`]).
    pub(super) fn backbone(
        &mut self,
        images: Id,
        n: usize,
        calibrate: &mut dyn FnMut(&str, &[f32], Map),
    ) -> (Id, Map) {
        let b = "model.backbone";
        let m = Map {
            c: 3,
            n,
            h: self.spec.image[0],
            w: self.spec.image[1],
        };
        let w = self.w(&format!("{b}.conv1.weight"));
        let (x, m) = self.tape.conv(
            images,
            m,
            w,
            64,
            Kernel {
                k: 7,
                stride: 2,
                pad: 3,
            },
        );
        calibrate(&format!("{b}.bn1"), self.tape.value(x), m);
        let x = self.frozen_bn(x, m, &format!("{b}.bn1"), true);
        let (mut x, mut m) = self.tape.max_pool(x, m);
        for (stage, &blocks) in self.spec.backbone_blocks.iter().enumerate() {
            let c = 64 << stage;
            for k in 0..blocks {
                let p = format!("{b}.layer{}.{k}", stage + 1);
                let stride = if k == 0 && stage > 0 { 2 } else { 1 };
                let w1 = self.w(&format!("{p}.conv1.weight"));
                let (y, ym) = self.tape.conv(
                    x,
                    m,
                    w1,
                    c,
                    Kernel {
                        k: 3,
                        stride,
                        pad: 1,
                    },
                );
                calibrate(&format!("{p}.bn1"), self.tape.value(y), ym);
                let y = self.frozen_bn(y, ym, &format!("{p}.bn1"), true);
                let w2 = self.w(&format!("{p}.conv2.weight"));
                let (y, ym) = self.tape.conv(
                    y,
                    ym,
                    w2,
                    c,
                    Kernel {
                        k: 3,
                        stride: 1,
                        pad: 1,
                    },
                );
                calibrate(&format!("{p}.bn2"), self.tape.value(y), ym);
                let y = self.frozen_bn(y, ym, &format!("{p}.bn2"), false);
                let skip = if stride == 2 {
                    let wd = self.w(&format!("{p}.downsample.0.weight"));
                    let (s, sm) = self.tape.conv(
                        x,
                        m,
                        wd,
                        c,
                        Kernel {
                            k: 1,
                            stride: 2,
                            pad: 0,
                        },
                    );
                    calibrate(&format!("{p}.downsample.1"), self.tape.value(s), sm);
                    self.frozen_bn(s, sm, &format!("{p}.downsample.1"), false)
                } else {
                    x
                };
                let y = self.tape.add(y, skip);
                x = self.tape.relu(y);
                m = ym;
            }
        }
        (x, m)
    }
}

/// Sets every frozen batch norm's running mean and variance to its input's statistics on
/// `batch` (weight 1, bias 0), stage by stage, so that a backbone trained from scratch
/// starts with unit-scale activations. The norms stay frozen afterwards.
pub fn calibrate_batch_norms(spec: &ActSpec, p: &mut ParamSet, batch: &Batch) {
    // Each norm depends on the ones before it, so calibrate one at a time in order.
    let names: Vec<String> = p
        .entries
        .iter()
        .filter(|e| e.name.contains("backbone") && e.name.ends_with("running_mean"))
        .map(|e| e.name.trim_end_matches(".running_mean").to_owned())
        .collect();
    for target in &names {
        let mut found: Option<(Vec<f32>, Vec<f32>)> = None;
        {
            let mut g = Graph::new(spec, p, None);
            let images = g.tape.constant(batch.images.clone());
            let mut hook = |name: &str, x: &[f32], m: Map| {
                if name == target && found.is_none() {
                    let plane = m.n * m.h * m.w;
                    let (mut mean, mut var) = (Vec::new(), Vec::new());
                    for ch in x.chunks_exact(plane) {
                        let mu = ch.iter().map(|&v| f64::from(v)).sum::<f64>() / plane as f64;
                        let v = ch.iter().map(|&v| (f64::from(v) - mu).powi(2)).sum::<f64>()
                            / plane as f64;
                        mean.push(mu as f32);
                        var.push(v.max(1e-6) as f32);
                    }
                    found = Some((mean, var));
                }
            };
            g.backbone(images, batch.n, &mut hook);
        }
        if let Some((mean, var)) = found {
            p.get_mut(&format!("{target}.running_mean"))
                .copy_from_slice(&mean);
            p.get_mut(&format!("{target}.running_var"))
                .copy_from_slice(&var);
        }
    }
}
