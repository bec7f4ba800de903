//! Command-line surface of `manigraph`.

use std::path::Path;

use anyhow::Context as _;
use clap::{Parser, Subcommand};

pub mod baseline;
pub mod compare;
pub mod dataset;
pub mod demo_accuracy;
pub mod demo_files;
pub mod model;
pub mod plot_graph;
pub mod reconstruct;
pub mod synth;
pub mod vision;
pub mod vision_demo_scores;
pub mod vision_hand;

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
    /// Train a graph network from a YAML run configuration.
    Train(model::TrainArgs),
    /// Score a trained model on a dataset split (metrics JSON + confusion matrix PNG).
    Evaluate(model::EvaluateArgs),
    /// Compare two `evaluate --with-predictions` reports on the same windows: a paired
    /// demonstration bootstrap of the second model's scores minus the first's.
    Compare(compare::CompareArgs),
    /// Pool several `evaluate --with-predictions` reports (a cross-validation's held-out
    /// folds) into one metrics JSON, with the demonstration bootstrap's intervals.
    Pool(compare::PoolArgs),
    /// Average several `--with-predictions` reports on the same windows (an ensemble of a
    /// network and the baseline, say) into one metrics JSON.
    Average(compare::AverageArgs),
    /// Fit the token baseline (event tokens + logistic regression, no graph network) to a
    /// run configuration's training windows and score it on one split.
    Baseline(baseline::BaselineArgs),
    /// Draw several `evaluate --bootstrap` reports' intervals (one row each) against goals.
    PlotIntervals(compare::PlotIntervalsArgs),
    /// Time a training epoch and single-window / batched inference, with and without the
    /// edge-type speed-up.
    Bench(model::BenchArgs),
    /// Render scripted demonstrations of the MANIAC actions: RealSense `.bag` + ground truth.
    Synth(synth::SynthArgs),
    /// Score `/action_prediction` on synthetic demonstrations of every action (the thesis's
    /// Table 12 analogue), through the builder and predictor logic, no middleware.
    EvaluateDemos(demo_accuracy::DemoAccuracyArgs),
    /// Draw scene graphs (node-link JSON, as `dataset export` writes) as PNG pictures.
    PlotGraph(plot_graph::PlotGraphArgs),
    /// Draw windows beside the graphs their codes decode to (count decoder), as PNG.
    Reconstruct(reconstruct::ReconstructArgs),
    /// Train and evaluate the perception networks on synthetic images.
    Vision {
        #[command(subcommand)]
        command: vision::VisionCommand,
    },
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Dataset { command } => dataset::run(command),
        Command::Train(args) => model::run_train(&args),
        Command::Evaluate(args) => model::run_evaluate(&args),
        Command::Compare(args) => compare::run_compare(&args),
        Command::Pool(args) => compare::run_pool(&args),
        Command::Average(args) => compare::run_average(&args),
        Command::Baseline(args) => baseline::run_baseline(&args),
        Command::PlotIntervals(args) => compare::run_plot_intervals(&args),
        Command::Bench(args) => model::run_bench(&args),
        Command::Synth(args) => synth::run_synth(&args),
        Command::EvaluateDemos(args) => demo_accuracy::run_demo_accuracy(&args),
        Command::PlotGraph(args) => plot_graph::run_plot_graph(&args),
        Command::Reconstruct(args) => reconstruct::run_reconstruct(&args),
        Command::Vision { command } => vision::run(command),
    }
}

/// Creates the folder `path` is to be written in, where it has one.
fn create_parent_dir(path: &Path) -> anyhow::Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating {}", parent.display()))?;
    }
    Ok(())
}

/// Writes `value` as pretty JSON to `path`, creating its folder.
fn write_json(path: &Path, value: &impl serde::Serialize) -> anyhow::Result<()> {
    create_parent_dir(path)?;
    std::fs::write(path, serde_json::to_string_pretty(value)?)
        .with_context(|| format!("writing {}", path.display()))
}
