//! glibc's malloc thresholds for training. A training step allocates and frees buffers of
//! a few megabytes each (activations, gradients, patch matrices). By default glibc maps
//! buffers above its (dynamic) mmap threshold afresh and trims the heap's free top back to
//! the kernel, so every step pays for page faults on memory it just had. Raising
//! the mmap threshold to glibc's largest (32 MiB) and the trim threshold to 1 GiB keeps the
//! buffers in the heap between steps. Measured with `cargo bench -p pfp-act-train --bench
//! act_train --profile dev -- small`, machine otherwise paused: the forward pass took 83–89 ms
//! per step as glibc comes (4 runs) and 68–75 ms with both thresholds set (7 runs, through
//! `GLIBC_TUNABLES` or this function); backward and AdamW did not change, and whole steps
//! (26–31 samples/s) vary too much here to show more. The trim threshold alone made a step
//! much slower (18.7 samples/s, one run): setting any threshold turns off glibc's dynamic
//! one, so the mmap threshold must be set with it. Weights and results do not change.

/// Sets both thresholds for the whole process (once is enough; again is harmless). A no-op
/// where the C library is not glibc.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
#[allow(unsafe_code)]
pub fn keep_large_buffers() {
    use std::ffi::c_int;
    // glibc's `malloc.h`.
    const M_TRIM_THRESHOLD: c_int = -1;
    const M_MMAP_THRESHOLD: c_int = -3;
    unsafe extern "C" {
        fn mallopt(param: c_int, value: c_int) -> c_int;
    }
    // SAFETY: `mallopt` takes plain integers and does its own locking of malloc's state, so
    // it may be called from any thread at any time; an option it rejects returns 0.
    let set = unsafe {
        [
            mallopt(M_MMAP_THRESHOLD, 32 << 20),
            mallopt(M_TRIM_THRESHOLD, 1 << 30),
        ]
    };
    if set.contains(&0) {
        tracing::debug!(?set, "glibc rejected a malloc threshold");
    }
}

/// Sets both thresholds for the whole process (a no-op where the C library is not glibc).
#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
pub fn keep_large_buffers() {}
