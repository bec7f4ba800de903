//! Detection noise for training windows: what a perception front end does to a scene
//! graph (an object missed in one keyframe, a contact seen where there is none or missed
//! where there is one), applied at random so a model trained on clean keyframe graphs
//! does not break on the graphs our networks build.

use std::collections::{HashMap, HashSet};

use crate::features::{contact_relations, hand_classes, involved_instances, keep_instances};
use crate::graph::{Relation, RelationSet, SceneGraph};
use crate::schema::Schema;

/// How much noise (probabilities in [0, 1]; 0 leaves the window as it is).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectionNoise {
    /// Each object node that is not a hand is left out of its step (a missed detection);
    /// a step never loses its last node.
    pub drop_object: f64,
    /// Each pair of objects in one step has its contact flipped (touching <-> not).
    pub flip_contact: f64,
    /// Each bystander (an instance that is not a hand and touches nothing in any step of
    /// the window) leaves every step of it: scenes differ in what else stands on the
    /// table, and a detector only sees its catalogue, so the action must not hang on the
    /// bystanders (one draw per instance, before the other noise).
    pub drop_bystander: f64,
}

impl DetectionNoise {
    pub fn is_off(&self) -> bool {
        self.drop_object <= 0.0 && self.flip_contact <= 0.0 && self.drop_bystander <= 0.0
    }

    /// Both probabilities in [0, 1].
    pub fn check(&self) -> Result<(), String> {
        for (name, p) in [
            ("drop_object", self.drop_object),
            ("flip_contact", self.flip_contact),
            ("drop_bystander", self.drop_bystander),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(format!("{name} must be in [0, 1], got {p}"));
            }
        }
        Ok(())
    }

    /// `window` with noise drawn from `uniform` (each call a number in [0, 1)). Temporal
    /// relations are never flipped; they leave with a dropped node.
    pub fn apply(
        &self,
        window: &SceneGraph,
        schema: &Schema,
        uniform: &mut impl FnMut() -> f64,
    ) -> SceneGraph {
        if self.is_off() {
            return window.clone();
        }
        // Bystanders are judged on the window's own contacts, before any flip.
        let staged = self.drop_bystanders(window, schema, uniform);
        let flipped = self.flip_contacts(&staged, schema, uniform);
        self.drop_objects(&flipped, schema, uniform)
    }

    fn drop_bystanders(
        &self,
        window: &SceneGraph,
        schema: &Schema,
        uniform: &mut impl FnMut() -> f64,
    ) -> SceneGraph {
        if self.drop_bystander <= 0.0 {
            return window.clone();
        }
        let involved = involved_instances(window, schema);
        // Instances in order of first appearance, so the draws do not depend on hashing.
        let mut seen = HashSet::new();
        let mut kept = HashSet::new();
        for o in &window.objects {
            let instance = o.instance.as_str();
            if !seen.insert(instance) {
                continue;
            }
            if involved.contains(instance) || uniform() >= self.drop_bystander {
                kept.insert(instance);
            }
        }
        keep_instances(window, &kept)
    }

    fn flip_contacts(
        &self,
        window: &SceneGraph,
        schema: &Schema,
        uniform: &mut impl FnMut() -> f64,
    ) -> SceneGraph {
        let contacts = contact_relations(schema);
        let (Some(&contact), true) = (contacts.first(), self.flip_contact > 0.0) else {
            return window.clone();
        };
        let unrelated = schema.relation_id("noconnection").ok();
        // One draw per unordered pair, so both directions of a pair flip together.
        let mut flip: HashMap<(usize, usize), bool> = HashMap::new();
        let mut out = window.clone();
        for relation in &mut out.relations {
            let (a, b) = (relation.source, relation.target);
            if window.objects[a].step != window.objects[b].step
                || relation.types.contains(schema.temporal_relation)
            {
                continue;
            }
            let key = (a.min(b), a.max(b));
            if !*flip
                .entry(key)
                .or_insert_with(|| uniform() < self.flip_contact)
            {
                continue;
            }
            let touching = contacts.iter().any(|&c| relation.types.contains(c));
            let mut types = RelationSet::EMPTY;
            if touching {
                for t in relation.types.iter() {
                    if !contacts.contains(&t) {
                        types.insert(t);
                    }
                }
                if let (true, Some(n)) = (types.is_empty(), unrelated) {
                    types.insert(n);
                }
            } else {
                for t in relation.types.iter() {
                    if Some(t) != unrelated {
                        types.insert(t);
                    }
                }
                types.insert(contact);
            }
            relation.types = types;
        }
        // A contact removed from a pair that had nothing else leaves no edge (no
        // "no connection" type in the schema).
        out.relations.retain(|r| !r.types.is_empty());
        out
    }

    fn drop_objects(
        &self,
        window: &SceneGraph,
        schema: &Schema,
        uniform: &mut impl FnMut() -> f64,
    ) -> SceneGraph {
        if self.drop_object <= 0.0 {
            return window.clone();
        }
        let hands = hand_classes(schema);
        let mut left_in_step: HashMap<u32, usize> = HashMap::new();
        for o in &window.objects {
            *left_in_step.entry(o.step).or_default() += 1;
        }
        let mut keep = vec![true; window.objects.len()];
        for (i, o) in window.objects.iter().enumerate() {
            if hands.contains(&o.class) || uniform() >= self.drop_object {
                continue;
            }
            let left = left_in_step.entry(o.step).or_default();
            if *left > 1 {
                *left -= 1;
                keep[i] = false;
            }
        }
        let mut new_index = vec![usize::MAX; window.objects.len()];
        let mut objects = Vec::new();
        for (i, o) in window.objects.iter().enumerate() {
            if keep[i] {
                new_index[i] = objects.len();
                objects.push(o.clone());
            }
        }
        // Relations stay sorted by (source, target): the map keeps the objects' order.
        let relations = window
            .relations
            .iter()
            .filter(|r| keep[r.source] && keep[r.target])
            .map(|r| Relation {
                source: new_index[r.source],
                target: new_index[r.target],
                types: r.types,
            })
            .collect();
        SceneGraph {
            sequence: window.sequence.clone(),
            frames: window.frames.clone(),
            objects,
            relations,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::SceneObject;
    use crate::test_support::two_step_window;

    /// Hand, cup and box in two steps: the hand holds the cup, the cup stands on the box.
    fn window(schema: &Schema) -> SceneGraph {
        two_step_window(
            schema,
            &[("hand", "Hand"), ("cup", "Cup"), ("box", "Box")],
            &[
                (0, 1, "touching"),
                (1, 2, "touching"),
                (0, 2, "noconnection"),
            ],
        )
    }

    fn touching_pairs(g: &SceneGraph, schema: &Schema) -> Vec<(String, String, u32)> {
        let touching = schema.relation_id("touching").expect("touching");
        g.relations
            .iter()
            .filter(|r| r.types.contains(touching))
            .map(|r| {
                let (s, t) = (&g.objects[r.source], &g.objects[r.target]);
                (s.instance.clone(), t.instance.clone(), s.step)
            })
            .collect()
    }

    fn noise(drop_object: f64, flip_contact: f64) -> DetectionNoise {
        DetectionNoise {
            drop_object,
            flip_contact,
            drop_bystander: 0.0,
        }
    }

    /// `window` plus a bowl that touches nothing in either step.
    fn window_with_bystander(schema: &Schema) -> SceneGraph {
        let objects = [
            ("hand", "Hand"),
            ("cup", "Cup"),
            ("box", "Box"),
            ("bowl", "Bowl"),
        ];
        let mut relations = vec![(0, 1, "touching"), (1, 2, "touching")];
        relations.extend([(0, 2), (0, 3), (1, 3), (2, 3)].map(|(a, b)| (a, b, "noconnection")));
        two_step_window(schema, &objects, &relations)
    }

    #[test]
    fn a_dropped_bystander_leaves_every_step_and_the_involved_objects_stay() {
        let schema = Schema::maniac().expect("schema");
        let w = window_with_bystander(&schema);
        let drop_all = DetectionNoise {
            drop_bystander: 1.0,
            ..DetectionNoise::default()
        };
        let mut draws = 0;
        let out = drop_all.apply(&w, &schema, &mut || {
            draws += 1;
            0.0
        });
        // One draw per instance that is not involved: the bowl only.
        assert_eq!(draws, 1);
        assert_eq!(out, window(&schema));
        // A draw above the probability keeps it.
        let half = DetectionNoise {
            drop_bystander: 0.5,
            ..DetectionNoise::default()
        };
        assert_eq!(half.apply(&w, &schema, &mut || 0.7), w);
    }

    #[test]
    fn no_noise_leaves_the_window_as_it_is() {
        let schema = Schema::maniac().expect("schema");
        let w = window(&schema);
        let mut never = || panic!("no draw without noise");
        assert_eq!(DetectionNoise::default().apply(&w, &schema, &mut never), w);
    }

    #[test]
    fn every_contact_flips_both_ways_and_temporal_edges_stay() {
        let schema = Schema::maniac().expect("schema");
        let w = window(&schema);
        let out = noise(0.0, 1.0).apply(&w, &schema, &mut || 0.5);
        // Only hand-box touched after the flip, in both directions and both steps.
        let mut pairs = touching_pairs(&out, &schema);
        pairs.sort();
        let expected: Vec<(String, String, u32)> = [
            ("box", "hand", 0),
            ("box", "hand", 1),
            ("hand", "box", 0),
            ("hand", "box", 1),
        ]
        .iter()
        .map(|(a, b, s)| ((*a).to_owned(), (*b).to_owned(), *s))
        .collect();
        assert_eq!(pairs, expected);
        let temporal = |g: &SceneGraph| {
            g.relations
                .iter()
                .filter(|r| r.types.contains(schema.temporal_relation))
                .count()
        };
        assert_eq!(temporal(&out), temporal(&w));
        assert_eq!(out.relations.len(), w.relations.len());
    }

    #[test]
    fn dropped_objects_take_their_edges_and_hands_stay() {
        let schema = Schema::maniac().expect("schema");
        let w = window(&schema);
        let out = noise(1.0, 0.0).apply(&w, &schema, &mut || 0.0);
        // Every object may go, but a hand never does and a step keeps a node: the hand.
        let instances: Vec<(&str, u32)> = out
            .objects
            .iter()
            .map(|o| (o.instance.as_str(), o.step))
            .collect();
        assert_eq!(instances, vec![("hand", 0), ("hand", 1)]);
        // Only the hand's temporal edge (both ways) is left.
        assert_eq!(out.relations.len(), 2);
        assert!(
            out.relations
                .iter()
                .all(|r| r.types.contains(schema.temporal_relation))
        );
    }

    #[test]
    fn a_step_keeps_its_last_node() {
        let schema = Schema::maniac().expect("schema");
        let mut g = SceneGraph::new("demo", 1);
        g.objects.push(SceneObject::new(
            "cup",
            schema.class_id("Cup").expect("class"),
        ));
        assert_eq!(
            noise(1.0, 0.0)
                .apply(&g, &schema, &mut || 0.0)
                .objects
                .len(),
            1
        );
    }

    #[test]
    fn probabilities_outside_zero_one_are_refused() {
        assert!(
            noise(1.5, 0.0)
                .check()
                .expect_err("1.5")
                .contains("drop_object")
        );
    }
}
