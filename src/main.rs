use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cli;

/// Discrete Element Method for adhesive cementitious micro-particles settling in pore solution.
#[derive(Parser)]
#[command(name = "cemdem", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the force laws and contact parameters of one pair of particles.
    Forces(cli::forces::Args),
    /// Run a scene, writing an MCAP recording.
    Run(cli::run::Args),
    /// Recompute packing and structure from recordings.
    Replay(cli::replay::Args),
    /// Describe what a recording holds.
    Info(cli::info::Args),
    /// Measure throughput, time per stage and memory on a scene.
    Bench(cli::bench::Args),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Forces(a) => cli::forces::main(a),
        Command::Run(a) => cli::run::main(a),
        Command::Replay(a) => cli::replay::main(a),
        Command::Info(a) => cli::info::main(a),
        Command::Bench(a) => cli::bench::main(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
