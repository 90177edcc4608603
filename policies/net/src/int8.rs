//! Integer inference: the network with 8-bit weights that stay 8-bit, the large layers
//! computed as `u8 × i8` integer products ([`crate::qgemm`]).
//!
//! * Weights are symmetric per output channel, `w ≈ q · scale[o]`, `q ∈ [−127, 127]`: the
//!   values of the weight-only int8 ONNX file, which is where they are usually read from.
//! * conv1 reads the image bytes themselves. The normalisation `(v / 255 − mean_c) / std_c`
//!   is affine per channel, so the patch is taken channel by channel and each channel's exact
//!   integer sum is scaled by `1 / (255 std_c)`; the mean's part is a constant per output.
//!   Nothing of the input is rounded.
//! * Every other layer whose input is a ReLU output (conv2, conv3, fc, the perception head's
//!   hidden layers, the concat controller's) quantizes that input per sample to `u8` with
//!   scale `max / 255` (no zero point: it is never negative).
//! * The small layers (proprioception MLP, the head's and controller's last layers, every
//!   controller layer of the PFP and the bypass, whose inputs may be negative) run in fp32 on
//!   the dequantized weights, exactly as a weight-only model does. They hold 2 % of the
//!   multiply-adds.

use crate::forward::IMAGE_BYTES;
use crate::model::Model;
use crate::norm::Normalizer;
use crate::qgemm::{Int8Kernel, Packed};
use crate::spec::*;

#[path = "int8_infer.rs"]
mod infer;

/// Largest quantized magnitude.
const QMAX: f32 = 127.0;
/// Fully connected layers with fewer weights than this run in fp32 (the convolutions always
/// run in int8).
const MIN_INT8_WEIGHTS: usize = 65_536;

/// One layer's 8-bit weights (`out × fan_in`, pfp-net's layout: `(ky, kx, c)` for
/// convolutions), per-output scales and fp32 biases.
#[derive(Debug, Clone, PartialEq)]
pub struct QuantLayer {
    pub q: Vec<i8>,
    pub scale: Vec<f32>,
    pub bias: Vec<f32>,
}

impl QuantLayer {
    /// Symmetric per-output quantization of fp32 `weights` (`out × fan_in`), as
    /// `pfp-onnx` quantizes the ONNX file's weights at 8 bits.
    pub fn quantize(weights: &[f32], bias: &[f32]) -> Self {
        let out = bias.len();
        let fan_in = weights.len() / out.max(1);
        let mut q = Vec::with_capacity(weights.len());
        let mut scale = Vec::with_capacity(out);
        for row in weights.chunks_exact(fan_in.max(1)) {
            let m = row.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            let s = if m > 0.0 { m / QMAX } else { 1.0 };
            q.extend(row.iter().map(|v| (v / s).round().clamp(-QMAX, QMAX) as i8));
            scale.push(s);
        }
        Self {
            q,
            scale,
            bias: bias.to_vec(),
        }
    }

    fn dequantized(&self) -> Vec<f32> {
        let fan_in = self.q.len() / self.scale.len().max(1);
        self.q
            .iter()
            .enumerate()
            .map(|(i, &v)| f32::from(v) * self.scale[i / fan_in])
            .collect()
    }
}

/// Why the parts of a [`QuantNet`] do not fit together.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum QuantError {
    #[error("{arch} has {expected} layers, {found} were given")]
    LayerCount {
        arch: Arch,
        expected: usize,
        found: usize,
    },
    #[error("layer `{layer}`: {what} has {found} values, expected {expected}")]
    Size {
        layer: &'static str,
        what: &'static str,
        found: usize,
        expected: usize,
    },
    #[error("layer `{layer}` has a non-finite or non-positive scale")]
    Scale { layer: &'static str },
    #[error("this CPU cannot run the {kernel} int8 kernel (it needs {needs})")]
    Kernel {
        kernel: Int8Kernel,
        needs: &'static str,
    },
}

/// How a layer is computed.
#[derive(Debug, Clone)]
enum Kernel {
    /// Integer products on `u8` inputs, the weights packed in the order the patches are built.
    Int8 { q: Packed, scale: Vec<f32> },
    /// fp32 on the dequantized weights.
    Float { w: Vec<f32> },
}

#[derive(Debug, Clone)]
struct Layer {
    spec: LayerSpec,
    kernel: Kernel,
    bias: Vec<f32>,
}

/// Per-sample buffers.
#[derive(Debug, Clone)]
struct Buffers {
    /// The image, one plane per channel.
    planes: Vec<u8>,
    cols: Vec<u8>,
    acc: Vec<i32>,
    y: Vec<f32>,
    u: Vec<u8>,
    a3: Vec<u8>,
    f: Vec<f32>,
    z: Vec<f32>,
    h: Vec<f32>,
    s: Vec<f32>,
    cin: Vec<f32>,
    c: Vec<f32>,
    a: Vec<f32>,
}

/// The int8 network of one architecture with its normaliser.
#[derive(Debug, Clone)]
pub struct QuantNet {
    arch: Arch,
    norm: Normalizer,
    layers: Vec<Layer>,
    /// conv1's constant per output: the weights applied to the channel means.
    conv1_offset: Vec<f32>,
    buf: Buffers,
    /// Which integer kernel runs the products.
    kernel: Int8Kernel,
}

/// Whether layer `l`'s input is a ReLU output (or `z`, made of two), so never negative.
fn input_is_relu(arch: Arch, l: usize) -> bool {
    match l {
        L_CONV2 | L_CONV3 | L_FC | L_PROPRIO2 | L_HEAD1 | L_HEAD2 | L_HEAD3 | L_CTRL2 | L_CTRL3 => {
            true
        }
        L_CTRL1 => arch == Arch::Concat,
        _ => false,
    }
}

/// conv1's weights `(ky, kx, c)` reordered to `(c, ky, kx)`, so each channel is one
/// contiguous part of the patch.
fn channel_major(q: &[i8]) -> Vec<i8> {
    let (k, ci, per) = (CONV1.kernel, CONV1.c_in, CONV1.patch());
    let mut out = vec![0; q.len()];
    for (src, dst) in q.chunks_exact(per).zip(out.chunks_exact_mut(per)) {
        for c in 0..ci {
            for p in 0..k * k {
                dst[c * k * k + p] = src[p * ci + c];
            }
        }
    }
    out
}

impl QuantNet {
    /// Builds the network from each layer's 8-bit weights in [`Arch::layers`] order.
    pub fn new(arch: Arch, norm: Normalizer, layers: Vec<QuantLayer>) -> Result<Self, QuantError> {
        let specs = arch.layers();
        if layers.len() != specs.len() {
            return Err(QuantError::LayerCount {
                arch,
                expected: specs.len(),
                found: layers.len(),
            });
        }
        let mut built = Vec::with_capacity(specs.len());
        let mut conv1_offset = Vec::new();
        for (l, (spec, ql)) in specs.iter().zip(layers).enumerate() {
            let check = |what, found, expected| {
                if found == expected {
                    Ok(())
                } else {
                    Err(QuantError::Size {
                        layer: spec.name,
                        what,
                        found,
                        expected,
                    })
                }
            };
            check("q", ql.q.len(), spec.weights())?;
            check("scale", ql.scale.len(), spec.out)?;
            check("bias", ql.bias.len(), spec.out)?;
            if ql.scale.iter().any(|s| !s.is_finite() || *s <= 0.0) {
                return Err(QuantError::Scale { layer: spec.name });
            }
            let kernel = if l == L_CONV1 {
                let q = channel_major(&ql.q);
                let kk = CONV1.kernel * CONV1.kernel;
                conv1_offset = q
                    .chunks_exact(CONV1.patch())
                    .zip(&ql.scale)
                    .map(|(row, s)| {
                        (0..CONV1.c_in)
                            .map(|c| {
                                let sum: i32 = row[c * kk..(c + 1) * kk]
                                    .iter()
                                    .map(|&v| i32::from(v))
                                    .sum();
                                -norm.image_mean[c] / norm.image_std[c] * sum as f32
                            })
                            .sum::<f32>()
                            * s
                    })
                    .collect();
                Kernel::Int8 {
                    q: Packed::new(&q, spec.out, spec.fan_in, CONV1.c_in),
                    scale: ql.scale.clone(),
                }
            } else if matches!(l, L_CONV2 | L_CONV3)
                || (input_is_relu(arch, l) && spec.weights() >= MIN_INT8_WEIGHTS)
            {
                Kernel::Int8 {
                    q: Packed::new(&ql.q, spec.out, spec.fan_in, 1),
                    scale: ql.scale.clone(),
                }
            } else {
                Kernel::Float {
                    w: ql.dequantized(),
                }
            };
            built.push(Layer {
                spec: *spec,
                kernel,
                bias: ql.bias,
            });
        }
        let widest = specs.iter().map(|s| s.out.max(s.fan_in)).max().unwrap_or(0);
        let cols = [CONV1, CONV2, CONV3]
            .iter()
            .map(|c| c.positions() * c.patch())
            .max()
            .unwrap_or(0);
        let outs = CONV1.positions() * CONV1.c_out * CONV1.c_in;
        Ok(Self {
            arch,
            norm,
            layers: built,
            conv1_offset,
            kernel: Int8Kernel::detect(),
            buf: Buffers {
                planes: vec![0; IMAGE_BYTES],
                cols: vec![0; cols],
                acc: vec![0; outs.max(widest)],
                y: vec![0.0; CONV1.positions() * CONV1.c_out],
                u: vec![0; CONV1.positions() * CONV1.c_out],
                a3: vec![0; FLAT],
                f: vec![0.0; FEATURE],
                z: vec![0.0; Z],
                h: vec![0.0; widest],
                s: vec![0.0; STATE],
                cin: vec![0.0; arch.ctrl_in()],
                c: vec![0.0; widest],
                a: vec![0.0; ACTION],
            },
        })
    }

    /// Quantizes a trained fp32 model's weights (as the int8 ONNX export does).
    pub fn quantize(model: &Model) -> Result<Self, QuantError> {
        let layers = (0..model.arch().layers().len())
            .map(|l| QuantLayer::quantize(model.params.weight(l), model.params.bias(l)))
            .collect();
        Self::new(model.arch(), model.norm.clone(), layers)
    }

    pub fn arch(&self) -> Arch {
        self.arch
    }

    /// The integer kernel the products run on: at first the fastest this CPU has (or the
    /// one `PFP_INT8_KERNEL` names).
    pub fn kernel(&self) -> Int8Kernel {
        self.kernel
    }

    /// Runs the products on `kernel` from now on. Every kernel gives the same results.
    ///
    /// # Errors
    /// If this CPU cannot run `kernel` (the kernel is left as it was).
    pub fn set_kernel(&mut self, kernel: Int8Kernel) -> Result<(), QuantError> {
        if !kernel.usable() {
            return Err(QuantError::Kernel {
                kernel,
                needs: kernel.needs(),
            });
        }
        self.kernel = kernel;
        Ok(())
    }

    pub fn normalizer(&self) -> &Normalizer {
        &self.norm
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use pfp_api::PROPRIO_DIM;

    use super::*;
    use crate::forward::{Activations, Inputs, decode, forward};
    use crate::params::Params;

    fn model(arch: Arch, blind: bool) -> Model {
        let mut norm = Normalizer::identity();
        norm.image_mean = [0.4, 0.5, 0.45];
        norm.image_std = [0.25, 0.2, 0.3];
        norm.blind = blind;
        Model {
            params: Params::init(arch, 11),
            norm,
            info: String::new(),
        }
    }

    /// The fp32 forward pass on the dequantized weights: what the weight-only int8 model
    /// computes.
    fn weight_only(
        m: &Model,
        net: &QuantNet,
        image: &[u8],
        proprio: &[f32],
    ) -> ([f32; 6], Option<[f32; 15]>) {
        let mut params = m.params.clone();
        for l in 0..m.arch().layers().len() {
            let ql = QuantLayer::quantize(m.params.weight(l), m.params.bias(l));
            let off = m.arch().layer_offset(l);
            let w = ql.dequantized();
            params.data[off..off + w.len()].copy_from_slice(&w);
        }
        let mut act = Activations::new(net.arch(), 1);
        let inputs = Inputs {
            images: image,
            augs: None,
            proprio,
        };
        forward(&params, &m.norm, &inputs, &mut act);
        decode(&m.norm, act.state_raw(), act.action_raw())
    }

    #[test]
    fn the_int8_network_follows_the_weight_only_model_for_every_architecture() {
        let image: Vec<u8> = (0..IMAGE_BYTES).map(|i| ((i * 7919) % 251) as u8).collect();
        let proprio: Vec<f32> = (0..PROPRIO_DIM).map(|i| i as f32 * 0.1 - 0.5).collect();
        for arch in [Arch::Pfp, Arch::Bypass, Arch::Concat] {
            for blind in [false, true] {
                let m = model(arch, blind);
                let mut net = QuantNet::quantize(&m).unwrap();
                let (a, s) = net.infer(&image, &proprio);
                let (wa, ws) = weight_only(&m, &net, &image, &proprio);
                let scale = wa.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-3);
                for (x, y) in a.iter().zip(&wa) {
                    assert!(
                        (x - y).abs() <= 0.01 * scale,
                        "{arch} blind {blind}: {a:?} vs {wa:?}"
                    );
                }
                assert_eq!(s.is_some(), ws.is_some());
                if let (Some(s), Some(ws)) = (s, ws) {
                    let scale = ws.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-3);
                    for (x, y) in s.iter().zip(&ws) {
                        assert!((x - y).abs() <= 0.01 * scale, "{arch}: {s:?} vs {ws:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn every_kernel_gives_the_portable_outputs_bit_for_bit() {
        let image: Vec<u8> = (0..IMAGE_BYTES).map(|i| ((i * 7919) % 251) as u8).collect();
        let proprio: Vec<f32> = (0..PROPRIO_DIM).map(|i| i as f32 * 0.1 - 0.5).collect();
        for arch in [Arch::Pfp, Arch::Bypass, Arch::Concat] {
            let mut net = QuantNet::quantize(&model(arch, false)).unwrap();
            net.set_kernel(Int8Kernel::Portable).unwrap();
            let want = net.infer(&image, &proprio);
            for kernel in Int8Kernel::available() {
                net.set_kernel(kernel).unwrap();
                assert_eq!(net.kernel(), kernel);
                assert_eq!(net.infer(&image, &proprio), want, "{arch} on {kernel}");
            }
        }
        // A kernel this CPU cannot run is refused, and the kernel stays as it was.
        if let Some(k) = Int8Kernel::ALL.into_iter().find(|k| !k.usable()) {
            let before = net_kernel_after_refusal(k);
            assert_eq!(before, Int8Kernel::Portable);
        }
    }

    fn net_kernel_after_refusal(k: Int8Kernel) -> Int8Kernel {
        let mut net = QuantNet::quantize(&model(Arch::Pfp, false)).unwrap();
        net.set_kernel(Int8Kernel::Portable).unwrap();
        assert!(net.set_kernel(k).is_err(), "{k} is not usable here");
        net.kernel()
    }

    #[test]
    fn parts_that_do_not_fit_are_errors() {
        let m = model(Arch::Pfp, false);
        let mut layers: Vec<QuantLayer> = (0..12)
            .map(|l| QuantLayer::quantize(m.params.weight(l), m.params.bias(l)))
            .collect();
        layers[3].scale.pop();
        let err = QuantNet::new(Arch::Pfp, m.norm.clone(), layers.clone()).unwrap_err();
        assert!(err.to_string().contains("`fc`: scale"), "{err}");
        layers.pop();
        assert!(QuantNet::new(Arch::Pfp, m.norm.clone(), layers).is_err());
    }
}
