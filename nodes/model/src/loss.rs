//! Training losses: cross-entropy for the action, BCE + KL (and slot terms) for the VAE.

use tch::{Kind, Reduction, Tensor};

use crate::batch::Batch;
use crate::config::{Objective, TrainConfig};
use crate::mixup::Mixup;
use crate::network::{EMPTY_PAIR_LOGIT, Forward, PackedPairs};

/// The parts of one batch's loss (host values for logging).
#[derive(Debug, Clone, Copy, Default)]
pub struct LossParts {
    pub total: f64,
    pub action: f64,
    pub reconstruction: f64,
    pub kl: f64,
}

/// Weights of the action cross-entropy: per class (`[A]`, `TrainConfig::class_balanced`)
/// and per window of the batch (`[B]`, `TrainConfig::held_group_balance`); none by default.
#[derive(Debug, Default)]
pub struct ActionWeights {
    pub classes: Option<Tensor>,
    pub windows: Option<Tensor>,
}

/// Per-class cross-entropy weights (inverse frequency, mean 1) from training labels.
pub fn class_weights(labels: &[u16], num_actions: usize) -> Tensor {
    let mut counts = vec![0f64; num_actions];
    for &l in labels {
        if usize::from(l) < num_actions {
            counts[usize::from(l)] += 1.0;
        }
    }
    let present = counts.iter().filter(|c| **c > 0.0).count().max(1) as f64;
    let total: f64 = counts.iter().sum();
    let weights: Vec<f32> = counts
        .iter()
        .map(|&c| {
            if c > 0.0 {
                (total / (present * c)) as f32
            } else {
                0.0
            }
        })
        .collect();
    Tensor::from_slice(&weights)
}

/// KL divergence of N(mu, sigma) from N(0, 1): summed over latent dimensions, mean over
/// graphs (the thesis's `-0.5 * sum(1 + logvar - mu^2 - exp(logvar))` per graph).
pub fn kl_divergence(mu: &Tensor, logvar: &Tensor) -> Tensor {
    let per_graph = (logvar.exp() + mu.pow_tensor_scalar(2) - logvar - 1.0).sum_dim_intlist(
        [1i64].as_slice(),
        false,
        Kind::Float,
    ) * 0.5;
    per_graph.mean(Kind::Float)
}

/// The reconstruction loss (without KL) of a forward pass.
pub fn reconstruction_loss(
    out: &Forward,
    batch: &Batch,
    balanced_relations: bool,
) -> Option<Tensor> {
    let adjacency_target = batch.adjacency_target();
    // With packed pairs, their edge targets (`[P]`) serve the relation term below.
    let (mut loss, packed_edge_target) = match &out.packed_pairs {
        Some(packed) => {
            let (loss, edge_target) = packed_adjacency_loss(packed, &adjacency_target);
            (loss, Some(edge_target))
        }
        None => (
            out.adjacency_logits
                .as_ref()?
                .binary_cross_entropy_with_logits::<Tensor>(
                    &adjacency_target,
                    None,
                    None,
                    Reduction::Mean,
                ),
            None,
        ),
    };
    if let Some(classes) = &out.slot_class_logits {
        let c1 = classes.size()[2];
        let class_target = batch.slot_class_target();
        loss += classes.view([-1, c1]).cross_entropy_loss::<Tensor>(
            &class_target.view([-1]),
            None,
            Reduction::Mean,
            -100,
            0.0,
        );
    }
    if let Some(counts) = &out.count_estimates {
        let size = counts.size();
        let target: Vec<f32> = batch
            .step_class_counts(size[1])
            .iter()
            .map(|&c| c as f32)
            .collect();
        let target = Tensor::from_slice(&target).view([size[0], size[1], size[2]]);
        // Squared error summed over a graph's (step, class) entries: one wrong count
        // misplaces every later slot, so each entry weighs as much as the adjacency.
        loss += (counts - target)
            .square()
            .sum_dim_intlist([1i64, 2].as_slice(), false, Kind::Float)
            .mean(Kind::Float);
    }
    if let (Some(packed), Some(edge_target)) = (&out.packed_pairs, &packed_edge_target) {
        loss += packed_relation_loss(packed, edge_target, batch, balanced_relations);
    } else if let Some(relations) = &out.relation_logits {
        let r = relations.size()[3];
        loss += relation_loss(
            &relations.reshape([-1, r]),
            &batch.relation_target().reshape([-1, r]),
            &adjacency_target.reshape([-1]),
            balanced_relations,
        );
    }
    Some(loss)
}

/// The mean edge BCE over every cell of `[B, N, N]`, from the packed pairs' logits: every
/// other cell holds the fixed empty-pair logit, so its term is a constant (counted by its
/// target, in case one were set there). Also returns the packed pairs' edge targets.
fn packed_adjacency_loss(packed: &PackedPairs, adjacency_target: &Tensor) -> (Tensor, Tensor) {
    let edge_target = adjacency_target
        .reshape([-1])
        .index_select(0, &packed.cells);
    let filled = packed
        .logits
        .select(1, packed.relations())
        .binary_cross_entropy_with_logits::<Tensor>(&edge_target, None, None, Reduction::Sum);
    let cells = adjacency_target.numel() as f64;
    let other_cells = cells - packed.cells.size()[0] as f64;
    let other_edges = adjacency_target.sum(Kind::Float) - edge_target.sum(Kind::Float);
    let empty_term = |target: f32| {
        Tensor::from(EMPTY_PAIR_LOGIT as f32).binary_cross_entropy_with_logits::<Tensor>(
            &Tensor::from(target),
            None,
            None,
            Reduction::Sum,
        )
    };
    let others = (-&other_edges + other_cells) * empty_term(0.0) + other_edges * empty_term(1.0);
    ((filled + others) / cells, edge_target)
}

/// The relation BCE over the packed pairs (no other pair has an edge).
fn packed_relation_loss(
    packed: &PackedPairs,
    edge_target: &Tensor,
    batch: &Batch,
    balanced_relations: bool,
) -> Tensor {
    let r = packed.relations();
    let relation_target = batch
        .relation_target()
        .reshape([-1, r])
        .index_select(0, &packed.cells);
    relation_loss(
        &packed.logits.narrow(1, 0, r),
        &relation_target,
        edge_target,
        balanced_relations,
    )
}

/// The relation BCE of `[M, R]` logits against `[M, R]` targets, averaged over the pairs
/// where an edge exists (`edges`, `[M]`): relation types only matter there. With
/// `balanced_relations`, each type's present pairs weigh as much rarer as they are than its
/// absent ones (at most 20x), so rare contacts are not decoded away.
fn relation_loss(
    relations: &Tensor,
    targets: &Tensor,
    edges: &Tensor,
    balanced_relations: bool,
) -> Tensor {
    let mask = edges.unsqueeze(1).expand_as(targets);
    let positive_weight = balanced_relations.then(|| {
        let dims = [0i64];
        let present = (targets * &mask).sum_dim_intlist(dims.as_slice(), false, Kind::Float);
        let absent = mask.sum_dim_intlist(dims.as_slice(), false, Kind::Float) - &present;
        (absent / present.clamp_min(1.0)).clamp(1.0, 20.0)
    });
    let per_entry = relations.binary_cross_entropy_with_logits::<Tensor>(
        targets,
        None,
        positive_weight,
        Reduction::None,
    );
    let denominator = mask.sum(Kind::Float).clamp_min(1.0);
    (per_entry * &mask).sum(Kind::Float) / denominator
}

/// Combines the terms for the run's objective.
pub fn total_loss(
    out: &Forward,
    batch: &Batch,
    config: &TrainConfig,
    weights: &ActionWeights,
) -> (Tensor, LossParts) {
    total_loss_mixed(out, batch, config, weights, None)
}

/// [`total_loss`] of a pass whose action head read `mixup`'s mix of the windows: the
/// action term is the mix of the cross-entropies with each window's label and with its
/// partner's.
pub fn total_loss_mixed(
    out: &Forward,
    batch: &Batch,
    config: &TrainConfig,
    weights: &ActionWeights,
    mixup: Option<&Mixup>,
) -> (Tensor, LossParts) {
    let mut parts = LossParts::default();
    // With window weights, the weighted mean of the per-window terms (each already
    // carrying its class weight; under mixup a window's weight weighs both its terms);
    // without, torch's mean, as before window weights existed.
    let cross_entropy = |logits: &Tensor, labels: &Tensor| match &weights.windows {
        Some(windows) => {
            let per_window = logits.cross_entropy_loss(
                labels,
                weights.classes.as_ref(),
                Reduction::None,
                -1,
                config.label_smoothing,
            );
            (per_window * windows).sum(Kind::Float) / windows.sum(Kind::Float)
        }
        None => logits.cross_entropy_loss(
            labels,
            weights.classes.as_ref(),
            Reduction::Mean,
            -1,
            config.label_smoothing,
        ),
    };
    let action = out.action_logits.as_ref().map(|logits| match mixup {
        Some(m) => {
            cross_entropy(logits, &batch.y) * m.share
                + cross_entropy(logits, &m.partner_labels(&batch.y)) * (1.0 - m.share)
        }
        None => cross_entropy(logits, &batch.y),
    });
    let reconstruction = match (
        reconstruction_loss(out, batch, config.balanced_relations),
        &out.mu,
        &out.logvar,
    ) {
        (Some(rec), Some(mu), Some(logvar)) => {
            let kl = kl_divergence(mu, logvar);
            parts.reconstruction = rec.double_value(&[]);
            parts.kl = kl.double_value(&[]);
            Some(rec + kl * config.kl_weight)
        }
        _ => None,
    };
    if let Some(a) = &action {
        parts.action = a.double_value(&[]);
    }
    let zero = || Tensor::zeros([], (Kind::Float, tch::Device::Cpu));
    let total = match config.objective {
        Objective::Action => action.unwrap_or_else(zero),
        Objective::Reconstruction => reconstruction.unwrap_or_else(zero),
        Objective::EndToEnd => match (action, reconstruction) {
            (Some(a), Some(r)) => a + r * config.alpha,
            (Some(a), None) => a,
            (None, Some(r)) => r,
            (None, None) => zero(),
        },
    };
    parts.total = total.double_value(&[]);
    (total, parts)
}
