//! The three architectures of the study: layer sizes and the flat parameter layout.
//!
//! All share a NatureCNN image encoder (3→32 8×8/4, 32→64 4×4/2, 64→64 3×3/1, flatten
//! 4 096 → 1 024) and a proprioception MLP (11→128→128), ReLU after every hidden layer.
//!
//! * [`Arch::Pfp`] (the seed's, 5 224 245 parameters): the perception head g
//!   (1 152→512→512→15) and the controller h (26→256→256→6), whose only inputs are the
//!   predicted state ŝ and the proprioception.
//! * [`Arch::Bypass`] (DextrAH-G-inspired, 5 486 389; the seed's is 5.7 M): the same head,
//!   and a controller that also sees the image feature vector (1 050→256→256→6).
//! * [`Arch::Concat`] (direct image-to-action, 5 770 022; the seed's is 5.9 M): no state
//!   head; the encoder and proprioception features go straight to an action MLP
//!   (1 152→768→768→6).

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

/// The bypass controller's input: ŝ, the proprioception and the image feature vector.
pub const BYPASS_CTRL_IN: usize = CTRL_IN + FEATURE;
/// The concat action MLP's width.
pub const CONCAT_HIDDEN: usize = 768;

const fn layers(ctrl_in: usize, ctrl_hidden: usize, head: bool) -> [LayerSpec; 12] {
    let (hh, hz, hs) = if head {
        (HEAD_HIDDEN, Z, STATE)
    } else {
        (0, 0, 0)
    };
    [
        layer("conv1", CONV1.c_out, CONV1.patch()),
        layer("conv2", CONV2.c_out, CONV2.patch()),
        layer("conv3", CONV3.c_out, CONV3.patch()),
        layer("fc", FEATURE, FLAT),
        layer("proprio1", PROPRIO_HIDDEN, PROPRIO_DIM),
        layer("proprio2", PROPRIO_HIDDEN, PROPRIO_HIDDEN),
        layer("head1", hh, hz),
        layer("head2", hh, hh),
        layer("head3", hs, hh),
        layer("ctrl1", ctrl_hidden, ctrl_in),
        layer("ctrl2", ctrl_hidden, ctrl_hidden),
        layer("ctrl3", ACTION, ctrl_hidden),
    ]
}

/// Every layer of each architecture in parameter order (a layer an architecture lacks has no
/// parameters). Convolution weights are stored `[out, ky, kx, in]`.
const PFP_LAYERS: [LayerSpec; 12] = layers(CTRL_IN, CTRL_HIDDEN, true);
const BYPASS_LAYERS: [LayerSpec; 12] = layers(BYPASS_CTRL_IN, CTRL_HIDDEN, true);
const CONCAT_LAYERS: [LayerSpec; 12] = layers(Z, CONCAT_HIDDEN, false);

/// Which network: what the controller sees.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Arch {
    /// Only ŝ and the proprioception (the forced bottleneck).
    #[default]
    Pfp,
    /// ŝ, the proprioception and the image features (ŝ still supervised).
    Bypass,
    /// The image and proprioception features, no state head.
    Concat,
}

impl Arch {
    pub const ALL: [Arch; 3] = [Arch::Pfp, Arch::Bypass, Arch::Concat];

    pub const fn name(self) -> &'static str {
        match self {
            Arch::Pfp => "pfp",
            Arch::Bypass => "bypass",
            Arch::Concat => "concat",
        }
    }

    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.name() == name)
    }

    pub const fn layers(self) -> &'static [LayerSpec; 12] {
        match self {
            Arch::Pfp => &PFP_LAYERS,
            Arch::Bypass => &BYPASS_LAYERS,
            Arch::Concat => &CONCAT_LAYERS,
        }
    }

    /// Whether the network predicts the scene state.
    pub const fn has_state(self) -> bool {
        !matches!(self, Arch::Concat)
    }

    /// Width of the controller's input and hidden layers.
    pub const fn ctrl_in(self) -> usize {
        self.layers()[L_CTRL1].fan_in
    }

    pub const fn ctrl_hidden(self) -> usize {
        self.layers()[L_CTRL1].out
    }

    /// Start of layer `l`'s weights in the flat parameter vector (its biases follow them).
    pub const fn layer_offset(self, l: usize) -> usize {
        let layers = self.layers();
        let mut off = 0;
        let mut i = 0;
        while i < l {
            off += layers[i].params();
            i += 1;
        }
        off
    }

    /// Total parameter count.
    pub const fn param_count(self) -> usize {
        self.layer_offset(12)
    }

    /// Whether layer `l` exists in this architecture.
    pub const fn has_layer(self, l: usize) -> bool {
        self.layers()[l].params() > 0
    }

    /// The shape layer `l`'s weight tensor has in a model file.
    pub fn weight_shape(self, l: usize) -> Vec<usize> {
        let spec = self.layers()[l];
        match l {
            L_CONV1 => vec![spec.out, CONV1.kernel, CONV1.kernel, CONV1.c_in],
            L_CONV2 => vec![spec.out, CONV2.kernel, CONV2.kernel, CONV2.c_in],
            L_CONV3 => vec![spec.out, CONV3.kernel, CONV3.kernel, CONV3.c_in],
            _ => vec![spec.out, spec.fan_in],
        }
    }
}

impl std::fmt::Display for Arch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The seed's PFP parameter count.
pub const PARAM_COUNT: usize = Arch::Pfp.param_count();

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
        // Within 10 % of the seed's 5.7 M and 5.9 M.
        assert_eq!(Arch::Bypass.param_count(), 5_486_389);
        assert_eq!(Arch::Concat.param_count(), 5_770_022);
        assert!(!Arch::Concat.has_layer(L_HEAD1) && Arch::Bypass.has_layer(L_HEAD3));
        assert_eq!(Arch::parse("bypass"), Some(Arch::Bypass));
    }
}
