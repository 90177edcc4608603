//! Times ACT's native inference pass at LeRobot's default size on a random checkpoint
//! (for profiling: `perf record` this example).
//!
//! `cargo run -p pfp-act --example chunk_time --profile dev -- [SIDE] [CALLS]`

use pfp_act::fixture::Fixture;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let side = args.first().copied().unwrap_or(96);
    let calls = args.get(1).copied().unwrap_or(20);
    let dir = std::env::temp_dir().join(format!("pfp-act-chunk-time-{}", std::process::id()));
    Fixture::lerobot_default(side, side).write(&dir)?;
    let net = pfp_act::ActNet::load(&pfp_act::Checkpoint::open(&dir)?)?;
    let image: Vec<u8> = (0..side * side * 3).map(|i| (i * 31 % 251) as u8).collect();
    let state = [1.0f32, -2.0, 3.0, 0.5, 10.0, 40.0];
    let input = pfp_act::ActInput {
        images: vec![&image],
        state: Some(&state),
        env_state: None,
    };
    let t0 = std::time::Instant::now();
    for _ in 0..calls {
        std::hint::black_box(net.predict_chunk(&input)?);
    }
    println!(
        "{:.1} ms per chunk",
        t0.elapsed().as_secs_f64() * 1e3 / calls as f64
    );
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
