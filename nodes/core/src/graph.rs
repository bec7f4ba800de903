//! Scene-graph types: objects are nodes, directed multi-relational edges between them.

use serde::{Deserialize, Serialize};

use crate::schema::{ClassId, RelationId, Schema};

/// A set of relation types on one ordered pair (multi-hot; at most 32 relation types).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct RelationSet(u32);

impl RelationSet {
    pub const EMPTY: Self = Self(0);

    pub fn single(relation: RelationId) -> Self {
        Self::EMPTY.with(relation)
    }

    #[must_use]
    pub fn with(self, relation: RelationId) -> Self {
        Self(self.0 | (1u32 << relation))
    }

    pub fn insert(&mut self, relation: RelationId) {
        *self = self.with(relation);
    }

    pub fn contains(self, relation: RelationId) -> bool {
        relation < 32 && self.0 & (1u32 << relation) != 0
    }

    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    pub fn len(self) -> usize {
        self.0.count_ones() as usize
    }

    /// The set without `relation`.
    #[must_use]
    pub fn without(self, relation: RelationId) -> Self {
        if relation < 32 {
            Self(self.0 & !(1u32 << relation))
        } else {
            self
        }
    }

    /// The relation ids in ascending order (one step per member, not per possible id:
    /// featurisation calls this for every edge of every window).
    pub fn iter(self) -> impl Iterator<Item = RelationId> {
        let mut rest = self.0;
        std::iter::from_fn(move || {
            (rest != 0).then(|| {
                let lowest = rest.trailing_zeros() as RelationId;
                rest &= rest - 1;
                lowest
            })
        })
    }

    pub fn bits(self) -> u32 {
        self.0
    }

    /// Applies a relation-to-relation map to every member.
    #[must_use]
    pub fn map(self, f: impl Fn(RelationId) -> RelationId) -> Self {
        self.iter().fold(Self::EMPTY, |set, r| set.with(f(r)))
    }
}

/// An oriented 3D box in metres: centre, half extents along its own axes, and the rotation
/// from box to camera/world frame as a unit quaternion `[x, y, z, w]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrientedBox {
    pub center: [f64; 3],
    pub half_extents: [f64; 3],
    pub rotation: [f64; 4],
}

impl OrientedBox {
    /// An axis-aligned box from its min/max corners.
    pub fn from_min_max(min: [f64; 3], max: [f64; 3]) -> Self {
        let center = [0, 1, 2].map(|i| 0.5 * (min[i] + max[i]));
        let half_extents = [0, 1, 2].map(|i| 0.5 * (max[i] - min[i]).abs());
        Self {
            center,
            half_extents,
            rotation: [0.0, 0.0, 0.0, 1.0],
        }
    }

    /// The box reflected through the plane x = 0 (left/right mirror of the scene).
    /// Exact for axis-aligned boxes; for rotated ones the rotation is reflected too.
    #[must_use]
    pub fn mirrored_x(self) -> Self {
        let [qx, qy, qz, qw] = self.rotation;
        Self {
            center: [-self.center[0], self.center[1], self.center[2]],
            half_extents: self.half_extents,
            // Conjugating a rotation by the reflection diag(-1, 1, 1) negates its y and z
            // quaternion components.
            rotation: [qx, -qy, -qz, qw],
        }
    }
}

/// One object (node) of a scene graph.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneObject {
    /// Stable identifier of the physical object for the whole sequence (MANIAC segment id,
    /// Bimacs `instance_name`); temporal edges link equal instances.
    pub instance: String,
    pub class: ClassId,
    /// Which graph of a window this node came from (0 for a single graph).
    pub step: u32,
    /// 3D position, where the source has one. MANIAC mixes metres and pixel coordinates
    /// (z = 0) between demonstrations, so models must not rely on it.
    pub position: Option<[f64; 3]>,
    /// 3D box, where the source has one.
    pub bbox: Option<OrientedBox>,
    /// The box some time earlier (Bimacs: 333 ms), for dynamic relations.
    pub past_bbox: Option<OrientedBox>,
    /// Detection confidence in [0, 1], where the source has one.
    pub confidence: Option<f64>,
    /// Graphs of its sequence since this instance was first in one, counted up to this
    /// graph ([`SEEN_SINCE_START`] where it was in the sequence's first graph); `None` where
    /// nobody counted. Set by `window::SeenForTracker` (windows of a dataset, the predictor);
    /// a property of the sequence, not of one graph, so left out of a graph's serde form (the
    /// node-link JSON of a window carries it).
    #[serde(skip)]
    pub seen_for: Option<u32>,
}

/// [`SceneObject::seen_for`] of an instance already in view when its sequence began: nothing
/// says when it came, so it counts as seen for longer than any measured age.
pub const SEEN_SINCE_START: u32 = u32::MAX;

impl SceneObject {
    pub fn new(instance: impl Into<String>, class: ClassId) -> Self {
        Self {
            instance: instance.into(),
            class,
            step: 0,
            position: None,
            bbox: None,
            past_bbox: None,
            confidence: None,
            seen_for: None,
        }
    }
}

/// A directed edge `source -> target` carrying one or more relation types.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Relation {
    /// Index into [`SceneGraph::objects`].
    pub source: usize,
    /// Index into [`SceneGraph::objects`].
    pub target: usize,
    pub types: RelationSet,
}

/// Problems in a graph's internal consistency.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GraphError {
    #[error("relation {index} refers to object {object}, but the graph has {len} objects")]
    DanglingRelation {
        index: usize,
        object: usize,
        len: usize,
    },
    #[error("relation {index} has no relation type")]
    EmptyRelation { index: usize },
    #[error("relation {index} repeats or breaks the order of the pair ({from}, {to})")]
    DuplicatePair {
        index: usize,
        from: usize,
        to: usize,
    },
    #[error("instance {instance:?} appears twice in step {step}")]
    DuplicateInstance { instance: String, step: u32 },
    #[error("object {index} has step {step}, but the graph has {frames} frames")]
    StepOutOfRange {
        index: usize,
        step: u32,
        frames: usize,
    },
    #[error("object {index} has class id {class}, but the schema has {len} classes")]
    ClassOutOfRange {
        index: usize,
        class: ClassId,
        len: usize,
    },
    #[error("relation {index} uses relation id {relation}, but the schema has {len} relations")]
    RelationOutOfRange {
        index: usize,
        relation: RelationId,
        len: usize,
    },
}

/// A scene graph: one frame, or a window of consecutive frames joined by temporal edges.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneGraph {
    /// The demonstration / recording this graph belongs to.
    pub sequence: String,
    /// Source frame number of each step (one entry for a single graph).
    pub frames: Vec<i64>,
    pub objects: Vec<SceneObject>,
    /// Kept sorted by `(source, target)`, one entry per ordered pair.
    pub relations: Vec<Relation>,
}

impl SceneGraph {
    /// An empty single-frame graph.
    pub fn new(sequence: impl Into<String>, frame: i64) -> Self {
        Self {
            sequence: sequence.into(),
            frames: vec![frame],
            objects: Vec::new(),
            relations: Vec::new(),
        }
    }

    /// The frame number of the last (most recent) step.
    pub fn last_frame(&self) -> Option<i64> {
        self.frames.last().copied()
    }

    /// Adds relation types to the ordered pair, merging with what the pair already has.
    pub fn add_relation(&mut self, source: usize, target: usize, types: RelationSet) {
        match self
            .relations
            .binary_search_by_key(&(source, target), |r| (r.source, r.target))
        {
            Ok(i) => self.relations[i].types = RelationSet(self.relations[i].types.0 | types.0),
            Err(i) => self.relations.insert(
                i,
                Relation {
                    source,
                    target,
                    types,
                },
            ),
        }
    }

    /// The relation types stored on the ordered pair (empty where it has none).
    pub fn relation_types(&self, source: usize, target: usize) -> RelationSet {
        self.relations
            .binary_search_by_key(&(source, target), |r| (r.source, r.target))
            .map_or(RelationSet::EMPTY, |i| self.relations[i].types)
    }

    /// Adds the relation in both directions (undirected source data such as MANIAC).
    pub fn add_symmetric_relation(&mut self, a: usize, b: usize, types: RelationSet) {
        self.add_relation(a, b, types);
        self.add_relation(b, a, types);
    }

    /// The index of the object with this instance id in this step.
    pub fn find_instance(&self, step: u32, instance: &str) -> Option<usize> {
        self.objects
            .iter()
            .position(|o| o.step == step && o.instance == instance)
    }

    /// Checks indices, ordering, uniqueness and (if given) vocabulary ranges.
    pub fn validate(&self, schema: Option<&Schema>) -> Result<(), GraphError> {
        let len = self.objects.len();
        let mut seen = std::collections::HashSet::new();
        for (index, o) in self.objects.iter().enumerate() {
            if o.step as usize >= self.frames.len() {
                return Err(GraphError::StepOutOfRange {
                    index,
                    step: o.step,
                    frames: self.frames.len(),
                });
            }
            if !seen.insert((o.step, o.instance.as_str())) {
                return Err(GraphError::DuplicateInstance {
                    instance: o.instance.clone(),
                    step: o.step,
                });
            }
            if let Some(s) = schema
                && usize::from(o.class) >= s.objects.len()
            {
                return Err(GraphError::ClassOutOfRange {
                    index,
                    class: o.class,
                    len: s.objects.len(),
                });
            }
        }
        let mut previous: Option<(usize, usize)> = None;
        for (index, r) in self.relations.iter().enumerate() {
            for object in [r.source, r.target] {
                if object >= len {
                    return Err(GraphError::DanglingRelation { index, object, len });
                }
            }
            if r.types.is_empty() {
                return Err(GraphError::EmptyRelation { index });
            }
            if let Some(s) = schema
                && let Some(relation) = r
                    .types
                    .iter()
                    .find(|&t| usize::from(t) >= s.relations.len())
            {
                return Err(GraphError::RelationOutOfRange {
                    index,
                    relation,
                    len: s.relations.len(),
                });
            }
            let pair = (r.source, r.target);
            if previous.is_some_and(|p| p >= pair) {
                return Err(GraphError::DuplicatePair {
                    index,
                    from: r.source,
                    to: r.target,
                });
            }
            previous = Some(pair);
        }
        Ok(())
    }

    /// The left/right mirror image of the scene (Dreher et al.'s left-hand trick): classes
    /// and relations swapped by the schema's mirror pairs, x coordinates negated.
    #[must_use]
    pub fn mirrored(&self, schema: &Schema) -> Self {
        let objects = self
            .objects
            .iter()
            .map(|o| SceneObject {
                class: schema.mirror_class(o.class),
                position: o.position.map(|[x, y, z]| [-x, y, z]),
                bbox: o.bbox.map(OrientedBox::mirrored_x),
                past_bbox: o.past_bbox.map(OrientedBox::mirrored_x),
                ..o.clone()
            })
            .collect();
        let relations = self
            .relations
            .iter()
            .map(|r| Relation {
                types: r.types.map(|t| schema.mirror_relation(t)),
                ..*r
            })
            .collect();
        Self {
            sequence: self.sequence.clone(),
            frames: self.frames.clone(),
            objects,
            relations,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relation_set_is_a_bitset() {
        let s = RelationSet::single(3).with(0).with(3);
        assert_eq!(s.len(), 2);
        assert_eq!(s.iter().collect::<Vec<_>>(), vec![0, 3]);
        assert!(s.contains(0) && !s.contains(1) && !s.contains(40));
        assert_eq!(s.map(|r| r + 1).iter().collect::<Vec<_>>(), vec![1, 4]);
        let edges = RelationSet::single(31).with(0).with(17);
        assert_eq!(edges.iter().collect::<Vec<_>>(), vec![0, 17, 31]);
        assert_eq!(edges.without(17).iter().collect::<Vec<_>>(), vec![0, 31]);
        assert_eq!(edges.without(40), edges);
        assert!(RelationSet::single(5).without(5).is_empty());
        assert_eq!(RelationSet::EMPTY.iter().count(), 0);
    }

    #[test]
    fn add_relation_merges_and_keeps_pairs_sorted() {
        let mut g = SceneGraph::new("demo", 7);
        for i in 0..3 {
            g.objects.push(SceneObject::new(i.to_string(), 0));
        }
        g.add_relation(2, 0, RelationSet::single(1));
        g.add_symmetric_relation(0, 1, RelationSet::single(0));
        g.add_relation(2, 0, RelationSet::single(2));
        let pairs: Vec<_> = g.relations.iter().map(|r| (r.source, r.target)).collect();
        assert_eq!(pairs, vec![(0, 1), (1, 0), (2, 0)]);
        assert_eq!(g.relations[2].types.iter().collect::<Vec<_>>(), vec![1, 2]);
        assert_eq!(g.relation_types(2, 0), RelationSet::single(1).with(2));
        assert_eq!(g.relation_types(0, 2), RelationSet::EMPTY);
        assert_eq!(g.validate(None), Ok(()));
    }

    #[test]
    fn validate_rejects_dangling_and_duplicate_entries() {
        let mut g = SceneGraph::new("demo", 0);
        g.objects.push(SceneObject::new("a", 0));
        g.relations.push(Relation {
            source: 0,
            target: 5,
            types: RelationSet::single(0),
        });
        assert!(matches!(
            g.validate(None),
            Err(GraphError::DanglingRelation { .. })
        ));
        g.relations.clear();
        g.objects.push(SceneObject::new("a", 0));
        assert!(matches!(
            g.validate(None),
            Err(GraphError::DuplicateInstance { .. })
        ));
    }

    #[test]
    fn mirroring_swaps_hands_and_left_right_relations() {
        let schema = Schema::bimacs().expect("schema");
        let mut g = SceneGraph::new("take", 0);
        let mut hand = SceneObject::new("right hand_1", 15);
        hand.bbox = Some(OrientedBox::from_min_max([0.1, 0.0, 1.0], [0.3, 0.1, 1.2]));
        g.objects.push(hand);
        g.objects.push(SceneObject::new("bowl_1", 0));
        let left_of = schema.relation_id("left of").expect("relation");
        let above = schema.relation_id("above").expect("relation");
        g.add_relation(0, 1, RelationSet::single(left_of).with(above));
        let m = g.mirrored(&schema);
        assert_eq!(m.objects[0].class, 14);
        assert_eq!(m.objects[1].class, 0);
        let right_of = schema.relation_id("right of").expect("relation");
        assert_eq!(
            m.relations[0].types,
            RelationSet::single(right_of).with(above)
        );
        let b = m.objects[0].bbox.expect("box");
        assert!((b.center[0] + 0.2).abs() < 1e-12);
        assert_eq!(m.mirrored(&schema), g);
    }
}
