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
    /// The dimensionless numbers of a scene's particles and which terms of the model matter.
    Regime(cli::regime::Args),
}

/// Commands that only print end quietly when their reader goes away (`cemdem info f | head`),
/// as other Unix tools do, instead of panicking on the broken pipe. Commands that run or stream
/// keep Rust's ignored SIGPIPE so that a viewer disconnecting cannot kill a run mid-recording.
fn exit_quietly_on_broken_pipe() {
    // SAFETY: called before any other thread exists; restores the default disposition.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    let command = Cli::parse().command;
    if matches!(command, Command::Forces(_) | Command::Info(_) | Command::Regime(_)) {
        exit_quietly_on_broken_pipe();
    }
    let result = match command {
        Command::Forces(a) => cli::forces::main(a),
        Command::Run(a) => cli::run::main(a),
        Command::Replay(a) => cli::replay::main(a),
        Command::Info(a) => cli::info::main(a),
        Command::Bench(a) => cli::bench::main(a),
        Command::Regime(a) => cli::regime::main(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
