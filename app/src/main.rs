//! `pfp`: PFP Studio's one binary. Each subcommand lives in its own file under `cli/`.

use clap::Parser as _;

fn main() -> std::process::ExitCode {
    let cli = pfp_app::cli::Cli::parse();
    if !matches!(cli.command, pfp_app::cli::Command::Gui(_)) {
        rasterize_on_calling_threads();
    }
    pfp_app::init_tracing();
    pfp_app::deploy::exit::install_panic_hook();
    match cli.run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Mesa's software rasterizer (llvmpipe) hands every frame to its own thread pool, one thread
/// per core by default. Headless commands already run one simulator per core, and at 96×96
/// the hand-off costs more than it saves: rasterizing on the calling thread renders the same
/// pixels, and `pfp eval` on 2 cores runs 1.4 times the steps per second (`cargo bench -p
/// pfp-app --bench eval`). The GUI keeps Mesa's default, and a value the user set is kept.
#[allow(unsafe_code)]
fn rasterize_on_calling_threads() {
    if std::env::var_os("LP_NUM_THREADS").is_none() {
        // SAFETY: called first thing in `main`, before any thread exists, so nothing can read
        // or write the environment concurrently.
        unsafe { std::env::set_var("LP_NUM_THREADS", "0") };
    }
}
