//! The ways out of a process that drives an arm: a panic anywhere halts it, and an exit that
//! could not confirm torque off says so plainly.
//!
//! The panic hook sets a flag that every safety thread watches (`pfp-safety` halts the arm
//! through its halter within 5 ms, as on the emergency stop), then tells the operator to
//! check the arm, and hands on to the default hook.

use std::sync::atomic::{AtomicBool, Ordering};

static PANICKED: AtomicBool = AtomicBool::new(false);

/// Whether any thread of this process has panicked.
pub fn panicked() -> bool {
    PANICKED.load(Ordering::Acquire)
}

/// Installs the hook (once, first thing in `main`).
pub fn install_panic_hook() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        PANICKED.store(true, Ordering::Release);
        default(info);
        eprintln!(
            "pfp: a thread panicked; any arm this process drives is being halted (torque off \
             or hold, as configured). If the arm does not go limp or stop, cut its power."
        );
    }));
}

/// Tells the operator that torque may still be on, and what to do.
pub fn torque_may_be_on(reason: &str) {
    eprintln!(
        "WARNING: torque off could not be confirmed ({reason}). The follower's motors may \
         still hold torque: cut the arm's power supply before touching it."
    );
}
