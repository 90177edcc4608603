//! The follower as the hardware source shares it: behind a mutex, so that the safety thread
//! can halt it while the control thread is inside a bus transaction.

use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use anyhow::Context as _;
use pfp_feetech::{AbortHandle, So101Arm};

use super::source::Halter;

/// The follower, shared with the safety thread.
pub(crate) type SharedArm = Arc<Mutex<So101Arm>>;

pub(crate) fn lock(arm: &SharedArm) -> MutexGuard<'_, So101Arm> {
    arm.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The safety thread's way to the follower. The control thread may be inside a bus
/// transaction holding the arm's lock (a stalled bus waits out every timeout and retry), so
/// the halter aborts that transaction first, takes the lock within a few milliseconds, and
/// halts with a latch: no goal the control thread computed before the halt is written after
/// it, and torque stays off until the operator's Reset releases it.
pub(crate) struct ArmHalter {
    pub(crate) arm: SharedArm,
    pub(crate) abort: AbortHandle,
}

impl Halter for ArmHalter {
    fn halt(&self) -> anyhow::Result<()> {
        self.abort.abort();
        let mut arm = lock(&self.arm);
        self.abort.clear();
        arm.halt_latched("emergency stop or watchdog")
            .context("halting the follower")
    }
}
