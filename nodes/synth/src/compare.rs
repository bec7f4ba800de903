//! Scores built scene graphs against the generator's ground truth: per frame, the set of
//! touching pairs (by instance id) must be exactly the true set.

use std::collections::BTreeSet;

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
