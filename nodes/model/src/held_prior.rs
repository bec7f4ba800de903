//! The held-class prior of a class-blind network (`ModelConfig::held_class_blind`): how
//! many of each action's training demonstrations hold each object class, turned into a
//! Dirichlet-smoothed log p(class | action) table that inference adds to the blind network's
//! action log-probabilities (`ModelConfig::held_class_prior_weight`).
//!
//! Counted per demonstration, not per window or keyframe: a long demonstration would otherwise outvote
//! the others, and the pseudo-count would vanish beside hundreds of windows, so a pairing
//! one demonstration shows would again look nearly impossible.

use std::collections::{BTreeMap, BTreeSet};

use manigraph_core::features::held_instances;
use manigraph_core::window::LabelledSequence;
use manigraph_core::{ActionId, ClassId, SceneGraph, Schema};

/// The distinct classes of the objects a hand holds at some step of `window` (a window or
/// one keyframe).
pub fn held_classes(window: &SceneGraph, schema: &Schema) -> BTreeSet<ClassId> {
    held_instances(window, schema)
        .into_iter()
        .zip(&window.objects)
        .filter(|(held, _)| *held)
        .map(|(_, object)| object.class)
        .collect()
}

/// Per action, the demonstrations counted and, per object class, how many of them hold it
/// in at least one window.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HeldClassCounts {
    pub actions: usize,
    pub classes: usize,
    /// `[actions]` demonstrations counted.
    pub demonstrations: Vec<usize>,
    /// `[actions x classes]` row-major: demonstrations of the action holding the class.
    pub holding: Vec<usize>,
}

impl HeldClassCounts {
    /// Counts `sequences`, the dataset's own training demonstrations (not synthetic scenes,
    /// not time-reversed or thinned copies, which would count one demonstration twice or
    /// under its partner action): a demonstration of an action holds a class when a hand
    /// touches an object of it in some keyframe labelled with that action. A sequence counts
    /// once per action it is labelled with (a thesis-mode concatenation of several
    /// demonstrations, or a Bimacs recording seen from one hand, counts as one).
    pub fn count(sequences: &[LabelledSequence], schema: &Schema) -> Self {
        let (actions, classes) = (schema.actions.len(), schema.objects.len());
        let mut by_demonstration = BTreeMap::<(&str, ActionId), BTreeSet<ClassId>>::new();
        for sequence in sequences {
            for (graph, label) in sequence.graphs.iter().zip(&sequence.labels) {
                let Some(label) = *label else { continue };
                if usize::from(label) >= actions {
                    continue;
                }
                by_demonstration
                    .entry((sequence.id.as_str(), label))
                    .or_default()
                    .extend(held_classes(graph, schema));
            }
        }
        let mut counts = Self {
            actions,
            classes,
            demonstrations: vec![0; actions],
            holding: vec![0; actions * classes],
        };
        for ((_, label), held) in by_demonstration {
            let action = usize::from(label);
            counts.demonstrations[action] += 1;
            for class in held.into_iter().map(usize::from).filter(|&c| c < classes) {
                counts.holding[action * classes + class] += 1;
            }
        }
        counts
    }

    /// `[classes x actions]` row-major log p(class | action): per action, a categorical over
    /// the classes some counted demonstration holds, with `smoothing` added to every cell.
    /// A class no counted demonstration holds gets a zero row: with no evidence it moves no
    /// action.
    pub fn log_prior(&self, smoothing: f64) -> Vec<f32> {
        let (a, k) = (self.actions, self.classes);
        let ever_held: Vec<bool> = (0..k)
            .map(|c| (0..a).any(|action| self.holding[action * k + c] > 0))
            .collect();
        let support = ever_held.iter().filter(|&&h| h).count() as f64;
        let mut table = vec![0.0f32; k * a];
        for action in 0..a {
            let row = &self.holding[action * k..(action + 1) * k];
            let total: usize = row.iter().sum();
            let denominator = total as f64 + smoothing * support;
            for class in (0..k).filter(|&c| ever_held[c]) {
                let p = (row[class] as f64 + smoothing) / denominator;
                table[class * a + action] = p.ln() as f32;
            }
        }
        table
    }
}

/// The prior's addition to one window's action logits: `weight` times the sum of the rows
/// of `table` (`[classes x actions]`, from [`HeldClassCounts::log_prior`]) of its distinct
/// held classes.
pub fn prior_logits(
    table: &[f32],
    actions: usize,
    held: &BTreeSet<ClassId>,
    weight: f32,
) -> Vec<f32> {
    let mut sum = vec![0.0f32; actions];
    for class in held.iter().map(|&c| usize::from(c)) {
        if let Some(row) = table.get(class * actions..(class + 1) * actions) {
            for (s, v) in sum.iter_mut().zip(row) {
                *s += weight * v;
            }
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two actions, three classes; class 2 never held.
    fn counts() -> HeldClassCounts {
        HeldClassCounts {
            actions: 2,
            classes: 3,
            demonstrations: vec![3, 2],
            // Action 0: class 0 in 3 demonstrations, class 1 in 1; action 1: class 1 in 2.
            holding: vec![3, 1, 0, 0, 2, 0],
        }
    }

    #[test]
    fn the_log_prior_is_the_smoothed_share_of_each_actions_held_classes() {
        let table = counts().log_prior(1.0);
        // Support: classes 0 and 1. Action 0: (3 + 1) / (4 + 2), (1 + 1) / 6;
        // action 1: (0 + 1) / (2 + 2), (2 + 1) / 4.
        let expected = [
            (4.0f64 / 6.0).ln(),
            (1.0f64 / 4.0).ln(),
            (2.0f64 / 6.0).ln(),
            (3.0f64 / 4.0).ln(),
            0.0,
            0.0,
        ];
        for (got, want) in table.iter().zip(expected) {
            assert!((f64::from(*got) - want).abs() < 1e-6, "{table:?}");
        }
    }

    #[test]
    fn prior_logits_add_the_rows_of_the_held_classes_times_the_weight() {
        let table = counts().log_prior(1.0);
        let both: BTreeSet<ClassId> = [0, 1].into();
        let got = prior_logits(&table, 2, &both, 2.0);
        let want = [
            2.0 * ((4.0f64 / 6.0).ln() + (2.0f64 / 6.0).ln()),
            2.0 * ((1.0f64 / 4.0).ln() + (3.0f64 / 4.0).ln()),
        ];
        for (g, w) in got.iter().zip(want) {
            assert!((f64::from(*g) - w).abs() < 1e-5, "{got:?}");
        }
        // A class never held, and one beyond the table, add nothing.
        assert_eq!(prior_logits(&table, 2, &[2, 9].into(), 1.0), vec![0.0, 0.0]);
        assert_eq!(
            prior_logits(&table, 2, &BTreeSet::new(), 1.0),
            vec![0.0, 0.0]
        );
    }
}
