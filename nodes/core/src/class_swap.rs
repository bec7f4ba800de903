//! Class substitution for training windows: an object's class is swapped for another of its
//! group (another food for a food, another container for a container) in every step of the
//! window, so the network meets object combinations the demonstrations never had. MANIAC's
//! test demonstrations pair actions with objects their training demonstrations lack (a
//! banana cut, a spoon taken down); a window with a cucumber cut then also reads as one
//! with a banana cut.

use std::collections::{HashMap, HashSet};

use crate::features::{contact_relations, hand_classes, involved_instances_of};
use crate::graph::SceneGraph;
use crate::schema::{ClassId, RelationId, Schema};

/// How often, and within which groups, classes are swapped (config; off by default).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClassSubstitution {
    /// The probability that one object (not a hand) takes another class of its group, one
    /// draw per object and window (0 = off).
    pub rate: f64,
    /// Groups of interchangeable class names; a class in no group keeps its class.
    pub groups: Vec<Vec<String>>,
    /// Swap only bystanders (objects that are not a hand and touch nothing in any step of
    /// the window): what stands around an action then varies, and what it is done with
    /// keeps its class, so a swap cannot turn a cut cucumber into something never cut.
    pub bystanders_only: bool,
}

/// [`ClassSubstitution`] resolved against a schema: each class's alternatives.
#[derive(Debug, Clone, PartialEq)]
pub struct ClassSwaps {
    rate: f64,
    /// Indexed by class id: the other classes of its group (empty: never swapped).
    alternatives: Vec<Vec<ClassId>>,
    hands: Vec<ClassId>,
    /// With `bystanders_only`: the contact relations that make an object involved.
    bystander_contacts: Option<Vec<RelationId>>,
}

impl ClassSubstitution {
    pub fn is_off(&self) -> bool {
        self.rate <= 0.0
    }

    /// The alternatives of every class of `schema`, restricted to the classes `allowed`
    /// (indexed by class id; e.g. those the training windows hold, so a swap never brings
    /// in a class the network has no weights for). Errors name an unknown class, a class
    /// in two groups, a hand class, or a rate outside [0, 1].
    pub fn resolve(&self, schema: &Schema, allowed: &[bool]) -> Result<ClassSwaps, String> {
        if !(0.0..=1.0).contains(&self.rate) {
            return Err(format!("rate must be in [0, 1], got {}", self.rate));
        }
        let hands = hand_classes(schema);
        let mut alternatives = vec![Vec::new(); schema.objects.len()];
        let mut grouped = HashSet::new();
        for group in &self.groups {
            let mut ids = Vec::with_capacity(group.len());
            for name in group {
                let id = schema
                    .class_id(name)
                    .map_err(|e| format!("groups: {name}: {e}"))?;
                if hands.contains(&id) {
                    return Err(format!("groups: {name} is a hand; hands keep their class"));
                }
                if !grouped.insert(id) {
                    return Err(format!("groups: {name} is in more than one group"));
                }
                ids.push(id);
            }
            let usable: Vec<ClassId> = ids
                .iter()
                .copied()
                .filter(|&id| allowed.get(usize::from(id)).copied().unwrap_or(false))
                .collect();
            for &id in &ids {
                alternatives[usize::from(id)] = usable
                    .iter()
                    .copied()
                    .filter(|&other| other != id)
                    .collect();
            }
        }
        Ok(ClassSwaps {
            rate: self.rate,
            alternatives,
            hands,
            bystander_contacts: self.bystanders_only.then(|| contact_relations(schema)),
        })
    }
}

impl ClassSwaps {
    /// The other classes `class` may take (none for a class in no group).
    pub fn alternatives(&self, class: ClassId) -> &[ClassId] {
        self.alternatives
            .get(usize::from(class))
            .map_or(&[], Vec::as_slice)
    }

    /// `window` with swaps drawn from `uniform` (each call a number in [0, 1)): per object
    /// (instance; with `bystanders_only` per bystander), in order of first appearance, one
    /// draw whether it swaps and, if so, one that picks its new class; every step of the
    /// object takes the same class, so the temporal links still join one object. Relations
    /// are left as they are.
    pub fn apply(&self, window: &SceneGraph, uniform: &mut impl FnMut() -> f64) -> SceneGraph {
        let mut out = window.clone();
        if self.rate <= 0.0 {
            return out;
        }
        let involved = self
            .bystander_contacts
            .as_ref()
            .map(|contacts| involved_instances_of(window, &self.hands, contacts));
        let mut new_class: HashMap<&str, ClassId> = HashMap::new();
        let mut seen = HashSet::new();
        for o in &window.objects {
            if !seen.insert(o.instance.as_str()) || self.hands.contains(&o.class) {
                continue;
            }
            // Involved objects take no draw, so the bystanders' draws stay in step.
            if involved
                .as_ref()
                .is_some_and(|set| set.contains(o.instance.as_str()))
            {
                continue;
            }
            let choices = self.alternatives(o.class);
            if choices.is_empty() || uniform() >= self.rate {
                continue;
            }
            let pick = ((uniform() * choices.len() as f64) as usize).min(choices.len() - 1);
            new_class.insert(o.instance.as_str(), choices[pick]);
        }
        for o in &mut out.objects {
            if let Some(&class) = new_class.get(o.instance.as_str()) {
                o.class = class;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::two_step_window;

    /// A hand cutting a cucumber with a knife on a plate, in two steps.
    fn cutting(schema: &Schema) -> SceneGraph {
        let objects = [
            ("hand", "Hand"),
            ("knife", "Knife"),
            ("cucumber", "Cucumber"),
            ("plate", "Plate"),
        ];
        let relations = [(0, 1, "touching"), (1, 2, "touching"), (2, 3, "touching")];
        two_step_window(schema, &objects, &relations)
    }

    fn groups(names: &[&[&str]]) -> Vec<Vec<String>> {
        names
            .iter()
            .map(|g| g.iter().map(|n| n.to_string()).collect())
            .collect()
    }

    fn class_of(schema: &Schema, g: &SceneGraph, instance: &str) -> Vec<String> {
        g.objects
            .iter()
            .filter(|o| o.instance == instance)
            .map(|o| schema.objects.names()[usize::from(o.class)].clone())
            .collect()
    }

    #[test]
    fn a_swapped_object_takes_one_class_of_its_group_in_every_step() {
        let schema = Schema::maniac().expect("schema");
        let all = vec![true; schema.objects.len()];
        let substitution = ClassSubstitution {
            rate: 1.0,
            groups: groups(&[&["Cucumber", "Banana", "Carrot"], &["Knife", "Chopper"]]),
            bystanders_only: false,
        };
        let swaps = substitution.resolve(&schema, &all).expect("resolves");
        let w = cutting(&schema);
        // Draws per object in order: knife (swap, pick), cucumber (swap, pick); the hand and
        // the plate (in no group) draw nothing.
        let mut draws = vec![0.0, 0.9, 0.0, 0.6].into_iter();
        let out = swaps.apply(&w, &mut || {
            draws.next().expect("no more draws than objects")
        });
        assert_eq!(draws.next(), None);
        assert_eq!(class_of(&schema, &out, "knife"), ["Chopper", "Chopper"]);
        // Cucumber's alternatives are Banana and Carrot, in group order: 0.6 picks Carrot.
        assert_eq!(class_of(&schema, &out, "cucumber"), ["Carrot", "Carrot"]);
        assert_eq!(class_of(&schema, &out, "hand"), ["Hand", "Hand"]);
        assert_eq!(class_of(&schema, &out, "plate"), ["Plate", "Plate"]);
        assert_eq!(out.relations, w.relations);
        // A draw at or above the rate keeps the class.
        let half = ClassSubstitution {
            rate: 0.5,
            ..substitution
        }
        .resolve(&schema, &all)
        .expect("resolves");
        assert_eq!(half.apply(&w, &mut || 0.5), w);
    }

    #[test]
    fn bystanders_only_swaps_what_touches_nothing_and_keeps_what_the_action_uses() {
        let schema = Schema::maniac().expect("schema");
        let all = vec![true; schema.objects.len()];
        // The cutting scene with a cup that stands by, touching nothing in either step.
        let objects = [
            ("hand", "Hand"),
            ("knife", "Knife"),
            ("cucumber", "Cucumber"),
            ("plate", "Plate"),
            ("cup", "Cup"),
        ];
        let relations = [(0, 1, "touching"), (1, 2, "touching"), (2, 3, "touching")];
        let w = two_step_window(&schema, &objects, &relations);
        let swaps = ClassSubstitution {
            rate: 1.0,
            groups: groups(&[
                &["Cucumber", "Banana"],
                &["Knife", "Chopper"],
                &["Cup", "Bowl", "Plate"],
            ]),
            bystanders_only: true,
        }
        .resolve(&schema, &all)
        .expect("resolves");
        // Only the cup draws (swap, pick): the knife, cucumber and plate touch something.
        let mut draws = vec![0.0, 0.9].into_iter();
        let out = swaps.apply(&w, &mut || draws.next().expect("two draws, the cup's"));
        assert_eq!(draws.next(), None);
        assert_eq!(class_of(&schema, &out, "cup"), ["Plate", "Plate"]);
        for (instance, class) in [
            ("knife", "Knife"),
            ("cucumber", "Cucumber"),
            ("plate", "Plate"),
        ] {
            assert_eq!(
                class_of(&schema, &out, instance),
                [class, class],
                "{instance}"
            );
        }
        assert_eq!(out.relations, w.relations);
        // Without the flag the same swaps reach the objects in use as well.
        let every = ClassSubstitution {
            rate: 1.0,
            groups: groups(&[&["Cucumber", "Banana"]]),
            bystanders_only: false,
        }
        .resolve(&schema, &all)
        .expect("resolves");
        let out = every.apply(&w, &mut || 0.0);
        assert_eq!(class_of(&schema, &out, "cucumber"), ["Banana", "Banana"]);
    }

    #[test]
    fn only_allowed_classes_are_taken_and_bad_groups_are_named() {
        let schema = Schema::maniac().expect("schema");
        let mut allowed = vec![true; schema.objects.len()];
        let banana = schema.class_id("Banana").expect("banana");
        allowed[usize::from(banana)] = false;
        let fruit = |names: &[&str]| ClassSubstitution {
            rate: 1.0,
            groups: groups(&[names]),
            bystanders_only: false,
        };
        let swaps = fruit(&["Cucumber", "Banana", "Carrot"])
            .resolve(&schema, &allowed)
            .expect("resolves");
        let carrot = schema.class_id("Carrot").expect("carrot");
        let cucumber = schema.class_id("Cucumber").expect("cucumber");
        assert_eq!(swaps.alternatives(cucumber), [carrot]);
        // A class that is not allowed may still be swapped away from.
        assert_eq!(swaps.alternatives(banana), [cucumber, carrot]);
        let error = |s: ClassSubstitution| s.resolve(&schema, &allowed).expect_err("refused");
        assert!(error(fruit(&["Cucumber", "Durian"])).contains("Durian"));
        assert!(error(fruit(&["Hand", "Arm"])).contains("Hand is a hand"));
        let twice = ClassSubstitution {
            rate: 1.0,
            groups: groups(&[&["Cup", "Bowl"], &["Bowl", "Box"]]),
            bystanders_only: false,
        };
        assert!(error(twice).contains("Bowl is in more than one group"));
        assert!(
            error(ClassSubstitution {
                rate: 1.5,
                ..fruit(&["Cup"])
            })
            .contains("1.5")
        );
    }
}
