//! Windows of consecutive graphs joined by temporal edges.

use serde::{Deserialize, Serialize};

use std::collections::HashMap;

use crate::graph::{RelationSet, SEEN_SINCE_START, SceneGraph, SceneObject};
use crate::schema::{ActionId, RelationId};

/// How windows are cut from sequences.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WindowMode {
    /// Stride 1, every window lies inside one demonstration and ends at a labelled graph;
    /// its label is the label of its last (most recent) graph. A sequence of `n` graphs
    /// gives `n - W + 1` windows. This is what an online predictor sees.
    #[default]
    DemoBounded,
    /// Thesis-compatible, for comparison only: one window per graph of the sequence as
    /// given (the thesis concatenates all demonstrations of one action and split), shifted
    /// back where it would run past the end; labelled with its first graph's label.
    ThesisCompatible,
}

/// A labelled sequence of graphs (one demonstration, one recording seen from one hand, or
/// in thesis mode the concatenation of several demonstrations).
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledSequence {
    pub id: String,
    pub graphs: Vec<SceneGraph>,
    /// One entry per graph; `None` where the graph has no ground truth.
    pub labels: Vec<Option<ActionId>>,
}

/// A window: `len` graphs of sequence `sequence` starting at `start`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WindowRef {
    pub sequence: usize,
    pub start: usize,
    pub len: usize,
    pub label: ActionId,
}

/// Plans the windows of `size` graphs over the sequences, in sequence order.
pub fn plan_windows(
    sequences: &[LabelledSequence],
    size: usize,
    mode: WindowMode,
) -> Vec<WindowRef> {
    let size = size.max(1);
    let mut windows = Vec::new();
    for (sequence, s) in sequences.iter().enumerate() {
        let n = s.graphs.len().min(s.labels.len());
        match mode {
            WindowMode::DemoBounded => {
                for end in size.saturating_sub(1)..n {
                    if let Some(label) = s.labels[end] {
                        windows.push(WindowRef {
                            sequence,
                            start: end + 1 - size,
                            len: size,
                            label,
                        });
                    }
                }
            }
            WindowMode::ThesisCompatible => {
                let len = size.min(n);
                for i in 0..n {
                    let start = i.min(n - len);
                    if let Some(label) = s.labels[start] {
                        windows.push(WindowRef {
                            sequence,
                            start,
                            len,
                            label,
                        });
                    }
                }
            }
        }
    }
    windows
}

/// Keeps only one of every `keep_every` windows whose label is in `thinned` (per sequence),
/// e.g. Dreher et al. drop 2 of 3 idle and hold samples from training.
pub fn thin_labels(
    windows: &[WindowRef],
    thinned: &[ActionId],
    keep_every: usize,
) -> Vec<WindowRef> {
    let keep_every = keep_every.max(1);
    let mut counter: std::collections::HashMap<(usize, ActionId), usize> = Default::default();
    windows
        .iter()
        .filter(|w| {
            if !thinned.contains(&w.label) {
                return true;
            }
            let seen = counter.entry((w.sequence, w.label)).or_insert(0);
            *seen += 1;
            (*seen - 1).is_multiple_of(keep_every)
        })
        .copied()
        .collect()
}

/// Joins consecutive graphs into one: node `step` = position in the window, relations kept,
/// and a temporal edge in both directions between the same instance in consecutive graphs
/// of the same sequence.
pub fn concat_window(graphs: &[&SceneGraph], temporal: RelationId) -> SceneGraph {
    let mut sequences: Vec<&str> = graphs.iter().map(|g| g.sequence.as_str()).collect();
    sequences.dedup();
    let mut window = SceneGraph {
        sequence: sequences.join("+"),
        frames: Vec::with_capacity(graphs.len()),
        objects: Vec::new(),
        relations: Vec::new(),
    };
    let mut offsets = Vec::with_capacity(graphs.len());
    for (step, g) in graphs.iter().enumerate() {
        let offset = window.objects.len();
        offsets.push(offset);
        window.frames.push(g.last_frame().unwrap_or_default());
        window.objects.extend(g.objects.iter().map(|o| SceneObject {
            step: step as u32,
            ..o.clone()
        }));
        window
            .relations
            .extend(g.relations.iter().map(|r| crate::graph::Relation {
                source: r.source + offset,
                target: r.target + offset,
                types: r.types,
            }));
    }
    let temporal_set = RelationSet::single(temporal);
    for step in 1..graphs.len() {
        let (previous, current) = (graphs[step - 1], graphs[step]);
        if previous.sequence != current.sequence {
            continue;
        }
        for (j, o) in current.objects.iter().enumerate() {
            if let Some(i) = previous
                .objects
                .iter()
                .position(|p| p.instance == o.instance)
            {
                let (a, b) = (offsets[step - 1] + i, offsets[step] + j);
                window.add_relation(a, b, temporal_set);
                window.add_relation(b, a, temporal_set);
            }
        }
    }
    window.relations.sort_by_key(|r| (r.source, r.target));
    window
}

/// The last `steps` graphs of a window (all of it where it has no more), as
/// [`concat_window`] would join them: what a model with a shorter window reads of a longer
/// one, so models of several window sizes can score the same windows.
pub fn window_suffix(window: &SceneGraph, steps: usize) -> SceneGraph {
    let first_kept = window.frames.len().saturating_sub(steps);
    // Each kept object's index in the cut window, in the window's own order.
    let mut kept = vec![None; window.objects.len()];
    let mut objects = Vec::new();
    for (index, o) in window.objects.iter().enumerate() {
        if o.step as usize >= first_kept {
            kept[index] = Some(objects.len());
            objects.push(SceneObject {
                step: o.step - first_kept as u32,
                ..o.clone()
            });
        }
    }
    let relations = window
        .relations
        .iter()
        .filter_map(|r| {
            Some(crate::graph::Relation {
                source: kept.get(r.source).copied().flatten()?,
                target: kept.get(r.target).copied().flatten()?,
                types: r.types,
            })
        })
        .collect();
    SceneGraph {
        sequence: window.sequence.clone(),
        frames: window.frames[first_kept..].to_vec(),
        objects,
        relations,
    }
}

/// Counts, over the graphs of one sequence fed in order, how long each instance has been in
/// view ([`SceneObject::seen_for`]): an instance's first graph is its graph 0, and an instance
/// that leaves and comes back keeps its first graph.
///
/// Why: an uncovered object comes into view only as its cover is lifted, while the object a
/// cup is taken down from stood on the table all along; in one window's contacts the two
/// actions are the same. Counting from the first sighting (not the last) keeps segments that
/// flicker for a keyframe old.
#[derive(Debug, Clone, Default)]
pub struct SeenForTracker {
    first_graph: HashMap<String, u32>,
    graphs_seen: u32,
}

impl SeenForTracker {
    pub fn new() -> Self {
        Self::default()
    }

    /// Records `graph` as the sequence's next graph without changing it.
    pub fn observe(&mut self, graph: &SceneGraph) {
        let index = self.graphs_seen;
        for o in &graph.objects {
            self.first_graph.entry(o.instance.clone()).or_insert(index);
        }
        self.graphs_seen = self.graphs_seen.saturating_add(1);
    }

    /// Records `graph` as the sequence's next graph and sets its objects' `seen_for`.
    pub fn annotate(&mut self, graph: &mut SceneGraph) {
        let index = self.graphs_seen;
        self.observe(graph);
        for o in &mut graph.objects {
            let first = self.first_graph.get(&o.instance).copied().unwrap_or(index);
            o.seen_for = Some(if first == 0 {
                SEEN_SINCE_START
            } else {
                index - first
            });
        }
    }
}

/// Builds the graph of one planned window; its objects' `seen_for` count from the start of
/// their sequence.
pub fn materialise(
    sequences: &[LabelledSequence],
    window: &WindowRef,
    temporal: RelationId,
) -> SceneGraph {
    let s = &sequences[window.sequence];
    let mut tracker = SeenForTracker::new();
    for g in &s.graphs[..window.start] {
        tracker.observe(g);
    }
    let graphs: Vec<SceneGraph> = s.graphs[window.start..window.start + window.len]
        .iter()
        .map(|g| {
            let mut g = g.clone();
            tracker.annotate(&mut g);
            g
        })
        .collect();
    let refs: Vec<&SceneGraph> = graphs.iter().collect();
    concat_window(&refs, temporal)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn graph(seq: &str, frame: i64, instances: &[&str]) -> SceneGraph {
        let mut g = SceneGraph::new(seq, frame);
        for i in instances {
            g.objects.push(SceneObject::new(*i, 0));
        }
        if instances.len() > 1 {
            g.add_symmetric_relation(0, 1, RelationSet::single(0));
        }
        g
    }

    fn sequence(id: &str, n: usize, label: ActionId) -> LabelledSequence {
        LabelledSequence {
            id: id.into(),
            graphs: (0..n).map(|f| graph(id, f as i64, &["a", "b"])).collect(),
            labels: vec![Some(label); n],
        }
    }

    /// Four graphs of one sequence: the cup leaves after graph 0 and comes back in graph 3,
    /// the apple comes in graph 2.
    fn cup_leaves_and_apple_comes() -> LabelledSequence {
        LabelledSequence {
            id: "d".into(),
            graphs: vec![
                graph("d", 0, &["table", "cup"]),
                graph("d", 1, &["table"]),
                graph("d", 2, &["table", "apple"]),
                graph("d", 3, &["table", "apple", "cup"]),
            ],
            labels: vec![Some(0); 4],
        }
    }

    #[test]
    fn seen_for_counts_from_an_instance_first_graph_and_marks_the_sequence_start() {
        let s = cup_leaves_and_apple_comes();
        let graphs = &s.graphs;
        let w = WindowRef {
            sequence: 0,
            start: 2,
            len: 2,
            label: 0,
        };
        let window = materialise(std::slice::from_ref(&s), &w, 1);
        let ages: Vec<(&str, u32, Option<u32>)> = window
            .objects
            .iter()
            .map(|o| (o.instance.as_str(), o.step, o.seen_for))
            .collect();
        // The cup left and came back: still seen since the start; the apple came at graph 2.
        assert_eq!(
            ages,
            vec![
                ("table", 0, Some(SEEN_SINCE_START)),
                ("apple", 0, Some(0)),
                ("table", 1, Some(SEEN_SINCE_START)),
                ("apple", 1, Some(1)),
                ("cup", 1, Some(SEEN_SINCE_START)),
            ]
        );
        // Windows cut by hand know nothing of the sequence.
        let plain = concat_window(&[&graphs[2], &graphs[3]], 1);
        assert!(plain.objects.iter().all(|o| o.seen_for.is_none()));
    }

    #[test]
    fn a_window_suffix_is_the_shorter_window_ending_at_the_same_graph() {
        let s = cup_leaves_and_apple_comes();
        let window = |start: usize, len: usize| {
            materialise(
                std::slice::from_ref(&s),
                &WindowRef {
                    sequence: 0,
                    start,
                    len,
                    label: 0,
                },
                1,
            )
        };
        let whole = window(0, 4);
        for steps in 1..=4 {
            assert_eq!(
                window_suffix(&whole, steps),
                window(4 - steps, steps),
                "{steps}"
            );
        }
        assert_eq!(window_suffix(&whole, 9), whole);
    }

    #[test]
    fn demo_bounded_windows_never_cross_sequences() {
        let seqs = [sequence("d1", 5, 0), sequence("d2", 2, 1)];
        let w = plan_windows(&seqs, 4, WindowMode::DemoBounded);
        assert_eq!(w.len(), 2);
        assert!(w.iter().all(|w| w.sequence == 0 && w.len == 4));
        assert_eq!(plan_windows(&seqs, 1, WindowMode::DemoBounded).len(), 7);
    }

    #[test]
    fn demo_bounded_windows_end_at_labelled_graphs_and_take_their_label() {
        let mut s = sequence("d", 4, 0);
        s.labels = vec![Some(3), None, Some(1), Some(2)];
        let w = plan_windows(&[s], 2, WindowMode::DemoBounded);
        assert_eq!(
            w.iter().map(|w| (w.start, w.label)).collect::<Vec<_>>(),
            vec![(1, 1), (2, 2)]
        );
    }

    #[test]
    fn thesis_mode_keeps_one_window_per_graph_shifting_back_at_the_end() {
        let seqs = [sequence("d1", 5, 0), sequence("d2", 2, 1)];
        let w = plan_windows(&seqs, 4, WindowMode::ThesisCompatible);
        assert_eq!(w.len(), 7);
        let starts: Vec<_> = w.iter().map(|w| (w.sequence, w.start, w.len)).collect();
        assert_eq!(
            starts,
            vec![
                (0, 0, 4),
                (0, 1, 4),
                (0, 1, 4),
                (0, 1, 4),
                (0, 1, 4),
                (1, 0, 2),
                (1, 0, 2)
            ]
        );
    }

    #[test]
    fn temporal_edges_link_the_same_instance_both_ways() {
        let g1 = graph("d", 10, &["a", "b"]);
        let g2 = graph("d", 11, &["b", "c"]);
        let w = concat_window(&[&g1, &g2], 9);
        assert_eq!(w.frames, vec![10, 11]);
        assert_eq!(w.objects.len(), 4);
        assert_eq!(w.objects[2].step, 1);
        let temporal: Vec<_> = w
            .relations
            .iter()
            .filter(|r| r.types.contains(9))
            .map(|r| (r.source, r.target))
            .collect();
        // b is object 1 in step 0 and object 2 (0 + offset 2) in step 1; a and c have no
        // partner.
        assert_eq!(temporal, vec![(1, 2), (2, 1)]);
        assert_eq!(w.validate(None), Ok(()));
    }

    #[test]
    fn no_temporal_edges_across_sequences() {
        let g1 = graph("d1", 10, &["a", "b"]);
        let g2 = graph("d2", 0, &["a", "b"]);
        let w = concat_window(&[&g1, &g2], 9);
        assert_eq!(w.sequence, "d1+d2");
        assert!(w.relations.iter().all(|r| !r.types.contains(9)));
    }

    #[test]
    fn thinning_keeps_one_in_three_of_the_named_labels() {
        let mut s = sequence("d", 7, 0);
        s.labels[6] = Some(4);
        let w = plan_windows(&[s], 1, WindowMode::DemoBounded);
        let thinned = thin_labels(&w, &[0], 3);
        assert_eq!(
            thinned.iter().map(|w| w.start).collect::<Vec<_>>(),
            vec![0, 3, 6]
        );
    }
}
