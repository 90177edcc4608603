//! Weight-only quantization: round trip, file sizes, and rejection of bad input.

#![allow(clippy::unwrap_used)]

use crate::common;

use pfp_net::Arch;
use pfp_onnx::pb::data_type;
use pfp_onnx::{OnnxError, decode, dequantized_weight, export, quantize, tensor_f32_values};

#[test]
fn dequantized_weights_are_within_half_a_scale() {
    let fp32 = export(&common::model(2));
    let original = decode(&fp32).unwrap();
    let mut errors = Vec::new();
    for bits in [8u8, 6, 4] {
        let (bytes, report) = quantize(&fp32, bits).expect("quantizes");
        assert_eq!(report.bits, bits);
        assert_eq!(
            report.tensors,
            Arch::Pfp.layers().len(),
            "every conv and linear weight"
        );
        let q = decode(&bytes).unwrap();
        let g = q.graph.as_ref().unwrap();
        let qmax = f32::from((1u8 << (bits - 1)) - 1);
        for spec in Arch::Pfp.layers() {
            let name = format!("{}.weight", spec.name);
            let w = dequantized_weight(&original, &name).unwrap().unwrap();
            let d = dequantized_weight(&q, &name).unwrap().unwrap();
            assert!(
                g.initializer
                    .iter()
                    .all(|t| t.name.as_deref() != Some(name.as_str()))
            );
            let scale_t = g
                .initializer
                .iter()
                .find(|t| t.name.as_deref() == Some(format!("{name}_scale").as_str()))
                .unwrap();
            let scales = tensor_f32_values(scale_t).unwrap();
            assert_eq!(
                scales.len(),
                spec.out,
                "{name}: one scale per output channel"
            );
            let per_channel = w.len() / spec.out;
            for (i, (a, b)) in w.iter().zip(&d).enumerate() {
                let s = scales[i / per_channel];
                assert!(
                    (a - b).abs() <= s / 2.0 + 1e-7,
                    "{name}[{i}]: {a} vs {b}, scale {s}"
                );
            }
            let qt = g
                .initializer
                .iter()
                .find(|t| t.name.as_deref() == Some(format!("{name}_quantized").as_str()))
                .unwrap();
            let qv = pfp_onnx::tensor_i8_values(qt).unwrap();
            assert!(qv.iter().all(|&v| f32::from(v).abs() <= qmax));
            // Biases stay fp32 initializers.
            let bias = format!("{}.bias", spec.name);
            let b = g
                .initializer
                .iter()
                .find(|t| t.name.as_deref() == Some(bias.as_str()));
            assert_eq!(b.unwrap().data_type, Some(data_type::FLOAT));
        }
        errors.push(report.max_abs_error);
    }
    assert!(errors[0] < errors[1] && errors[1] < errors[2], "{errors:?}");
}

#[test]
fn int8_file_is_about_a_quarter_of_fp32() {
    let fp32 = export(&common::model(3));
    let (q8, r8) = quantize(&fp32, 8).unwrap();
    let ratio = q8.len() as f64 / fp32.len() as f64;
    assert!((0.24..0.28).contains(&ratio), "ratio {ratio}");
    assert_eq!(r8.bytes_before, fp32.len());
    assert_eq!(r8.bytes_after, q8.len());
    // 6 and 4 bits use the same int8 container.
    for bits in [6, 4] {
        assert_eq!(quantize(&fp32, bits).unwrap().0.len(), q8.len());
    }
}

#[test]
fn rejects_unsupported_bit_counts() {
    let fp32 = export(&common::model(4));
    for bits in [0u8, 1, 2, 3, 5, 7, 9, 16] {
        let err = quantize(&fp32, bits);
        assert!(
            matches!(err, Err(OnnxError::UnsupportedBits(b)) if b == bits),
            "{bits}"
        );
    }
}

#[test]
fn corrupt_bytes_are_errors() {
    let fp32 = export(&common::model(5));
    for seed in 1..20 {
        let junk = common::noise(4096, seed);
        assert!(decode(&junk).is_err(), "seed {seed}");
        assert!(quantize(&junk, 8).is_err(), "seed {seed}");
    }
    assert!(decode(&fp32[..fp32.len() / 2]).is_err());
    assert!(decode(b"").is_err());
    let err = quantize(b"not an onnx model", 8);
    assert!(
        matches!(err, Err(OnnxError::Decode(_) | OnnxError::NotAModel(_))),
        "{err:?}"
    );
}
