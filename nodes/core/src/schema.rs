//! Dataset schemas: which vocabularies a graph uses and how it is mirrored.

use serde::{Deserialize, Serialize};

use crate::vocab::{Vocabulary, VocabularyError};

/// Index into a schema's object-class vocabulary.
pub type ClassId = u16;
/// Index into a schema's relation vocabulary (at most 32 relation types).
pub type RelationId = u8;
/// Index into a schema's action vocabulary.
pub type ActionId = u16;

/// Errors building a schema.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SchemaError {
    #[error(transparent)]
    Vocabulary(#[from] VocabularyError),
    #[error(transparent)]
    UnknownName(#[from] crate::vocab::UnknownName),
    #[error("schema {schema}: {message}")]
    Invalid { schema: String, message: String },
}

/// Everything a loader, the featuriser and a model must agree on.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Schema {
    /// Short name stored in exported graphs and manifests ("maniac", "bimacs").
    pub name: String,
    pub objects: Vocabulary,
    pub relations: Vocabulary,
    pub actions: Vocabulary,
    /// The relation that links one instance to itself in the next graph of a window.
    pub temporal_relation: RelationId,
    /// Object classes swapped when a scene is mirrored left/right (e.g. the two hands).
    #[serde(default)]
    pub mirrored_classes: Vec<(ClassId, ClassId)>,
    /// Relations swapped when a scene is mirrored left/right (left of / right of).
    #[serde(default)]
    pub mirrored_relations: Vec<(RelationId, RelationId)>,
}

const MANIAC_OBJECTS: [&str; 21] = [
    "Apple", "Arm", "Ball", "Banana", "Body", "Bowl", "Box", "Bread", "Carrot", "Chopper",
    "Cucumber", "Cup", "Hand", "Knife", "Liquid", "Pepper", "Plate", "Sausage", "Slice", "Spoon",
    "null",
];
const MANIAC_RELATIONS: [&str; 3] = ["noconnection", "temporal", "touching"];
/// The MANIAC action labels, in vocabulary order.
pub const MANIAC_ACTIONS: [&str; 8] = [
    "chopping",
    "cutting",
    "hiding",
    "pushing",
    "put on top",
    "stirring",
    "take down",
    "uncover",
];

const BIMACS_OBJECTS: [&str; 16] = [
    "bowl",
    "knife",
    "screwdriver",
    "cutting board",
    "whisk",
    "hammer",
    "bottle",
    "cup",
    "banana",
    "cereals",
    "sponge",
    "wood",
    "saw",
    "hard drive",
    "left hand",
    "right hand",
];
const BIMACS_RELATIONS: [&str; 16] = [
    "contact",
    "above",
    "below",
    "left of",
    "right of",
    "behind of",
    "in front of",
    "inside",
    "surround",
    "moving together",
    "halting together",
    "fixed moving together",
    "getting close",
    "moving apart",
    "stable",
    "temporal",
];
const BIMACS_ACTIONS: [&str; 14] = [
    "idle", "approach", "retreat", "lift", "place", "hold", "pour", "cut", "hammer", "saw", "stir",
    "screw", "drink", "wipe",
];

impl Schema {
    /// Looks a relation up by canonical name, as a typed id.
    pub fn relation_id(&self, name: &str) -> Result<RelationId, SchemaError> {
        let id = self
            .relations
            .resolve(name)
            .map_err(|e| self.invalid(e.to_string()))?;
        RelationId::try_from(id).map_err(|_| self.invalid(format!("relation id {id} too large")))
    }

    /// Looks an object class up by canonical name, as a typed id.
    pub fn class_id(&self, name: &str) -> Result<ClassId, SchemaError> {
        let id = self
            .objects
            .resolve(name)
            .map_err(|e| self.invalid(e.to_string()))?;
        ClassId::try_from(id).map_err(|_| self.invalid(format!("class id {id} too large")))
    }

    fn invalid(&self, message: String) -> SchemaError {
        SchemaError::Invalid {
            schema: self.name.clone(),
            message,
        }
    }

    fn validated(self) -> Result<Self, SchemaError> {
        if self.relations.len() > 32 {
            return Err(self.invalid("more than 32 relation types".into()));
        }
        if usize::from(self.temporal_relation) >= self.relations.len() {
            return Err(self.invalid("temporal relation out of range".into()));
        }
        Ok(self)
    }

    /// MANIAC: 21 object classes (20 objects + `null`), relations no connection / temporal /
    /// touching, 8 actions. Class index 0 is Apple, as in the thesis code.
    pub fn maniac() -> Result<Self, SchemaError> {
        let relations = Vocabulary::new("MANIAC relation", &MANIAC_RELATIONS, &[])?;
        let temporal = relations.resolve("temporal")?;
        Schema {
            name: "maniac".into(),
            objects: Vocabulary::new("MANIAC object class", &MANIAC_OBJECTS, &[])?,
            relations,
            actions: Vocabulary::new("MANIAC action", &MANIAC_ACTIONS, &[])?,
            temporal_relation: temporal as RelationId,
            mirrored_classes: vec![],
            mirrored_relations: vec![],
        }
        .validated()
    }

    /// Bimanual Actions (Dreher et al. 2020): 16 classes, 15 spatial relations + temporal,
    /// 14 actions; mirroring swaps the hands and left of / right of.
    pub fn bimacs() -> Result<Self, SchemaError> {
        let objects = Vocabulary::new(
            "Bimacs object class",
            &BIMACS_OBJECTS,
            &[("bottel", "bottle")],
        )?;
        let relations = Vocabulary::new("Bimacs relation", &BIMACS_RELATIONS, &[])?;
        let id = |v: &Vocabulary, n: &str| v.resolve(n);
        let (left_hand, right_hand) = (id(&objects, "left hand")?, id(&objects, "right hand")?);
        let (left_of, right_of) = (id(&relations, "left of")?, id(&relations, "right of")?);
        let temporal = id(&relations, "temporal")?;
        Schema {
            name: "bimacs".into(),
            objects,
            relations,
            actions: Vocabulary::new("Bimacs action", &BIMACS_ACTIONS, &[])?,
            temporal_relation: temporal as RelationId,
            mirrored_classes: vec![(left_hand as ClassId, right_hand as ClassId)],
            mirrored_relations: vec![(left_of as RelationId, right_of as RelationId)],
        }
        .validated()
    }

    /// The built-in schema with this name.
    pub fn by_name(name: &str) -> Result<Self, SchemaError> {
        match crate::vocab::normalise_name(name).as_str() {
            "maniac" => Self::maniac(),
            "bimacs" => Self::bimacs(),
            _ => Err(SchemaError::Invalid {
                schema: name.into(),
                message: "no such built-in schema (known: maniac, bimacs)".into(),
            }),
        }
    }

    /// The class a class turns into when the scene is mirrored.
    pub fn mirror_class(&self, class: ClassId) -> ClassId {
        mirror_of(&self.mirrored_classes, class)
    }

    /// The relation a relation turns into when the scene is mirrored.
    pub fn mirror_relation(&self, relation: RelationId) -> RelationId {
        mirror_of(&self.mirrored_relations, relation)
    }
}

fn mirror_of<T: Copy + PartialEq>(pairs: &[(T, T)], value: T) -> T {
    for &(a, b) in pairs {
        if value == a {
            return b;
        }
        if value == b {
            return a;
        }
    }
    value
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maniac_schema_matches_the_thesis_vocabularies() {
        let s = Schema::maniac().expect("schema");
        assert_eq!(s.objects.len(), 21);
        assert_eq!(s.objects.resolve("Apple"), Ok(0));
        assert_eq!(s.objects.resolve("null"), Ok(20));
        assert_eq!(
            s.relations.names(),
            ["noconnection", "temporal", "touching"]
        );
        assert_eq!(s.relation_id("NoConnection"), Ok(0));
        assert_eq!(s.temporal_relation, 1);
        assert_eq!(s.actions.resolve("PUT_ON_TOP"), Ok(4));
        assert_eq!(s.actions.len(), 8);
    }

    #[test]
    fn bimacs_schema_has_16_classes_and_15_relations_plus_temporal() {
        let s = Schema::bimacs().expect("schema");
        assert_eq!(s.objects.len(), 16);
        assert_eq!(s.relations.len(), 16);
        assert_eq!(s.temporal_relation, 15);
        assert_eq!(s.actions.len(), 14);
        assert_eq!(s.objects.resolve("bottel"), Ok(6));
        assert_eq!(s.mirror_class(14), 15);
        assert_eq!(s.mirror_class(15), 14);
        assert_eq!(s.mirror_class(0), 0);
        assert_eq!(s.mirror_relation(3), 4);
        assert_eq!(s.mirror_relation(0), 0);
    }

    #[test]
    fn schema_round_trips_through_json() {
        let s = Schema::bimacs().expect("schema");
        let back: Schema =
            serde_json::from_str(&serde_json::to_string(&s).expect("ser")).expect("de");
        assert_eq!(back, s);
        assert!(Schema::by_name("nope").is_err());
    }
}
