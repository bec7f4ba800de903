//! `manigraph train`, `manigraph evaluate`, `manigraph bench`: the graph network.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;

use manigraph_model::config::{DatasetName, TrainConfig};
use manigraph_model::data::{WindowSet, prepare};
use manigraph_model::evaluate::{ClassMasks, Evaluation, evaluate_with_class_masks};
use manigraph_model::train::{train, validation_report, write_history};
use serde_json::json;

use super::dataset::{DatasetKind, WindowModeArg};

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Run configuration (YAML; unknown keys are rejected).
    #[arg(long)]
    pub config: PathBuf,
    /// Output folder for the model (manifest, weights) and the logs.
    #[arg(long)]
    pub out: PathBuf,
    /// Override the config's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override the config's window size.
    #[arg(long)]
    pub window: Option<usize>,
    /// Override the config's window mode.
    #[arg(long, value_enum)]
    pub window_mode: Option<WindowModeArg>,
    /// Override the config's epochs.
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Override the config's learning rate.
    #[arg(long)]
    pub learning_rate: Option<f64>,
    /// Override any config key, `key.path=value` (value read as YAML), e.g.
    /// `--set model.head_dropout=0.5`; repeatable, applied before the other overrides.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Train exactly this many epochs and keep the last (overrides `fixed_epochs`).
    #[arg(long)]
    pub fixed_epochs: Option<usize>,
    /// Also train on the validation demonstrations (MANIAC refit; needs a fixed epoch count).
    #[arg(long)]
    pub train_on_validation: bool,
    /// Identifier stored in the manifest and published with predictions (default: the
    /// output folder's name).
    #[arg(long)]
    pub model_id: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SplitArg {
    Training,
    Validation,
    Test,
}

/// The dataset split a model is run on (`evaluate`, `reconstruct`).
#[derive(Debug, Args)]
pub struct SplitData {
    #[arg(long)]
    pub dataset: DatasetKind,
    #[arg(long)]
    pub root: PathBuf,
    #[arg(long, value_enum, default_value = "test")]
    pub split: SplitArg,
}

#[derive(Debug, Args)]
pub struct EvaluateArgs {
    /// Model folder (manifest.json + weights) or ensemble folder (ensemble.json); repeat it
    /// to score the average of several models' probabilities (a seed ensemble). The windows
    /// are the first model's; a member with a shorter window reads their last graphs.
    #[arg(long, required = true)]
    pub model: Vec<PathBuf>,
    #[command(flatten)]
    pub data: SplitData,
    /// Where to write the metrics JSON; the confusion matrix PNG goes beside it.
    #[arg(long)]
    pub json: PathBuf,
    /// Window mode to evaluate on (default: the model's).
    #[arg(long, value_enum)]
    pub window_mode: Option<WindowModeArg>,
    /// Also write every window's prediction into the JSON.
    #[arg(long)]
    pub with_predictions: bool,
    /// Test-time class masks: score the mean class probabilities of this many passes, each
    /// hiding every node's class with the model's training class-dropout rate (0: one
    /// unmasked pass).
    #[arg(long, default_value_t = 0)]
    pub class_masks: usize,
    /// The masks' hiding rate instead of the model's training class dropout.
    #[arg(long)]
    pub class_mask_rate: Option<f64>,
    /// Seed of the masks.
    #[arg(long, default_value_t = 0)]
    pub class_mask_seed: u64,
    /// Demonstration-bootstrap resamples for 95 % intervals of accuracy, weighted and macro
    /// F1 (each action's demonstrations drawn with replacement; 0: no intervals).
    #[arg(long, default_value_t = 0)]
    pub bootstrap: usize,
    /// Seed of the bootstrap's draws.
    #[arg(long, default_value_t = 0)]
    pub bootstrap_seed: u64,
    /// Score the causally smoothed probabilities (the predictor node's `smoothing_decay`):
    /// each window's are an exponential moving average of the log probabilities of its
    /// demonstration's windows so far, with this weight on the past (0: each window alone).
    #[arg(long, default_value_t = 0.0)]
    pub smoothing_decay: f32,
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Run configuration whose data and network are timed (training epoch and inference).
    #[arg(long)]
    pub config: PathBuf,
    /// Inference repetitions for the latency percentiles.
    #[arg(long, default_value_t = 2000)]
    pub iterations: usize,
    /// Epochs to train the network whose inference is timed.
    #[arg(long, default_value_t = 3)]
    pub epochs: usize,
    /// Training steps timed on the (slow) per-edge path; the speed-up path times a whole
    /// epoch of steps.
    #[arg(long, default_value_t = 8)]
    pub per_edge_steps: usize,
    /// Write the results as JSON here too.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Leave out the (slow) per-edge path.
    #[arg(long)]
    pub skip_per_edge: bool,
    /// Time only the online predictor's plain-Rust path (no libtorch training step or
    /// forward timings): what a profiler of that path wants to see alone.
    #[arg(long)]
    pub plain_rust_only: bool,
    /// libtorch threads, instead of the config's `threads` (this machine has 2 cores).
    #[arg(long)]
    pub threads: Option<i32>,
}

fn apply_overrides(config: &mut TrainConfig, args: &TrainArgs) {
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(window) = args.window {
        config.window = window;
    }
    if let Some(mode) = args.window_mode {
        config.window_mode = mode.into();
    }
    if let Some(epochs) = args.epochs {
        config.epochs = epochs;
    }
    if let Some(lr) = args.learning_rate {
        config.learning_rate = lr;
    }
    if let Some(epochs) = args.fixed_epochs {
        config.fixed_epochs = epochs;
    }
    if args.train_on_validation {
        config.train_on_validation = true;
    }
}

pub fn run_train(args: &TrainArgs) -> Result<()> {
    let mut config = TrainConfig::from_yaml_file_with(&args.config, &args.set)?;
    apply_overrides(&mut config, args);
    let model_id = args.model_id.clone().unwrap_or_else(|| {
        args.out
            .file_name()
            .map_or_else(|| "model".to_owned(), |n| n.to_string_lossy().into_owned())
    });
    let data = prepare(&config)
        .with_context(|| format!("preparing the data of {}", args.config.display()))?;
    tracing::info!(
        description = %data.description,
        train = data.train.len(),
        validation = data.validation.len(),
        test = data.test.len(),
        "windows"
    );
    let started = Instant::now();
    let mut outcome =
        train(&config, &data, &model_id, true).with_context(|| format!("training {model_id}"))?;
    let seconds = started.elapsed().as_secs_f64();
    outcome
        .model
        .save(&args.out)
        .with_context(|| format!("saving the model to {}", args.out.display()))?;
    write_history(&args.out, &model_id, &outcome.history).context("writing the training log")?;
    let summary = validation_report(&outcome.validation, &config);
    let report = args.out.join("validation.json");
    std::fs::write(
        &report,
        serde_json::to_string_pretty(&json!({
            "model_id": model_id,
            "best_epoch": outcome.best_epoch,
            "epochs_run": outcome.history.len(),
            "train_seconds": seconds,
            "validation": summary,
        }))?,
    )
    .with_context(|| format!("writing {}", report.display()))?;
    println!(
        "{model_id}: best epoch {} of {} ({seconds:.1} s), validation {}",
        outcome.best_epoch,
        outcome.history.len(),
        summary
    );
    Ok(())
}

/// The windows of one split of a dataset, made as the model's training config makes them
/// (window size and mode, folds; `window_mode` overrides the mode), with the split's
/// description; refused if the dataset's schema is not the model's.
pub(crate) fn model_windows(
    model: &manigraph_model::manifest::TrainedModel,
    data: &SplitData,
    window_mode: Option<WindowModeArg>,
) -> Result<(manigraph_core::Schema, WindowSet, String)> {
    let mut config = model.manifest.training.clone();
    config.dataset = match data.dataset {
        DatasetKind::Maniac => DatasetName::Maniac,
        DatasetKind::Bimacs => DatasetName::Bimacs,
    };
    config.root = data.root.clone();
    if let Some(mode) = window_mode {
        config.window_mode = mode.into();
    }
    let prepared = prepare(&config).context("preparing the evaluation windows")?;
    let (schema, set, description) = pick_split(prepared, data.split);
    if schema != model.manifest.schema {
        bail!(
            "the dataset's schema ({}) is not the model's ({})",
            schema.name,
            model.manifest.schema.name
        );
    }
    Ok((schema, set, description))
}

fn pick_split(
    data: manigraph_model::data::PreparedData,
    split: SplitArg,
) -> (manigraph_core::Schema, WindowSet, String) {
    let (set, description) = match split {
        SplitArg::Training => (data.train, data.description),
        SplitArg::Validation => (data.validation, data.description),
        SplitArg::Test => (data.test, data.test_description),
    };
    (data.schema, set, description)
}

/// The metrics JSON of issue 3: accuracy, macro/weighted/micro P-R-F1, top-3, confusion,
/// labels, n_samples, per-class, and reconstruction when the model has that branch.
pub fn evaluation_json(
    e: &Evaluation,
    model_id: &str,
    description: &str,
    with_predictions: bool,
) -> serde_json::Value {
    let mut v = json!({ "model_id": model_id, "data": description });
    if let Some(c) = &e.classification {
        let prf = |p: &manigraph_model::metrics::Prf| json!({"precision": p.precision, "recall": p.recall, "f1": p.f1});
        v["accuracy"] = json!(c.accuracy);
        v["n_samples"] = json!(c.n_samples);
        v["labels"] = json!(c.labels);
        v["confusion"] = json!(c.confusion);
        v["micro"] = prf(&c.micro);
        v["macro"] = prf(&c.macro_avg);
        v["weighted"] = prf(&c.weighted);
        v["top3_accuracy"] = json!(c.top3_accuracy);
        v["top3"] = json!({"macro": prf(&c.top3_macro), "weighted": prf(&c.top3_weighted)});
        v["per_class"] = c
            .per_class
            .iter()
            .map(|(name, p)| (name.clone(), json!({"precision": p.precision, "recall": p.recall, "f1": p.f1, "support": p.support})))
            .collect::<serde_json::Map<_, _>>()
            .into();
    }
    if let Some(r) = &e.reconstruction {
        let within = |w: &[(i64, f64)]| {
            w.iter()
                .map(|(t, s)| (t.to_string(), json!(s)))
                .collect::<serde_json::Map<_, _>>()
        };
        v["reconstruction"] = json!({
            "auc": r.auc,
            "ap": r.ap,
            "graphs": r.graphs,
            "nodes_within": within(&r.nodes_within),
            "edges_within": within(&r.edges_within),
            "node_class_accuracy": r.node_class_accuracy,
            "relation_accuracy": r.relation_accuracy,
            "relation_f1": r.relation_f1.as_ref().map(|f1| {
                f1.iter()
                    .map(|(name, v)| (name.clone(), json!(v)))
                    .collect::<serde_json::Map<_, _>>()
            }),
            "nodes_beyond_slots": r.nodes_beyond_slots,
            "members": r.members,
        });
    }
    if with_predictions {
        v["predictions"] = json!(e.predictions);
    }
    v
}

/// What `manigraph train` (or an ensemble folder) keeps in a model folder: `evaluate --json`
/// must not write over it (the checkpoint's record would be lost, and sweep summaries read it).
const MODEL_RECORDS: [&str; 4] = [
    "manifest.json",
    "validation.json",
    "training_log.json",
    "ensemble.json",
];

/// Refuses a metrics path that is one of a model folder's own records.
fn refuse_overwriting_a_model_record(json: &Path, models: &[PathBuf]) -> Result<()> {
    let name = json
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or_default();
    if !MODEL_RECORDS.contains(&name) {
        return Ok(());
    }
    let parent = json
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let Ok(parent) = parent.canonicalize() else {
        return Ok(());
    };
    for dir in models {
        if dir.canonicalize().is_ok_and(|d| d == parent) {
            bail!(
                "--json {} would overwrite the model's own {name} (written by `manigraph train`); \
                 write the metrics to another file, e.g. {}",
                json.display(),
                dir.join("metrics.json").display()
            );
        }
    }
    Ok(())
}

/// The test-time class masks `args` ask for on model `m` (none for `--class-masks 0`).
fn class_masks(
    args: &EvaluateArgs,
    m: &manigraph_model::manifest::TrainedModel,
) -> Result<Option<ClassMasks>> {
    if args.class_masks == 0 {
        return Ok(None);
    }
    let rate = args.class_mask_rate.unwrap_or(m.net.config.class_dropout);
    if !(rate > 0.0 && rate < 1.0) {
        let hint = match args.class_mask_rate {
            Some(_) => "",
            None => " (it was trained without class dropout: give --class-mask-rate)",
        };
        bail!(
            "--class-masks {}: the hiding rate must be in (0, 1), got {rate} for {}{hint}",
            args.class_masks,
            m.manifest.model_id
        );
    }
    Ok(Some(ClassMasks {
        passes: args.class_masks,
        rate,
        seed: args.class_mask_seed,
    }))
}

pub fn run_evaluate(args: &EvaluateArgs) -> Result<()> {
    refuse_overwriting_a_model_record(&args.json, &args.model)?;
    // An ensemble folder (ensemble.json) stands for its members.
    let mut models = Vec::new();
    for dir in &args.model {
        let (_, members) = manigraph_model::manifest::load_models(dir)
            .with_context(|| format!("loading the model {}", dir.display()))?;
        models.extend(members);
    }
    let model = &models[0];
    for other in &models[1..] {
        // The windows are built with the first model's schema, so every member must read it.
        if other.manifest.labels != model.manifest.labels
            || other.manifest.schema != model.manifest.schema
        {
            bail!(
                "{} and {} differ in labels or schema: not an ensemble",
                model.manifest.model_id,
                other.manifest.model_id
            );
        }
        // A member with a shorter window reads the last graphs of each window; one with a
        // longer window would need graphs the windows do not have.
        if other.manifest.window > model.manifest.window {
            bail!(
                "{} reads {} graphs, more than the {} of the first model {}, whose windows are \
                 scored: give the model with the longest window first",
                other.manifest.model_id,
                other.manifest.window,
                model.manifest.window,
                model.manifest.model_id
            );
        }
        // The windows come from the first model's config: a member validated on another
        // cross-validation fold would be scored on demonstrations it trained on.
        let fold = |m: &manigraph_model::manifest::TrainedModel| {
            let t = &m.manifest.training;
            (
                t.cross_validation_folds,
                t.cross_validation_fold,
                t.cross_validation_grouping,
            )
        };
        if !matches!(args.data.split, SplitArg::Test) && fold(other) != fold(model) {
            bail!(
                "{} and {} hold out different cross-validation folds: their {:?} splits differ",
                model.manifest.model_id,
                other.manifest.model_id,
                args.data.split
            );
        }
    }
    // The members that read each window's last graphs, by their window.
    let shorter_windows: Vec<usize> = models
        .iter()
        .map(|m| m.manifest.window)
        .filter(|&w| w < model.manifest.window)
        .collect();
    let window_mode = args
        .window_mode
        .map_or(model.manifest.training.window_mode, Into::into);
    // A thesis-mode window is labelled by its first graph, so its last graphs are not the
    // shorter window of the same label.
    if !shorter_windows.is_empty() && window_mode != manigraph_core::window::WindowMode::DemoBounded
    {
        bail!(
            "models of different windows are averaged on demo-bounded windows only, not {window_mode:?}"
        );
    }
    let (schema, set, data_description) = model_windows(model, &args.data, args.window_mode)?;
    let mut evaluations = Vec::with_capacity(models.len());
    for m in &models {
        let masks = class_masks(args, m)?;
        let shorter;
        let member_set = if m.manifest.window < model.manifest.window {
            shorter = set.last_steps(m.manifest.window);
            &shorter
        } else {
            &set
        };
        evaluations.push(evaluate_with_class_masks(
            &m.net, member_set, &schema, 256, masks,
        ));
    }
    let mut evaluation = manigraph_model::evaluate::ensemble(evaluations, &schema)
        .context("the models scored different windows")?;
    if args.smoothing_decay != 0.0 {
        manigraph_model::smoothing::smooth_predictions(
            &mut evaluation.predictions,
            args.smoothing_decay,
        )
        .context("--smoothing-decay")?;
        evaluation.classification = manigraph_model::evaluate::classification_of(
            &evaluation.predictions,
            schema.actions.names(),
        );
    }
    // The masks change the score, so the report says which were used.
    let data_description = match args.class_masks {
        0 => data_description,
        n => format!(
            "{data_description}, mean of {n} class-masked passes (rate {}, seed {})",
            args.class_mask_rate
                .map_or("of training".to_string(), |r| r.to_string()),
            args.class_mask_seed
        ),
    };
    let data_description = match args.smoothing_decay {
        0.0 => data_description,
        d => format!("{data_description}, smoothed over each demonstration's windows (decay {d})"),
    };
    let description = if models.len() > 1 {
        // Members of shorter windows read each window's last graphs: the report says so.
        let windows: std::collections::BTreeSet<String> =
            shorter_windows.iter().map(usize::to_string).collect();
        let views = match shorter_windows.len() {
            0 => String::new(),
            n => format!(
                " ({n} of them reading the last {} graphs of each window)",
                windows.into_iter().collect::<Vec<_>>().join(" or ")
            ),
        };
        format!(
            "{data_description}, split {:?}, ensemble of {} models{views}",
            args.data.split,
            models.len()
        )
    } else {
        format!("{data_description}, split {:?}", args.data.split)
    };
    let model_id = models
        .iter()
        .map(|m| m.manifest.model_id.as_str())
        .collect::<Vec<_>>()
        .join("+");
    let mut v = evaluation_json(&evaluation, &model_id, &description, args.with_predictions);
    let bootstrap = super::compare::add_demonstration_scores(
        &mut v,
        &evaluation.predictions,
        args.bootstrap,
        args.bootstrap_seed,
    )?;
    super::write_json(&args.json, &v)?;
    // Several `--model`s are scored as one: say so rather than name only the first.
    let shown_name = if models.len() > 1 {
        format!("ensemble of {} models", models.len())
    } else {
        model.manifest.model_id.clone()
    };
    if let Some(c) = &evaluation.classification {
        let png = args.json.with_extension("confusion.png");
        manigraph_model::plot::confusion_matrix(
            &png,
            // The split first: a long data description wraps onto a second line and is cut there.
            &format!(
                "{shown_name}, split {:?} - {data_description}",
                args.data.split
            ),
            &c.labels,
            &c.confusion,
        )
        .context("drawing the confusion matrix")?;
        println!(
            "{}: accuracy {:.4}, weighted F1 {:.4}, macro F1 {:.4}, top-3 {:.4} on {} windows",
            shown_name, c.accuracy, c.weighted.f1, c.macro_avg.f1, c.top3_accuracy, c.n_samples
        );
    }
    if let Some(b) = &bootstrap {
        println!(
            "{:.0} % demonstration-bootstrap intervals ({} resamples of {} demonstrations): accuracy [{:.4}, {:.4}], weighted F1 [{:.4}, {:.4}], macro F1 [{:.4}, {:.4}]",
            100.0 * b.level,
            b.resamples,
            b.demonstrations,
            b.accuracy.low,
            b.accuracy.high,
            b.weighted_f1.low,
            b.weighted_f1.high,
            b.macro_f1.low,
            b.macro_f1.high
        );
    }
    if let Some(r) = &evaluation.reconstruction {
        let relation_f1 = r
            .relation_f1
            .iter()
            .flatten()
            .map(|(name, f1)| format!(", {name} F1 {f1:.4}"))
            .collect::<String>();
        let whose = match r.members {
            1 => String::new(),
            n => format!(" (mean of {n} members' decoders)"),
        };
        println!(
            "reconstruction{whose}: AUC {:.4}, AP {:.4}, nodes exact {:.4}, node classes {:?}{relation_f1}",
            r.auc,
            r.ap,
            r.nodes_within.first().map_or(0.0, |x| x.1),
            r.node_class_accuracy
        );
    }
    Ok(())
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i]
}

pub fn run_bench(args: &BenchArgs) -> Result<()> {
    let mut config = TrainConfig::from_yaml_file(&args.config)?;
    if let Some(threads) = args.threads {
        config.threads = threads;
    }
    let data = prepare(&config).context("preparing the benchmark windows")?;
    let mut results = serde_json::Map::new();
    results.insert("config".into(), json!(args.config));
    results.insert("threads".into(), json!(config.threads));
    results.insert("training_windows".into(), json!(data.train.len()));
    // One trained network serves both paths' inference timings (same weights).
    let mut c = config.clone();
    c.epochs = args.epochs;
    c.patience = usize::MAX;
    c.model.edge_type_speedup = true;
    let outcome = train(&c, &data, "bench", false)?;
    let paths: &[bool] = if args.plain_rust_only {
        &[]
    } else if args.skip_per_edge {
        &[true]
    } else {
        &[true, false]
    };
    for &speedup in paths {
        // The per-edge path builds one C_in x C_out matrix per edge: time a few steps.
        let steps = if speedup {
            usize::MAX
        } else {
            args.per_edge_steps
        };
        let (step, batches) =
            manigraph_model::train::time_training_steps(&c, &data, speedup, steps)?;
        let epoch_seconds = step.total * batches as f64;
        let net = &outcome.model.net;
        let one: Vec<_> = (0..data.test.len().min(64))
            .map(|i| (&data.test.graphs[i], None))
            .collect();
        let mut latencies = Vec::with_capacity(args.iterations);
        manigraph_model::tch::no_grad(|| {
            for k in 0..args.iterations {
                let window = &one[k % one.len().max(1)];
                let t = Instant::now();
                let batch = net.batch(std::slice::from_ref(window), &data.schema);
                let _ = net.forward_with(&batch, false, speedup);
                latencies.push(t.elapsed().as_secs_f64() * 1e3);
            }
        });
        latencies.sort_by(f64::total_cmp);
        let mut batch64 = Vec::new();
        manigraph_model::tch::no_grad(|| {
            for _ in 0..(args.iterations / 20).max(5) {
                let t = Instant::now();
                let batch = net.batch(&one, &data.schema);
                let _ = net.forward_with(&batch, false, speedup);
                batch64.push(t.elapsed().as_secs_f64() * 1e3);
            }
        });
        batch64.sort_by(f64::total_cmp);
        let key = if speedup {
            "edge_type_speedup"
        } else {
            "per_edge"
        };
        let entry = json!({
            "train_step_ms_mean": step.total * 1e3,
            "train_step_phases_ms_mean": {
                "batch": step.batch * 1e3,
                "forward": step.forward * 1e3,
                "loss": step.loss * 1e3,
                "backward": step.backward * 1e3,
                "optimizer": step.optimizer * 1e3,
            },
            "train_batches_per_epoch": batches,
            "train_epoch_seconds": epoch_seconds,
            "batch1_ms_p50": percentile(&latencies, 0.5),
            "batch1_ms_p99": percentile(&latencies, 0.99),
            "batch64_ms_p50": percentile(&batch64, 0.5),
            "batch64_ms_per_window": percentile(&batch64, 0.5) / one.len().max(1) as f64,
        });
        println!("{key}: {entry}");
        results.insert(key.into(), entry);
    }
    // The online predictor's path: the same trained weights in plain Rust, one window at a
    // time (featurisation included, as above).
    if let Some(cpu) = manigraph_model::cpu::CpuActionModel::new(&outcome.model.net, &data.schema) {
        let windows: Vec<_> = (0..data.test.len().min(64))
            .map(|i| &data.test.graphs[i])
            .collect();
        let mut latencies = Vec::with_capacity(args.iterations);
        for k in 0..args.iterations {
            let t = Instant::now();
            let probabilities = cpu.predict_proba(windows[k % windows.len().max(1)], &data.schema);
            std::hint::black_box(probabilities);
            latencies.push(t.elapsed().as_secs_f64() * 1e3);
        }
        latencies.sort_by(f64::total_cmp);
        let t = Instant::now();
        for w in &windows {
            std::hint::black_box(cpu.predict_proba(w, &data.schema));
        }
        let per_window = t.elapsed().as_secs_f64() * 1e3 / windows.len().max(1) as f64;
        // The first window of a run, on a fresh engine with and without the warm-up (its
        // caches are empty until then).
        let first_window_ms = |warm_up: bool| -> Result<(f64, f64)> {
            let fresh = manigraph_model::cpu::CpuActionModel::new(&outcome.model.net, &data.schema)
                .context("the trained network has no action head")?;
            let t = Instant::now();
            if warm_up {
                fresh.warm_up(&data.schema, config.window);
            }
            let warm_up_ms = t.elapsed().as_secs_f64() * 1e3;
            let first = windows.first().context("no test windows")?;
            let t = Instant::now();
            std::hint::black_box(fresh.predict_proba(first, &data.schema));
            Ok((warm_up_ms, t.elapsed().as_secs_f64() * 1e3))
        };
        let (_, first_cold_ms) = first_window_ms(false)?;
        let (warm_up_ms, first_warmed_ms) = first_window_ms(true)?;
        let entry = json!({
            "batch1_ms_p50": percentile(&latencies, 0.5),
            "batch1_ms_p99": percentile(&latencies, 0.99),
            "sequential64_ms_per_window": per_window,
            "first_window_cold_ms": first_cold_ms,
            "warm_up_ms": warm_up_ms,
            "first_window_after_warm_up_ms": first_warmed_ms,
        });
        println!("plain_rust: {entry}");
        results.insert("plain_rust".into(), entry);
    }
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&results)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
