//! Pre-process of the baseline: a window as a set of event tokens in the manner of a
//! semantic event chain (SEC). Each pair of objects that share a step contributes the
//! sequence of its relations over the window's steps, once with both classes, once with one
//! and once with none; each object held by a hand adds, for every object beside it, the
//! hand's and that object's sequences together (what tells a cover lifted off an object
//! from an object taken down off another is whom the held object touched before and after).

use std::collections::{BTreeMap, BTreeSet};

use manigraph_core::schema::{ClassId, RelationId, Schema};
use manigraph_core::{RelationSet, SceneGraph};

/// What a relation sequence writes for a step where one of the pair is not in the graph.
const ABSENT: &str = "-";

/// The classes and relations the tokens single out, resolved once per schema.
#[derive(Debug, Clone)]
pub struct Tokenizer {
    class_names: Vec<String>,
    /// Classes that are a hand (named "... hand" or "Hand").
    hands: Vec<bool>,
    /// The relations that make an object held when it has one with a hand.
    holding: Vec<RelationId>,
    temporal: RelationId,
}

impl Tokenizer {
    /// Hands are the classes whose name ends in "hand" (MANIAC's Hand, Bimacs's left and
    /// right hand); an object is held when a hand touches it ("touching" in MANIAC,
    /// "contact" in Bimacs).
    pub fn new(schema: &Schema) -> Self {
        let class_names: Vec<String> = schema.objects.names().to_vec();
        let hands = class_names
            .iter()
            .map(|n| n.to_ascii_lowercase().ends_with("hand"))
            .collect();
        let holding = ["touching", "contact"]
            .iter()
            .filter_map(|n| schema.relations.resolve(n).ok())
            .map(|id| id as RelationId)
            .collect();
        Self {
            class_names,
            hands,
            holding,
            temporal: schema.temporal_relation,
        }
    }

    fn class_name(&self, class: ClassId) -> &str {
        self.class_names
            .get(class as usize)
            .map_or("?", String::as_str)
    }

    fn is_hand(&self, class: ClassId) -> bool {
        self.hands.get(class as usize).copied().unwrap_or(false)
    }

    /// The window's tokens (a set: a token counts once however often it occurs).
    pub fn tokens(&self, window: &SceneGraph) -> BTreeSet<String> {
        let steps = window.frames.len().max(1);
        // Each instance's class and its node in every step (instances in name order, so the
        // tokens do not depend on the graph's node order).
        let mut instances: BTreeMap<&str, (ClassId, Vec<Option<usize>>)> = BTreeMap::new();
        for (index, object) in window.objects.iter().enumerate() {
            let entry = instances
                .entry(object.instance.as_str())
                .or_insert_with(|| (object.class, vec![None; steps]));
            if let Some(slot) = entry.1.get_mut(object.step as usize) {
                *slot = Some(index);
            }
        }
        // Both directions: a pair's relation may be stored on either.
        let relation = |a: usize, b: usize| -> RelationSet {
            window
                .relation_types(b, a)
                .iter()
                .fold(window.relation_types(a, b), RelationSet::with)
                .without(self.temporal)
        };
        let list: Vec<(ClassId, &Vec<Option<usize>>)> =
            instances.values().map(|(c, nodes)| (*c, nodes)).collect();
        // A pair's relation sequence, `None` where the two never share a step.
        let sequence = |a: usize, b: usize| -> Option<(String, bool)> {
            let (mut shared, mut holds) = (false, false);
            let parts: Vec<String> = (0..steps)
                .map(|step| match (list[a].1[step], list[b].1[step]) {
                    (Some(i), Some(j)) => {
                        shared = true;
                        let types = relation(i, j);
                        holds |= self.holding.iter().any(|r| types.contains(*r));
                        let ids: Vec<String> = types.iter().map(|r| r.to_string()).collect();
                        if ids.is_empty() {
                            "0".to_string()
                        } else {
                            ids.join("+")
                        }
                    }
                    _ => ABSENT.to_string(),
                })
                .collect();
            shared.then(|| (parts.join("."), holds))
        };
        let mut tokens = BTreeSet::new();
        for (class, nodes) in &list {
            let presence: String = nodes
                .iter()
                .map(|n| if n.is_some() { '1' } else { '0' })
                .collect();
            tokens.insert(format!("object {} {presence}", self.class_name(*class)));
            tokens.insert(format!("object * {presence}"));
        }
        let mut sequences: BTreeMap<(usize, usize), (String, bool)> = BTreeMap::new();
        for a in 0..list.len() {
            for b in a + 1..list.len() {
                if let Some(s) = sequence(a, b) {
                    sequences.insert((a, b), s);
                }
            }
        }
        for (&(a, b), (s, _)) in &sequences {
            let (ca, cb) = (self.class_name(list[a].0), self.class_name(list[b].0));
            let (first, second) = if ca <= cb { (ca, cb) } else { (cb, ca) };
            tokens.insert(format!("pair {first} {second} {s}"));
            tokens.insert(format!("pair {ca} * {s}"));
            tokens.insert(format!("pair {cb} * {s}"));
            tokens.insert(format!("pair * * {s}"));
        }
        let pair = |a: usize, b: usize| sequences.get(&(a.min(b), a.max(b)));
        for hand in (0..list.len()).filter(|&h| self.is_hand(list[h].0)) {
            for held in (0..list.len()).filter(|&o| o != hand && !self.is_hand(list[o].0)) {
                let Some((hand_sequence, true)) = pair(hand, held) else {
                    continue;
                };
                let held_class = self.class_name(list[held].0);
                tokens.insert(format!("held {held_class} {hand_sequence}"));
                for other in (0..list.len()).filter(|&o| o != hand && o != held) {
                    if self.is_hand(list[other].0) {
                        continue;
                    }
                    let Some((beside, _)) = pair(held, other) else {
                        continue;
                    };
                    let other_class = self.class_name(list[other].0);
                    let events = format!("{hand_sequence} | {beside}");
                    tokens.insert(format!("held {held_class} beside {other_class} {events}"));
                    tokens.insert(format!("held {held_class} beside * {events}"));
                    tokens.insert(format!("held * beside {other_class} {events}"));
                    tokens.insert(format!("held * beside * {events}"));
                }
            }
        }
        tokens
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use manigraph_core::SceneObject;
    use manigraph_core::window::concat_window;

    fn step(schema: &Schema, frame: i64, cover_on_ball: bool) -> SceneGraph {
        let class = |n: &str| schema.objects.resolve(n).expect("class") as ClassId;
        let relation = |n: &str| schema.relation_id(n).expect("relation");
        let mut g = SceneGraph::new("Uncover_1", frame);
        g.objects.push(SceneObject::new("hand", class("Hand")));
        g.objects.push(SceneObject::new("bowl", class("Bowl")));
        g.objects.push(SceneObject::new("ball", class("Ball")));
        let touching = RelationSet::single(relation("touching"));
        let apart = RelationSet::single(relation("noconnection"));
        g.add_relation(0, 1, touching);
        g.add_relation(0, 2, apart);
        g.add_relation(1, 2, if cover_on_ball { touching } else { apart });
        g
    }

    #[test]
    fn a_lifted_cover_gives_the_held_objects_events_with_and_without_classes() {
        let schema = Schema::maniac().expect("schema");
        let (first, second) = (step(&schema, 1, true), step(&schema, 2, false));
        let window = concat_window(&[&first, &second], schema.temporal_relation);
        let tokens = Tokenizer::new(&schema).tokens(&window);
        // MANIAC: noconnection 0, touching 2; the hand touches the bowl in both steps and
        // the bowl leaves the ball.
        for expected in [
            "object Bowl 11",
            "object * 11",
            "pair Bowl Hand 2.2",
            "pair Ball Bowl 2.0",
            "pair * * 2.0",
            "pair Ball * 0.0",
            "held Bowl 2.2",
            "held Bowl beside Ball 2.2 | 2.0",
            "held * beside * 2.2 | 2.0",
            "held * beside Ball 2.2 | 2.0",
        ] {
            assert!(
                tokens.contains(expected),
                "{expected} missing from {tokens:?}"
            );
        }
        // The ball is never touched by the hand, so it is not held; temporal edges are no
        // relation of a pair.
        assert!(!tokens.iter().any(|t| t.starts_with("held Ball")));
        assert!(
            !tokens
                .iter()
                .any(|t| t.contains('1') && t.starts_with("pair"))
        );
        assert_eq!(tokens.len(), 21, "{tokens:?}");
    }

    #[test]
    fn an_object_missing_from_a_step_reads_absent_there() {
        let schema = Schema::maniac().expect("schema");
        let first = step(&schema, 1, true);
        let mut second = step(&schema, 2, false);
        // The ball goes out of view in the second step.
        second.objects.pop();
        second.relations.retain(|r| r.source != 2 && r.target != 2);
        let window = concat_window(&[&first, &second], schema.temporal_relation);
        let tokens = Tokenizer::new(&schema).tokens(&window);
        assert!(tokens.contains("object Ball 10"));
        assert!(tokens.contains("pair Ball Bowl 2.-"));
        assert!(tokens.contains("held Bowl beside Ball 2.2 | 2.-"));
        // The same window in another node order gives the same tokens.
        let mut shuffled = window.clone();
        shuffled.objects.reverse();
        let n = shuffled.objects.len();
        let mut relations = shuffled.relations.clone();
        for r in &mut relations {
            (r.source, r.target) = (n - 1 - r.source, n - 1 - r.target);
        }
        relations.sort_by_key(|r| (r.source, r.target));
        shuffled.relations = relations;
        assert_eq!(Tokenizer::new(&schema).tokens(&shuffled), tokens);
    }
}
