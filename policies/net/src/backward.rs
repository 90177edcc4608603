//! The backward pass of [`crate::forward::forward`] for this fixed graph.

use pfp_api::PROPRIO_DIM;

use crate::conv::col2im;
use crate::forward::{Activations, sigmoid};
use crate::matmul::{MatRef, matmul};
use crate::params::Params;
use crate::spec::*;

/// Gradient buffers of the backward pass, sized like an [`Activations`].
#[derive(Debug, Clone)]
pub struct Scratch {
    dc2: Vec<f32>,
    dc1: Vec<f32>,
    dcin: Vec<f32>,
    ds: Vec<f32>,
    dh2: Vec<f32>,
    dh1: Vec<f32>,
    dz: Vec<f32>,
    df: Vec<f32>,
    dp2: Vec<f32>,
    dp1: Vec<f32>,
    da3: Vec<f32>,
    dcols3: Vec<f32>,
    da2: Vec<f32>,
    dcols2: Vec<f32>,
    da1: Vec<f32>,
}

impl Scratch {
    pub fn new(arch: Arch, capacity: usize) -> Self {
        let v = |n: usize| vec![0.0; capacity * n];
        Self {
            dc2: v(arch.ctrl_hidden()),
            dc1: v(arch.ctrl_hidden()),
            dcin: v(arch.ctrl_in()),
            ds: v(STATE),
            dh2: v(HEAD_HIDDEN),
            dh1: v(HEAD_HIDDEN),
            dz: v(Z),
            df: v(FEATURE),
            dp2: v(PROPRIO_HIDDEN),
            dp1: v(PROPRIO_HIDDEN),
            da3: v(FLAT),
            dcols3: v(CONV3.positions() * CONV3.patch()),
            da2: v(CONV2.positions() * CONV2.c_out),
            dcols2: v(CONV2.positions() * CONV2.patch()),
            da1: v(CONV1.positions() * CONV1.c_out),
        }
    }
}

/// Zeroes `d` where the ReLU output `y` is not positive.
fn relu_mask(d: &mut [f32], y: &[f32]) {
    for (d, &y) in d.iter_mut().zip(y) {
        if y <= 0.0 {
            *d = 0.0;
        }
    }
}

/// Weight and bias gradients of layer `l` from `dy` (`rows × out`, pre-activation) and its
/// input `x` (`rows × fan_in`); optionally the input gradient `dx` (`rows × fan_in`).
fn linear_back(
    p: &Params,
    g: &mut Params,
    l: usize,
    x: &[f32],
    dy: &[f32],
    rows: usize,
    dx: Option<&mut [f32]>,
) {
    let spec = p.arch.layers()[l];
    let (gw, gb) = g.layer_mut(l);
    // dW = dyᵀ x.
    matmul(
        gw,
        MatRef::rows(dy, rows, spec.out).t(),
        MatRef::rows(x, rows, spec.fan_in),
        false,
    );
    gb.fill(0.0);
    for row in dy[..rows * spec.out].chunks_exact(spec.out) {
        for (b, d) in gb.iter_mut().zip(row) {
            *b += d;
        }
    }
    if let Some(dx) = dx {
        // dx = dy W.
        matmul(
            dx,
            MatRef::rows(dy, rows, spec.out),
            MatRef::rows(p.weight(l), spec.out, spec.fan_in),
            false,
        );
    }
}

/// Overwrites `g` with the gradient of the loss, given the loss gradients with respect to the
/// raw head output (`d_state`, `batch × 15`; ignored without a state head) and the raw
/// controller output (`d_action`, `batch × 6`) of the forward pass recorded in `act`.
pub fn backward(
    p: &Params,
    act: &Activations,
    d_state: &[f32],
    d_action: &[f32],
    g: &mut Params,
    sc: &mut Scratch,
) {
    let (b, arch) = (act.batch, act.arch);
    let (hidden, width) = (arch.ctrl_hidden(), arch.ctrl_in());

    // Controller.
    linear_back(p, g, L_CTRL3, &act.c2, d_action, b, Some(&mut sc.dc2));
    relu_mask(&mut sc.dc2[..b * hidden], &act.c2);
    linear_back(p, g, L_CTRL2, &act.c1, &sc.dc2, b, Some(&mut sc.dc1));
    relu_mask(&mut sc.dc1[..b * hidden], &act.c1);
    linear_back(p, g, L_CTRL1, &act.cin, &sc.dc1, b, Some(&mut sc.dcin));

    if arch == Arch::Concat {
        // The controller's input is z itself.
        sc.dz[..b * Z].copy_from_slice(&sc.dcin[..b * Z]);
    } else {
        // ŝ receives the state loss and the controller's gradient (through the sigmoid on
        // grasp).
        for n in 0..b {
            let ds = &mut sc.ds[n * STATE..(n + 1) * STATE];
            let dcin = &sc.dcin[n * width..(n + 1) * width];
            let s = &act.s[n * STATE..(n + 1) * STATE];
            let dl = &d_state[n * STATE..(n + 1) * STATE];
            for i in 0..STATE_CONT {
                ds[i] = dl[i] + dcin[i];
            }
            let sg = sigmoid(s[STATE_CONT]);
            ds[STATE_CONT] = dl[STATE_CONT] + dcin[STATE_CONT] * sg * (1.0 - sg);
        }
        // Perception head.
        linear_back(p, g, L_HEAD3, &act.h2, &sc.ds, b, Some(&mut sc.dh2));
        relu_mask(&mut sc.dh2[..b * HEAD_HIDDEN], &act.h2);
        linear_back(p, g, L_HEAD2, &act.h1, &sc.dh2, b, Some(&mut sc.dh1));
        relu_mask(&mut sc.dh1[..b * HEAD_HIDDEN], &act.h1);
        linear_back(p, g, L_HEAD1, &act.z, &sc.dh1, b, Some(&mut sc.dz));
    }
    for n in 0..b {
        let dz = &sc.dz[n * Z..(n + 1) * Z];
        let df = &mut sc.df[n * FEATURE..(n + 1) * FEATURE];
        df.copy_from_slice(&dz[..FEATURE]);
        if arch == Arch::Bypass {
            // The bypass controller also reads the image features directly.
            let dcin = &sc.dcin[n * width + CTRL_IN..(n + 1) * width];
            for (d, c) in df.iter_mut().zip(dcin) {
                *d += c;
            }
        }
        sc.dp2[n * PROPRIO_HIDDEN..(n + 1) * PROPRIO_HIDDEN].copy_from_slice(&dz[FEATURE..]);
    }

    // Proprioception MLP (its input needs no gradient).
    relu_mask(&mut sc.dp2[..b * PROPRIO_HIDDEN], &act.p2);
    linear_back(p, g, L_PROPRIO2, &act.p1, &sc.dp2, b, Some(&mut sc.dp1));
    relu_mask(&mut sc.dp1[..b * PROPRIO_HIDDEN], &act.p1);
    linear_back(p, g, L_PROPRIO1, &act.q, &sc.dp1, b, None);
    debug_assert_eq!(arch.layers()[L_PROPRIO1].fan_in, PROPRIO_DIM);

    // Image encoder.
    relu_mask(&mut sc.df[..b * FEATURE], &act.f);
    linear_back(p, g, L_FC, &act.a3, &sc.df, b, Some(&mut sc.da3));
    relu_mask(&mut sc.da3[..b * FLAT], &act.a3);
    let r3 = b * CONV3.positions();
    linear_back(p, g, L_CONV3, &act.cols3, &sc.da3, r3, Some(&mut sc.dcols3));
    col2im(&CONV3, b, &sc.dcols3, &mut sc.da2);
    relu_mask(&mut sc.da2[..b * CONV2.positions() * CONV2.c_out], &act.a2);
    let r2 = b * CONV2.positions();
    linear_back(p, g, L_CONV2, &act.cols2, &sc.da2, r2, Some(&mut sc.dcols2));
    col2im(&CONV2, b, &sc.dcols2, &mut sc.da1);
    relu_mask(&mut sc.da1[..b * CONV1.positions() * CONV1.c_out], &act.a1);
    let r1 = b * CONV1.positions();
    // The image is data: conv1 needs no input gradient.
    linear_back(p, g, L_CONV1, &act.cols1, &sc.da1, r1, None);
}
