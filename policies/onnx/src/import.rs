//! An exported ONNX file read back into a [`pfp_net::Model`], so that a shipped model (fp32,
//! or weight-only quantized: its weights dequantized) can be fine-tuned: its architecture,
//! normaliser and provenance from the metadata, each layer's weights and biases from the
//! initializers, convolutions back in pfp-net's `[out, ky, kx, in]` layout.

use pfp_net::spec::{CONV1, CONV2, CONV3, L_CONV1, L_CONV2, L_CONV3};
use pfp_net::{Model, Params};

use crate::builder::{decode, metadata, tensor_f32_values};
use crate::error::OnnxError;
use crate::export::{INFO_KEY, arch, conv_layout, normalizer};
use crate::quant::dequantized_weight;

/// The model in an exported (and possibly quantized) ONNX file's bytes.
pub fn import(bytes: &[u8]) -> Result<Model, OnnxError> {
    let proto = decode(bytes)?;
    let arch = arch(&proto)?;
    let norm = normalizer(&proto)?;
    let graph = proto
        .graph
        .as_ref()
        .ok_or_else(|| OnnxError::NotAModel("no graph".into()))?;
    let mut params = Params::zeros(arch);
    for (l, spec) in arch.layers().iter().enumerate() {
        if spec.params() == 0 {
            continue;
        }
        let missing = |what: &str| OnnxError::Tensor {
            name: format!("{}.{what}", spec.name),
            reason: "not in the file: is it a model `pfp export` wrote?".into(),
        };
        let weight = dequantized_weight(&proto, &format!("{}.weight", spec.name))?
            .ok_or_else(|| missing("weight"))?;
        let bias_name = format!("{}.bias", spec.name);
        let bias = graph
            .initializer
            .iter()
            .find(|t| t.name.as_deref() == Some(bias_name.as_str()))
            .ok_or_else(|| missing("bias"))
            .and_then(tensor_f32_values)?;
        if weight.len() != spec.weights() || bias.len() != spec.out {
            return Err(OnnxError::Tensor {
                name: spec.name.into(),
                reason: format!(
                    "{} weights and {} biases, the architecture has {} and {}",
                    weight.len(),
                    bias.len(),
                    spec.weights(),
                    spec.out
                ),
            });
        }
        let weight = match l {
            L_CONV1 => conv_layout(&weight, &CONV1, false),
            L_CONV2 => conv_layout(&weight, &CONV2, false),
            L_CONV3 => conv_layout(&weight, &CONV3, false),
            _ => weight,
        };
        let (w, b) = params.layer_mut(l);
        w.copy_from_slice(&weight);
        b.copy_from_slice(&bias);
    }
    Ok(Model {
        params,
        norm,
        info: metadata(&proto, INFO_KEY).unwrap_or_default().to_string(),
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use pfp_net::{Arch, Normalizer};

    fn model(arch: Arch) -> Model {
        let mut norm = Normalizer::identity();
        norm.proprio_mean[3] = 0.25;
        Model {
            params: Params::init(arch, 3),
            norm,
            info: "{\"note\":\"import test\"}".into(),
        }
    }

    #[test]
    fn an_exported_model_comes_back_exactly() {
        for arch in [Arch::Pfp, Arch::Bypass, Arch::Concat] {
            let m = model(arch);
            let back = import(&crate::export(&m)).unwrap();
            assert_eq!(back.params.arch, arch);
            assert_eq!(back.params.data, m.params.data, "{arch:?}");
            assert_eq!(back.norm, m.norm);
            assert_eq!(back.info, m.info);
        }
    }

    #[test]
    fn a_quantized_model_comes_back_within_half_a_step() {
        let m = model(Arch::Pfp);
        let (q, _) = crate::quantize(&crate::export(&m), 8).unwrap();
        let back = import(&q).unwrap();
        for (l, spec) in Arch::Pfp.layers().iter().enumerate() {
            let (a, b) = (m.params.weight(l), back.params.weight(l));
            let max = a.iter().fold(0.0f32, |s, v| s.max(v.abs()));
            for (x, y) in a.iter().zip(b) {
                assert!(
                    (x - y).abs() <= max / 127.0 * 0.51 + 1e-7,
                    "{}: {x} vs {y}",
                    spec.name
                );
            }
            assert_eq!(m.params.bias(l), back.params.bias(l));
        }
        assert!(import(b"not a model").is_err());
    }
}
