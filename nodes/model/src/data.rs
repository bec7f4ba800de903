//! Windows for training and evaluation, materialised from a dataset and a run config.

use manigraph_core::window::{
    LabelledSequence, WindowMode, materialise, plan_windows, thin_labels,
};
use manigraph_core::{ActionId, SceneGraph, Schema};
use manigraph_datasets::bimacs::{BimacsDataset, Hand};
use manigraph_datasets::maniac::{ManiacDataset, Split};

use crate::config::{DatasetName, TrainConfig};
use crate::error::{ModelError, Result};

/// Materialised windows (graphs joined by temporal edges) with their labels.
#[derive(Debug, Clone, Default)]
pub struct WindowSet {
    pub graphs: Vec<SceneGraph>,
    pub labels: Vec<ActionId>,
}

impl WindowSet {
    pub fn len(&self) -> usize {
        self.graphs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.graphs.is_empty()
    }

    fn from_sequences(
        sequences: &[LabelledSequence],
        size: usize,
        mode: WindowMode,
        schema: &Schema,
        thinned: &[ActionId],
    ) -> Self {
        let mut planned = plan_windows(sequences, size, mode);
        if !thinned.is_empty() {
            planned = thin_labels(&planned, thinned, 3);
        }
        let graphs = planned
            .iter()
            .map(|w| materialise(sequences, w, schema.temporal_relation))
            .collect();
        let labels = planned.iter().map(|w| w.label).collect();
        Self { graphs, labels }
    }

    /// The largest node count of one window.
    pub fn max_nodes(&self) -> usize {
        self.graphs
            .iter()
            .map(|g| g.objects.len())
            .max()
            .unwrap_or(0)
    }
}

/// Training, validation and test windows of one run.
#[derive(Debug, Clone)]
pub struct PreparedData {
    pub schema: Schema,
    pub train: WindowSet,
    pub validation: WindowSet,
    pub test: WindowSet,
    /// What the split is, for reports ("MANIAC fixed split", "Bimacs fold: test subject 2").
    pub description: String,
}

/// `sequences` plus, for each sequence of an action in one of `pairs`, the same played
/// backwards and labelled with the pair's other action (graphs without a label, or with a
/// label outside the pairs, stay unlabelled in the reversed copy: no window ends there).
pub fn add_time_reversed(
    sequences: Vec<LabelledSequence>,
    pairs: &[(ActionId, ActionId)],
) -> Vec<LabelledSequence> {
    let partner = |a: ActionId| {
        pairs.iter().find_map(|&(x, y)| {
            if a == x {
                Some(y)
            } else if a == y {
                Some(x)
            } else {
                None
            }
        })
    };
    let reversed: Vec<LabelledSequence> = sequences
        .iter()
        .filter(|s| s.labels.iter().flatten().any(|&a| partner(a).is_some()))
        .map(|s| LabelledSequence {
            id: format!("{}:reversed", s.id),
            graphs: s.graphs.iter().rev().cloned().collect(),
            labels: s.labels.iter().rev().map(|l| l.and_then(partner)).collect(),
        })
        .collect();
    sequences.into_iter().chain(reversed).collect()
}

/// The action ids of `config.time_reversed_pairs` (names resolved in `schema`).
fn reversed_pairs(config: &TrainConfig, schema: &Schema) -> Result<Vec<(ActionId, ActionId)>> {
    config
        .time_reversed_pairs
        .iter()
        .map(|[a, b]| {
            let id = |name: &str| {
                schema
                    .actions
                    .resolve(name)
                    .map(|i| i as ActionId)
                    .map_err(|e| ModelError::Invalid(format!("time_reversed_pairs: {e}")))
            };
            Ok((id(a)?, id(b)?))
        })
        .collect()
}

/// Loads the dataset of `config` and cuts its windows.
pub fn prepare(config: &TrainConfig) -> Result<PreparedData> {
    let root = config.resolved_root();
    let (size, mode) = (config.window.max(1), config.window_mode);
    match config.dataset {
        DatasetName::Maniac => {
            let ds = ManiacDataset::load(&root)?;
            let sequences = |split| match mode {
                WindowMode::DemoBounded => ds.sequences(split),
                WindowMode::ThesisCompatible => ds.thesis_sequences(split),
            };
            let set =
                |split| WindowSet::from_sequences(&sequences(split), size, mode, &ds.schema, &[]);
            let pairs = reversed_pairs(config, &ds.schema)?;
            let train = if pairs.is_empty() {
                set(Split::Training)
            } else {
                WindowSet::from_sequences(
                    &add_time_reversed(sequences(Split::Training), &pairs),
                    size,
                    mode,
                    &ds.schema,
                    &[],
                )
            };
            Ok(PreparedData {
                train,
                validation: set(Split::Validation),
                test: set(Split::Test),
                description: format!("MANIAC fixed split, {size}-graph windows ({mode:?})"),
                schema: ds.schema,
            })
        }
        DatasetName::Bimacs => {
            if !config.time_reversed_pairs.is_empty() {
                return Err(ModelError::Invalid(
                    "time_reversed_pairs: MANIAC only (Bimacs labels are per hand and frame)"
                        .into(),
                ));
            }
            let ds = BimacsDataset::load(&root)?;
            let folds = ds.leave_one_subject_out(config.validation_take);
            let fold = match config.test_subject {
                Some(s) => folds.iter().find(|f| f.test_subject == s),
                None => folds.first(),
            }
            .ok_or_else(|| {
                ModelError::Invalid(format!(
                    "no leave-one-subject-out fold for test subject {:?}",
                    config.test_subject
                ))
            })?;
            let thinned: Vec<ActionId> = if config.drop_idle_hold {
                ["idle", "hold"]
                    .iter()
                    .filter_map(|n| ds.schema.actions.resolve(n).ok())
                    .map(|a| a as ActionId)
                    .collect()
            } else {
                Vec::new()
            };
            let sequences = |indices: &[usize]| -> Vec<LabelledSequence> {
                indices
                    .iter()
                    .flat_map(|&i| Hand::BOTH.map(|h| ds.recordings[i].sequence(h, &ds.schema)))
                    .collect()
            };
            Ok(PreparedData {
                train: WindowSet::from_sequences(
                    &sequences(&fold.train),
                    size,
                    mode,
                    &ds.schema,
                    &thinned,
                ),
                validation: WindowSet::from_sequences(
                    &sequences(&fold.validation),
                    size,
                    mode,
                    &ds.schema,
                    &[],
                ),
                test: WindowSet::from_sequences(
                    &sequences(&fold.test),
                    size,
                    mode,
                    &ds.schema,
                    &[],
                ),
                description: format!(
                    "Bimacs leave-one-subject-out fold: test subject {}, validation take {}, both hands, {size}-graph windows",
                    fold.test_subject, config.validation_take
                ),
                schema: ds.schema,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_reversal_plays_paired_actions_backwards_with_the_partner_label() {
        let sequence = |id: &str, label: ActionId, n: i64| LabelledSequence {
            id: id.into(),
            graphs: (0..n).map(|f| SceneGraph::new(id, f)).collect(),
            labels: (0..n).map(|f| (f != 1).then_some(label)).collect(),
        };
        // Actions 4 (put on top) <-> 6 (take down); 0 (chopping) has no partner.
        let out = add_time_reversed(
            vec![sequence("put", 4, 3), sequence("chop", 0, 2)],
            &[(4, 6)],
        );
        assert_eq!(out.len(), 3, "the chopping demonstration is not reversed");
        let reversed = &out[2];
        assert_eq!(reversed.id, "put:reversed");
        let frames: Vec<i64> = reversed.graphs.iter().map(|g| g.frames[0]).collect();
        assert_eq!(frames, [2, 1, 0]);
        assert_eq!(reversed.labels, [Some(6), None, Some(6)]);
        assert_eq!(out[0], sequence("put", 4, 3), "originals unchanged");
    }
}
