//! The training loop: seeded shuffling, Adam(W), LR schedule, per-epoch validation, early
//! stopping, checkpoint chosen by validation, logs and curves.

use std::path::Path;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use tch::nn::{self, OptimizerConfig, VarStore};
use tch::{Device, Tensor};

use manigraph_core::{SceneGraph, Schema};

use crate::config::{Objective, Selection, TrainConfig};
use crate::data::PreparedData;
use crate::error::{ModelError, Result};
use crate::evaluate::{Evaluation, ReconstructionReport, evaluate};
use crate::held_prior::held_group_weights;
use crate::loss::{ActionWeights, class_weights, total_loss, total_loss_mixed};
use crate::manifest::{
    InitialModel, MANIFEST_FORMAT, Manifest, TrainedModel, copy_variables, parameter_count,
};
use crate::mixup::Mixup;
use crate::network::{NetworkShape, SceneGraphNet};

/// Which of `num_classes` object classes occur in `graphs` (indexed by class id).
fn classes_in(graphs: &[SceneGraph], num_classes: usize) -> Vec<bool> {
    let mut present = vec![false; num_classes];
    for o in graphs.iter().flat_map(|g| &g.objects) {
        if let Some(p) = present.get_mut(usize::from(o.class)) {
            *p = true;
        }
    }
    present
}

/// The shuffles, noise, swaps and mixup draw from the project's generator, independent of
/// torch's.
pub use manigraph_core::random::SplitMix64;

/// One row of the training log.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EpochLog {
    pub epoch: usize,
    pub learning_rate: f64,
    pub train_loss: f64,
    pub train_action_loss: f64,
    pub train_reconstruction_loss: f64,
    pub train_kl: f64,
    pub validation_accuracy: f64,
    pub validation_weighted_f1: f64,
    pub validation_macro_f1: f64,
    pub validation_auc: f64,
    /// Share of validation graphs whose node count is decoded exactly, and of their slots
    /// decoded with the right class (0 without a slot decoder).
    #[serde(default)]
    pub validation_nodes_exact: f64,
    #[serde(default)]
    pub validation_node_classes: f64,
    /// The score the checkpoint is chosen by (weighted F1, or AUC without an action head).
    pub selection_score: f64,
    pub seconds: f64,
}

/// What a run produced.
pub struct TrainOutcome {
    pub model: TrainedModel,
    pub history: Vec<EpochLog>,
    pub best_epoch: usize,
    pub validation: Evaluation,
}

/// A copy of every variable (trainable or not, e.g. batch-norm statistics), by name.
type Snapshot = Vec<(String, Tensor)>;

/// The best checkpoint so far: (selection score, epoch, weights).
type Best = (f64, usize, Snapshot);

fn snapshot(vs: &VarStore) -> Snapshot {
    let mut vars: Vec<(String, Tensor)> = vs
        .variables()
        .into_iter()
        .map(|(k, v)| (k, v.detach().copy()))
        .collect();
    vars.sort_by(|a, b| a.0.cmp(&b.0));
    vars
}

fn restore(vs: &VarStore, saved: &[(String, Tensor)]) {
    let current = vs.variables();
    tch::no_grad(|| {
        for (name, value) in saved {
            if let Some(var) = current.get(name) {
                let mut var = var.shallow_clone();
                var.copy_(value);
            }
        }
    });
}

/// An exponential moving average of every variable, kept beside the live weights
/// (`weight_average_decay`).
struct WeightAverage {
    decay: f64,
    /// Updates so far: the first ones use a lower decay, so the random initial weights do
    /// not linger in the average (the warm-up of TensorFlow's and timm's averages).
    updates: u64,
    /// (name, average, live variable); the live tensors share storage with the var store.
    variables: Vec<(String, Tensor, Tensor)>,
}

impl WeightAverage {
    fn new(vs: &VarStore, decay: f64) -> Self {
        let variables = vs
            .variables()
            .into_iter()
            .map(|(name, var)| (name, var.detach().copy(), var))
            .collect();
        Self {
            decay,
            updates: 0,
            variables,
        }
    }

    /// The decay of update `t` (0-based): `min(decay, (1 + t) / (10 + t))`.
    fn decay_at(&self, t: u64) -> f64 {
        self.decay.min((1.0 + t as f64) / (10.0 + t as f64))
    }

    /// Moves the average towards the live weights (after an optimizer step).
    fn update(&mut self) {
        let step = 1.0 - self.decay_at(self.updates);
        self.updates += 1;
        tch::no_grad(|| {
            for (_, average, live) in &mut self.variables {
                if average.is_floating_point() {
                    let _ = average.lerp_(live, step);
                } else {
                    average.copy_(live);
                }
            }
        });
    }

    fn snapshot(&self) -> Snapshot {
        self.variables
            .iter()
            .map(|(name, average, _)| (name.clone(), average.shallow_clone()))
            .collect()
    }
}

fn selection_score(evaluation: &Evaluation, selection: Selection) -> f64 {
    match (
        selection,
        &evaluation.classification,
        &evaluation.reconstruction,
    ) {
        (Selection::ActionAndReconstruction | Selection::ActionAndContacts, c, Some(r)) => {
            let mut terms = vec![r.auc, r.nodes_within.first().map_or(0.0, |x| x.1)];
            terms.extend(r.node_class_accuracy);
            terms.extend(c.as_ref().map(|c| c.weighted.f1));
            if selection == Selection::ActionAndContacts {
                terms.extend(mean_relation_f1(r));
            }
            terms.iter().sum::<f64>() / terms.len() as f64
        }
        (_, Some(c), _) => c.weighted.f1,
        (_, None, Some(r)) => r.auc,
        (_, None, None) => 0.0,
    }
}

/// The mean F1 over the relation types a slot decoder reports (`None` without any).
fn mean_relation_f1(report: &ReconstructionReport) -> Option<f64> {
    let scores = report.relation_f1.as_ref().filter(|s| !s.is_empty())?;
    Some(scores.iter().map(|(_, f1)| f1).sum::<f64>() / scores.len() as f64)
}

/// Summary of an evaluation for manifests and logs.
pub fn evaluation_summary(e: &Evaluation) -> serde_json::Value {
    let mut v = serde_json::Map::new();
    if let Some(c) = &e.classification {
        v.insert("accuracy".into(), c.accuracy.into());
        v.insert("weighted_f1".into(), c.weighted.f1.into());
        v.insert("macro_f1".into(), c.macro_avg.f1.into());
        v.insert("top3_accuracy".into(), c.top3_accuracy.into());
        v.insert("n_samples".into(), c.n_samples.into());
    }
    if let Some(r) = &e.reconstruction {
        v.insert("reconstruction_auc".into(), r.auc.into());
        v.insert("reconstruction_ap".into(), r.ap.into());
        v.insert(
            "nodes_exact".into(),
            r.nodes_within.first().map_or(0.0, |x| x.1).into(),
        );
        if let Some(acc) = r.node_class_accuracy {
            v.insert("node_class_accuracy".into(), acc.into());
        }
    }
    serde_json::Value::Object(v)
}

/// The validation summary of a trained model; `held_out` is false when the validation
/// windows were trained on (a refit), so its numbers are not a validation score.
pub fn validation_report(evaluation: &Evaluation, config: &TrainConfig) -> serde_json::Value {
    let mut summary = evaluation_summary(evaluation);
    if let Some(map) = summary.as_object_mut() {
        map.insert("held_out".into(), (!config.train_on_validation).into());
    }
    summary
}

/// Copies the weights of the trained model in `dir` into `vs`, after checking that it is
/// the same network on the same kind of windows (`TrainConfig::init_from`).
fn start_from(
    vs: &VarStore,
    dir: &Path,
    config: &TrainConfig,
    schema: &Schema,
) -> Result<InitialModel> {
    let source = TrainedModel::load(dir)?;
    let m = &source.manifest;
    let mismatch = if m.model != config.model {
        Some("another model config".to_owned())
    } else if (m.window, m.window_mode) != (config.window, config.window_mode) {
        Some(format!(
            "{}-graph {:?} windows, not {}-graph {:?}",
            m.window, m.window_mode, config.window, config.window_mode
        ))
    } else if m.objective != config.objective {
        Some(format!(
            "objective {:?}, not {:?}",
            m.objective, config.objective
        ))
    } else if m.schema != *schema {
        Some("another dataset schema".to_owned())
    } else {
        None
    };
    let named = |why: String| ModelError::Invalid(format!("init_from {}: {why}", dir.display()));
    if let Some(why) = mismatch {
        return Err(named(why));
    }
    copy_variables(vs, &source.vs).map_err(|e| named(e.to_string()))?;
    tracing::info!(from = %dir.display(), model = %m.model_id, "training starts from trained weights");
    Ok(InitialModel {
        model_id: m.model_id.clone(),
        path: dir.to_owned(),
        weights_sha256: m.weights_sha256.clone(),
    })
}

/// Trains a model on prepared windows. `model_id` names it in manifests and predictions.
pub fn train(
    config: &TrainConfig,
    data: &PreparedData,
    model_id: &str,
    show_progress: bool,
) -> Result<TrainOutcome> {
    if data.train.is_empty() || data.validation.is_empty() {
        return Err(ModelError::Invalid(format!(
            "{}: empty training or validation windows",
            data.description
        )));
    }
    config.check()?;
    tch::set_num_threads(config.threads.max(1));
    tch::manual_seed(config.seed as i64);
    let schema = &data.schema;
    for name in &config.model.message_free_relations {
        schema
            .relations
            .resolve(name)
            .map_err(|e| ModelError::Invalid(format!("model.message_free_relations: {e}")))?;
    }
    let max_nodes = if config.model.max_nodes > 0 {
        config.model.max_nodes
    } else {
        data.train.max_nodes() as i64
    };
    let shape = NetworkShape::for_schema(schema, max_nodes, config.window);
    let vs = VarStore::new(Device::Cpu);
    let with_head = config.objective != Objective::Reconstruction;
    let mut net = SceneGraphNet::new(&vs.root(), &config.model, shape, with_head)?;
    let initialised_from = config
        .init_from
        .as_deref()
        .map(|dir| start_from(&vs, dir, config, schema))
        .transpose()?;
    net.set_class_categories(schema)?;
    let in_training = classes_in(&data.train.graphs, schema.objects.len());
    if config.model.unknown_unseen_classes {
        net.set_known_classes(&in_training);
    }
    if config.model.held_class_prior_weight > 0.0 {
        let counts = &data.held_class_counts;
        tracing::info!(
            demonstrations = counts.demonstrations.iter().sum::<usize>(),
            weight = config.model.held_class_prior_weight,
            smoothing = config.model.held_class_prior_smoothing,
            "held-class prior counted"
        );
        net.set_held_class_prior(&counts.log_prior(config.model.held_class_prior_smoothing))?;
    }
    let mut optimizer = nn::AdamW {
        wd: config.weight_decay,
        ..Default::default()
    }
    .build(&vs, config.learning_rate)?;
    let weights = config
        .class_balanced
        .then(|| class_weights(&data.train.labels, schema.actions.len()));
    let window_weights = (config.held_group_balance > 0.0).then(|| {
        let w = held_group_weights(
            &data.train.graphs,
            &data.train.labels,
            schema,
            config.held_group_balance,
        );
        let (low, high) = w
            .iter()
            .fold((f32::INFINITY, 0f32), |(l, h), &x| (l.min(x), h.max(x)));
        tracing::info!(
            power = config.held_group_balance,
            low,
            high,
            "held-group window weights"
        );
        w
    });
    let mut average = (config.weight_average_decay > 0.0)
        .then(|| WeightAverage::new(&vs, config.weight_average_decay));

    let class_swaps = (!config.class_substitution.is_off())
        .then(|| {
            config
                .class_substitution
                .resolve(schema, &in_training)
                .map_err(|m| ModelError::Invalid(format!("class_substitution: {m}")))
        })
        .transpose()?;

    let mut rng = SplitMix64::new(config.seed);
    // Its own stream: the shuffles stay those of a run without noise.
    let mut noise_rng = SplitMix64::new(config.seed ^ 0xD1B5_4A32_D192_ED03);
    // And the swaps theirs: the noise stays that of a run without swaps.
    let mut swap_rng = SplitMix64::new(config.seed ^ 0x8CB9_2BA7_2F3D_8DD7);
    // And mixup its own.
    let mut mixup_rng = SplitMix64::new(config.seed ^ 0x5851_F42D_4C95_7F2D);
    let mut order: Vec<usize> = (0..data.train.len()).collect();
    let mut history = Vec::new();
    let mut best: Option<Best> = None;
    let progress = if show_progress {
        ProgressBar::new(config.epochs as u64)
    } else {
        ProgressBar::hidden()
    };
    progress.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] epoch {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    progress.set_prefix(model_id.to_owned());
    let batch_size = config.batch_size.max(1);
    // A fixed epoch count stops inside the same schedule the early-stopped run followed.
    let epochs_to_run = if config.fixed_epochs > 0 {
        config.fixed_epochs
    } else {
        config.epochs
    };
    for epoch in 1..=epochs_to_run {
        let started = Instant::now();
        let lr = config
            .lr_schedule
            .rate(config.learning_rate, epoch, config.epochs);
        optimizer.set_lr(lr);
        rng.shuffle(&mut order);
        let (mut sums, mut batches) = ([0f64; 4], 0usize);
        for chunk in order.chunks(batch_size) {
            // BatchNorm needs more than one graph's worth of nodes; a last batch of one is skipped.
            if chunk.len() < 2 {
                continue;
            }
            // This epoch's swaps and noise, each from its own stream (nothing when both are off).
            let augmented: Vec<SceneGraph> =
                if class_swaps.is_none() && config.detection_noise.is_off() {
                    Vec::new()
                } else {
                    chunk
                        .iter()
                        .map(|&i| {
                            let window = &data.train.graphs[i];
                            let swapped = class_swaps
                                .as_ref()
                                .map(|swaps| swaps.apply(window, &mut || swap_rng.next_f64()));
                            let window = swapped.as_ref().unwrap_or(window);
                            config
                                .detection_noise
                                .apply(window, schema, &mut || noise_rng.next_f64())
                        })
                        .collect()
                };
            let refs: Vec<_> = chunk
                .iter()
                .enumerate()
                .map(|(k, &i)| {
                    let graph = augmented.get(k).unwrap_or(&data.train.graphs[i]);
                    (graph, Some(data.train.labels[i]))
                })
                .collect();
            let batch = net.batch(&refs, schema);
            let mixup = (config.mixup_alpha > 0.0)
                .then(|| Mixup::draw(config.mixup_alpha, chunk.len(), &mut mixup_rng));
            let out = match &mixup {
                Some(mixup) => net.forward_mixed(&batch, mixup),
                None => net.forward_t(&batch, true),
            };
            let batch_weights = ActionWeights {
                classes: weights.as_ref().map(Tensor::shallow_clone),
                windows: window_weights.as_ref().map(|w| {
                    let chunk_weights: Vec<f32> = chunk.iter().map(|&i| w[i]).collect();
                    Tensor::from_slice(&chunk_weights)
                }),
            };
            let (loss, parts) =
                total_loss_mixed(&out, &batch, config, &batch_weights, mixup.as_ref());
            optimizer.zero_grad();
            loss.backward();
            optimizer.step();
            if let Some(average) = &mut average {
                average.update();
            }
            sums[0] += parts.total;
            sums[1] += parts.action;
            sums[2] += parts.reconstruction;
            sums[3] += parts.kl;
            batches += 1;
        }
        // With weight averaging, validation and the checkpoint see the average; the live
        // weights come back before the next epoch.
        let live = average.as_ref().map(|average| {
            let live = snapshot(&vs);
            restore(&vs, &average.snapshot());
            live
        });
        let validation = evaluate(&net, &data.validation, schema, 256);
        let score = selection_score(&validation, config.selection);
        let n = batches.max(1) as f64;
        let log = EpochLog {
            epoch,
            learning_rate: lr,
            train_loss: sums[0] / n,
            train_action_loss: sums[1] / n,
            train_reconstruction_loss: sums[2] / n,
            train_kl: sums[3] / n,
            validation_accuracy: validation
                .classification
                .as_ref()
                .map_or(0.0, |c| c.accuracy),
            validation_weighted_f1: validation
                .classification
                .as_ref()
                .map_or(0.0, |c| c.weighted.f1),
            validation_macro_f1: validation
                .classification
                .as_ref()
                .map_or(0.0, |c| c.macro_avg.f1),
            validation_auc: validation.reconstruction.as_ref().map_or(0.0, |r| r.auc),
            validation_nodes_exact: validation
                .reconstruction
                .as_ref()
                .and_then(|r| r.nodes_within.first())
                .map_or(0.0, |x| x.1),
            validation_node_classes: validation
                .reconstruction
                .as_ref()
                .and_then(|r| r.node_class_accuracy)
                .unwrap_or(0.0),
            selection_score: score,
            seconds: started.elapsed().as_secs_f64(),
        };
        progress.set_message(format!(
            "loss {:.4} val acc {:.3} wF1 {:.3} auc {:.3}",
            log.train_loss, log.validation_accuracy, log.validation_weighted_f1, log.validation_auc
        ));
        progress.inc(1);
        if epoch % 10 == 0 {
            // Progress for non-interactive runs (the bar only draws on a terminal).
            tracing::info!(
                model = model_id,
                epoch,
                loss = log.train_loss,
                validation_accuracy = log.validation_accuracy,
                validation_weighted_f1 = log.validation_weighted_f1,
                validation_auc = log.validation_auc,
                validation_nodes_exact = log.validation_nodes_exact,
                validation_node_classes = log.validation_node_classes,
                "epoch"
            );
        }
        history.push(log);
        if !sums[0].is_finite() {
            return Err(ModelError::Invalid(format!(
                "{model_id}: loss became {} at epoch {epoch}",
                sums[0]
            )));
        }
        if config.fixed_epochs > 0 {
            if epoch == epochs_to_run {
                best = Some((score, epoch, snapshot(&vs)));
            }
        } else if best.as_ref().is_none_or(|(s, _, _)| score > *s) {
            best = Some((score, epoch, snapshot(&vs)));
        } else if best
            .as_ref()
            .is_some_and(|(_, e, _)| epoch - e >= config.patience)
        {
            break;
        }
        if let Some(live) = live {
            restore(&vs, &live);
        }
    }
    progress.finish_and_clear();
    let (_, best_epoch, saved) =
        best.ok_or_else(|| ModelError::Invalid("no epoch was trained".into()))?;
    restore(&vs, &saved);
    let validation = evaluate(&net, &data.validation, schema, 256);
    let manifest = Manifest {
        format: MANIFEST_FORMAT.into(),
        model_id: model_id.to_owned(),
        schema: schema.clone(),
        labels: schema.actions.names().to_vec(),
        window: config.window,
        window_mode: config.window_mode,
        feature_schema_version: manigraph_core::features::FEATURE_SCHEMA_VERSION,
        objective: config.objective,
        shape,
        model: config.model.clone(),
        training: config.clone(),
        parameters: parameter_count(&vs),
        best_epoch,
        validation: validation_report(&validation, config),
        weights_file: String::new(),
        weights_sha256: String::new(),
        initialised_from,
    };
    Ok(TrainOutcome {
        model: TrainedModel { vs, net, manifest },
        history,
        best_epoch,
        validation,
    })
}

/// Writes `training_log.csv`, `training_log.json` and `training_curve.png` into `dir`.
pub fn write_history(dir: &Path, title: &str, history: &[EpochLog]) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| ModelError::io(dir, e))?;
    let mut csv = String::from(
        "epoch,learning_rate,train_loss,train_action_loss,train_reconstruction_loss,train_kl,validation_accuracy,validation_weighted_f1,validation_macro_f1,validation_auc,validation_nodes_exact,validation_node_classes,selection_score,seconds\n",
    );
    for h in history {
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            h.epoch,
            h.learning_rate,
            h.train_loss,
            h.train_action_loss,
            h.train_reconstruction_loss,
            h.train_kl,
            h.validation_accuracy,
            h.validation_weighted_f1,
            h.validation_macro_f1,
            h.validation_auc,
            h.validation_nodes_exact,
            h.validation_node_classes,
            h.selection_score,
            h.seconds
        ));
    }
    let csv_path = dir.join("training_log.csv");
    std::fs::write(&csv_path, csv).map_err(|e| ModelError::io(&csv_path, e))?;
    let json_path = dir.join("training_log.json");
    let json =
        serde_json::to_string_pretty(history).map_err(|e| ModelError::Invalid(e.to_string()))?;
    std::fs::write(&json_path, json).map_err(|e| ModelError::io(&json_path, e))?;
    let col = |f: fn(&EpochLog) -> f64| history.iter().map(f).collect::<Vec<f64>>();
    let (loss, acc, wf1, auc) = (
        col(|h| h.train_loss),
        col(|h| h.validation_accuracy),
        col(|h| h.validation_weighted_f1),
        col(|h| h.validation_auc),
    );
    let mut scores = vec![
        crate::plot::Series {
            name: "validation accuracy",
            values: &acc,
        },
        crate::plot::Series {
            name: "validation weighted F1",
            values: &wf1,
        },
    ];
    if auc.iter().any(|v| *v > 0.0) {
        scores.push(crate::plot::Series {
            name: "validation adjacency AUC",
            values: &auc,
        });
    }
    crate::plot::training_curves(
        &dir.join("training_curve.png"),
        title,
        &[crate::plot::Series {
            name: "training loss",
            values: &loss,
        }],
        &scores,
    )
}

/// Mean seconds per training step, in total and by phase.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepTimes {
    pub total: f64,
    /// Featurising the windows into a batch.
    pub batch: f64,
    pub forward: f64,
    pub loss: f64,
    /// `zero_grad` and `backward`.
    pub backward: f64,
    pub optimizer: f64,
}

/// Times training steps (forward, backward, Adam step) of a freshly initialised network
/// over the first `max_batches` training batches, with or without the edge-type speed-up.
/// Returns the mean times per step and the batches per epoch.
pub fn time_training_steps(
    config: &TrainConfig,
    data: &PreparedData,
    distinct_edge_types: bool,
    max_batches: usize,
) -> Result<(StepTimes, usize)> {
    tch::set_num_threads(config.threads.max(1));
    tch::manual_seed(config.seed as i64);
    let schema = &data.schema;
    let shape = NetworkShape::for_schema(schema, data.train.max_nodes() as i64, config.window);
    let vs = VarStore::new(Device::Cpu);
    let mut net = SceneGraphNet::new(
        &vs.root(),
        &config.model,
        shape,
        config.objective != Objective::Reconstruction,
    )?;
    net.set_class_categories(schema)?;
    let mut optimizer = nn::Adam::default().build(&vs, config.learning_rate)?;
    let indices: Vec<usize> = (0..data.train.len()).collect();
    let batches: Vec<&[usize]> = indices.chunks(config.batch_size.max(1)).collect();
    let mut sums = StepTimes::default();
    let mut steps = 0usize;
    for chunk in batches.iter().take(max_batches.max(1)) {
        let started = Instant::now();
        let refs: Vec<_> = chunk
            .iter()
            .map(|&i| (&data.train.graphs[i], Some(data.train.labels[i])))
            .collect();
        let batch = net.batch(&refs, schema);
        let batched = Instant::now();
        let out = net.forward_with(&batch, true, distinct_edge_types);
        let forwarded = Instant::now();
        let (loss, _) = total_loss(&out, &batch, config, &ActionWeights::default());
        let lossed = Instant::now();
        optimizer.zero_grad();
        loss.backward();
        let backwarded = Instant::now();
        optimizer.step();
        let stepped = Instant::now();
        sums.batch += (batched - started).as_secs_f64();
        sums.forward += (forwarded - batched).as_secs_f64();
        sums.loss += (lossed - forwarded).as_secs_f64();
        sums.backward += (backwarded - lossed).as_secs_f64();
        sums.optimizer += (stepped - backwarded).as_secs_f64();
        sums.total += (stepped - started).as_secs_f64();
        steps += 1;
    }
    let n = steps.max(1) as f64;
    let mean = StepTimes {
        total: sums.total / n,
        batch: sums.batch / n,
        forward: sums.forward / n,
        loss: sums.loss / n,
        backward: sums.backward / n,
        optimizer: sums.optimizer / n,
    };
    Ok((mean, batches.len()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::ClassificationReport;

    #[test]
    fn the_weight_average_moves_by_one_minus_the_decay_and_restores_by_name() {
        let vs = VarStore::new(Device::Cpu);
        let mut weight = vs.root().zeros("weight", &[2]);
        let mut average = WeightAverage::new(&vs, 0.75);
        // The warm-up: update t decays by (1 + t) / (10 + t) until that reaches 0.75 (t = 26).
        assert_eq!(average.decay_at(0), 0.1);
        assert_eq!(average.decay_at(1), 2.0 / 11.0);
        assert_eq!(average.decay_at(2), 0.25);
        assert_eq!(average.decay_at(100), 0.75);
        tch::no_grad(|| {
            weight.copy_(&Tensor::from_slice(&[4.0f32, -8.0]));
        });
        average.update();
        tch::no_grad(|| {
            weight.copy_(&Tensor::from_slice(&[0.0f32, 2.0]));
        });
        average.update();
        // 0 + 0.9 * (4 - 0) = 3.6, then 3.6 + (9/11) * (0 - 3.6) = 0.6545...;
        // 0 + 0.9 * (-8 - 0) = -7.2, then -7.2 + (9/11) * (2 + 7.2) = 0.3272...
        let expected = [3.6 - 9.0 / 11.0 * 3.6, -7.2 + 9.0 / 11.0 * 9.2];
        let saved = average.snapshot();
        let values = |t: &Tensor| Vec::<f32>::try_from(t.flatten(0, -1)).expect("floats");
        let (_, averaged) = saved
            .iter()
            .find(|(name, _)| name == "weight")
            .expect("named");
        for (got, want) in values(averaged).iter().zip(expected) {
            assert!((f64::from(*got) - want).abs() < 1e-6, "{got} != {want}");
        }
        assert_eq!(values(&weight), vec![0.0, 2.0], "the live weights stay");
        restore(&vs, &saved);
        assert_eq!(values(&weight), values(averaged));
    }

    /// Half the actions right (weighted F1 1/3) and a reconstruction whose counts and
    /// classes are perfect, as the node histogram makes them.
    fn evaluation(touching_f1: Option<f64>) -> Evaluation {
        let labels = vec!["a".to_string(), "b".to_string()];
        let scores = vec![vec![1.0, 0.0], vec![1.0, 0.0]];
        Evaluation {
            classification: Some(ClassificationReport::compute(&[0, 1], &scores, &labels)),
            reconstruction: Some(ReconstructionReport {
                auc: 1.0,
                ap: 1.0,
                graphs: 2,
                nodes_within: vec![(0, 1.0)],
                edges_within: vec![(0, 1.0)],
                node_class_accuracy: Some(1.0),
                relation_accuracy: None,
                relation_f1: touching_f1.map(|f1| vec![("touching".to_string(), f1)]),
                nodes_beyond_slots: 0,
                members: 1,
            }),
            predictions: Vec::new(),
        }
    }

    #[test]
    fn the_contacts_score_adds_the_relation_f1_to_the_reconstruction_terms() {
        let with_contacts = evaluation(Some(0.5));
        let weighted_f1 = 1.0 / 3.0;
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
        assert!(close(
            selection_score(&with_contacts, Selection::WeightedF1),
            weighted_f1
        ));
        // AUC, exact nodes, node classes and weighted F1.
        assert!(close(
            selection_score(&with_contacts, Selection::ActionAndReconstruction),
            (3.0 + weighted_f1) / 4.0
        ));
        // ... and the touching F1 as a fifth term.
        assert!(close(
            selection_score(&with_contacts, Selection::ActionAndContacts),
            (3.5 + weighted_f1) / 5.0
        ));
        // A decoder that reports no relation types is scored on the other four terms.
        assert!(close(
            selection_score(&evaluation(None), Selection::ActionAndContacts),
            (3.0 + weighted_f1) / 4.0
        ));
    }
}
