//! Command-line surface of `manigraph`.

use clap::{Parser, Subcommand};

pub mod dataset;

/// Offline tools of manigraph: scene-graph datasets (and, later, training and evaluation).
#[derive(Debug, Parser)]
#[command(name = "manigraph", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Inspect and convert the MANIAC and Bimacs datasets.
    Dataset {
        #[command(subcommand)]
        command: dataset::DatasetCommand,
    },
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Dataset { command } => dataset::run(command),
    }
}
