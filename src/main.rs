use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = zerobot::cli::Cli::parse();
    zerobot::cli::run(cli)
}
