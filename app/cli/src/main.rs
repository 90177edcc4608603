//! `pfp`: PFP Studio's one binary: argument parsing and printing, one file per subcommand.
//! The work itself is the libraries' below: `pfp-deploy` (the loop on an arm or in the
//! simulator), `pfp-lab` (evaluation, training pipelines, the study) and `pfp-gui`.

mod adapt;
mod bus;
mod bus_emulate;
mod bus_scan;
mod calibrate;
mod camera_calibrate;
mod check_arm;
mod collect;
mod dagger;
mod dataset;
mod dataset_trim;
mod domain;
mod episode_list;
mod eval;
mod export;
mod find_port;
mod gui;
mod protection_args;
mod quantize;
mod render;
mod replay;
mod replay_sim;
mod run;
mod run_keys;
mod run_report;
mod setup_meshes;
mod setup_motors;
mod source_args;
mod speed_args;
mod study;
mod teleop;
mod train;
mod train_act;
mod train_args;
mod train_data;

use clap::{Parser, Subcommand};

/// PFP Studio: Perception-Factored Policies for the SO-101 arm, from simulation to hardware.
#[derive(Debug, Parser)]
#[command(name = "pfp", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Headless rollouts of a policy in the benchmark; prints and optionally writes a summary.
    Eval(eval::EvalArgs),
    /// Records oracle demonstrations (image, proprioception, action, privileged state).
    Collect(collect::CollectArgs),
    /// Trains a policy (the PFP family or ACT) on recorded episodes (resumes from the output
    /// folder).
    Train(train_args::TrainArgs),
    /// Filtered DAgger: student rollouts relabelled by the oracle, filtered, aggregated, retrained.
    Dagger(dagger::DaggerArgs),
    /// Fits a policy to a new domain (your desk): collect there, fine-tune, DAgger, quantize.
    Adapt(adapt::AdaptArgs),
    /// Runs the deployment loop headless (simulator or camera + arm); teleoperates, records.
    Run(Box<run::RunArgs>),
    /// The desktop app: camera view with the policy's overlay, controls, emergency stop.
    Gui(gui::GuiArgs),
    /// Exports a trained model to ONNX (fp32, normalisation folded in).
    Export(export::ExportArgs),
    /// Weight-only post-training quantization of an ONNX model (8, 6 or 4 bits).
    Quantize(quantize::QuantizeArgs),
    /// Renders the overview image of an episode's first frame to a PNG file.
    Render(render::RenderArgs),
    /// Decimates the official SO-101 meshes for fast software rendering (run by the set-up).
    SetupMeshes(setup_meshes::SetupMeshesArgs),
    /// Servo-bus tools: a virtual SO-101 on a pseudo-terminal, a scan of a bus.
    Bus(bus::BusArgs),
    /// Records an arm's homing offsets and joint ranges into a LeRobot calibration file.
    Calibrate(calibrate::CalibrateArgs),
    /// A new arm's first look, torque off, nothing written: each joint against its calibrated
    /// range, the calibration its servos hold (swapped ports), supply voltage, temperature.
    CheckArm(check_arm::CheckArmArgs),
    /// Gives the six motors ids 1..6 and 1 Mbaud, one motor at a time.
    SetupMotors(setup_motors::SetupMotorsArgs),
    /// Finds the arm's serial port (the one that disappears when unplugged).
    FindPort(find_port::FindPortArgs),
    /// The leader arm drives the follower; prints the loop rate and error counts.
    Teleop(teleop::TeleopArgs),
    /// Replays a recorded episode's actions on the follower at the data set's rate.
    Replay(replay::ReplayArgs),
    /// Recorded data sets: what one holds.
    Dataset(dataset::DatasetArgs),
    /// Simulator domains: one made from a calibrated camera view of a desk.
    Domain(domain::DomainArgs),
    /// Solves the camera's pose from known points and their pixels; writes the camera pose file.
    CameraCalibrate(camera_calibrate::CameraCalibrateArgs),
    /// The study of Tables 1–3 (architectures, λ_priv, weight precision): resumable; writes
    /// results.json and the report.
    Study(study::StudyArgs),
}

impl Cli {
    pub fn run(self) -> anyhow::Result<()> {
        match self.command {
            Command::Eval(args) => eval::run(args),
            Command::Collect(args) => collect::run(args),
            Command::Train(args) => train::run(args),
            Command::Dagger(args) => dagger::run(args),
            Command::Adapt(args) => adapt::run(args),
            Command::Run(args) => run::run(*args),
            Command::Gui(args) => gui::run(args),
            Command::Export(args) => export::run(args),
            Command::Quantize(args) => quantize::run(args),
            Command::Render(args) => render::run(args),
            Command::SetupMeshes(args) => setup_meshes::run(args),
            Command::Bus(args) => bus::run(args),
            Command::Calibrate(args) => calibrate::run(args),
            Command::CheckArm(args) => check_arm::run(args),
            Command::SetupMotors(args) => setup_motors::run(args),
            Command::FindPort(args) => find_port::run(args),
            Command::Teleop(args) => teleop::run(args),
            Command::Replay(args) => replay::run(args),
            Command::Dataset(args) => dataset::run(args),
            Command::Domain(args) => domain::run(args),
            Command::CameraCalibrate(args) => camera_calibrate::run(args),
            Command::Study(args) => study::run(args),
        }
    }
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    if !matches!(cli.command, Command::Gui(_)) {
        rasterize_on_calling_threads();
    }
    init_tracing();
    pfp_deploy::exit::install_panic_hook();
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
/// pfp-cli --bench eval`). The GUI keeps Mesa's default, and a value the user set is kept.
/// Sets up the `tracing` subscriber once, from `RUST_LOG` (default: warnings only).
fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .init();
}

#[allow(unsafe_code)]
fn rasterize_on_calling_threads() {
    if std::env::var_os("LP_NUM_THREADS").is_none() {
        // SAFETY: called first thing in `main`, before any thread exists, so nothing can read
        // or write the environment concurrently.
        unsafe { std::env::set_var("LP_NUM_THREADS", "0") };
    }
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory as _;

    #[test]
    fn cli_definition_is_consistent() {
        super::Cli::command().debug_assert();
    }
}
