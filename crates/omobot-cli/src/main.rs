//! `omobot`: the command line of the omobot workspace.
#![allow(clippy::print_stdout, clippy::print_stderr)]

mod bench;
mod detect;
mod model_path;

use clap::{Parser, Subcommand};

/// Fall detection and drive tools for the Omobot low-cost home robot.
#[derive(Parser)]
#[command(name = "omobot", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Detect persons and judge falls in images.
    Detect(detect::DetectArgs),
    /// Measure the pipeline's stages against bare model inference.
    Bench(bench::BenchArgs),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Detect(args) => detect::run(args),
        Command::Bench(args) => bench::run(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
