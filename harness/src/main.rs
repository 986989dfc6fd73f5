//! `harness`: the command-line co-simulation master.

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

use harness::archive::FmuArchive;

#[derive(Parser)]
#[command(
    name = "harness",
    version,
    about = "Co-simulation master for FMI 2.0 Co-Simulation FMUs"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Show the variables, capabilities and model structure of an FMU.
    Inspect {
        /// A .fmu file or an unzipped FMU folder.
        fmu: PathBuf,
    },
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = run(cli) {
        eprintln!("harness: error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Inspect { fmu } => {
            let archive = FmuArchive::open(&fmu)?;
            print!("{}", harness::inspect::report(&archive.description));
        }
    }
    Ok(())
}
