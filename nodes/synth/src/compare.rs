//! Scores built scene graphs against the generator's ground truth: per frame, the set of
//! touching pairs (by instance id) must be exactly the true set. Detectors name instances
//! their own way (dope_pose numbers same-class detections in the order it finds them), so
//! graphs from networks are first matched to the true instances by position.

use std::collections::{BTreeMap, BTreeSet};

use manigraph_msgs::SceneGraph;

use crate::truth::FrameTruth;

/// The touching pairs of a built graph, each pair once with sorted ids.
pub fn touching_pairs(graph: &SceneGraph) -> BTreeSet<[String; 2]> {
    graph
        .relations
        .iter()
        .filter(|r| r.relation_type == "touching")
        .filter_map(|r| {
            let a = graph.objects.get(r.subject as usize)?;
            let b = graph.objects.get(r.object as usize)?;
            let mut pair = [a.instance_id.clone(), b.instance_id.clone()];
            pair.sort();
            Some(pair)
        })
        .collect()
}

/// Whether `graph` has exactly the true touching relations of `frame`.
pub fn graph_matches(graph: &SceneGraph, frame: &FrameTruth) -> bool {
    let truth: BTreeSet<[String; 2]> = frame.touching.iter().cloned().collect();
    touching_pairs(graph) == truth
}

/// The hand's instance id in built graphs and in the truth.
const HAND_ID: &str = "hand_0";

/// Graph instance id -> true instance id: the hand by id, the objects greedily by
/// position (closest pair first; pairs farther apart than `max_distance_m` stay unmatched).
pub fn match_by_position(
    graph: &SceneGraph,
    frame: &FrameTruth,
    max_distance_m: f64,
) -> BTreeMap<String, String> {
    let mut matched = BTreeMap::new();
    let mut pairs = Vec::new();
    for object in &graph.objects {
        if object.instance_id == HAND_ID {
            matched.insert(object.instance_id.clone(), frame.hand.instance_id.clone());
            continue;
        }
        let p = &object.pose.position;
        for truth in &frame.objects {
            let [x, y, z] = truth.position;
            let distance = (p.x - x).hypot(p.y - y).hypot(p.z - z);
            if distance <= max_distance_m {
                pairs.push((
                    distance,
                    object.instance_id.clone(),
                    truth.instance_id.clone(),
                ));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut taken = BTreeSet::new();
    for (_, graph_id, truth_id) in pairs {
        if matched.contains_key(&graph_id) || taken.contains(&truth_id) {
            continue;
        }
        taken.insert(truth_id.clone());
        matched.insert(graph_id, truth_id);
    }
    matched
}

/// Whether `graph`'s touching relations, its instances renamed by [`match_by_position`],
/// are exactly the true ones (a relation of an unmatched instance never is).
pub fn graph_matches_by_position(
    graph: &SceneGraph,
    frame: &FrameTruth,
    max_distance_m: f64,
) -> bool {
    let (missing, extra) = relation_differences(graph, frame, max_distance_m);
    missing.is_empty() && extra.is_empty()
}

/// The true touching pairs the graph lacks, and the graph's pairs the truth lacks (graph
/// instances renamed by [`match_by_position`]; unmatched ones as `unmatched:<id>`).
pub fn relation_differences(
    graph: &SceneGraph,
    frame: &FrameTruth,
    max_distance_m: f64,
) -> (Vec<[String; 2]>, Vec<[String; 2]>) {
    let names = match_by_position(graph, frame, max_distance_m);
    let renamed: BTreeSet<[String; 2]> = touching_pairs(graph)
        .into_iter()
        .map(|pair| {
            let mut pair = pair.map(|id| {
                names
                    .get(&id)
                    .cloned()
                    .unwrap_or_else(|| format!("unmatched:{id}"))
            });
            pair.sort();
            pair
        })
        .collect();
    let truth: BTreeSet<[String; 2]> = frame.touching.iter().cloned().collect();
    (
        truth.difference(&renamed).cloned().collect(),
        renamed.difference(&truth).cloned().collect(),
    )
}

/// Frames compared and matched.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Agreement {
    pub frames: usize,
    pub matched: usize,
}

impl Agreement {
    pub fn add(&mut self, matched: bool) {
        self.frames += 1;
        self.matched += usize::from(matched);
    }

    pub fn rate(&self) -> f64 {
        if self.frames == 0 {
            0.0
        } else {
            self.matched as f64 / self.frames as f64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::truth::BoxTruth;
    use manigraph_msgs::{Point, Pose, Relation, SceneObject};

    fn object(id: &str, x: f64) -> SceneObject {
        SceneObject {
            instance_id: id.into(),
            pose: Pose {
                position: Point { x, y: 0.0, z: 0.5 },
                ..Pose::default()
            },
            ..SceneObject::default()
        }
    }

    fn truth(id: &str, x: f64) -> BoxTruth {
        BoxTruth {
            instance_id: id.into(),
            position: [x, 0.0, 0.5],
            orientation: [0.0, 0.0, 0.0, 1.0],
            visible_pixels: 100,
        }
    }

    #[test]
    fn instances_named_in_another_order_are_matched_by_position() {
        // The detector calls the cup at x = 0.2 "cup_0", the truth calls it "cup_1".
        let graph = SceneGraph {
            objects: vec![
                object("cup_0", 0.2),
                object("cup_1", 0.0),
                object("hand_0", 0.21),
            ],
            relations: vec![Relation {
                subject: 0,
                object: 2,
                relation_type: "touching".into(),
            }],
            ..SceneGraph::default()
        };
        let frame = FrameTruth {
            index: 0,
            stamp_ns: 0,
            objects: vec![truth("cup_0", 0.01), truth("cup_1", 0.19)],
            hand: truth("hand_0", 0.21),
            hand_box: [0.0; 4],
            touching: vec![["cup_1".into(), "hand_0".into()]],
        };
        let names = match_by_position(&graph, &frame, 0.1);
        assert_eq!(names["cup_0"], "cup_1");
        assert_eq!(names["cup_1"], "cup_0");
        assert!(graph_matches_by_position(&graph, &frame, 0.1));
        assert!(!graph_matches(&graph, &frame), "by id it does not match");
        // Too far from any true cup: unmatched, and its relation never matches.
        assert!(!graph_matches_by_position(&graph, &frame, 0.005));
    }
}
