//! The batched forward pass, keeping every activation the backward pass needs.

use pfp_api::{IMAGE_SIDE, PROPRIO_DIM};

use crate::conv::{ImageAug, im2col, image_patches};
use crate::matmul::{MatRef, matmul};
use crate::norm::Normalizer;
use crate::params::Params;
use crate::spec::*;

/// Bytes of one policy image.
pub const IMAGE_BYTES: usize = IMAGE_SIDE * IMAGE_SIDE * 3;

/// One batch of inputs: `batch` images (`96×96×3` bytes each, row-major RGB), their
/// augmentations (`None` for none) and raw proprioception (`batch × 11`).
#[derive(Debug, Clone, Copy)]
pub struct Inputs<'a> {
    pub images: &'a [u8],
    pub augs: Option<&'a [ImageAug]>,
    pub proprio: &'a [f32],
}

/// Every activation of one forward pass of one architecture, for up to `capacity` samples.
#[derive(Debug, Clone)]
pub struct Activations {
    pub(crate) arch: Arch,
    pub(crate) batch: usize,
    capacity: usize,
    warped: Vec<f32>,
    pub(crate) cols1: Vec<f32>,
    pub(crate) a1: Vec<f32>,
    pub(crate) cols2: Vec<f32>,
    pub(crate) a2: Vec<f32>,
    pub(crate) cols3: Vec<f32>,
    /// conv3 output, which is also the flattened `(h, w, c)` feature map.
    pub(crate) a3: Vec<f32>,
    pub(crate) f: Vec<f32>,
    pub(crate) q: Vec<f32>,
    pub(crate) p1: Vec<f32>,
    pub(crate) p2: Vec<f32>,
    pub(crate) z: Vec<f32>,
    pub(crate) h1: Vec<f32>,
    pub(crate) h2: Vec<f32>,
    /// Raw head output ŝ: 14 normalised continuous entries, then the grasp logit (empty
    /// without a state head).
    pub(crate) s: Vec<f32>,
    pub(crate) cin: Vec<f32>,
    pub(crate) c1: Vec<f32>,
    pub(crate) c2: Vec<f32>,
    /// Raw controller output: 5 normalised arm deltas, then the gripper logit.
    pub(crate) a: Vec<f32>,
}

impl Activations {
    pub fn new(arch: Arch, capacity: usize) -> Self {
        let v = |n: usize| vec![0.0; capacity * n];
        let head = |n: usize| if arch.has_state() { v(n) } else { Vec::new() };
        Self {
            arch,
            batch: 0,
            capacity,
            warped: vec![0.0; IMAGE_BYTES],
            cols1: v(CONV1.positions() * CONV1.patch()),
            a1: v(CONV1.positions() * CONV1.c_out),
            cols2: v(CONV2.positions() * CONV2.patch()),
            a2: v(CONV2.positions() * CONV2.c_out),
            cols3: v(CONV3.positions() * CONV3.patch()),
            a3: v(FLAT),
            f: v(FEATURE),
            q: v(PROPRIO_DIM),
            p1: v(PROPRIO_HIDDEN),
            p2: v(PROPRIO_HIDDEN),
            z: v(Z),
            h1: head(HEAD_HIDDEN),
            h2: head(HEAD_HIDDEN),
            s: head(STATE),
            cin: v(arch.ctrl_in()),
            c1: v(arch.ctrl_hidden()),
            c2: v(arch.ctrl_hidden()),
            a: v(ACTION),
        }
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Samples in the last forward pass.
    pub fn batch(&self) -> usize {
        self.batch
    }

    pub fn arch(&self) -> Arch {
        self.arch
    }

    /// Raw head outputs of the last pass, `batch × 15`; `None` without a state head.
    pub fn state_raw(&self) -> Option<&[f32]> {
        self.arch.has_state().then(|| &self.s[..self.batch * STATE])
    }

    /// Raw controller outputs of the last pass, `batch × 6`.
    pub fn action_raw(&self) -> &[f32] {
        &self.a[..self.batch * ACTION]
    }
}

pub fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// `y = x Wᵀ + b` over `rows` rows, then ReLU if asked.
pub(crate) fn linear(p: &Params, l: usize, x: &[f32], rows: usize, y: &mut [f32], relu: bool) {
    let spec = p.arch.layers()[l];
    let bias = p.bias(l);
    for row in y[..rows * spec.out].chunks_exact_mut(spec.out) {
        row.copy_from_slice(bias);
    }
    matmul(
        y,
        MatRef::rows(x, rows, spec.fan_in),
        MatRef::rows(p.weight(l), spec.out, spec.fan_in).t(),
        true,
    );
    if relu {
        for v in &mut y[..rows * spec.out] {
            *v = v.max(0.0);
        }
    }
}

/// Runs the network on `inputs` (at most `act.capacity()` samples).
///
/// # Panics
/// If the batch exceeds the capacity, the activations are of another architecture or the
/// input slices are inconsistent (callers check user input before this point).
pub fn forward(p: &Params, norm: &Normalizer, inputs: &Inputs<'_>, act: &mut Activations) {
    let b = inputs.proprio.len() / PROPRIO_DIM;
    assert!(
        b <= act.capacity,
        "batch larger than the activation buffers"
    );
    assert_eq!(
        p.arch, act.arch,
        "parameters and activations of different architectures"
    );
    assert_eq!(
        inputs.images.len(),
        b * IMAGE_BYTES,
        "images and proprio disagree"
    );
    act.batch = b;

    // Image encoder.
    let lut = norm.image_lut();
    let rows1 = CONV1.positions() * CONV1.patch();
    let black = norm.blind.then(|| vec![0u8; IMAGE_BYTES]);
    for n in 0..b {
        let (image, aug) = match &black {
            // The learned-blind control sees a black image, never augmented.
            Some(black) => (black.as_slice(), ImageAug::NONE),
            None => (
                &inputs.images[n * IMAGE_BYTES..(n + 1) * IMAGE_BYTES],
                inputs.augs.map_or(ImageAug::NONE, |a| a[n]),
            ),
        };
        image_patches(
            image,
            &aug,
            &lut,
            &mut act.warped,
            &mut act.cols1[n * rows1..(n + 1) * rows1],
        );
    }
    linear(
        p,
        L_CONV1,
        &act.cols1,
        b * CONV1.positions(),
        &mut act.a1,
        true,
    );
    im2col(&CONV2, b, &act.a1, &mut act.cols2);
    linear(
        p,
        L_CONV2,
        &act.cols2,
        b * CONV2.positions(),
        &mut act.a2,
        true,
    );
    im2col(&CONV3, b, &act.a2, &mut act.cols3);
    linear(
        p,
        L_CONV3,
        &act.cols3,
        b * CONV3.positions(),
        &mut act.a3,
        true,
    );
    linear(p, L_FC, &act.a3, b, &mut act.f, true);

    // Proprioception.
    for n in 0..b {
        let q = norm.proprio(&inputs.proprio[n * PROPRIO_DIM..(n + 1) * PROPRIO_DIM]);
        act.q[n * PROPRIO_DIM..(n + 1) * PROPRIO_DIM].copy_from_slice(&q);
    }
    linear(p, L_PROPRIO1, &act.q, b, &mut act.p1, true);
    linear(p, L_PROPRIO2, &act.p1, b, &mut act.p2, true);

    // z = [f, p]: the perception head's input (the concat controller's).
    for n in 0..b {
        let z = &mut act.z[n * Z..(n + 1) * Z];
        z[..FEATURE].copy_from_slice(&act.f[n * FEATURE..(n + 1) * FEATURE]);
        z[FEATURE..].copy_from_slice(&act.p2[n * PROPRIO_HIDDEN..(n + 1) * PROPRIO_HIDDEN]);
    }
    if p.arch.has_state() {
        // Perception head g: z → ŝ.
        linear(p, L_HEAD1, &act.z, b, &mut act.h1, true);
        linear(p, L_HEAD2, &act.h1, b, &mut act.h2, true);
        linear(p, L_HEAD3, &act.h2, b, &mut act.s, false);
    }
    controller_input(p.arch, act);
    linear(p, L_CTRL1, &act.cin, b, &mut act.c1, true);
    linear(p, L_CTRL2, &act.c1, b, &mut act.c2, true);
    linear(p, L_CTRL3, &act.c2, b, &mut act.a, false);
}

/// Builds the controller's input, the one place that decides what the controller sees:
/// PFP `[ŝ, q]` (grasp as a probability; no image feature), bypass `[ŝ, q, f]`, concat `z`.
fn controller_input(arch: Arch, act: &mut Activations) {
    let width = arch.ctrl_in();
    for n in 0..act.batch {
        let s = if arch.has_state() {
            &act.s[n * STATE..(n + 1) * STATE]
        } else {
            &[]
        };
        controller_row(
            arch,
            s,
            &act.q[n * PROPRIO_DIM..(n + 1) * PROPRIO_DIM],
            &act.f[n * FEATURE..(n + 1) * FEATURE],
            &act.z[n * Z..(n + 1) * Z],
            &mut act.cin[n * width..(n + 1) * width],
        );
    }
}

/// One sample's controller input from its raw head output `s`, normalised proprioception
/// `q`, image feature `f` and `z` (see [`controller_input`]).
pub(crate) fn controller_row(
    arch: Arch,
    s: &[f32],
    q: &[f32],
    f: &[f32],
    z: &[f32],
    cin: &mut [f32],
) {
    if arch == Arch::Concat {
        cin.copy_from_slice(z);
        return;
    }
    cin[..STATE_CONT].copy_from_slice(&s[..STATE_CONT]);
    cin[STATE_CONT] = sigmoid(s[STATE_CONT]);
    cin[STATE..CTRL_IN].copy_from_slice(q);
    if arch == Arch::Bypass {
        cin[CTRL_IN..].copy_from_slice(f);
    }
}

/// Turns one sample's raw outputs into world units: the action (5 arm deltas in radians, then
/// the probability of closing the gripper) and, where there is one, the scene state (14
/// entries in metres, then the grasp probability).
pub fn decode(
    norm: &Normalizer,
    s_raw: Option<&[f32]>,
    a_raw: &[f32],
) -> ([f32; ACTION], Option<[f32; STATE]>) {
    let action = std::array::from_fn(|i| {
        if i < ACTION_CONT {
            a_raw[i] * norm.action_std[i] + norm.action_mean[i]
        } else {
            sigmoid(a_raw[i])
        }
    });
    let state = s_raw.map(|s_raw| {
        std::array::from_fn(|i| {
            if i < STATE_CONT {
                s_raw[i] * norm.state_std[i] + norm.state_mean[i]
            } else {
                sigmoid(s_raw[i])
            }
        })
    });
    (action, state)
}
