//! Command-line definition: one file per subcommand.

mod eval;
mod render;
mod setup_meshes;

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
    /// Renders the overview image of an episode's first frame to a PNG file.
    Render(render::RenderArgs),
    /// Decimates the official SO-101 meshes for fast software rendering (run by the set-up).
    SetupMeshes(setup_meshes::SetupMeshesArgs),
}

impl Cli {
    pub fn run(self) -> anyhow::Result<()> {
        match self.command {
            Command::Eval(args) => eval::run(args),
            Command::Render(args) => render::run(args),
            Command::SetupMeshes(args) => setup_meshes::run(args),
        }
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
