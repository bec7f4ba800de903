//! Post-processing of network outputs into reports: classification, reconstruction.

use manigraph_core::Schema;
use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor};

use crate::batch::Batch;
use crate::data::WindowSet;
use crate::metrics::{ClassificationReport, average_precision, roc_auc, within_tolerances};
use crate::network::SceneGraphNet;
use crate::train::SplitMix64;

/// Tolerances of the node / edge count reports.
pub const COUNT_TOLERANCES: [i64; 4] = [0, 1, 2, 4];

/// How well graphs are reconstructed from their latent code.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReconstructionReport {
    /// Mean per-graph ROC-AUC of the padded N x N adjacency.
    pub auc: f64,
    /// Mean per-graph average precision of the padded N x N adjacency.
    pub ap: f64,
    pub graphs: usize,
    /// Tolerance -> share of graphs whose node count is within it.
    pub nodes_within: Vec<(i64, f64)>,
    /// Tolerance -> share of graphs whose edge count is within it.
    pub edges_within: Vec<(i64, f64)>,
    /// Share of real nodes whose slot decodes to their class (slot decoder only).
    pub node_class_accuracy: Option<f64>,
    /// Share of existing edges whose relation types all decode right (slot decoder only).
    pub relation_accuracy: Option<f64>,
    /// Per relation type (name, schema order): its F1 over the existing edges (slot decoders
    /// only; a type that neither occurs nor is predicted is left out). MANIAC's keyframe
    /// graphs are complete (every pair of a keyframe is touching or not connected), so the
    /// adjacency follows from the nodes; whether the contacts come back shows here.
    #[serde(default)]
    pub relation_f1: Option<Vec<(String, f64)>>,
    /// Nodes that did not fit in the decoder's N slots (windows larger than training's).
    pub nodes_beyond_slots: usize,
    /// How many models' reports this is the mean of: 1 for one model; an ensemble's
    /// decoders are not combined, so its report is its members' mean.
    #[serde(default = "one_member")]
    pub members: usize,
}

fn one_member() -> usize {
    1
}

impl ReconstructionReport {
    /// The mean of several models' reports on the same graphs, field by field (a relation
    /// type's F1 over the members that report it); `None` for no reports or reports on
    /// different graphs or tolerances.
    pub fn mean_of(reports: &[ReconstructionReport]) -> Option<ReconstructionReport> {
        let first = reports.first()?;
        let same_graphs = reports.iter().all(|r| {
            r.graphs == first.graphs
                && tolerances(&r.nodes_within) == tolerances(&first.nodes_within)
                && tolerances(&r.edges_within) == tolerances(&first.edges_within)
        });
        if !same_graphs {
            return None;
        }
        let mean = |field: fn(&ReconstructionReport) -> f64| {
            average(reports.iter().map(field)).unwrap_or(0.0)
        };
        let mean_within = |field: fn(&ReconstructionReport) -> &Vec<(i64, f64)>| {
            let shares = |i: usize| average(reports.iter().map(|r| field(r)[i].1));
            field(first)
                .iter()
                .enumerate()
                .map(|(i, (t, _))| (*t, shares(i).unwrap_or(0.0)))
                .collect()
        };
        let mean_present = |field: fn(&ReconstructionReport) -> Option<f64>| {
            average(reports.iter().filter_map(field))
        };
        // Per relation type, in the order the members first name them.
        let mut relation_scores: Vec<(String, Vec<f64>)> = Vec::new();
        for (name, f1) in reports.iter().flat_map(|r| r.relation_f1.iter().flatten()) {
            match relation_scores.iter_mut().find(|(n, _)| n == name) {
                Some((_, scores)) => scores.push(*f1),
                None => relation_scores.push((name.clone(), vec![*f1])),
            }
        }
        let relation_f1 = (!relation_scores.is_empty()).then(|| {
            relation_scores
                .into_iter()
                .map(|(name, scores)| (name, average(scores.into_iter()).unwrap_or(0.0)))
                .collect()
        });
        Some(ReconstructionReport {
            auc: mean(|r| r.auc),
            ap: mean(|r| r.ap),
            graphs: first.graphs,
            nodes_within: mean_within(|r| &r.nodes_within),
            edges_within: mean_within(|r| &r.edges_within),
            node_class_accuracy: mean_present(|r| r.node_class_accuracy),
            relation_accuracy: mean_present(|r| r.relation_accuracy),
            relation_f1,
            nodes_beyond_slots: reports
                .iter()
                .map(|r| r.nodes_beyond_slots)
                .max()
                .unwrap_or(0),
            members: reports.iter().map(|r| r.members).sum(),
        })
    }
}

/// The mean of `values`, `None` for none.
fn average(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, count) = values.fold((0.0, 0usize), |(s, c), v| (s + v, c + 1));
    (count > 0).then(|| sum / count as f64)
}

fn tolerances(within: &[(i64, f64)]) -> Vec<i64> {
    within.iter().map(|(t, _)| *t).collect()
}

/// One window's prediction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    /// The demonstration (recording) the window comes from, for per-demonstration scores
    /// and the demonstration bootstrap.
    #[serde(default)]
    pub demonstration: String,
    pub label: usize,
    pub predicted: usize,
    pub probabilities: Vec<f32>,
}

#[derive(Debug, Clone)]
pub struct Evaluation {
    pub classification: Option<ClassificationReport>,
    pub reconstruction: Option<ReconstructionReport>,
    pub predictions: Vec<Prediction>,
}

#[derive(Default)]
struct ReconstructionAccumulator {
    aucs: Vec<f64>,
    aps: Vec<f64>,
    predicted_nodes: Vec<i64>,
    true_nodes: Vec<i64>,
    predicted_edges: Vec<i64>,
    true_edges: Vec<i64>,
    class_hits: usize,
    class_total: usize,
    relation_hits: usize,
    relation_total: usize,
    /// Per relation type: true positives, false positives, false negatives.
    relation_counts: Vec<[usize; 3]>,
    beyond: usize,
    slots: bool,
}

fn host_vec(t: &tch::Tensor) -> Vec<f32> {
    Vec::<f32>::try_from(t.flatten(0, -1).to_kind(Kind::Float)).unwrap_or_default()
}

impl ReconstructionAccumulator {
    fn add(&mut self, out: &crate::network::Forward, batch: &Batch) {
        let Some(adjacency) = &out.adjacency_logits else {
            return;
        };
        let n = batch.max_nodes as usize;
        let probs = host_vec(&adjacency.sigmoid());
        let target = host_vec(&batch.adjacency_target());
        let decoded = out
            .slot_classes
            .as_ref()
            .map(Tensor::shallow_clone)
            .or_else(|| out.slot_class_logits.as_ref().map(|c| c.argmax(-1, false)));
        let classes = decoded.map(|c| {
            let classes: Vec<i64> = Vec::<i64>::try_from(c.flatten(0, -1)).unwrap_or_default();
            (classes, host_vec(&batch.slot_class_target()))
        });
        let relations = out
            .relation_logits
            .as_ref()
            .map(|r| (host_vec(&r.sigmoid()), host_vec(&batch.relation_target())));
        let num_classes = batch.num_classes;
        let r = batch.num_relations as usize;
        if relations.is_some() && self.relation_counts.len() < r {
            self.relation_counts.resize(r, [0; 3]);
        }
        for g in 0..batch.num_graphs as usize {
            let (p, t) = (
                &probs[g * n * n..(g + 1) * n * n],
                &target[g * n * n..(g + 1) * n * n],
            );
            let truth: Vec<bool> = t.iter().map(|v| *v > 0.5).collect();
            if let Some(auc) = roc_auc(p, &truth) {
                self.aucs.push(auc);
            }
            if let Some(ap) = average_precision(p, &truth) {
                self.aps.push(ap);
            }
            let size = batch.graph_sizes[g];
            self.beyond += (size - n as i64).max(0) as usize;
            self.true_nodes.push(size.min(n as i64));
            self.true_edges
                .push(truth.iter().filter(|v| **v).count() as i64);
            self.predicted_edges
                .push(p.iter().filter(|v| **v > 0.5).count() as i64);
            let predicted_nodes = match &classes {
                Some((argmax, class_target)) => {
                    self.slots = true;
                    let slot_pred = &argmax[g * n..(g + 1) * n];
                    let slot_true = &class_target[g * n..(g + 1) * n];
                    for (pred, truth) in slot_pred.iter().zip(slot_true) {
                        if (*truth as i64) < num_classes {
                            self.class_total += 1;
                            self.class_hits += usize::from(*pred == *truth as i64);
                        }
                    }
                    slot_pred.iter().filter(|c| **c < num_classes).count() as i64
                }
                // Thesis decoder: a node exists where its row or column has an edge.
                None => (0..n)
                    .filter(|&i| (0..n).any(|j| p[i * n + j] > 0.5 || p[j * n + i] > 0.5))
                    .count() as i64,
            };
            self.predicted_nodes.push(predicted_nodes);
            if let Some((rel_p, rel_t)) = &relations {
                for (pair, _) in truth.iter().enumerate().filter(|(_, exists)| **exists) {
                    let base = (g * n * n + pair) * r;
                    self.relation_total += 1;
                    let all_right =
                        (0..r).all(|k| (rel_p[base + k] > 0.5) == (rel_t[base + k] > 0.5));
                    self.relation_hits += usize::from(all_right);
                    for (k, counts) in self.relation_counts.iter_mut().enumerate() {
                        match (rel_p[base + k] > 0.5, rel_t[base + k] > 0.5) {
                            (true, true) => counts[0] += 1,
                            (true, false) => counts[1] += 1,
                            (false, true) => counts[2] += 1,
                            (false, false) => {}
                        }
                    }
                }
            }
        }
    }

    fn report(self, relation_names: &[String]) -> Option<ReconstructionReport> {
        if self.true_nodes.is_empty() {
            return None;
        }
        let mean = |v: &[f64]| average(v.iter().copied()).unwrap_or(0.0);
        let share = |hits: usize, total: usize| (total > 0).then(|| hits as f64 / total as f64);
        Some(ReconstructionReport {
            auc: mean(&self.aucs),
            ap: mean(&self.aps),
            graphs: self.true_nodes.len(),
            nodes_within: within_tolerances(
                &self.predicted_nodes,
                &self.true_nodes,
                &COUNT_TOLERANCES,
            ),
            edges_within: within_tolerances(
                &self.predicted_edges,
                &self.true_edges,
                &COUNT_TOLERANCES,
            ),
            node_class_accuracy: if self.slots {
                share(self.class_hits, self.class_total)
            } else {
                None
            },
            relation_accuracy: if self.slots {
                share(self.relation_hits, self.relation_total)
            } else {
                None
            },
            relation_f1: if self.slots {
                relation_f1_scores(relation_names, &self.relation_counts)
            } else {
                None
            },
            nodes_beyond_slots: self.beyond,
            members: 1,
        })
    }
}

/// F1 per relation type from its [true positive, false positive, false negative] counts.
/// A type that neither the graphs nor the decoder have (temporal at W = 1) has no F1, so it
/// is left out rather than reported as 0; `None` when no type is left.
fn relation_f1_scores(names: &[String], counts: &[[usize; 3]]) -> Option<Vec<(String, f64)>> {
    let scores: Vec<(String, f64)> = names
        .iter()
        .zip(counts)
        .filter(|(_, [tp, fp, fn_])| tp + fp + fn_ > 0)
        .map(|(name, &[tp, fp, fn_])| (name.clone(), crate::metrics::f1_from_counts(tp, fp, fn_)))
        .collect();
    (!scores.is_empty()).then_some(scores)
}

/// Test-time class masks: the class probabilities are the mean of `passes` eval-mode passes,
/// each with every node's class hidden (as an unknown class) with probability `rate`, as
/// class dropout hides them in training. A network trained with class dropout never saw a
/// window with every class shown; this scores it on windows masked as its training ones were.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassMasks {
    pub passes: usize,
    pub rate: f64,
    /// Seeds the masks' own generator (not torch's), so a score can be rerun exactly.
    pub seed: u64,
}

/// Runs the network over a window set in eval mode and scores it.
pub fn evaluate(
    net: &SceneGraphNet,
    set: &WindowSet,
    schema: &Schema,
    batch_size: usize,
) -> Evaluation {
    evaluate_with_class_masks(net, set, schema, batch_size, None)
}

/// The mean over `masks.passes` masked passes of the class probabilities.
fn masked_probabilities(
    net: &SceneGraphNet,
    batch: &Batch,
    masks: &ClassMasks,
    rng: &mut SplitMix64,
) -> Option<Tensor> {
    let mut sum: Option<Tensor> = None;
    for _ in 0..masks.passes {
        let keep: Vec<f32> = (0..batch.num_nodes)
            .map(|_| {
                if rng.next_f64() < masks.rate {
                    0.0
                } else {
                    1.0
                }
            })
            .collect();
        let keep = Tensor::from_slice(&keep).view([batch.num_nodes, 1]);
        let probs = net
            .forward_with_class_keep(batch, &keep)
            .action_logits?
            .softmax(-1, Kind::Float);
        sum = Some(match sum {
            Some(s) => s + probs,
            None => probs,
        });
    }
    sum.map(|s| s / masks.passes.max(1) as f64)
}

/// As [`evaluate`]; with `masks`, the class probabilities are those of [`ClassMasks`] (the
/// reconstruction still comes from the unmasked pass).
pub fn evaluate_with_class_masks(
    net: &SceneGraphNet,
    set: &WindowSet,
    schema: &Schema,
    batch_size: usize,
    masks: Option<ClassMasks>,
) -> Evaluation {
    let mut predictions = Vec::with_capacity(set.len());
    let mut reconstruction = ReconstructionAccumulator::default();
    // Their own stream: torch's global generator is shared with whatever else runs.
    let mut rng = SplitMix64::new(masks.map_or(0, |m| m.seed));
    tch::no_grad(|| {
        for start in (0..set.len()).step_by(batch_size.max(1)) {
            let end = (start + batch_size.max(1)).min(set.len());
            let refs: Vec<_> = (start..end)
                .map(|i| (&set.graphs[i], Some(set.labels[i])))
                .collect();
            let batch = net.batch(&refs, schema);
            let out = net.forward_t(&batch, false);
            let probs = match &masks {
                Some(m) if m.passes > 0 => masked_probabilities(net, &batch, m, &mut rng),
                _ => out
                    .action_logits
                    .as_ref()
                    .map(|l| l.softmax(-1, Kind::Float)),
            };
            if let Some(probs) = probs {
                let a = probs.size()[1] as usize;
                let flat = host_vec(&probs);
                for (k, i) in (start..end).enumerate() {
                    let p = flat[k * a..(k + 1) * a].to_vec();
                    let predicted = crate::metrics::top_k(&p, 1).first().copied().unwrap_or(0);
                    predictions.push(Prediction {
                        demonstration: set.graphs[i].sequence.clone(),
                        label: usize::from(set.labels[i]),
                        predicted,
                        probabilities: p,
                    });
                }
            }
            reconstruction.add(&out, &batch);
        }
    });
    Evaluation {
        classification: classification_of(&predictions, schema.actions.names()),
        reconstruction: reconstruction.report(schema.relations.names()),
        predictions,
    }
}

/// The scores of window predictions (none without windows).
pub fn classification_of(
    predictions: &[Prediction],
    labels: &[String],
) -> Option<ClassificationReport> {
    if predictions.is_empty() {
        return None;
    }
    let truth: Vec<usize> = predictions.iter().map(|p| p.label).collect();
    let scores: Vec<Vec<f32>> = predictions
        .iter()
        .map(|p| p.probabilities.clone())
        .collect();
    Some(ClassificationReport::compute(&truth, &scores, labels))
}

/// Divides each window's class probabilities, summed over `members` models, by their number
/// and takes the top class of the mean again.
pub fn average_summed(predictions: &mut [Prediction], members: f32) {
    for p in predictions {
        for a in &mut p.probabilities {
            *a /= members;
        }
        p.predicted = crate::metrics::top_class(&p.probabilities);
    }
}

/// Averages the class probabilities of several evaluations of the same windows (a seed
/// ensemble) and scores the average; the reconstruction report is the mean of the members
/// that have a decoder (see [`ReconstructionReport::mean_of`]).
pub fn ensemble(evaluations: Vec<Evaluation>, schema: &Schema) -> Option<Evaluation> {
    let mut iter = evaluations.into_iter();
    let first = iter.next()?;
    let mut predictions = first.predictions.clone();
    let mut members = 1.0f32;
    let mut reconstructions: Vec<ReconstructionReport> = first.reconstruction.into_iter().collect();
    for e in iter {
        reconstructions.extend(e.reconstruction);
        if e.predictions.len() != predictions.len() {
            return None;
        }
        for (p, q) in predictions.iter_mut().zip(&e.predictions) {
            if p.label != q.label
                || p.demonstration != q.demonstration
                || p.probabilities.len() != q.probabilities.len()
            {
                return None;
            }
            for (a, b) in p.probabilities.iter_mut().zip(&q.probabilities) {
                *a += b;
            }
        }
        members += 1.0;
    }
    average_summed(&mut predictions, members);
    let reconstruction = match reconstructions.is_empty() {
        true => None,
        false => Some(ReconstructionReport::mean_of(&reconstructions)?),
    };
    Some(Evaluation {
        classification: classification_of(&predictions, schema.actions.names()),
        reconstruction,
        predictions,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(auc: f64, nodes_exact: f64, touching: Option<f64>) -> ReconstructionReport {
        ReconstructionReport {
            auc,
            ap: auc / 2.0,
            graphs: 10,
            nodes_within: vec![(0, nodes_exact), (1, 1.0)],
            edges_within: vec![(0, 0.5), (1, 1.0)],
            node_class_accuracy: Some(nodes_exact),
            relation_accuracy: None,
            relation_f1: touching.map(|f1| vec![("touching".to_string(), f1)]),
            nodes_beyond_slots: 0,
            members: 1,
        }
    }

    #[test]
    fn a_relation_type_nobody_has_gets_no_f1() {
        let names: Vec<String> = ["touching", "temporal"].map(String::from).to_vec();
        // touching: 2 right, 1 extra, 1 missed -> F1 2*2 / (2*2 + 1 + 1); temporal: none at all.
        let scores = relation_f1_scores(&names, &[[2, 1, 1], [0, 0, 0]]).expect("touching");
        assert_eq!(scores.len(), 1);
        assert_eq!(scores[0].0, "touching");
        assert!((scores[0].1 - 4.0 / 6.0).abs() < 1e-12);
        // A type the decoder invents but no graph has scores 0, and is kept.
        let invented = relation_f1_scores(&names, &[[0, 0, 0], [0, 3, 0]]).expect("temporal");
        assert_eq!(invented, vec![("temporal".to_string(), 0.0)]);
        assert_eq!(relation_f1_scores(&names, &[[0, 0, 0], [0, 0, 0]]), None);
        assert_eq!(relation_f1_scores(&names, &[]), None);
    }

    #[test]
    fn an_ensembles_reconstruction_is_its_members_mean() {
        let mean =
            ReconstructionReport::mean_of(&[report(0.9, 0.4, Some(0.2)), report(0.7, 0.6, None)])
                .expect("same graphs");
        assert!((mean.auc - 0.8).abs() < 1e-12 && (mean.ap - 0.4).abs() < 1e-12);
        assert_eq!(mean.nodes_within[1], (1, 1.0));
        assert!((mean.nodes_within[0].1 - 0.5).abs() < 1e-12);
        assert!((mean.node_class_accuracy.expect("classes") - 0.5).abs() < 1e-12);
        assert_eq!(mean.relation_accuracy, None);
        // Only the first member reports the touching F1: the mean is over that one.
        assert_eq!(mean.relation_f1, Some(vec![("touching".to_string(), 0.2)]));
        assert_eq!(mean.members, 2);
        // Reports on different graphs are not averaged.
        let mut other = report(0.7, 0.6, None);
        other.graphs = 11;
        assert_eq!(
            ReconstructionReport::mean_of(&[report(0.9, 0.4, None), other]),
            None
        );
    }
}
