//! Vocabularies (object classes, relation types, actions) as data, with one tolerant lookup.

use std::collections::HashMap;
use std::fmt;

use serde::{Deserialize, Serialize};

/// A name that is not in a vocabulary.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {kind} {name:?} (known: {known})")]
pub struct UnknownName {
    /// What the vocabulary names, e.g. "MANIAC object class".
    pub kind: String,
    /// The name as it was written in the input.
    pub name: String,
    /// The canonical names, comma separated, for the error message.
    pub known: String,
}

/// An index that is out of range for a vocabulary.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{kind} id {id} out of range (vocabulary has {len} entries)")]
pub struct IdOutOfRange {
    pub kind: String,
    pub id: usize,
    pub len: usize,
}

/// Errors building a vocabulary from data.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum VocabularyError {
    #[error("{kind}: names {first:?} and {second:?} normalise to the same key {key:?}")]
    Collision {
        kind: String,
        first: String,
        second: String,
        key: String,
    },
    #[error("{kind}: alias {alias:?} points to {target:?}, which is not in the vocabulary")]
    DanglingAlias {
        kind: String,
        alias: String,
        target: String,
    },
}

/// The lookup key of a name: lower-case ASCII letters and digits only, so that
/// `Right_Hand`, `right hand` and `RightHand` all resolve to the same entry.
pub fn normalise_name(name: &str) -> String {
    name.chars()
        .filter(|c| c.is_alphanumeric())
        .flat_map(char::to_lowercase)
        .collect()
}

/// Serialised form of a vocabulary (what manifests store).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VocabularySpec {
    pub kind: String,
    pub names: Vec<String>,
    #[serde(default)]
    pub aliases: Vec<(String, String)>,
}

/// An ordered list of names; the position of a name is its id.
#[derive(Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "VocabularySpec", into = "VocabularySpec")]
pub struct Vocabulary {
    spec: VocabularySpec,
    lookup: HashMap<String, usize>,
}

impl fmt::Debug for Vocabulary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Vocabulary")
            .field("kind", &self.spec.kind)
            .field("names", &self.spec.names)
            .finish()
    }
}

impl TryFrom<VocabularySpec> for Vocabulary {
    type Error = VocabularyError;

    fn try_from(spec: VocabularySpec) -> Result<Self, Self::Error> {
        let mut lookup: HashMap<String, usize> = HashMap::new();
        for (id, name) in spec.names.iter().enumerate() {
            let key = normalise_name(name);
            if let Some(&other) = lookup.get(&key) {
                return Err(VocabularyError::Collision {
                    kind: spec.kind.clone(),
                    first: spec.names[other].clone(),
                    second: name.clone(),
                    key,
                });
            }
            lookup.insert(key, id);
        }
        for (alias, target) in &spec.aliases {
            let id = *lookup.get(&normalise_name(target)).ok_or_else(|| {
                VocabularyError::DanglingAlias {
                    kind: spec.kind.clone(),
                    alias: alias.clone(),
                    target: target.clone(),
                }
            })?;
            let key = normalise_name(alias);
            match lookup.get(&key) {
                Some(&existing) if existing != id => {
                    return Err(VocabularyError::Collision {
                        kind: spec.kind.clone(),
                        first: spec.names[existing].clone(),
                        second: alias.clone(),
                        key,
                    });
                }
                _ => {
                    lookup.insert(key, id);
                }
            }
        }
        Ok(Self { spec, lookup })
    }
}

impl From<Vocabulary> for VocabularySpec {
    fn from(v: Vocabulary) -> Self {
        v.spec
    }
}

impl Vocabulary {
    /// Builds a vocabulary from names and `(alias, canonical name)` pairs.
    pub fn new(
        kind: &str,
        names: &[&str],
        aliases: &[(&str, &str)],
    ) -> Result<Self, VocabularyError> {
        VocabularySpec {
            kind: kind.to_owned(),
            names: names.iter().map(|s| (*s).to_owned()).collect(),
            aliases: aliases
                .iter()
                .map(|(a, t)| ((*a).to_owned(), (*t).to_owned()))
                .collect(),
        }
        .try_into()
    }

    /// What this vocabulary names ("MANIAC object class", ...).
    pub fn kind(&self) -> &str {
        &self.spec.kind
    }

    pub fn len(&self) -> usize {
        self.spec.names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.spec.names.is_empty()
    }

    pub fn names(&self) -> &[String] {
        &self.spec.names
    }

    /// The canonical name of an id, or an error if the id is out of range.
    pub fn name(&self, id: usize) -> Result<&str, IdOutOfRange> {
        self.spec
            .names
            .get(id)
            .map(String::as_str)
            .ok_or_else(|| IdOutOfRange {
                kind: self.spec.kind.clone(),
                id,
                len: self.len(),
            })
    }

    /// Resolves a name written in any case/spacing/underscore style, or a known alias.
    pub fn resolve(&self, name: &str) -> Result<usize, UnknownName> {
        self.lookup
            .get(&normalise_name(name))
            .copied()
            .ok_or_else(|| UnknownName {
                kind: self.spec.kind.clone(),
                name: name.to_owned(),
                known: self.spec.names.join(", "),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hands() -> Vocabulary {
        Vocabulary::new(
            "test class",
            &["bottle", "right hand"],
            &[("bottel", "bottle")],
        )
        .expect("valid vocabulary")
    }

    #[test]
    fn resolves_case_spaces_underscores_and_aliases() {
        let v = hands();
        for name in [
            "right hand",
            "Right_Hand",
            "RIGHT  HAND",
            "RightHand",
            "right-hand",
        ] {
            assert_eq!(v.resolve(name), Ok(1), "{name}");
        }
        assert_eq!(v.resolve("bottel"), Ok(0));
        assert_eq!(v.resolve("Bottle"), Ok(0));
    }

    #[test]
    fn reports_unknown_names_with_the_known_ones() {
        let err = hands().resolve("spaceship").expect_err("unknown");
        assert_eq!(err.name, "spaceship");
        let text = err.to_string();
        assert!(text.contains("unknown test class \"spaceship\""), "{text}");
        assert!(text.contains("bottle, right hand"), "{text}");
    }

    #[test]
    fn rejects_colliding_names_and_dangling_aliases() {
        assert!(matches!(
            Vocabulary::new("k", &["left of", "Left_Of"], &[]),
            Err(VocabularyError::Collision { .. })
        ));
        assert!(matches!(
            Vocabulary::new("k", &["a"], &[("b", "c")]),
            Err(VocabularyError::DanglingAlias { .. })
        ));
    }

    #[test]
    fn serde_round_trip_rebuilds_the_lookup() {
        let v = hands();
        let json = serde_json::to_string(&v).expect("serialise");
        let back: Vocabulary = serde_json::from_str(&json).expect("deserialise");
        assert_eq!(back, v);
        assert_eq!(back.resolve("BOTTEL"), Ok(0));
    }

    #[test]
    fn name_of_out_of_range_id_is_an_error() {
        assert_eq!(hands().name(1), Ok("right hand"));
        assert!(hands().name(7).is_err());
    }
}
