//! Windows for training and evaluation, materialised from a dataset and a run config.

use manigraph_core::window::{
    LabelledSequence, WindowMode, materialise, plan_windows, thin_labels,
};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use serde::{Deserialize, Serialize};

use manigraph_core::{ActionId, ClassId, SceneGraph, Schema};
use manigraph_datasets::bimacs::{BimacsDataset, Hand};
use manigraph_datasets::maniac::{ManiacDataset, Split};

use crate::config::{DatasetName, FoldGrouping, TrainConfig};
use crate::error::{ModelError, Result};
use crate::held_prior::HeldClassCounts;
use crate::train::SplitMix64;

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

    /// Every window cut to its last `steps` graphs ([`manigraph_core::window::window_suffix`]),
    /// labels kept: the same windows as a model of window `steps` reads them.
    pub fn last_steps(&self, steps: usize) -> Self {
        Self {
            graphs: self
                .graphs
                .iter()
                .map(|g| manigraph_core::window::window_suffix(g, steps))
                .collect(),
            labels: self.labels.clone(),
        }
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

/// A file of labelled keyframe sequences to train on besides a dataset's demonstrations
/// (`manigraph evaluate-demos --save-sequences`: scripted demonstrations, e.g. among drawn
/// bystanders as scenes MANIAC does not have). Graphs hold class and relation ids of the
/// vocabularies named in the file, checked against the dataset's on load.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SequencesFile {
    /// Version of this layout, checked on load.
    pub format: u32,
    /// Where the sequences came from (the command and its settings).
    pub source: String,
    /// The object classes and relations the graphs' ids index.
    pub object_classes: Vec<String>,
    pub relations: Vec<String>,
    pub sequences: Vec<SavedSequence>,
}

/// One labelled sequence of a [`SequencesFile`]: every graph has the action's label.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SavedSequence {
    pub id: String,
    pub action: String,
    pub graphs: Vec<SceneGraph>,
}

impl SequencesFile {
    pub const FORMAT: u32 = 1;

    pub fn save(&self, path: &Path) -> Result<()> {
        let bytes = serde_json::to_vec(self)
            .map_err(|e| ModelError::Invalid(format!("{}: {e}", path.display())))?;
        std::fs::write(path, bytes).map_err(|e| ModelError::io(path, e))
    }

    /// Reads `path` and turns its sequences into labelled sequences of `schema`.
    pub fn load_labelled(path: &Path, schema: &Schema) -> Result<Vec<LabelledSequence>> {
        let bad = |message: String| ModelError::Invalid(format!("{}: {message}", path.display()));
        let bytes = std::fs::read(path).map_err(|e| ModelError::io(path, e))?;
        let file: SequencesFile = serde_json::from_slice(&bytes).map_err(|e| {
            bad(format!(
                "not a sequences file (evaluate-demos --save-sequences): {e}"
            ))
        })?;
        if file.format != Self::FORMAT {
            return Err(bad(format!(
                "sequences file format {} (this build reads {})",
                file.format,
                Self::FORMAT
            )));
        }
        if file.object_classes != schema.objects.names()
            || file.relations != schema.relations.names()
        {
            return Err(bad(format!(
                "its object classes or relations are not those of the {} dataset",
                schema.name
            )));
        }
        if file.sequences.is_empty() {
            return Err(bad("no sequences".into()));
        }
        file.sequences
            .into_iter()
            .map(|s| {
                let label = schema
                    .actions
                    .resolve(&s.action)
                    .map_err(|e| bad(format!("sequence {}: {e}", s.id)))?
                    as ActionId;
                Ok(LabelledSequence {
                    labels: vec![Some(label); s.graphs.len()],
                    id: s.id,
                    graphs: s.graphs,
                })
            })
            .collect()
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
    /// What the test windows are: MANIAC's test demonstrations are the same whichever fold
    /// or training set a model had, so a fold's name does not belong on a test report.
    pub test_description: String,
    /// Which classes the dataset's own training demonstrations hold, per action (synthetic
    /// scenes and augmented copies left out), for the held-class prior.
    pub held_class_counts: HeldClassCounts,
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

/// `sequences` plus `copies` copies of each, every graph of a copy (with its label) kept
/// with probability `1 - skip`; draws come from `seed`, so a run is repeatable.
pub fn add_keyframe_skips(
    sequences: Vec<LabelledSequence>,
    copies: usize,
    skip: f64,
    seed: u64,
) -> Vec<LabelledSequence> {
    // Its own stream, so switching the copies on does not move the shuffling or the noise.
    let mut rng = SplitMix64::new(seed ^ 0x5EED_0F5C_1F7E_A11E);
    let mut thinned = Vec::with_capacity(sequences.len() * copies);
    for copy in 1..=copies {
        for s in &sequences {
            let kept: Vec<usize> = (0..s.graphs.len())
                .filter(|_| rng.next_f64() >= skip)
                .collect();
            thinned.push(LabelledSequence {
                id: format!("{}:skip{copy}", s.id),
                graphs: kept.iter().map(|&i| s.graphs[i].clone()).collect(),
                labels: kept.iter().map(|&i| s.labels[i]).collect(),
            });
        }
    }
    sequences.into_iter().chain(thinned).collect()
}

/// The held-class counts of the dataset's own demonstrations trained on (none with
/// `synthetic_only`), and the training sequences with the configured additions: the
/// synthetic sequences (alone with `synthetic_only`), time-reversed copies, then the
/// keyframe-skip copies of them all.
fn augmented_training(
    training: Vec<LabelledSequence>,
    pairs: &[(ActionId, ActionId)],
    config: &TrainConfig,
    schema: &Schema,
) -> Result<(HeldClassCounts, Vec<LabelledSequence>)> {
    let mut training = if config.synthetic_only {
        Vec::new()
    } else {
        training
    };
    let held_class_counts = HeldClassCounts::count(&training, schema);
    if let Some(path) = &config.synthetic_training_sequences {
        training.extend(SequencesFile::load_labelled(path, schema)?);
    }
    if !pairs.is_empty() {
        training = add_time_reversed(training, pairs);
    }
    if config.keyframe_skip_copies > 0 {
        training = add_keyframe_skips(
            training,
            config.keyframe_skip_copies,
            config.keyframe_skip,
            config.seed,
        );
    }
    Ok((held_class_counts, training))
}

/// What a split description adds when the dataset's training demonstrations were left out.
fn synthetic_only_note(config: &TrainConfig) -> &'static str {
    if config.synthetic_only {
        " (training on the synthetic sequences only)"
    } else {
        ""
    }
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

/// `sequences` (one per demonstration) with only the first `per_action` demonstrations
/// (by name, i.e. number) of each action; 0 keeps them all.
fn first_demonstrations(
    mut sequences: Vec<LabelledSequence>,
    per_action: usize,
) -> Vec<LabelledSequence> {
    if per_action == 0 {
        return sequences;
    }
    sequences.sort_by(|a, b| a.id.cmp(&b.id));
    let mut kept = std::collections::BTreeMap::<Option<ActionId>, usize>::new();
    sequences.retain(|s| {
        let count = kept.entry(s.labels.first().copied().flatten()).or_default();
        *count += 1;
        *count <= per_action
    });
    sequences
}

/// Action -> group key -> the indices of its demonstrations in `sequences` (in their order);
/// BTreeMaps, so every walk over them is repeatable.
fn groups_by_action<K: Ord>(
    sequences: &[LabelledSequence],
    group: impl Fn(&LabelledSequence) -> K,
) -> BTreeMap<Option<ActionId>, BTreeMap<K, Vec<usize>>> {
    let mut groups = BTreeMap::<Option<ActionId>, BTreeMap<K, Vec<usize>>>::new();
    for (index, sequence) in sequences.iter().enumerate() {
        let action = sequence.labels.first().copied().flatten();
        groups
            .entry(action)
            .or_default()
            .entry(group(sequence))
            .or_default()
            .push(index);
    }
    groups
}

/// `sequences` (one per demonstration) split for k-fold cross-validation; returns (the other
/// folds, fold `fold`). `group` names the demonstrations that must share a fold (see
/// [`FoldGrouping`]); each action's groups, largest first (ties: first demonstration in
/// number order), go to the fold holding the fewest of that action's demonstrations so far
/// (ties: the lowest fold). With one group per demonstration that is fold `index % folds`.
fn cross_validation_split<K: Ord>(
    mut sequences: Vec<LabelledSequence>,
    folds: usize,
    fold: usize,
    group: impl Fn(&LabelledSequence) -> K,
) -> (Vec<LabelledSequence>, Vec<LabelledSequence>) {
    sequences.sort_by(|a, b| a.id.cmp(&b.id));
    let groups = groups_by_action(&sequences, group);
    let mut fold_of = vec![0; sequences.len()];
    for by_key in groups.into_values() {
        let mut members: Vec<Vec<usize>> = by_key.into_values().collect();
        members.sort_by_key(|m| (std::cmp::Reverse(m.len()), m[0]));
        let mut sizes = vec![0usize; folds];
        for member in members {
            let target = (0..folds).min_by_key(|&f| (sizes[f], f)).unwrap_or(0);
            sizes[target] += member.len();
            for index in member {
                fold_of[index] = target;
            }
        }
    }
    let (mut train, mut held_out) = (Vec::new(), Vec::new());
    for (sequence, sequence_fold) in sequences.into_iter().zip(fold_of) {
        if sequence_fold == fold {
            held_out.push(sequence);
        } else {
            train.push(sequence);
        }
    }
    (train, held_out)
}

/// What [`keep_scene_share`] kept.
#[derive(Debug)]
struct KeptScenes {
    sequences: Vec<LabelledSequence>,
    /// Scenes (action, group) kept, and before.
    scenes_kept: usize,
    scenes: usize,
}

/// Of each action's scenes in `sequences` (the demonstrations sharing a `group` key), a
/// `share` (rounded to the nearest count, at least one) with all their demonstrations; the
/// rest are dropped. Which scenes follows `seed`, so seeds average over the subsets as well
/// as over the weights.
fn keep_scene_share<K: Ord>(
    mut sequences: Vec<LabelledSequence>,
    share: f64,
    seed: u64,
    group: impl Fn(&LabelledSequence) -> K,
) -> KeptScenes {
    sequences.sort_by(|a, b| a.id.cmp(&b.id));
    let groups = groups_by_action(&sequences, group);
    // Its own stream: the choice of scenes must not move the shuffling of batches.
    let mut rng = SplitMix64::new(seed ^ 0x5CE7_E5A8_E000_0001);
    let mut kept = vec![false; sequences.len()];
    let (mut scenes, mut scenes_kept) = (0, 0);
    for by_key in groups.into_values() {
        let mut members: Vec<Vec<usize>> = by_key.into_values().collect();
        rng.shuffle(&mut members);
        let keep = ((members.len() as f64 * share).round() as usize).clamp(1, members.len());
        scenes += members.len();
        scenes_kept += keep;
        for index in members.into_iter().take(keep).flatten() {
            kept[index] = true;
        }
    }
    let sequences = sequences
        .into_iter()
        .zip(kept)
        .filter_map(|(s, k)| k.then_some(s))
        .collect();
    KeptScenes {
        sequences,
        scenes_kept,
        scenes,
    }
}

/// The object classes a demonstration shows, hands, arms and MANIAC's "null" left out: the
/// scene that [`FoldGrouping::ObjectSet`] keeps in one fold.
fn scene_classes(sequence: &LabelledSequence, schema: &Schema) -> BTreeSet<ClassId> {
    let ignored: Vec<ClassId> = ["Hand", "Arm", "null"]
        .iter()
        .filter_map(|name| schema.class_id(name).ok())
        .collect();
    sequence
        .graphs
        .iter()
        .flat_map(|g| g.objects.iter().map(|o| o.class))
        .filter(|class| !ignored.contains(class))
        .collect()
}

fn maniac_test_description(size: usize, mode: WindowMode) -> String {
    format!("MANIAC fixed split, {size}-graph windows ({mode:?})")
}

/// Loads the dataset of `config` and cuts its windows.
pub fn prepare(config: &TrainConfig) -> Result<PreparedData> {
    config.check()?;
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
            if config.cross_validation_folds > 0 {
                let mut pooled = ds.sequences(Split::Training);
                pooled.extend(ds.sequences(Split::Validation));
                let (folds, fold) = (config.cross_validation_folds, config.cross_validation_fold);
                let (training, held_out) = match config.cross_validation_grouping {
                    FoldGrouping::Demonstration => {
                        cross_validation_split(pooled, folds, fold, |s| s.id.clone())
                    }
                    FoldGrouping::ObjectSet => cross_validation_split(pooled, folds, fold, |s| {
                        scene_classes(s, &ds.schema)
                    }),
                };
                let (training, scenes) = if config.training_scene_share < 1.0 {
                    let kept =
                        keep_scene_share(training, config.training_scene_share, config.seed, |s| {
                            scene_classes(s, &ds.schema)
                        });
                    let note = format!(
                        ", training on {} of {} scenes ({} demonstrations, share {})",
                        kept.scenes_kept,
                        kept.scenes,
                        kept.sequences.len(),
                        config.training_scene_share
                    );
                    (kept.sequences, note)
                } else {
                    (training, String::new())
                };
                let (held_class_counts, training) =
                    augmented_training(training, &pairs, config, &ds.schema)?;
                return Ok(PreparedData {
                    held_class_counts,
                    train: WindowSet::from_sequences(&training, size, mode, &ds.schema, &[]),
                    validation: WindowSet::from_sequences(&held_out, size, mode, &ds.schema, &[]),
                    test: set(Split::Test),
                    description: format!(
                        "MANIAC {folds}-fold cross-validation on training + validation (fold {} held out, grouped by {:?}{scenes}{}), {size}-graph windows ({mode:?})",
                        fold + 1,
                        config.cross_validation_grouping,
                        synthetic_only_note(config)
                    ),
                    test_description: maniac_test_description(size, mode),
                    schema: ds.schema,
                });
            }
            let mut training = match mode {
                WindowMode::DemoBounded => first_demonstrations(
                    ds.sequences(Split::Training),
                    config.training_demonstrations,
                ),
                WindowMode::ThesisCompatible => sequences(Split::Training),
            };
            if config.train_on_validation {
                training.extend(ds.sequences(Split::Validation));
            }
            let (held_class_counts, training) =
                augmented_training(training, &pairs, config, &ds.schema)?;
            let train = WindowSet::from_sequences(&training, size, mode, &ds.schema, &[]);
            Ok(PreparedData {
                held_class_counts,
                train,
                validation: set(Split::Validation),
                test: set(Split::Test),
                description: format!(
                    "MANIAC fixed split{}{}, {size}-graph windows ({mode:?})",
                    if config.train_on_validation {
                        " (training on training + validation)"
                    } else {
                        ""
                    },
                    synthetic_only_note(config)
                ),
                test_description: maniac_test_description(size, mode),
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
            if config.keyframe_skip_copies > 0 {
                return Err(ModelError::Invalid(
                    "keyframe_skip_copies: MANIAC only (Bimacs sequences are camera frames, not keyframes)"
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
            let description = format!(
                "Bimacs leave-one-subject-out fold: test subject {}, validation take {}, both hands, {size}-graph windows",
                fold.test_subject, config.validation_take
            );
            Ok(PreparedData {
                held_class_counts: HeldClassCounts::count(&sequences(&fold.train), &ds.schema),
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
                test_description: description.clone(),
                description,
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

    #[test]
    fn keyframe_skip_copies_keep_graphs_with_their_labels_and_repeat_for_a_seed() {
        let sequence = |id: &str, n: i64| LabelledSequence {
            id: id.into(),
            graphs: (0..n).map(|f| SceneGraph::new(id, f)).collect(),
            // The label names the frame, so a graph parted from its label would show.
            labels: (0..n).map(|f| Some(f as ActionId)).collect(),
        };
        let originals = vec![sequence("a", 40), sequence("b", 30)];
        let out = add_keyframe_skips(originals.clone(), 2, 0.25, 7);
        assert_eq!(out.len(), 6, "two copies of each of the two");
        assert_eq!(&out[..2], &originals[..], "originals first and unchanged");
        let ids: Vec<&str> = out[2..].iter().map(|s| s.id.as_str()).collect();
        assert_eq!(ids, ["a:skip1", "b:skip1", "a:skip2", "b:skip2"]);
        let mut kept = 0;
        for copy in &out[2..] {
            let frames: Vec<i64> = copy.graphs.iter().map(|g| g.frames[0]).collect();
            let labels: Vec<i64> = copy
                .labels
                .iter()
                .map(|l| l.map_or(-1, i64::from))
                .collect();
            assert_eq!(frames, labels, "each kept graph keeps its own label");
            assert!(
                frames.windows(2).all(|w| w[0] < w[1]),
                "order kept: {frames:?}"
            );
            kept += frames.len();
        }
        // 140 draws at 0.75: the share kept is far from both 0 and 1.
        assert!((80..=125).contains(&kept), "kept {kept} of 140");
        assert_ne!(out[2].graphs, out[4].graphs, "the two copies differ");
        assert_eq!(out, add_keyframe_skips(originals.clone(), 2, 0.25, 7));
        assert_ne!(out, add_keyframe_skips(originals, 2, 0.25, 8));
    }

    #[test]
    fn the_demonstration_limit_keeps_the_first_of_each_action_by_number() {
        let all = vec![
            sequence("Cut_03", 1),
            sequence("Chop_02", 0),
            sequence("Cut_01", 1),
            sequence("Chop_01", 0),
            sequence("Cut_02", 1),
        ];
        let ids = |v: Vec<LabelledSequence>| v.into_iter().map(|s| s.id).collect::<Vec<_>>();
        assert_eq!(
            ids(first_demonstrations(all.clone(), 2)),
            ["Chop_01", "Chop_02", "Cut_01", "Cut_02"]
        );
        assert_eq!(
            ids(first_demonstrations(all.clone(), 0)).len(),
            5,
            "0 keeps all"
        );
    }

    /// A demonstration named `id`: one empty graph, labelled `label`.
    fn sequence(id: &str, label: ActionId) -> LabelledSequence {
        LabelledSequence {
            id: id.into(),
            graphs: vec![SceneGraph::new(id, 0)],
            labels: vec![Some(label)],
        }
    }

    #[test]
    fn cross_validation_folds_cover_every_demonstration_once_per_action() {
        let all: Vec<LabelledSequence> = (1..=5)
            .flat_map(|n| {
                [
                    sequence(&format!("Cut_{n:02}"), 1),
                    sequence(&format!("Chop_{n:02}"), 0),
                ]
            })
            .collect();
        let ids = |v: &[LabelledSequence]| v.iter().map(|s| s.id.clone()).collect::<Vec<_>>();
        let (train, held_out) = cross_validation_split(all.clone(), 3, 1, |s| s.id.clone());
        assert_eq!(ids(&held_out), ["Chop_02", "Chop_05", "Cut_02", "Cut_05"]);
        assert_eq!(train.len(), 6);
        let mut every: Vec<String> = (0..3)
            .flat_map(|f| ids(&cross_validation_split(all.clone(), 3, f, |s| s.id.clone()).1))
            .collect();
        every.sort();
        assert_eq!(
            every.len(),
            10,
            "each demonstration is held out exactly once"
        );
        every.dedup();
        assert_eq!(every.len(), 10);
    }

    #[test]
    fn grouped_folds_keep_each_group_together_and_balance_the_actions() {
        // Cut: scenes a a a b c d; Chop: one scene e e.
        let scenes = [
            ("Cut_01", 'a'),
            ("Cut_02", 'b'),
            ("Cut_03", 'a'),
            ("Cut_04", 'c'),
        ]
        .into_iter()
        .chain([("Cut_05", 'a'), ("Cut_06", 'd')]);
        let mut all: Vec<LabelledSequence> =
            scenes.clone().map(|(id, _)| sequence(id, 1)).collect();
        all.extend(["Chop_01", "Chop_02"].map(|id| sequence(id, 0)));
        let scene = |s: &LabelledSequence| {
            scenes
                .clone()
                .find(|(id, _)| *id == s.id)
                .map_or('e', |(_, scene)| scene)
        };
        let ids = |v: &[LabelledSequence]| v.iter().map(|s| s.id.clone()).collect::<Vec<_>>();
        let held_out: Vec<Vec<String>> = (0..3)
            .map(|f| ids(&cross_validation_split(all.clone(), 3, f, scene).1))
            .collect();
        // Scene a (3 demonstrations) first into fold 0, then b, c, d into the emptiest
        // folds; both Chop demonstrations share scene e and fold 0.
        assert_eq!(
            held_out[0],
            ["Chop_01", "Chop_02", "Cut_01", "Cut_03", "Cut_05"]
        );
        assert_eq!(held_out[1], ["Cut_02", "Cut_06"]);
        assert_eq!(held_out[2], ["Cut_04"]);
    }

    #[test]
    fn a_scene_share_keeps_whole_scenes_of_every_action() {
        // Cut: scenes a a b c (three scenes); Chop: one scene e e.
        let scene_of = [
            ("Cut_01", 'a'),
            ("Cut_02", 'a'),
            ("Cut_03", 'b'),
            ("Cut_04", 'c'),
            ("Chop_01", 'e'),
            ("Chop_02", 'e'),
        ];
        let all: Vec<LabelledSequence> = scene_of
            .iter()
            .map(|&(id, _)| sequence(id, if id.starts_with("Cut") { 1 } else { 0 }))
            .collect();
        let scene = |s: &LabelledSequence| {
            scene_of
                .iter()
                .find(|(id, _)| *id == s.id)
                .map(|&(_, scene)| scene)
        };
        for seed in 0..16 {
            let kept = keep_scene_share(all.clone(), 0.34, seed, scene);
            // round(3 x 0.34) = 1 of Cut's scenes; Chop keeps its only one.
            assert_eq!((kept.scenes_kept, kept.scenes), (2, 4), "seed {seed}");
            let cut_scenes: BTreeSet<_> = kept
                .sequences
                .iter()
                .filter(|s| s.id.starts_with("Cut"))
                .map(&scene)
                .collect();
            assert_eq!(cut_scenes.len(), 1, "seed {seed}");
            let cut_kept = kept
                .sequences
                .iter()
                .filter(|s| s.id.starts_with("Cut"))
                .count();
            let expected = if cut_scenes.contains(&Some('a')) {
                2
            } else {
                1
            };
            assert_eq!(
                cut_kept, expected,
                "a scene comes with all its demonstrations"
            );
            assert_eq!(
                kept.sequences
                    .iter()
                    .filter(|s| s.id.starts_with("Chop"))
                    .count(),
                2,
                "at least one scene per action"
            );
        }
        let all_kept = keep_scene_share(all.clone(), 1.0, 3, scene);
        assert_eq!(all_kept.sequences.len(), all.len());
        // Which scene stays follows the seed, and the same seed gives the same scenes.
        let ids = |k: KeptScenes| k.sequences.into_iter().map(|s| s.id).collect::<Vec<_>>();
        assert_eq!(
            ids(keep_scene_share(all.clone(), 0.34, 5, scene)),
            ids(keep_scene_share(all.clone(), 0.34, 5, scene))
        );
        let chosen: BTreeSet<Vec<String>> = (0..16)
            .map(|seed| ids(keep_scene_share(all.clone(), 0.34, seed, scene)))
            .collect();
        assert!(chosen.len() > 1, "every seed kept the same scene");
    }

    #[test]
    fn a_scene_share_trains_on_fewer_scenes_and_holds_out_the_same_fold() {
        let base = TrainConfig {
            root: manigraph_core::settings::maniac_dir(),
            window: 4,
            cross_validation_folds: 4,
            cross_validation_fold: 2,
            cross_validation_grouping: FoldGrouping::ObjectSet,
            ..TrainConfig::default()
        };
        let all = prepare(&base).expect("grouped fold");
        let half = prepare(&TrainConfig {
            training_scene_share: 0.5,
            ..base.clone()
        })
        .expect("half the scenes");
        assert!(half.train.len() < all.train.len());
        assert_eq!(half.validation.len(), all.validation.len());
        assert_eq!(half.validation.labels, all.validation.labels);
        assert!(
            half.description.contains("share 0.5") && !all.description.contains("share"),
            "{} / {}",
            half.description,
            all.description
        );
        for share in [0.0, 1.5, f64::NAN] {
            let err = prepare(&TrainConfig {
                training_scene_share: share,
                ..base.clone()
            })
            .expect_err("refused");
            assert!(err.to_string().contains("training_scene_share"), "{err}");
        }
        let err = prepare(&TrainConfig {
            training_scene_share: 0.5,
            cross_validation_grouping: FoldGrouping::Demonstration,
            ..base
        })
        .expect_err("a scene share needs scene-grouped folds");
        assert!(err.to_string().contains("object-set"), "{err}");
    }

    #[test]
    fn object_set_folds_never_show_a_held_out_scene_with_its_action_in_training() {
        let schema = Schema::maniac().expect("schema");
        let base = TrainConfig {
            root: manigraph_core::settings::maniac_dir(),
            window: 4,
            ..TrainConfig::default()
        };
        let ds = ManiacDataset::load(&base.resolved_root()).expect("MANIAC loads");
        let mut pooled = ds.sequences(Split::Training);
        pooled.extend(ds.sequences(Split::Validation));
        let key = |s: &LabelledSequence| (s.labels[0], scene_classes(s, &schema));
        let mut held_out_total = 0;
        for fold in 0..4 {
            let (train, held_out) =
                cross_validation_split(pooled.clone(), 4, fold, |s| scene_classes(s, &schema));
            held_out_total += held_out.len();
            let trained: BTreeSet<_> = train.iter().map(key).collect();
            for s in &held_out {
                assert!(
                    !trained.contains(&key(s)),
                    "{} shares its scene with training",
                    s.id
                );
            }
            assert!(!held_out.is_empty() && !train.is_empty(), "fold {fold}");
        }
        assert_eq!(
            held_out_total,
            pooled.len(),
            "each demonstration is held out once"
        );
        let config = TrainConfig {
            cross_validation_folds: 4,
            cross_validation_fold: 1,
            cross_validation_grouping: FoldGrouping::ObjectSet,
            ..base.clone()
        };
        let prepared = prepare(&config).expect("grouped fold");
        assert!(
            prepared.description.contains("ObjectSet"),
            "{}",
            prepared.description
        );
        let err = prepare(&TrainConfig {
            cross_validation_grouping: FoldGrouping::ObjectSet,
            ..base
        })
        .expect_err("grouping without folds is refused");
        assert!(
            err.to_string().contains("cross_validation_grouping"),
            "{err}"
        );
    }

    #[test]
    fn a_cross_validation_fold_holds_out_demonstrations_of_training_and_validation() {
        let base = TrainConfig {
            root: manigraph_core::settings::maniac_dir(),
            window: 4,
            ..TrainConfig::default()
        };
        let plain = prepare(&base).expect("MANIAC loads");
        let folds: Vec<PreparedData> = (0..4)
            .map(|fold| {
                prepare(&TrainConfig {
                    cross_validation_folds: 4,
                    cross_validation_fold: fold,
                    ..base.clone()
                })
                .expect("fold")
            })
            .collect();
        let held_out: usize = folds.iter().map(|f| f.validation.len()).sum();
        assert_eq!(held_out, plain.train.len() + plain.validation.len());
        for fold in &folds {
            assert_eq!(
                fold.train.len() + fold.validation.len(),
                held_out,
                "{}",
                fold.description
            );
            assert_eq!(
                fold.test.len(),
                plain.test.len(),
                "the test split is untouched"
            );
            assert_eq!(
                fold.test_description, plain.test_description,
                "a fold's test report names no fold"
            );
            assert!(
                fold.description.contains("held out"),
                "{}",
                fold.description
            );
        }
        let err = prepare(&TrainConfig {
            cross_validation_folds: 4,
            cross_validation_fold: 4,
            ..base
        })
        .expect_err("refused");
        assert!(err.to_string().contains("cross_validation_fold"), "{err}");
    }

    #[test]
    fn a_refit_trains_on_training_and_validation_windows() {
        let base = TrainConfig {
            root: manigraph_core::settings::maniac_dir(),
            window: 4,
            ..TrainConfig::default()
        };
        let plain = prepare(&base).expect("MANIAC loads");
        let refit = prepare(&TrainConfig {
            train_on_validation: true,
            fixed_epochs: 10,
            ..base.clone()
        })
        .expect("refit data");
        assert_eq!(
            refit.train.len(),
            plain.train.len() + plain.validation.len()
        );
        assert_eq!(
            refit.test.len(),
            plain.test.len(),
            "the test split is untouched"
        );
        let fewer = prepare(&TrainConfig {
            training_demonstrations: 7,
            ..base.clone()
        })
        .expect("7 demonstrations");
        assert!(fewer.train.len() < plain.train.len());
        assert_eq!(fewer.validation.len(), plain.validation.len());
        // Without a fixed epoch count there is nothing to choose the checkpoint with.
        let err = prepare(&TrainConfig {
            train_on_validation: true,
            ..base
        })
        .expect_err("refused");
        assert!(err.to_string().contains("fixed_epochs"), "{err}");
    }

    #[test]
    fn synthetic_sequences_join_the_training_windows_only_and_bad_files_are_named() {
        let base = TrainConfig {
            root: manigraph_core::settings::maniac_dir(),
            window: 4,
            cross_validation_folds: 4,
            cross_validation_grouping: FoldGrouping::ObjectSet,
            ..TrainConfig::default()
        };
        let plain = prepare(&base).expect("MANIAC loads");
        let ds = ManiacDataset::load(&base.root).expect("MANIAC loads");
        // Two MANIAC test demonstrations stand in for scripted ones: 6 and 5 graphs.
        let borrowed: Vec<SavedSequence> = ds
            .sequences(Split::Test)
            .into_iter()
            .take(2)
            .enumerate()
            .map(|(k, s)| SavedSequence {
                id: format!("synth_{k}"),
                action: "pushing".into(),
                graphs: s.graphs[..6 - k].to_vec(),
            })
            .collect();
        let file = SequencesFile {
            format: SequencesFile::FORMAT,
            source: "test".into(),
            object_classes: ds.schema.objects.names().to_vec(),
            relations: ds.schema.relations.names().to_vec(),
            sequences: borrowed,
        };
        let dir = std::env::temp_dir().join(format!("manigraph-seqs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("sequences.json");
        file.save(&path).expect("saved");
        let with = prepare(&TrainConfig {
            synthetic_training_sequences: Some(path.clone()),
            ..base.clone()
        })
        .expect("with synthetic sequences");
        // W = 4: 3 + 2 windows more, all labelled pushing; the held-out fold and test unchanged.
        assert_eq!(with.train.len(), plain.train.len() + 5);
        let pushing = ds.schema.actions.resolve("pushing").expect("pushing") as ActionId;
        let added = &with.train.labels[with.train.len() - 5..];
        assert!(added.iter().all(|&l| l == pushing), "{added:?}");
        assert_eq!(with.validation.len(), plain.validation.len());
        assert_eq!(with.test.len(), plain.test.len());
        // Alone: only those 5 windows are trained on, and the split says so.
        let alone = prepare(&TrainConfig {
            synthetic_training_sequences: Some(path.clone()),
            synthetic_only: true,
            ..base.clone()
        })
        .expect("the synthetic sequences alone");
        assert_eq!(alone.train.labels, added);
        assert_eq!(
            alone.held_class_counts.demonstrations.iter().sum::<usize>(),
            0
        );
        assert_eq!(alone.validation.len(), plain.validation.len());
        assert!(
            alone.description.contains("synthetic sequences only"),
            "{}",
            alone.description
        );
        // A file of another vocabulary, an unknown action, or no file at all: errors naming it.
        let mut other = file.clone();
        other.object_classes.reverse();
        let unknown = SequencesFile {
            sequences: vec![SavedSequence {
                action: "juggling".into(),
                ..file.sequences[0].clone()
            }],
            ..file.clone()
        };
        for (bad, expected) in [(other, "object classes"), (unknown, "juggling")] {
            bad.save(&path).expect("saved");
            let err = SequencesFile::load_labelled(&path, &ds.schema).expect_err("refused");
            let message = err.to_string();
            assert!(
                message.contains("sequences.json") && message.contains(expected),
                "{message}"
            );
        }
        let err = prepare(&TrainConfig {
            synthetic_training_sequences: Some(dir.join("missing.json")),
            ..base
        })
        .expect_err("refused");
        assert!(err.to_string().contains("missing.json"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
