//! The fp32 ONNX graph of a [`pfp_net::Model`].
//!
//! It reproduces [`pfp_net::forward`] followed by [`pfp_net::decode`] operation by operation:
//! the image is normalised in NHWC, transposed to NCHW for the convolutions, and transposed
//! back before flattening so the `fc` input keeps pfp-net's `(h, w, c)` order. The controller
//! reads only `controller_input`: for the PFP (continuous `state_raw`, grasp probability,
//! normalised proprioception), for the bypass the same plus `feature`, for concat `z`
//! (`feature`, proprioception feature). A network without a state head has no `state` output.

use pfp_api::{IMAGE_SIDE, PROPRIO_DIM};
use pfp_net::spec::{self, ConvSpec};
use pfp_net::{Arch, Model, Normalizer};

use crate::builder::{Dim, GraphBuilder, attr_int, attr_ints, metadata};
use crate::error::OnnxError;
use crate::pb::{ModelProto, OperatorSetIdProto, StringStringEntryProto, data_type};

/// Default-domain opset of exported graphs (per-axis `DequantizeLinear` needs 13).
pub const OPSET: i64 = 17;
/// The IR version that goes with [`OPSET`].
pub const IR_VERSION: i64 = 8;
pub const PRODUCER: &str = "pfp-studio";
/// Metadata key of the model's provenance text.
pub const INFO_KEY: &str = "pfp.info";
/// Metadata key of the normaliser (JSON).
pub const NORMALIZER_KEY: &str = "pfp.normalizer";
/// Metadata key of the architecture (`pfp`, `bypass`, `concat`; absent in older files: `pfp`).
pub const ARCH_KEY: &str = "pfp.arch";

/// Graph input: `uint8 [batch, 96, 96, 3]`, RGB row-major.
pub const IMAGE: &str = "image";
/// Graph input: `float [batch, 11]`, raw proprioception.
pub const PROPRIO: &str = "proprio";
/// Graph output: `float [batch, 6]`, 5 arm deltas (rad) then the gripper-close probability.
pub const ACTION: &str = "action";
/// Graph output: `float [batch, 15]`, 14 scene-state entries (m) then the grasp probability.
pub const STATE: &str = "state";
/// The perception head's raw output (the bottleneck).
pub const STATE_RAW: &str = "state_raw";
/// The controller's only input.
pub const CONTROLLER_INPUT: &str = "controller_input";
/// The image feature after `fc` and its ReLU.
pub const FEATURE: &str = "feature";

const BATCH: Dim = Dim::Symbolic("batch");

fn weight_name(model: &Model, l: usize) -> String {
    format!("{}.weight", model.arch().layers()[l].name)
}

fn bias_name(model: &Model, l: usize) -> String {
    format!("{}.bias", model.arch().layers()[l].name)
}

/// Convolution weights between pfp-net's `[out, ky, kx, in]` and ONNX's `[out, in, ky, kx]`
/// (`to_onnx` picks the direction).
pub(crate) fn conv_layout<T: Copy + Default>(w: &[T], c: &ConvSpec, to_onnx: bool) -> Vec<T> {
    let k = c.kernel;
    let mut out = vec![T::default(); w.len()];
    for o in 0..c.c_out {
        for y in 0..k {
            for x in 0..k {
                for i in 0..c.c_in {
                    let ohwi = ((o * k + y) * k + x) * c.c_in + i;
                    let oihw = ((o * c.c_in + i) * k + y) * k + x;
                    if to_onnx {
                        out[oihw] = w[ohwi];
                    } else {
                        out[ohwi] = w[oihw];
                    }
                }
            }
        }
    }
    out
}

fn conv(g: &mut GraphBuilder, model: &Model, l: usize, c: &ConvSpec, input: &str) -> String {
    let dims = [c.c_out, c.c_in, c.kernel, c.kernel].map(|d| d as i64);
    let w = g.f32(
        &weight_name(model, l),
        &dims,
        &conv_layout(model.params.weight(l), c, true),
    );
    let b = g.f32(
        &bias_name(model, l),
        &[c.c_out as i64],
        model.params.bias(l),
    );
    let k = c.kernel as i64;
    let s = c.stride as i64;
    let name = model.arch().layers()[l].name;
    let y = g.op(
        "Conv",
        &[input, &w, &b],
        name,
        vec![
            attr_ints("kernel_shape", &[k, k]),
            attr_ints("strides", &[s, s]),
        ],
    );
    g.op("Relu", &[&y], &format!("{name}_relu"), vec![])
}

/// `y = x Wᵀ + b` (Gemm with `transB = 1`) into `out`, or into the layer's name followed by a
/// ReLU into `out`.
fn linear(
    g: &mut GraphBuilder,
    model: &Model,
    l: usize,
    input: &str,
    out: &str,
    relu: bool,
) -> String {
    let spec = model.arch().layers()[l];
    let w = g.f32(
        &weight_name(model, l),
        &[spec.out as i64, spec.fan_in as i64],
        model.params.weight(l),
    );
    let b = g.f32(
        &bias_name(model, l),
        &[spec.out as i64],
        model.params.bias(l),
    );
    let gemm_out = if relu { spec.name } else { out };
    let y = g.op(
        "Gemm",
        &[input, &w, &b],
        gemm_out,
        vec![attr_int("transB", 1)],
    );
    if relu {
        g.op("Relu", &[&y], out, vec![])
    } else {
        y
    }
}

/// Splits `x [N, n+1]` into `x[:, :n]` and `sigmoid(x[:, n])`, returning both names.
fn split_logit(g: &mut GraphBuilder, x: &str, n: usize) -> (String, String) {
    let split = g.i64(&format!("{x}_split"), &[2], &[n as i64, 1]);
    let cont = format!("{x}_cont");
    let logit = format!("{x}_logit");
    g.op_multi(
        "Split",
        &[x, &split],
        &[&cont, &logit],
        vec![attr_int("axis", 1)],
    );
    let prob = g.op("Sigmoid", &[&logit], &format!("{x}_prob"), vec![]);
    (cont, prob)
}

/// `cont * std + mean`, concatenated with `prob`, into `out`.
fn denormalise(g: &mut GraphBuilder, cont: &str, prob: &str, mean: &[f32], std: &[f32], out: &str) {
    let n = mean.len() as i64;
    let s = g.f32(&format!("{out}_std"), &[n], std);
    let m = g.f32(&format!("{out}_mean"), &[n], mean);
    let scaled = g.op("Mul", &[cont, &s], &format!("{out}_scaled"), vec![]);
    let shifted = g.op("Add", &[&scaled, &m], &format!("{out}_cont"), vec![]);
    g.op("Concat", &[&shifted, prob], out, vec![attr_int("axis", 1)]);
}

/// The fp32 ONNX model (opset [`OPSET`]) of `model`, as bytes.
pub fn export(model: &Model) -> Vec<u8> {
    crate::builder::encode(&export_proto(model))
}

/// The fp32 ONNX model of `model`, as a message.
pub fn export_proto(model: &Model) -> ModelProto {
    let n = &model.norm;
    let side = IMAGE_SIDE as i64;
    let mut g = GraphBuilder::new("pfp");
    g.input(
        IMAGE,
        data_type::UINT8,
        &[BATCH, Dim::Fixed(side), Dim::Fixed(side), Dim::Fixed(3)],
    );
    g.input(
        PROPRIO,
        data_type::FLOAT,
        &[BATCH, Dim::Fixed(PROPRIO_DIM as i64)],
    );

    // 1. Image normalisation, in NHWC, then NCHW for the convolutions.
    let x = g.op(
        "Cast",
        &[IMAGE],
        "image_float",
        vec![attr_int("to", i64::from(data_type::FLOAT))],
    );
    // The learned-blind control: the image is zeroed inside the graph, as in training.
    let x = if n.blind {
        let zero = g.f32("const_blind_zero", &[], &[0.0]);
        g.op("Mul", &[&x, &zero], "image_zeroed", vec![])
    } else {
        x
    };
    let c255 = g.f32("const_255", &[], &[255.0]);
    let x = g.op("Div", &[&x, &c255], "image_unit", vec![]);
    let im = g.f32("image_mean", &[3], &n.image_mean);
    let is = g.f32("image_std", &[3], &n.image_std);
    let x = g.op("Sub", &[&x, &im], "image_centered", vec![]);
    let x = g.op("Div", &[&x, &is], "image_normalized", vec![]);
    let x = g.op(
        "Transpose",
        &[&x],
        "image_nchw",
        vec![attr_ints("perm", &[0, 3, 1, 2])],
    );

    // 2–3. Encoder; flatten in (h, w, c) order.
    let x = conv(&mut g, model, spec::L_CONV1, &spec::CONV1, &x);
    let x = conv(&mut g, model, spec::L_CONV2, &spec::CONV2, &x);
    let x = conv(&mut g, model, spec::L_CONV3, &spec::CONV3, &x);
    let x = g.op(
        "Transpose",
        &[&x],
        "conv3_nhwc",
        vec![attr_ints("perm", &[0, 2, 3, 1])],
    );
    let x = g.op("Flatten", &[&x], "conv3_flat", vec![attr_int("axis", 1)]);
    let f = linear(&mut g, model, spec::L_FC, &x, FEATURE, true);

    // 4. Proprioception.
    let pm = g.f32("proprio_mean", &[PROPRIO_DIM as i64], &n.proprio_mean);
    let ps = g.f32("proprio_std", &[PROPRIO_DIM as i64], &n.proprio_std);
    let q = g.op("Sub", &[PROPRIO, &pm], "proprio_centered", vec![]);
    let q = g.op("Div", &[&q, &ps], "proprio_normalized", vec![]);
    let p = linear(&mut g, model, spec::L_PROPRIO1, &q, "proprio1_relu", true);
    let p = linear(&mut g, model, spec::L_PROPRIO2, &p, "proprio_feature", true);

    // 5. Perception head (PFP and bypass).
    let arch = model.arch();
    let z = g.op("Concat", &[&f, &p], "z", vec![attr_int("axis", 1)]);
    let state = arch.has_state().then(|| {
        let h = linear(&mut g, model, spec::L_HEAD1, &z, "head1_relu", true);
        let h = linear(&mut g, model, spec::L_HEAD2, &h, "head2_relu", true);
        let s = linear(&mut g, model, spec::L_HEAD3, &h, STATE_RAW, false);
        split_logit(&mut g, &s, spec::STATE_CONT)
    });

    // 6. Controller: the PFP's is fed only by the scene state and the proprioception.
    let c = match (&state, arch) {
        (Some((s_cont, grasp)), Arch::Pfp) => g.op(
            "Concat",
            &[s_cont, grasp, &q],
            CONTROLLER_INPUT,
            vec![attr_int("axis", 1)],
        ),
        (Some((s_cont, grasp)), _) => g.op(
            "Concat",
            &[s_cont, grasp, &q, &f],
            CONTROLLER_INPUT,
            vec![attr_int("axis", 1)],
        ),
        (None, _) => g.op("Identity", &[&z], CONTROLLER_INPUT, vec![]),
    };
    let c = linear(&mut g, model, spec::L_CTRL1, &c, "ctrl1_relu", true);
    let c = linear(&mut g, model, spec::L_CTRL2, &c, "ctrl2_relu", true);
    let a = linear(&mut g, model, spec::L_CTRL3, &c, "action_raw", false);

    // 7. Outputs in world units.
    let (a_cont, gripper) = split_logit(&mut g, &a, spec::ACTION_CONT);
    denormalise(
        &mut g,
        &a_cont,
        &gripper,
        &n.action_mean,
        &n.action_std,
        ACTION,
    );
    g.output(
        ACTION,
        data_type::FLOAT,
        &[BATCH, Dim::Fixed(spec::ACTION as i64)],
    );
    if let Some((s_cont, grasp)) = &state {
        denormalise(&mut g, s_cont, grasp, &n.state_mean, &n.state_std, STATE);
        g.output(
            STATE,
            data_type::FLOAT,
            &[BATCH, Dim::Fixed(spec::STATE as i64)],
        );
    }

    let entry = |k: &str, v: String| StringStringEntryProto {
        key: Some(k.into()),
        value: Some(v),
    };
    ModelProto {
        ir_version: Some(IR_VERSION),
        producer_name: Some(PRODUCER.into()),
        producer_version: Some(env!("CARGO_PKG_VERSION").into()),
        graph: Some(g.finish()),
        opset_import: vec![OperatorSetIdProto {
            domain: Some(String::new()),
            version: Some(OPSET),
        }],
        metadata_props: vec![
            entry(INFO_KEY, model.info.clone()),
            entry(ARCH_KEY, arch.name().to_string()),
            entry(
                NORMALIZER_KEY,
                serde_json::to_string(&model.norm).unwrap_or_default(),
            ),
        ],
        ..Default::default()
    }
}

/// The architecture stored in an exported model's metadata (`pfp` where it is absent).
pub fn arch(model: &ModelProto) -> Result<Arch, OnnxError> {
    match metadata(model, ARCH_KEY) {
        None => Ok(Arch::Pfp),
        Some(name) => Arch::parse(name).ok_or_else(|| {
            OnnxError::NotAModel(format!(
                "unknown `{ARCH_KEY}` `{name}` (known: pfp, bypass, concat)"
            ))
        }),
    }
}

/// The normaliser stored in an exported model's metadata.
pub fn normalizer(model: &ModelProto) -> Result<Normalizer, OnnxError> {
    let json = metadata(model, NORMALIZER_KEY)
        .ok_or_else(|| OnnxError::NotAModel(format!("no `{NORMALIZER_KEY}` metadata")))?;
    serde_json::from_str(json)
        .map_err(|e| OnnxError::NotAModel(format!("bad `{NORMALIZER_KEY}` metadata: {e}")))
}
