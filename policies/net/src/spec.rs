//! The fixed PFP architecture: layer sizes and the flat parameter layout.
//!
//! Sizes follow the seed (5 224 245 parameters): a NatureCNN image encoder
//! (3→32 8×8/4, 32→64 4×4/2, 64→64 3×3/1, flatten 4 096 → 1 024), a proprioception MLP
//! (11→128→128), the perception head g (1 152→512→512→15) and the controller h
//! (26→256→256→6), ReLU after every hidden layer.

use pfp_api::{IMAGE_SIDE, PROPRIO_DIM, SCENE_STATE_DIM};

/// A convolution without padding on channels-last (`H × W × C`) activations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConvSpec {
    pub c_in: usize,
    pub c_out: usize,
    pub kernel: usize,
    pub stride: usize,
    pub side_in: usize,
    pub side_out: usize,
}

impl ConvSpec {
    const fn new(c_in: usize, c_out: usize, kernel: usize, stride: usize, side_in: usize) -> Self {
        Self {
            c_in,
            c_out,
            kernel,
            stride,
            side_in,
            side_out: (side_in - kernel) / stride + 1,
        }
    }

    /// Length of one im2col patch row: `kernel² × c_in`, ordered `(ky, kx, c)`.
    pub const fn patch(&self) -> usize {
        self.kernel * self.kernel * self.c_in
    }

    /// Output positions per sample.
    pub const fn positions(&self) -> usize {
        self.side_out * self.side_out
    }
}

pub const CONV1: ConvSpec = ConvSpec::new(3, 32, 8, 4, IMAGE_SIDE);
pub const CONV2: ConvSpec = ConvSpec::new(32, 64, 4, 2, CONV1.side_out);
pub const CONV3: ConvSpec = ConvSpec::new(64, 64, 3, 1, CONV2.side_out);
/// Flattened encoder output, ordered `(h, w, c)`.
pub const FLAT: usize = CONV3.positions() * CONV3.c_out;
pub const FEATURE: usize = 1024;
pub const PROPRIO_HIDDEN: usize = 128;
pub const Z: usize = FEATURE + PROPRIO_HIDDEN;
pub const HEAD_HIDDEN: usize = 512;
pub const STATE: usize = SCENE_STATE_DIM;
/// Continuous state entries (all but the grasp flag).
pub const STATE_CONT: usize = STATE - 1;
pub const CTRL_IN: usize = STATE + PROPRIO_DIM;
pub const CTRL_HIDDEN: usize = 256;
pub const ACTION: usize = 6;
/// Continuous action entries (the five arm deltas).
pub const ACTION_CONT: usize = ACTION - 1;

/// One layer: `out × fan_in` weights (row-major, `y = W x + b`) and `out` biases.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LayerSpec {
    pub name: &'static str,
    pub out: usize,
    pub fan_in: usize,
}

impl LayerSpec {
    pub const fn weights(&self) -> usize {
        self.out * self.fan_in
    }
    pub const fn params(&self) -> usize {
        self.out * (self.fan_in + 1)
    }
}

const fn layer(name: &'static str, out: usize, fan_in: usize) -> LayerSpec {
    LayerSpec { name, out, fan_in }
}

pub const L_CONV1: usize = 0;
pub const L_CONV2: usize = 1;
pub const L_CONV3: usize = 2;
pub const L_FC: usize = 3;
pub const L_PROPRIO1: usize = 4;
pub const L_PROPRIO2: usize = 5;
pub const L_HEAD1: usize = 6;
pub const L_HEAD2: usize = 7;
pub const L_HEAD3: usize = 8;
pub const L_CTRL1: usize = 9;
pub const L_CTRL2: usize = 10;
pub const L_CTRL3: usize = 11;

/// Every layer in parameter order. Convolution weights are stored `[out, ky, kx, in]`.
pub const LAYERS: [LayerSpec; 12] = [
    layer("conv1", CONV1.c_out, CONV1.patch()),
    layer("conv2", CONV2.c_out, CONV2.patch()),
    layer("conv3", CONV3.c_out, CONV3.patch()),
    layer("fc", FEATURE, FLAT),
    layer("proprio1", PROPRIO_HIDDEN, PROPRIO_DIM),
    layer("proprio2", PROPRIO_HIDDEN, PROPRIO_HIDDEN),
    layer("head1", HEAD_HIDDEN, Z),
    layer("head2", HEAD_HIDDEN, HEAD_HIDDEN),
    layer("head3", STATE, HEAD_HIDDEN),
    layer("ctrl1", CTRL_HIDDEN, CTRL_IN),
    layer("ctrl2", CTRL_HIDDEN, CTRL_HIDDEN),
    layer("ctrl3", ACTION, CTRL_HIDDEN),
];

/// Start of each layer's weights in the flat parameter vector (its biases follow them).
pub const fn layer_offset(l: usize) -> usize {
    let mut off = 0;
    let mut i = 0;
    while i < l {
        off += LAYERS[i].params();
        i += 1;
    }
    off
}

/// Total parameter count.
pub const PARAM_COUNT: usize = layer_offset(LAYERS.len());

/// The shape a layer's weight tensor has in a model file.
pub fn weight_shape(l: usize) -> Vec<usize> {
    let spec = LAYERS[l];
    match l {
        L_CONV1 => vec![spec.out, CONV1.kernel, CONV1.kernel, CONV1.c_in],
        L_CONV2 => vec![spec.out, CONV2.kernel, CONV2.kernel, CONV2.c_in],
        L_CONV3 => vec![spec.out, CONV3.kernel, CONV3.kernel, CONV3.c_in],
        _ => vec![spec.out, spec.fan_in],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_match_the_seed() {
        assert_eq!(CONV1.side_out, 23);
        assert_eq!(CONV2.side_out, 10);
        assert_eq!(CONV3.side_out, 8);
        assert_eq!(FLAT, 4096);
        assert_eq!(PARAM_COUNT, 5_224_245);
    }
}
