//! Pre-processing: scene graphs -> tensors (PyG layout) and reconstruction targets.

use manigraph_core::features::{GraphTensors, collate, edge_types, with_previous_relations};
use manigraph_core::{ActionId, SceneGraph, Schema};
use tch::{Kind, Tensor};

/// A batch of windows as tensors on the CPU.
#[derive(Debug)]
pub struct Batch {
    pub num_graphs: i64,
    pub num_nodes: i64,
    pub num_edges: i64,
    /// Graphs per window (time steps) for the temporal head.
    pub num_steps: i64,
    /// Decoder node slots N.
    pub max_nodes: i64,
    pub num_classes: i64,
    pub num_relations: i64,
    /// `[N, C]` one-hot classes.
    pub x: Tensor,
    /// `[E]` source and target node of each edge (messages flow source -> target).
    pub sources: Tensor,
    pub targets: Tensor,
    /// `[E, R]` edge features.
    pub edge_attr: Tensor,
    /// `[E]` row of `unique_edge_attr` of each edge, and `[U, R]` the distinct rows.
    pub edge_type: Tensor,
    pub unique_edge_attr: Tensor,
    /// `[N]` graph of each node, and `[N]` graph * num_steps + step.
    pub batch: Tensor,
    pub step_group: Tensor,
    /// `[N, 1]` incoming edges per node, at least 1 (mean aggregation).
    pub in_degree: Tensor,
    /// `[B, 1]` and `[B * T, 1]` nodes per graph / per (graph, step), at least 1.
    pub nodes_per_graph: Tensor,
    pub nodes_per_step: Tensor,
    /// `[N, 1]` 1 for an object a hand touches (`GraphTensors::hand_contact`); `[B * T, 1]`
    /// and `[B, 1]` how many per (graph, step) / per graph, at least 1.
    pub hand_contact: Tensor,
    pub handled_per_step: Tensor,
    pub handled_per_graph: Tensor,
    /// `[B]` labels (-1 where unlabelled).
    pub y: Tensor,
    /// `[N]` time step of each node in its window.
    pub node_step: Tensor,
    /// `[N, 2]` appears / vanishes flags (`GraphTensors::lifetime`).
    pub node_lifetime: Tensor,
    /// `[N, SEEN_FOR_BUCKETS]` time-in-view one-hot (`GraphTensors::seen_for`).
    pub node_seen_for: Tensor,
    /// `[N, 1]` 1 where the node is held in its window (`GraphTensors::held`).
    pub node_held: Tensor,
    /// `[N, 1]` 1 where the node is held or touches a held object in its window
    /// (`GraphTensors::near_held`).
    pub node_near_held: Tensor,
    /// `[N, 1]` 1 where the node touches a held object, not held itself, in its window
    /// (`GraphTensors::beside_held`).
    pub node_beside_held: Tensor,
    /// `[N, 1]` 1 where the node came into view at its step touching a held object
    /// (`GraphTensors::appears_beside_held`).
    pub node_appears_beside_held: Tensor,
    /// `[N, 1]` 1 where the node goes out of view after its step touching a held object
    /// (`GraphTensors::vanishes_beside_held`).
    pub node_vanishes_beside_held: Tensor,
    /// `[N, BOX_FEATURES]` each node's box against the acting hand's
    /// (`GraphTensors::box_geometry`).
    pub node_box: Tensor,
    /// `[N, BOX_FEATURES]` the same boxes as camera-independent quantities
    /// (`GraphTensors::box_invariant`).
    pub node_box_invariant: Tensor,
    /// `[N]` which physical object (window and instance) each node is, numbered across the
    /// batch, so a per-object draw reaches every step of that object; `num_objects` of them.
    pub node_object: Tensor,
    pub num_objects: i64,
    /// `[N, 1]` 1 where the node is a hand.
    pub node_is_hand: Tensor,
    /// Host copies used to build targets and metrics.
    pub host: GraphTensors,
    /// Index of each node inside its graph.
    pub node_slot: Vec<i64>,
    /// Nodes per graph.
    pub graph_sizes: Vec<i64>,
}

impl Batch {
    /// Featurises and collates windows. `max_nodes` sets the decoder's slots; nodes beyond
    /// it are still encoded but cannot be reconstructed (counted by the metrics).
    pub fn new(
        graphs: &[(&SceneGraph, Option<ActionId>)],
        schema: &Schema,
        max_nodes: i64,
    ) -> Self {
        Self::with_messages(graphs, schema, max_nodes, MessageOptions::default())
    }

    /// As [`new`](Self::new), with the message edges chosen and featurised by `options`.
    pub fn with_messages(
        graphs: &[(&SceneGraph, Option<ActionId>)],
        schema: &Schema,
        max_nodes: i64,
        options: MessageOptions,
    ) -> Self {
        let pruned: Vec<(SceneGraph, Option<ActionId>)>;
        let graphs = if options.drop_uninvolved {
            pruned = graphs
                .iter()
                .map(|(g, label)| (options.involved_part(g, schema), *label))
                .collect();
            &pruned
                .iter()
                .map(|(g, label)| (g, *label))
                .collect::<Vec<_>>()[..]
        } else {
            graphs
        };
        let windows: Vec<&SceneGraph> = graphs.iter().map(|(g, _)| *g).collect();
        let host = options.collate(graphs, &windows, schema);
        let r = host.edge_features;
        let message_host = message_tensors(&host, &windows, schema, options);
        let messages = message_host.as_ref().unwrap_or(&host);
        let types = edge_types(messages);
        let n = host.num_nodes as i64;
        let e = messages.num_edges as i64;
        let b = host.num_graphs as i64;
        let num_steps = graphs
            .iter()
            .map(|(g, _)| g.frames.len() as i64)
            .max()
            .unwrap_or(1)
            .max(1);
        let mut node_slot = Vec::with_capacity(host.num_nodes);
        let mut graph_sizes = Vec::with_capacity(graphs.len());
        for (g, _) in graphs {
            node_slot.extend(0..g.objects.len() as i64);
            graph_sizes.push(g.objects.len() as i64);
        }
        let c = host.node_features as i64;
        let r = r as i64;
        let message_width = messages.edge_features as i64;
        let x = Tensor::from_slice(&host.x).view([n, c]);
        let sources = Tensor::from_slice(messages.sources());
        let targets = Tensor::from_slice(messages.targets());
        let edge_attr = Tensor::from_slice(&messages.edge_attr).view([e, message_width]);
        let edge_type = Tensor::from_slice(&types.edge_type);
        let unique_edge_attr =
            Tensor::from_slice(&types.unique_attr).view([types.num_types as i64, message_width]);
        let batch = Tensor::from_slice(&host.batch);
        let step_group: Vec<i64> = host
            .batch
            .iter()
            .zip(&host.node_step)
            .map(|(g, s)| g * num_steps + s)
            .collect();
        let step_group = Tensor::from_slice(&step_group);
        let ones_e = Tensor::ones([e], (Kind::Float, tch::Device::Cpu));
        let in_degree = Tensor::zeros([n], (Kind::Float, tch::Device::Cpu))
            .index_add(0, &targets, &ones_e)
            .clamp_min(1.0)
            .unsqueeze(1);
        let ones_n = Tensor::ones([n], (Kind::Float, tch::Device::Cpu));
        let nodes_per_graph = Tensor::zeros([b], (Kind::Float, tch::Device::Cpu))
            .index_add(0, &batch, &ones_n)
            .clamp_min(1.0)
            .unsqueeze(1);
        let nodes_per_step = Tensor::zeros([b * num_steps], (Kind::Float, tch::Device::Cpu))
            .index_add(0, &step_group, &ones_n)
            .clamp_min(1.0)
            .unsqueeze(1);
        // Handled objects (touched by a hand), as a [n, 1] mask and counted per step and
        // window (at least 1: a group without one pools to zeros).
        let hand_contact = Tensor::from_slice(&host.hand_contact);
        let handled_per_step = Tensor::zeros([b * num_steps], (Kind::Float, tch::Device::Cpu))
            .index_add(0, &step_group, &hand_contact)
            .clamp_min(1.0)
            .unsqueeze(1);
        let handled_per_graph = Tensor::zeros([b], (Kind::Float, tch::Device::Cpu))
            .index_add(0, &batch, &hand_contact)
            .clamp_min(1.0)
            .unsqueeze(1);
        let hand_contact = hand_contact.unsqueeze(1);
        let y = Tensor::from_slice(&host.y);
        let node_step = Tensor::from_slice(&host.node_step);
        let node_lifetime = Tensor::from_slice(&host.lifetime).view([n, 2]);
        let node_seen_for = Tensor::from_slice(&host.seen_for)
            .view([n, manigraph_core::features::SEEN_FOR_BUCKETS as i64]);
        let node_held = Tensor::from_slice(&host.held).unsqueeze(1);
        let node_near_held = Tensor::from_slice(&host.near_held).unsqueeze(1);
        let node_beside_held = Tensor::from_slice(&host.beside_held).unsqueeze(1);
        let node_appears_beside_held = Tensor::from_slice(&host.appears_beside_held).unsqueeze(1);
        let node_vanishes_beside_held = Tensor::from_slice(&host.vanishes_beside_held).unsqueeze(1);
        let node_box = Tensor::from_slice(&host.box_geometry)
            .view([n, manigraph_core::features::BOX_FEATURES as i64]);
        let node_box_invariant = Tensor::from_slice(&host.box_invariant)
            .view([n, manigraph_core::features::BOX_FEATURES as i64]);
        let hands = manigraph_core::features::hand_classes(schema);
        let (mut node_object, mut is_hand) = (Vec::with_capacity(host.num_nodes), Vec::new());
        let mut num_objects = 0i64;
        for (g, _) in graphs {
            let mut instances = std::collections::HashMap::new();
            for o in &g.objects {
                let next = num_objects + instances.len() as i64;
                node_object.push(*instances.entry(o.instance.as_str()).or_insert(next));
                is_hand.push(if hands.contains(&o.class) { 1f32 } else { 0.0 });
            }
            num_objects += instances.len() as i64;
        }
        let node_object = Tensor::from_slice(&node_object);
        let node_is_hand = Tensor::from_slice(&is_hand).unsqueeze(1);
        Self {
            num_graphs: b,
            num_nodes: n,
            num_edges: e,
            num_steps,
            max_nodes,
            num_classes: c,
            num_relations: r,
            x,
            sources,
            targets,
            edge_attr,
            edge_type,
            unique_edge_attr,
            batch,
            step_group,
            in_degree,
            nodes_per_graph,
            nodes_per_step,
            hand_contact,
            handled_per_step,
            handled_per_graph,
            y,
            node_step,
            node_lifetime,
            node_seen_for,
            node_held,
            node_near_held,
            node_beside_held,
            node_appears_beside_held,
            node_vanishes_beside_held,
            node_box,
            node_box_invariant,
            node_object,
            num_objects,
            node_is_hand,
            host,
            node_slot,
            graph_sizes,
        }
    }

    /// Reorders each graph's reconstruction slots by (step, class, position in the graph).
    #[must_use]
    pub fn with_canonical_slots(mut self) -> Self {
        let mut start = 0usize;
        for &size in &self.graph_sizes {
            let end = start + size as usize;
            let mut nodes: Vec<usize> = (start..end).collect();
            nodes.sort_by_key(|&i| (self.host.node_step[i], self.host.node_class[i], i));
            for (rank, node) in nodes.into_iter().enumerate() {
                self.node_slot[node] = rank as i64;
            }
            start = end;
        }
        self
    }

    /// Flat index `graph * N * N + slot(source) * N + slot(target)` of each edge whose two
    /// endpoints have a slot.
    fn pair_indices(&self) -> Vec<(usize, i64)> {
        let n = self.max_nodes;
        let host = &self.host;
        (0..host.num_edges)
            .filter_map(|k| {
                let (s, t) = (host.sources()[k] as usize, host.targets()[k] as usize);
                let (ss, ts) = (self.node_slot[s], self.node_slot[t]);
                (ss < n && ts < n).then(|| (k, host.batch[s] * n * n + ss * n + ts))
            })
            .collect()
    }

    /// `[B, N, N]` padded adjacency: 1 where an edge (of any relation) joins two slots.
    pub fn adjacency_target(&self) -> Tensor {
        let n = self.max_nodes;
        let mut dense = vec![0f32; (self.num_graphs * n * n) as usize];
        for (_, flat) in self.pair_indices() {
            dense[flat as usize] = 1.0;
        }
        Tensor::from_slice(&dense).view([self.num_graphs, n, n])
    }

    /// `[B, N]` class of each slot, `C` (one past the last class) for empty slots.
    pub fn slot_class_target(&self) -> Tensor {
        let n = self.max_nodes;
        let mut target = vec![self.num_classes; (self.num_graphs * n) as usize];
        for (node, (&slot, &graph)) in self.node_slot.iter().zip(&self.host.batch).enumerate() {
            if slot < n {
                target[(graph * n + slot) as usize] = self.host.node_class[node];
            }
        }
        Tensor::from_slice(&target).view([self.num_graphs, n])
    }

    /// `[B, N, N, R]` multi-hot relations of each ordered slot pair.
    pub fn relation_target(&self) -> Tensor {
        let (n, r) = (self.max_nodes, self.num_relations);
        let mut dense = vec![0f32; (self.num_graphs * n * n * r) as usize];
        let attr = &self.host.edge_attr;
        for (k, flat) in self.pair_indices() {
            let base = (flat * r) as usize;
            let row = &attr[k * r as usize..(k + 1) * r as usize];
            dense[base..base + r as usize].copy_from_slice(row);
        }
        Tensor::from_slice(&dense).view([self.num_graphs, n, n, r])
    }

    /// `[B, N, k]` each node's row of `values` (`[nodes, k]`) at the slot it fills; slots
    /// without a node, and nodes beyond the `N` slots, give and get zeros.
    pub fn scatter_to_slots(&self, values: &Tensor) -> Tensor {
        let (graphs, slots) = (self.num_graphs, self.max_nodes);
        let unused = graphs * slots;
        let rows: Vec<i64> = self
            .node_slot
            .iter()
            .zip(&self.host.batch)
            .map(|(&slot, &graph)| {
                if slot < slots {
                    graph * slots + slot
                } else {
                    unused
                }
            })
            .collect();
        let width = values.size()[1];
        Tensor::zeros([unused + 1, width], (values.kind(), values.device()))
            .index_add(0, &Tensor::from_slice(&rows), values)
            .narrow(0, 0, unused)
            .view([graphs, slots, width])
    }

    /// `[B, N]` 1 for slots holding a real node.
    pub fn slot_mask(&self) -> Tensor {
        let n = self.max_nodes;
        let mask: Vec<f32> = self
            .graph_sizes
            .iter()
            .flat_map(|&size| (0..n).map(move |i| if i < size { 1.0 } else { 0.0 }))
            .collect();
        Tensor::from_slice(&mask).view([self.num_graphs, n])
    }

    /// `[B * steps * classes]` nodes of each class at each step of each graph (the count
    /// decoder's target and the slot layout of training).
    pub fn step_class_counts(&self, steps: i64) -> Vec<i64> {
        let (s, c) = (steps.max(1), self.num_classes);
        let mut counts = vec![0i64; (self.num_graphs * s * c) as usize];
        let host = &self.host;
        for node in 0..host.num_nodes {
            let step = host.node_step[node].clamp(0, s - 1);
            let at = (host.batch[node] * s + step) * c + host.node_class[node];
            counts[at as usize] += 1;
        }
        counts
    }
}

/// Canonical slots spelled out from per-(step, class) counts: slot `i` of graph `g` (at
/// `g * N + i`) holds the `rank`-th node of `class` at `step`, in (step, class) order, the
/// order [`Batch::with_canonical_slots`] gives the targets. Empty slots have class `C`.
#[derive(Debug, Clone, PartialEq)]
pub struct SlotLayout {
    pub step: Vec<i64>,
    pub class: Vec<i64>,
    pub rank: Vec<i64>,
    /// 1 where the slot holds a node.
    pub filled: Vec<f32>,
}

impl SlotLayout {
    /// `counts` is `[B, steps, classes]` flat; at most `slots` nodes per graph are laid out.
    pub fn from_counts(counts: &[i64], steps: i64, classes: i64, slots: i64) -> Self {
        let per_graph = (steps * classes).max(1) as usize;
        let graphs = counts.len() / per_graph;
        let n = slots.max(0) as usize;
        let mut layout = Self {
            step: vec![0; graphs * n],
            class: vec![classes; graphs * n],
            rank: vec![0; graphs * n],
            filled: vec![0.0; graphs * n],
        };
        for (g, graph_counts) in counts.chunks(per_graph).enumerate() {
            let mut slot = 0usize;
            'fill: for (k, &count) in graph_counts.iter().enumerate() {
                for rank in 0..count.max(0) {
                    if slot == n {
                        break 'fill;
                    }
                    let at = g * n + slot;
                    layout.step[at] = k as i64 / classes;
                    layout.class[at] = k as i64 % classes;
                    layout.rank[at] = rank;
                    layout.filled[at] = 1.0;
                    slot += 1;
                }
            }
        }
        layout
    }
}

/// Which edges carry messages and what their edge network reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MessageOptions {
    /// Bit mask of relation types that carry no message (`message_free_relations`).
    pub ignored: u32,
    /// Append each edge's relations one step earlier (`previous_relations`).
    pub previous_relations: bool,
    /// Windows lose their uninvolved objects first (`drop_uninvolved_objects`).
    pub drop_uninvolved: bool,
    /// ... and only what a chain of contacts joins to a hand counts (`involved_through_hand`).
    pub through_hand: bool,
    /// Bystanders keep their nodes but lose their class (`anonymous_bystanders`).
    pub anonymous_bystanders: bool,
}

impl MessageOptions {
    /// The windows collated, with bystander classes hidden where the options say so.
    pub(crate) fn collate(
        &self,
        graphs: &[(&SceneGraph, Option<ActionId>)],
        windows: &[&SceneGraph],
        schema: &Schema,
    ) -> GraphTensors {
        let mut host = collate(graphs, schema);
        if self.anonymous_bystanders {
            let c = host.node_features;
            let mut node = 0;
            for window in windows {
                let involved = manigraph_core::features::involved_instances(window, schema);
                for object in &window.objects {
                    if !involved.contains(object.instance.as_str()) {
                        host.x[node * c..(node + 1) * c].fill(0.0);
                    }
                    node += 1;
                }
            }
        }
        host
    }

    /// `window` without its uninvolved objects, by the rule these options name.
    pub fn involved_part(&self, window: &SceneGraph, schema: &Schema) -> SceneGraph {
        if self.through_hand {
            manigraph_core::features::hand_connected_objects(window, schema)
        } else {
            manigraph_core::features::involved_objects(window, schema)
        }
    }
}

/// The message edges of collated windows `host` (of `windows`); `None` when they are the
/// edges of `host` unchanged.
pub(crate) fn message_tensors(
    host: &GraphTensors,
    windows: &[&SceneGraph],
    schema: &Schema,
    options: MessageOptions,
) -> Option<GraphTensors> {
    if options.previous_relations {
        let wide = with_previous_relations(host, windows, schema.temporal_relation);
        // An edge whose own type is message-free still speaks if its pair just changed.
        Some(message_edges(&wide, options.ignored).unwrap_or(wide))
    } else {
        message_edges(host, options.ignored)
    }
}

/// The edges that carry messages when the relation types in the bit mask `ignored` are
/// dropped (an edge left with no type carries none); `None` when nothing is ignored.
pub(crate) fn message_edges(host: &GraphTensors, ignored: u32) -> Option<GraphTensors> {
    if ignored == 0 {
        return None;
    }
    let r = host.edge_features;
    let mut m = GraphTensors {
        edge_index: Vec::new(),
        edge_attr: Vec::new(),
        num_edges: 0,
        ..host.clone()
    };
    let (mut sources, mut targets) = (Vec::new(), Vec::new());
    m.edge_attr.reserve(host.edge_attr.len());
    for k in 0..host.num_edges {
        // The row goes straight onto the kept ones and is taken back if nothing is left of
        // it (a temporary row per edge was a heap allocation per edge of every window).
        let kept = m.edge_attr.len();
        m.edge_attr.extend((0..r).map(|t| match ignored & (1 << t) {
            0 => host.edge_attr[k * r + t],
            _ => 0.0,
        }));
        if m.edge_attr[kept..].iter().any(|v| *v != 0.0) {
            sources.push(host.sources()[k]);
            targets.push(host.targets()[k]);
        } else {
            m.edge_attr.truncate(kept);
        }
    }
    m.num_edges = sources.len();
    m.edge_index = sources.into_iter().chain(targets).collect();
    Some(m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use manigraph_core::window::{WindowMode, materialise, plan_windows};
    use manigraph_datasets::maniac::{ManiacDataset, Split};

    #[test]
    fn anonymous_bystanders_hide_only_the_classes_of_objects_that_touch_nothing() {
        let ds = ManiacDataset::load(&manigraph_core::settings::maniac_dir()).expect("MANIAC");
        let sequences = ds.sequences(Split::Validation);
        let windows: Vec<SceneGraph> = plan_windows(&sequences, 4, WindowMode::DemoBounded)
            .iter()
            .map(|w| materialise(&sequences, w, ds.schema.temporal_relation))
            .collect();
        let refs: Vec<&SceneGraph> = windows.iter().collect();
        let graphs: Vec<(&SceneGraph, Option<ActionId>)> =
            refs.iter().map(|g| (*g, None)).collect();
        let plain = MessageOptions::default().collate(&graphs, &refs, &ds.schema);
        let hidden = MessageOptions {
            anonymous_bystanders: true,
            ..Default::default()
        }
        .collate(&graphs, &refs, &ds.schema);
        let c = plain.node_features;
        let (mut node, mut bystanders) = (0, 0);
        for window in &windows {
            let involved = manigraph_core::features::involved_instances(window, &ds.schema);
            for object in &window.objects {
                let row = |t: &GraphTensors| t.x[node * c..(node + 1) * c].to_vec();
                if involved.contains(object.instance.as_str()) {
                    assert_eq!(row(&hidden), row(&plain), "{}", window.sequence);
                } else {
                    assert!(row(&hidden).iter().all(|v| *v == 0.0));
                    assert_eq!(
                        row(&plain).iter().sum::<f32>(),
                        1.0,
                        "a bystander has a class"
                    );
                    bystanders += 1;
                }
                node += 1;
            }
        }
        assert!(
            bystanders > 100,
            "MANIAC windows hold bystanders: {bystanders}"
        );
        // Everything but the class vectors stays: same nodes, edges and targets.
        assert_eq!(hidden.edge_index, plain.edge_index);
        assert_eq!(hidden.node_class, plain.node_class);
    }
}
