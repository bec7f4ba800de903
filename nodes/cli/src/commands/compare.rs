//! Demonstration-level uncertainty of test scores: per-demonstration hits and bootstrap
//! intervals in `evaluate`'s JSON, `manigraph compare` for two models' reports,
//! `manigraph pool` for one score of several reports (a cross-validation's held-out folds),
//! and `manigraph plot-intervals` to draw several reports' intervals against a goal.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use manigraph_model::bootstrap::{
    BootstrapReport, demonstration_bootstrap, paired_bootstrap, per_demonstration,
};
use manigraph_model::evaluate::{Evaluation, Prediction, classification_of};
use manigraph_model::smoothing::smooth_predictions;
use serde_json::json;

/// The intervals' level: the 2.5th to the 97.5th percentile of the resamples.
const LEVEL: f64 = 0.95;

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The first model's metrics JSON (`evaluate --with-predictions`); repeat it to pool
    /// several reports (the held-out folds of a cross-validation, in a fixed order).
    #[arg(long, required = true)]
    pub first: Vec<PathBuf>,
    /// The second model's metrics JSON(s), on the same windows in the same order.
    #[arg(long, required = true)]
    pub second: Vec<PathBuf>,
    /// Bootstrap resamples.
    #[arg(long, default_value_t = 10_000)]
    pub resamples: usize,
    /// Seed of the bootstrap's draws.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Also write the comparison as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct PoolArgs {
    /// A metrics JSON written by `evaluate --with-predictions`; repeat it to pool several
    /// (a cross-validation's held-out folds, over its seeds), all with the same labels.
    #[arg(long, required = true)]
    pub report: Vec<PathBuf>,
    /// Demonstration-bootstrap resamples for the intervals (0: none).
    #[arg(long, default_value_t = 10_000)]
    pub bootstrap: usize,
    /// Seed of the bootstrap's draws.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The pooled metrics JSON to write (the keys `evaluate` writes, with `bootstrap` and
    /// `per_demonstration`).
    #[arg(long)]
    pub json: PathBuf,
    /// Smooth each report's predictions as `evaluate --smoothing-decay` does, before pooling.
    #[arg(long, default_value_t = 0.0)]
    pub smoothing_decay: f32,
    /// Also write the pooled window predictions (so that `compare` can read the result).
    #[arg(long)]
    pub with_predictions: bool,
}

#[derive(Debug, Args)]
pub struct AverageArgs {
    /// A metrics JSON written with `--with-predictions` (by `evaluate` or `baseline`); repeat
    /// it: every report must score the same windows in the same order with the same labels.
    #[arg(long, required = true)]
    pub report: Vec<PathBuf>,
    /// The metrics JSON of the averaged class probabilities.
    #[arg(long)]
    pub json: PathBuf,
    /// Also write the averaged window predictions (so that `compare` can read the result).
    #[arg(long)]
    pub with_predictions: bool,
}

/// Adds `per_demonstration` (every demonstration's windows and hits) to an evaluation's
/// JSON and, with `resamples > 0`, `bootstrap` (the demonstration bootstrap's intervals).
pub fn add_demonstration_scores(
    v: &mut serde_json::Value,
    predictions: &[Prediction],
    resamples: usize,
    seed: u64,
) -> Result<Option<BootstrapReport>> {
    if predictions.is_empty() {
        return Ok(None);
    }
    let (truth, predicted, demonstrations) = columns(predictions);
    let labels = v["labels"].clone();
    v["per_demonstration"] = per_demonstration(&truth, &predicted, &demonstrations)
        .context("scoring the demonstrations")?
        .into_iter()
        .map(|d| {
            json!({
                "demonstration": d.demonstration,
                "label": labels.get(d.label).cloned().unwrap_or(json!(d.label)),
                "windows": d.windows,
                "correct": d.correct,
            })
        })
        .collect();
    if resamples == 0 {
        return Ok(None);
    }
    let report =
        demonstration_bootstrap(&truth, &predicted, &demonstrations, resamples, LEVEL, seed)
            .context("the demonstration bootstrap")?;
    v["bootstrap"] = serde_json::to_value(&report)?;
    Ok(Some(report))
}

fn columns(predictions: &[Prediction]) -> (Vec<usize>, Vec<usize>, Vec<String>) {
    (
        predictions.iter().map(|p| p.label).collect(),
        predictions.iter().map(|p| p.predicted).collect(),
        predictions
            .iter()
            .map(|p| p.demonstration.clone())
            .collect(),
    )
}

/// A metrics JSON that `evaluate` wrote.
fn read_report(path: &Path) -> Result<serde_json::Value> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))
}

/// What `compare` and `pool` read of a report written with `--with-predictions`.
struct ReportPredictions {
    model_id: String,
    labels: Vec<String>,
    predictions: Vec<Prediction>,
}

/// A report's model name, labels and window predictions.
fn read_predictions(path: &Path) -> Result<ReportPredictions> {
    let v = read_report(path)?;
    let Some(list) = v.get("predictions") else {
        bail!(
            "{}: no \"predictions\" (write it with `manigraph evaluate --with-predictions`)",
            path.display()
        );
    };
    let predictions: Vec<Prediction> = serde_json::from_value(list.clone()).with_context(|| {
        format!(
            "{}: \"predictions\" is not a list of predictions",
            path.display()
        )
    })?;
    if let Some(i) = predictions.iter().position(|p| p.demonstration.is_empty()) {
        bail!(
            "{}: prediction {i} names no demonstration (written before reports named them; evaluate again)",
            path.display()
        );
    }
    let labels = serde_json::from_value(v["labels"].clone())
        .with_context(|| format!("{}: no list of \"labels\"", path.display()))?;
    Ok(ReportPredictions {
        model_id: v["model_id"].as_str().unwrap_or("?").to_string(),
        labels,
        predictions,
    })
}

/// The reports' model names and their predictions, pooled in the order given; all must
/// have the same labels. With `smoothing_decay` above 0 each report's predictions are
/// smoothed on their own (a demonstration's windows never run into another report's).
fn read_pooled(paths: &[PathBuf], smoothing_decay: f32) -> Result<ReportPredictions> {
    let mut names = Vec::new();
    let mut pooled: Option<ReportPredictions> = None;
    for path in paths {
        let mut report = read_predictions(path)?;
        if smoothing_decay != 0.0 {
            smooth_predictions(&mut report.predictions, smoothing_decay)
                .with_context(|| format!("smoothing {}", path.display()))?;
        }
        names.push(report.model_id);
        match &mut pooled {
            None => {
                pooled = Some(ReportPredictions {
                    model_id: String::new(),
                    ..report
                })
            }
            Some(so_far) if so_far.labels != report.labels => bail!(
                "{}: other labels than {}: not one label set to pool",
                path.display(),
                paths[0].display()
            ),
            Some(so_far) => so_far.predictions.extend(report.predictions),
        }
    }
    let Some(mut pooled) = pooled else {
        bail!("no report given");
    };
    pooled.model_id = names.join(" + ");
    Ok(pooled)
}

/// How a side is named in messages: its report, or how many were pooled.
fn shown(paths: &[PathBuf]) -> String {
    match paths {
        [one] => one.display().to_string(),
        many => format!("{} reports from {}", many.len(), many[0].display()),
    }
}

/// Refuses two sides that do not score the same windows in the same order (the same label and
/// demonstration, window by window).
fn check_same_windows(
    first_shown: &str,
    first: &[Prediction],
    second_shown: &str,
    second: &[Prediction],
) -> Result<()> {
    if first.len() != second.len() {
        bail!(
            "{first_shown} has {} windows and {second_shown} has {}: not the same windows",
            first.len(),
            second.len()
        );
    }
    if let Some(i) = first
        .iter()
        .zip(second)
        .position(|(a, b)| a.label != b.label || a.demonstration != b.demonstration)
    {
        bail!(
            "window {i} differs between {first_shown} and {second_shown} (label or demonstration): not the same windows"
        );
    }
    Ok(())
}

/// Refuses a prediction whose label or probabilities do not fit the report's labels.
fn check_fits_labels(shown: &str, predictions: &[Prediction], labels: &[String]) -> Result<()> {
    match predictions
        .iter()
        .position(|p| p.label >= labels.len() || p.probabilities.len() != labels.len())
    {
        Some(i) => bail!(
            "{shown}: prediction {i} does not fit its {} labels",
            labels.len()
        ),
        None => Ok(()),
    }
}

pub fn run_compare(args: &CompareArgs) -> Result<()> {
    let (first, second) = (
        read_pooled(&args.first, 0.0)?,
        read_pooled(&args.second, 0.0)?,
    );
    let (first_name, first) = (first.model_id, first.predictions);
    let (second_name, second) = (second.model_id, second.predictions);
    let (first_shown, second_shown) = (shown(&args.first), shown(&args.second));
    check_same_windows(&first_shown, &first, &second_shown, &second)?;
    let (truth, first_predicted, demonstrations) = columns(&first);
    let second_predicted: Vec<usize> = second.iter().map(|p| p.predicted).collect();
    let report = paired_bootstrap(
        &truth,
        &first_predicted,
        &second_predicted,
        &demonstrations,
        args.resamples,
        LEVEL,
        args.seed,
    )
    .context("the paired demonstration bootstrap")?;
    let accuracy = |p: &[usize]| {
        p.iter().zip(&truth).filter(|(p, t)| p == t).count() as f64 / truth.len() as f64
    };
    println!(
        "second ({}) minus first ({}) on {} windows of {} demonstrations: accuracy {:+.4} ({:.0} % interval [{:+.4}, {:+.4}]), weighted F1 [{:+.4}, {:+.4}], macro F1 [{:+.4}, {:+.4}]; the second is more accurate in {:.1} % of {} resamples, less in {:.1} %",
        second_shown,
        first_shown,
        truth.len(),
        report.demonstrations,
        accuracy(&second_predicted) - accuracy(&first_predicted),
        100.0 * report.level,
        report.accuracy_difference.low,
        report.accuracy_difference.high,
        report.weighted_f1_difference.low,
        report.weighted_f1_difference.high,
        report.macro_f1_difference.low,
        report.macro_f1_difference.high,
        100.0 * report.second_more_accurate,
        report.resamples,
        100.0 * report.second_less_accurate,
    );
    if let Some(path) = &args.json {
        let v = json!({
            "first": {"reports": args.first, "model_id": first_name, "accuracy": accuracy(&first_predicted)},
            "second": {"reports": args.second, "model_id": second_name, "accuracy": accuracy(&second_predicted)},
            "paired_bootstrap": report,
        });
        super::write_json(path, &v)?;
    }
    Ok(())
}

/// One score of several reports' windows together: a cross-validation's held-out folds (and
/// its seeds) scored as one set, with the demonstration bootstrap's intervals, so that
/// `plot-intervals` can draw pooled candidates as it draws test reports.
pub fn run_pool(args: &PoolArgs) -> Result<()> {
    let ReportPredictions {
        model_id,
        labels,
        predictions,
    } = read_pooled(&args.report, args.smoothing_decay)?;
    check_fits_labels(
        &format!("{} (pooled)", shown(&args.report)),
        &predictions,
        &labels,
    )?;
    let evaluation = Evaluation {
        classification: classification_of(&predictions, &labels),
        reconstruction: None,
        predictions,
    };
    let description = match args.smoothing_decay {
        0.0 => format!("pooled: {}", shown(&args.report)),
        d => format!(
            "pooled: {}, each smoothed over its demonstrations' windows (decay {d})",
            shown(&args.report)
        ),
    };
    let mut v =
        super::model::evaluation_json(&evaluation, &model_id, &description, args.with_predictions);
    v["reports"] = json!(args.report);
    add_demonstration_scores(&mut v, &evaluation.predictions, args.bootstrap, args.seed)?;
    super::write_json(&args.json, &v)?;
    let interval = |key: &str| {
        let b = &v["bootstrap"][key];
        match (b["low"].as_f64(), b["high"].as_f64()) {
            (Some(low), Some(high)) => format!(" ({low:.3}-{high:.3})"),
            _ => String::new(),
        }
    };
    println!(
        "{}: {} windows of {} reports: accuracy {:.4}{}, weighted F1 {:.4}{}, macro F1 {:.4}{}",
        args.json.display(),
        v["n_samples"],
        args.report.len(),
        v["accuracy"].as_f64().unwrap_or(f64::NAN),
        interval("accuracy"),
        v["weighted"]["f1"].as_f64().unwrap_or(f64::NAN),
        interval("weighted_f1"),
        v["macro"]["f1"].as_f64().unwrap_or(f64::NAN),
        interval("macro_f1"),
    );
    Ok(())
}

/// Several models' reports on the same windows as one ensemble: the class probabilities
/// averaged window by window, each report weighing the same (an `evaluate` of several
/// models averages its members alike, but cannot hold a model that is not a network).
pub fn run_average(args: &AverageArgs) -> Result<()> {
    if args.report.len() < 2 {
        bail!(
            "average needs two reports or more, got {}",
            args.report.len()
        );
    }
    let first = read_predictions(&args.report[0])?;
    let mut names = vec![first.model_id.clone()];
    let mut predictions = first.predictions;
    let labels = first.labels;
    let first_shown = args.report[0].display().to_string();
    check_fits_labels(&first_shown, &predictions, &labels)?;
    for path in &args.report[1..] {
        let report = read_predictions(path)?;
        if report.labels != labels {
            bail!(
                "{}: other labels than {}: not the same classes",
                path.display(),
                args.report[0].display()
            );
        }
        let path_shown = path.display().to_string();
        check_fits_labels(&path_shown, &report.predictions, &labels)?;
        check_same_windows(&first_shown, &predictions, &path_shown, &report.predictions)?;
        for (sum, p) in predictions.iter_mut().zip(&report.predictions) {
            for (a, b) in sum.probabilities.iter_mut().zip(&p.probabilities) {
                *a += b;
            }
        }
        names.push(report.model_id);
    }
    manigraph_model::evaluate::average_summed(&mut predictions, args.report.len() as f32);
    let evaluation = Evaluation {
        classification: classification_of(&predictions, &labels),
        reconstruction: None,
        predictions,
    };
    let description = format!(
        "average of {} reports' class probabilities: {}",
        args.report.len(),
        args.report
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let mut v = super::model::evaluation_json(
        &evaluation,
        &names.join(" & "),
        &description,
        args.with_predictions,
    );
    v["reports"] = json!(args.report);
    add_demonstration_scores(&mut v, &evaluation.predictions, 0, 0)?;
    super::write_json(&args.json, &v)?;
    println!(
        "{}: average of {} reports on {} windows: accuracy {:.4}, weighted F1 {:.4}, macro F1 {:.4}",
        args.json.display(),
        args.report.len(),
        v["n_samples"],
        v["accuracy"].as_f64().unwrap_or(f64::NAN),
        v["weighted"]["f1"].as_f64().unwrap_or(f64::NAN),
        v["macro"]["f1"].as_f64().unwrap_or(f64::NAN),
    );
    Ok(())
}

/// A score that `evaluate --bootstrap` gives an interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum IntervalMetric {
    Accuracy,
    WeightedF1,
    MacroF1,
}

impl IntervalMetric {
    /// (the score's key, its key in `bootstrap`, its name on the plot).
    fn keys(self) -> (&'static str, &'static str, &'static str) {
        match self {
            Self::Accuracy => ("accuracy", "accuracy", "accuracy"),
            Self::WeightedF1 => ("weighted", "weighted_f1", "weighted F1"),
            Self::MacroF1 => ("macro", "macro_f1", "macro F1"),
        }
    }
}

#[derive(Debug, Args)]
pub struct PlotIntervalsArgs {
    /// `NAME=FILE` (or just FILE, named by its stem): a metrics JSON written by
    /// `evaluate --bootstrap N`; repeat it, one row each, top first.
    #[arg(long, required = true)]
    pub report: Vec<String>,
    #[arg(long, value_enum, default_value = "accuracy")]
    pub metric: IntervalMetric,
    /// A goal drawn as a dashed line; repeat it for several.
    #[arg(long)]
    pub goal: Vec<f64>,
    /// The PNG to write.
    #[arg(long)]
    pub out: PathBuf,
    /// The plot's title.
    #[arg(
        long,
        default_value = "MANIAC test split, 95 % demonstration-bootstrap intervals"
    )]
    pub title: String,
}

/// One report's score and interval for `metric`.
fn report_interval(path: &Path, metric: IntervalMetric) -> Result<(f64, f64, f64)> {
    let v = read_report(path)?;
    let (score, interval, _) = metric.keys();
    let value = match metric {
        IntervalMetric::Accuracy => v[score].as_f64(),
        _ => v[score]["f1"].as_f64(),
    };
    let bound = |end: &str| v["bootstrap"][interval][end].as_f64();
    match (value, bound("low"), bound("high")) {
        (Some(value), Some(low), Some(high)) => Ok((value, low, high)),
        _ => bail!(
            "{}: no {interval} interval (write it with `manigraph evaluate --bootstrap N`)",
            path.display()
        ),
    }
}

pub fn run_plot_intervals(args: &PlotIntervalsArgs) -> Result<()> {
    let mut named = Vec::with_capacity(args.report.len());
    for entry in &args.report {
        let (name, file) = match entry.split_once('=') {
            Some((name, file)) => (name.to_string(), PathBuf::from(file)),
            None => {
                let file = PathBuf::from(entry);
                let stem = file.file_stem().map(|s| s.to_string_lossy().into_owned());
                (stem.unwrap_or_else(|| entry.clone()), file)
            }
        };
        let (value, low, high) = report_interval(&file, args.metric)?;
        named.push((name, value, low, high));
    }
    let rows: Vec<manigraph_model::plot::IntervalRow> = named
        .iter()
        .map(
            |(name, value, low, high)| manigraph_model::plot::IntervalRow {
                name,
                value: *value,
                low: *low,
                high: *high,
            },
        )
        .collect();
    let goals: Vec<(String, f64)> = args.goal.iter().map(|g| (format!("{g}"), *g)).collect();
    let goals: Vec<(&str, f64)> = goals.iter().map(|(n, g)| (n.as_str(), *g)).collect();
    super::create_parent_dir(&args.out)?;
    manigraph_model::plot::intervals(&args.out, &args.title, args.metric.keys().2, &rows, &goals)
        .context("drawing the intervals")?;
    println!("{}: {} rows", args.out.display(), rows.len());
    Ok(())
}
