//! Per-thread buffers of the trainer and the validation pass.

use pfp_net::backward::Scratch;
use pfp_net::spec::{ACTION, STATE};
use pfp_net::{Activations, Arch, Params};

use crate::batch::Shard;

/// Per-thread buffers.
pub(crate) struct Worker {
    pub shard: Shard,
    pub act: Activations,
    pub scratch: Scratch,
    pub grad: Params,
    pub d_state: Vec<f32>,
    pub d_action: Vec<f32>,
}

impl Worker {
    pub fn new(arch: Arch, capacity: usize, recorded_action_weight: f32) -> Self {
        Self {
            shard: Shard::new(capacity, recorded_action_weight),
            act: Activations::new(arch, capacity),
            scratch: Scratch::new(arch, capacity),
            grad: Params::zeros(arch),
            d_state: vec![0.0; capacity * STATE],
            d_action: vec![0.0; capacity * ACTION],
        }
    }

    pub fn capacity(&self) -> usize {
        self.act.capacity()
    }
}
