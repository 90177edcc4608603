//! `pfp`: PFP Studio's one binary. Each subcommand lives in its own file under `cli/`.

use clap::Parser as _;

fn main() -> std::process::ExitCode {
    pfp_app::init_tracing();
    let cli = pfp_app::cli::Cli::parse();
    match cli.run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
