//! The held-class prior of a class-blind network (`ModelConfig::held_class_blind`): how
//! many of each action's training demonstrations hold each object class, turned into a
//! Dirichlet-smoothed log p(class | action) table that inference adds to the blind network's
//! action log-probabilities (`ModelConfig::held_class_prior_weight`).
//!
//! Counted per demonstration, not per window or keyframe: a long demonstration would otherwise outvote
//! the others, and the pseudo-count would vanish beside hundreds of windows, so a pairing
//! one demonstration shows would again look nearly impossible.
//!
//! Also the training windows' weights of `TrainConfig::held_group_balance`, from the same
//! held classes ([`held_group_weights`]).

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

/// Per training window, its weight in the action loss under `TrainConfig::held_group_balance`
/// = `power`: a window of action `a` belongs to one group per distinct class a hand holds in
/// it (or to the one group "holds nothing"); it gets the mean over its groups of
/// `(N_a / (G_a * n_g)) ^ power` (`N_a` windows of `a`, `G_a` groups of `a`, `n_g` windows
/// of `a` in the group), and each action's weights are scaled to sum to `N_a`, so only the
/// balance inside an action moves. Power 0 gives every window 1.
///
/// Counted per window, not per demonstration as the prior is: the loss is a sum over
/// windows, and a group's share of it is its share of the windows.
pub fn held_group_weights(
    windows: &[SceneGraph],
    labels: &[ActionId],
    schema: &Schema,
    power: f64,
) -> Vec<f32> {
    let groups: Vec<Vec<Option<ClassId>>> = windows
        .iter()
        .map(|window| {
            let held: Vec<Option<ClassId>> =
                held_classes(window, schema).into_iter().map(Some).collect();
            if held.is_empty() { vec![None] } else { held }
        })
        .collect();
    let mut in_group = BTreeMap::<(ActionId, Option<ClassId>), usize>::new();
    let mut in_action = BTreeMap::<ActionId, usize>::new();
    for (window_groups, &label) in groups.iter().zip(labels) {
        *in_action.entry(label).or_default() += 1;
        for &group in window_groups {
            *in_group.entry((label, group)).or_default() += 1;
        }
    }
    let mut groups_of_action = BTreeMap::<ActionId, usize>::new();
    for &(label, _) in in_group.keys() {
        *groups_of_action.entry(label).or_default() += 1;
    }
    let raw: Vec<f64> = groups
        .iter()
        .zip(labels)
        .map(|(window_groups, &label)| {
            let windows = in_action[&label] as f64;
            let group_count = groups_of_action[&label] as f64;
            let sum: f64 = window_groups
                .iter()
                .map(|&group| {
                    (windows / (group_count * in_group[&(label, group)] as f64)).powf(power)
                })
                .sum();
            sum / window_groups.len() as f64
        })
        .collect();
    let mut raw_sum = BTreeMap::<ActionId, f64>::new();
    for (&w, &label) in raw.iter().zip(labels) {
        *raw_sum.entry(label).or_default() += w;
    }
    raw.iter()
        .zip(labels)
        .map(|(&w, label)| (w * in_action[label] as f64 / raw_sum[label]) as f32)
        .collect()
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

    /// A one-keyframe MANIAC scene where a hand holds `held` (if any) beside a plate.
    fn holding(schema: &Schema, held: Option<&str>) -> SceneGraph {
        use manigraph_core::graph::{RelationSet, SceneObject};
        let class = |name: &str| schema.class_id(name).expect("class");
        let mut g = SceneGraph::new("d", 0);
        g.objects.push(SceneObject::new("hand", class("Hand")));
        g.objects.push(SceneObject::new("plate", class("Plate")));
        if let Some(name) = held {
            g.objects.push(SceneObject::new("held", class(name)));
            let touching = schema.relation_id("touching").expect("relation");
            g.add_symmetric_relation(0, 2, RelationSet::single(touching));
        }
        g
    }

    #[test]
    fn held_group_weights_balance_the_held_classes_inside_each_action() {
        let schema = Schema::maniac().expect("schema");
        // Action 0: three windows hold a cup, one a bowl; action 1: two hold nothing.
        let windows = [
            holding(&schema, Some("Cup")),
            holding(&schema, Some("Cup")),
            holding(&schema, Some("Cup")),
            holding(&schema, Some("Bowl")),
            holding(&schema, None),
            holding(&schema, None),
        ];
        let labels = [0, 0, 0, 0, 1, 1];
        let close = |got: &[f32], want: &[f64]| {
            got.len() == want.len()
                && got
                    .iter()
                    .zip(want)
                    .all(|(g, w)| (f64::from(*g) - w).abs() < 1e-5)
        };
        assert_eq!(
            held_group_weights(&windows, &labels, &schema, 0.0),
            vec![1.0; 6]
        );
        // Power 1: cup 4 / (2 * 3), bowl 4 / (2 * 1); they already sum to 4.
        let even = held_group_weights(&windows, &labels, &schema, 1.0);
        assert!(
            close(&even, &[2.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0, 2.0, 1.0, 1.0]),
            "{even:?}"
        );
        // Power 1/2: sqrt(2/3) and sqrt(2), scaled so the action's four sum to 4.
        let half = held_group_weights(&windows, &labels, &schema, 0.5);
        let scale = 4.0 / (3.0 * (2.0f64 / 3.0).sqrt() + 2.0f64.sqrt());
        let want = [
            (2.0f64 / 3.0).sqrt() * scale,
            (2.0f64 / 3.0).sqrt() * scale,
            (2.0f64 / 3.0).sqrt() * scale,
            2.0f64.sqrt() * scale,
            1.0,
            1.0,
        ];
        assert!(close(&half, &want), "{half:?}");
        // A window holding two classes takes the mean of its two groups' weights.
        let mut both = holding(&schema, Some("Cup"));
        both.objects.push(manigraph_core::graph::SceneObject::new(
            "bowl",
            schema.class_id("Bowl").expect("class"),
        ));
        let touching = schema.relation_id("touching").expect("relation");
        both.add_symmetric_relation(0, 3, manigraph_core::graph::RelationSet::single(touching));
        let mixed = held_group_weights(
            &[both, holding(&schema, Some("Cup"))],
            &[0, 0],
            &schema,
            1.0,
        );
        // Cup group 2 windows, bowl 1; groups 2: cup 2 / (2 * 2) = 0.5, bowl 2 / (2 * 1) = 1;
        // raw 0.75 and 0.5, scaled by 2 / 1.25.
        assert!(close(&mixed, &[1.2, 0.8]), "{mixed:?}");
    }
}
