//! `manigraph baseline`: the token baseline (no graph network) fitted to a run
//! configuration's training windows and scored on one split, in `evaluate`'s report format
//! (so `compare`, `pool` and `average` read it as they read a network's).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use manigraph_model::baseline::TokenBaseline;
use manigraph_model::baseline::logistic::LogisticConfig;
use manigraph_model::config::TrainConfig;
use manigraph_model::data::prepare;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BaselineSplit {
    /// The config's validation windows (its held-out fold under cross-validation).
    Validation,
    Test,
}

#[derive(Debug, Args)]
pub struct BaselineArgs {
    /// Run configuration (YAML, as for `train`): its data, window and folds are used; its
    /// model settings are not (the baseline has no network).
    #[arg(long)]
    pub config: PathBuf,
    /// Override any config key, `key.path=value`, as for `train`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Override the config's window size.
    #[arg(long)]
    pub window: Option<usize>,
    /// The split to score.
    #[arg(long, value_enum)]
    pub split: BaselineSplit,
    /// The metrics JSON to write (with a confusion-matrix PNG beside it).
    #[arg(long)]
    pub json: PathBuf,
    /// Also write every window's prediction (for `compare`, `pool` and `average`).
    #[arg(long)]
    pub with_predictions: bool,
    /// L2 weight of the regression (default: the baseline's fixed setting).
    #[arg(long)]
    pub l2: Option<f64>,
    /// Full-batch Adam steps (default: the fixed setting).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Fewest training windows a token must occur in (default: the fixed setting).
    #[arg(long)]
    pub min_count: Option<usize>,
}

pub fn run_baseline(args: &BaselineArgs) -> Result<()> {
    let mut config = TrainConfig::from_yaml_file_with(&args.config, &args.set)?;
    if let Some(window) = args.window {
        config.window = window;
    }
    let defaults = LogisticConfig::default();
    let fit = LogisticConfig {
        l2: args.l2.unwrap_or(defaults.l2),
        steps: args.steps.unwrap_or(defaults.steps),
        min_count: args.min_count.unwrap_or(defaults.min_count),
        ..defaults
    };
    let data = prepare(&config)
        .with_context(|| format!("preparing the data of {}", args.config.display()))?;
    let baseline = TokenBaseline::fit(&data.train, &data.schema, &fit).with_context(|| {
        format!(
            "fitting the baseline to the training windows of {}",
            args.config.display()
        )
    })?;
    let (set, split_description) = match args.split {
        BaselineSplit::Validation => (&data.validation, data.description.as_str()),
        BaselineSplit::Test => (&data.test, data.test_description.as_str()),
    };
    let evaluation = baseline.evaluate(set, &data.schema);
    let model_id = format!(
        "token-baseline-w{}-fold{}",
        config.window, config.cross_validation_fold
    );
    let description = format!(
        "{split_description}, split {:?}, token baseline (logistic regression on {} event tokens of {} training windows; l2 {}, {} steps, min count {})",
        args.split,
        baseline.feature_count(),
        data.train.len(),
        fit.l2,
        fit.steps,
        fit.min_count
    );
    let mut v =
        super::model::evaluation_json(&evaluation, &model_id, &description, args.with_predictions);
    super::compare::add_demonstration_scores(&mut v, &evaluation.predictions, 0, 0)?;
    super::write_json(&args.json, &v)?;
    if let Some(c) = &evaluation.classification {
        manigraph_model::plot::confusion_matrix(
            &args.json.with_extension("confusion.png"),
            &format!(
                "token baseline, split {:?} - {split_description}",
                args.split
            ),
            &c.labels,
            &c.confusion,
        )
        .context("drawing the confusion matrix")?;
        println!(
            "token baseline ({} tokens): accuracy {:.4}, weighted F1 {:.4}, macro F1 {:.4}, top-3 {:.4} on {} windows",
            baseline.feature_count(),
            c.accuracy,
            c.weighted.f1,
            c.macro_avg.f1,
            c.top3_accuracy,
            c.n_samples
        );
    }
    Ok(())
}
