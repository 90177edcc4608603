//! Benchmark (not a test): one step of the native int8 engine on every kernel this CPU can
//! run, random weights (the cost does not depend on the values), median over 2000 calls.
//!
//! Run: `cargo bench -p pfp-net --bench int8`. `PFP_INT8_BENCH_KERNEL=avx2` runs only that
//! kernel (for a profiler).

use std::time::Instant;

use pfp_net::{Arch, Int8Kernel, Model, Normalizer, Params, QuantNet};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = Model {
        params: Params::init(Arch::Pfp, 1),
        norm: Normalizer::identity(),
        info: "{}".into(),
    };
    let base = QuantNet::quantize(&model)?;
    let image: Vec<u8> = (0..pfp_net::IMAGE_BYTES)
        .map(|i| (i * 31 % 251) as u8)
        .collect();
    let proprio = [0.1f32; pfp_api::PROPRIO_DIM];
    let only = std::env::var("PFP_INT8_BENCH_KERNEL").ok();
    println!("cpu: {}", pfp_net::cpu_features());
    for kernel in Int8Kernel::available() {
        if only.as_deref().is_some_and(|k| k != kernel.name()) {
            continue;
        }
        let mut net = base.clone();
        net.set_kernel(kernel)?;
        let calls = if kernel == Int8Kernel::Portable {
            300
        } else {
            2000
        };
        let mut t = Vec::with_capacity(calls);
        for i in 0..calls + 100 {
            let t0 = Instant::now();
            std::hint::black_box(net.infer(&image, &proprio));
            if i >= 100 {
                t.push(t0.elapsed().as_secs_f64() * 1e3);
            }
        }
        t.sort_by(f64::total_cmp);
        println!(
            "native int8 {kernel:<12} median {:.3} ms, p99 {:.3} ms ({calls} calls)",
            t[t.len() / 2],
            t[t.len() * 99 / 100]
        );
    }
    Ok(())
}
