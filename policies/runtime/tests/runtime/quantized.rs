//! Weight-only quantized models under ONNX Runtime: they load and stay close to fp32, and
//! fewer bits cost accuracy.

#![allow(clippy::unwrap_used)]

use crate::common;

use pfp_runtime::OrtPolicy;

#[test]
fn int8_stays_close_to_fp32_and_4_bit_is_worse() {
    let model = common::model(21);
    let fp32 = pfp_onnx::export(&model);
    let obs = common::observations(3, 4);
    let cfg = common::config();
    let mut reference = OrtPolicy::load(&common::write("quant_fp32.onnx", &fp32), &cfg).unwrap();
    let base: Vec<_> = obs.iter().map(|o| reference.infer(o).unwrap()).collect();
    let mut errors = Vec::new();
    for bits in [8u8, 4] {
        let (bytes, report) = pfp_onnx::quantize(&fp32, bits).unwrap();
        let path = common::write(&format!("quant_int{bits}.onnx"), &bytes);
        let mut q = OrtPolicy::load(&path, &cfg).expect("quantized model loads");
        let (mut da, mut total) = (0.0f32, 0.0f64);
        for (o, (a0, s0)) in obs.iter().zip(&base) {
            let (a, s) = q.infer(o).unwrap();
            da = da.max(common::max_diff(&a, a0));
            let sum = |x: &[f32], y: &[f32]| -> f64 {
                x.iter().zip(y).map(|(p, r)| f64::from((p - r).abs())).sum()
            };
            total += sum(&a, a0) + sum(&s.unwrap(), &s0.unwrap());
        }
        eprintln!(
            "{bits}-bit: {} bytes ({} fp32), max action diff {da:e}, summed output error {total:e}",
            report.bytes_after, report.bytes_before
        );
        if bits == 8 {
            assert!(da < 0.02, "8-bit action differs by {da}");
        }
        errors.push(total);
    }
    assert!(
        errors[1] > errors[0],
        "4-bit ({}) not worse than 8-bit ({})",
        errors[1],
        errors[0]
    );
}

#[test]
fn the_native_int8_engine_reads_the_quantized_file_and_follows_onnx_runtime() {
    let model = common::model(23);
    let fp32 = pfp_onnx::export(&model);
    let (int8, _) = pfp_onnx::quantize(&fp32, 8).unwrap();
    let cfg = common::config();
    let mut ort = OrtPolicy::load(&common::write("native_int8.onnx", &int8), &cfg).unwrap();
    let mut native = pfp_onnx::quant_net(&int8).unwrap();
    // The file's weights, read back, are exactly what quantizing the model gives.
    let mut direct = pfp_net::QuantNet::quantize(&model).unwrap();
    for o in common::observations(5, 3) {
        let (a, s) = native.infer(&o.image, &o.proprio);
        assert_eq!((a, s), direct.infer(&o.image, &o.proprio));
        let (a0, s0) = ort.infer(&o).unwrap();
        let scale = a0.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-3);
        assert!(common::max_diff(&a, &a0) <= 0.02 * scale, "{a:?} vs {a0:?}");
        assert!(common::max_diff(&s.unwrap(), &s0.unwrap()) < 0.02);
    }
    // An fp32 file has no 8-bit weights to run.
    let err = pfp_onnx::quant_net(&fp32).unwrap_err().to_string();
    assert!(err.contains("pfp quantize"), "{err}");
}

#[test]
fn the_integer_operator_file_runs_on_onnx_runtime_and_follows_the_weight_only_one() {
    let model = common::model(29);
    let fp32 = pfp_onnx::export(&model);
    let (int8, _) = pfp_onnx::quantize(&fp32, 8).unwrap();
    let (ops, rewritten) = pfp_onnx::integer_ops(&int8, pfp_onnx::MIN_INTEGER_WEIGHTS).unwrap();
    // The three convolutions and the four layers of at least 65 536 weights (fc, head1,
    // head2, ctrl2); the small layers stay as they were.
    assert_eq!(rewritten, 7);
    let graph = pfp_onnx::decode(&ops).unwrap().graph.unwrap();
    let count = |op: &str| {
        graph
            .node
            .iter()
            .filter(|n| n.op_type.as_deref() == Some(op))
            .count()
    };
    assert_eq!((count("ConvInteger"), count("Conv")), (3, 0));
    assert_eq!(count("MatMulInteger"), 4);
    assert_eq!(count("DynamicQuantizeLinear"), 7);
    let cfg = common::config();
    let mut weight_only = OrtPolicy::load(&common::write("ops_w.onnx", &int8), &cfg).unwrap();
    let mut integer = OrtPolicy::load(&common::write("ops_i.onnx", &ops), &cfg).unwrap();
    for o in common::observations(6, 3) {
        let (a0, s0) = weight_only.infer(&o).unwrap();
        let (a, s) = integer.infer(&o).unwrap();
        let scale = a0.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-3);
        assert!(common::max_diff(&a, &a0) <= 0.03 * scale, "{a:?} vs {a0:?}");
        assert!(common::max_diff(&s.unwrap(), &s0.unwrap()) < 0.03);
    }
}
