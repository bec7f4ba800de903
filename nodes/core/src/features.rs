//! Dense arrays for a graph network (the PyTorch Geometric layout), deterministic order.

use crate::graph::{OrientedBox, SEEN_SINCE_START, SceneGraph, SceneObject};
use crate::schema::{ActionId, RelationId, Schema};

/// Version of the feature layout; stored in model manifests and checked on load.
pub const FEATURE_SCHEMA_VERSION: u32 = 1;

/// A batch of graphs as flat row-major arrays.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GraphTensors {
    pub num_nodes: usize,
    pub num_edges: usize,
    pub num_graphs: usize,
    /// Width of `x`: number of object classes (one-hot).
    pub node_features: usize,
    /// Width of `edge_attr`: number of relation types (one-hot / multi-hot).
    pub edge_features: usize,
    /// `[num_nodes, node_features]`.
    pub x: Vec<f32>,
    /// `[2, num_edges]`: the first row holds sources, the second targets.
    pub edge_index: Vec<i64>,
    /// `[num_edges, edge_features]`.
    pub edge_attr: Vec<f32>,
    /// `[num_nodes]`: which graph of the batch each node belongs to.
    pub batch: Vec<i64>,
    /// `[num_nodes]`: the time step of each node inside its window.
    pub node_step: Vec<i64>,
    /// `[num_nodes]`: the object class of each node (the argmax of `x`).
    pub node_class: Vec<i64>,
    /// `[num_nodes]`: 1 where the node is an object (not a hand) that touches a hand in its
    /// own graph of the window, else 0 (see [`hand_contacts`]).
    pub hand_contact: Vec<f32>,
    /// `[num_nodes, 2]`: per node, 1 where its instance is missing from the step before
    /// (it appears) and 1 where it is missing from the step after (it vanishes), inside
    /// the window; 0 at the window's first / last step (see [`lifetime_flags`]).
    pub lifetime: Vec<f32>,
    /// `[num_nodes, SEEN_FOR_BUCKETS]`: one-hot of how long the node's instance has been in
    /// view (see [`seen_for_bucket`]).
    pub seen_for: Vec<f32>,
    /// `[num_nodes]`: 1 where the node's instance is held (a hand touches it; body parts
    /// never are) at some step of its window, else 0 (see [`held_instances`]).
    pub held: Vec<f32>,
    /// `[num_nodes]`: 1 where the node's instance is held or touches a held object at some
    /// step of its window, else 0 (see [`near_held_instances`]).
    pub near_held: Vec<f32>,
    /// `[num_nodes]`: 1 where the node's instance touches a held object, not held itself, at
    /// some step of its window (see [`beside_held_instances`]).
    pub beside_held: Vec<f32>,
    /// `[num_nodes]`: 1 where the node's instance is missing from the window's step before
    /// and the node touches a held object, not held itself (see [`appears_beside_held`]).
    pub appears_beside_held: Vec<f32>,
    /// `[num_nodes]`: 1 where the node's instance is missing from the window's step after
    /// and the node touches a held object, not held itself (see [`vanishes_beside_held`]).
    pub vanishes_beside_held: Vec<f32>,
    /// `[num_nodes, BOX_FEATURES]`: the node's box against the acting hand's at its step
    /// (see [`box_geometry`]).
    pub box_geometry: Vec<f32>,
    /// `[num_nodes, BOX_FEATURES]`: the same boxes in quantities that stay put when the
    /// camera turns about its vertical axis or moves (see [`box_geometry_invariant`]).
    pub box_invariant: Vec<f32>,
    /// `[num_graphs]`: the action label, `-1` where unlabelled.
    pub y: Vec<i64>,
}

impl GraphTensors {
    /// Sources (first row of `edge_index`).
    pub fn sources(&self) -> &[i64] {
        &self.edge_index[..self.num_edges]
    }

    /// Targets (second row of `edge_index`).
    pub fn targets(&self) -> &[i64] {
        &self.edge_index[self.num_edges..]
    }
}

/// Featurises one graph: nodes in stored order, edges in `(source, target)` order.
pub fn featurize(graph: &SceneGraph, label: Option<ActionId>, schema: &Schema) -> GraphTensors {
    collate(&[(graph, label)], schema)
}

/// The order edges of `graph` take in the tensors: by (source, target).
fn edge_order(graph: &SceneGraph) -> Vec<usize> {
    let mut order: Vec<usize> = (0..graph.relations.len()).collect();
    order.sort_by_key(|&k| (graph.relations[k].source, graph.relations[k].target));
    order
}

/// Featurises and batches graphs; node indices in `edge_index` are offset per graph.
pub fn collate(graphs: &[(&SceneGraph, Option<ActionId>)], schema: &Schema) -> GraphTensors {
    let c = schema.objects.len();
    let r = schema.relations.len();
    let num_nodes: usize = graphs.iter().map(|(g, _)| g.objects.len()).sum();
    let num_edges: usize = graphs.iter().map(|(g, _)| g.relations.len()).sum();
    let mut t = GraphTensors {
        num_nodes,
        num_edges,
        num_graphs: graphs.len(),
        node_features: c,
        edge_features: r,
        x: vec![0.0; num_nodes * c],
        edge_index: vec![0; 2 * num_edges],
        edge_attr: vec![0.0; num_edges * r],
        batch: Vec::with_capacity(num_nodes),
        node_step: Vec::with_capacity(num_nodes),
        node_class: Vec::with_capacity(num_nodes),
        hand_contact: Vec::with_capacity(num_nodes),
        lifetime: Vec::with_capacity(2 * num_nodes),
        seen_for: vec![0.0; num_nodes * SEEN_FOR_BUCKETS],
        held: Vec::with_capacity(num_nodes),
        near_held: Vec::with_capacity(num_nodes),
        beside_held: Vec::with_capacity(num_nodes),
        appears_beside_held: Vec::with_capacity(num_nodes),
        vanishes_beside_held: Vec::with_capacity(num_nodes),
        box_geometry: Vec::with_capacity(num_nodes * BOX_FEATURES),
        box_invariant: Vec::with_capacity(num_nodes * BOX_FEATURES),
        y: Vec::with_capacity(graphs.len()),
    };
    let held_objects = HeldObjects::new(schema);
    let (mut node_offset, mut edge_offset) = (0usize, 0usize);
    for (graph_index, (g, label)) in graphs.iter().enumerate() {
        for (i, o) in g.objects.iter().enumerate() {
            let class = usize::from(o.class);
            if class < c {
                t.x[(node_offset + i) * c + class] = 1.0;
            }
            t.batch.push(graph_index as i64);
            t.node_step.push(i64::from(o.step));
            t.node_class.push(class as i64);
            t.seen_for[(node_offset + i) * SEEN_FOR_BUCKETS + seen_for_bucket(o.seen_for)] = 1.0;
        }
        t.hand_contact.extend(
            hand_contacts(g, schema)
                .into_iter()
                .map(|touched| if touched { 1.0f32 } else { 0.0 }),
        );
        // One pass over the contacts and the steps serves all four held-object columns.
        let as_float = |marked: bool| if marked { 1.0f32 } else { 0.0 };
        let (held, beside) = held_objects.held_and_beside(g);
        let near: Vec<bool> = held.iter().zip(&beside).map(|(h, b)| *h || *b).collect();
        t.held
            .extend(spread_over_instances(g, &held).into_iter().map(as_float));
        t.near_held
            .extend(spread_over_instances(g, &near).into_iter().map(as_float));
        t.beside_held
            .extend(spread_over_instances(g, &beside).into_iter().map(as_float));
        for ([appears, vanishes], beside) in lifetime_flags(g).into_iter().zip(beside) {
            t.lifetime.push(as_float(appears));
            t.lifetime.push(as_float(vanishes));
            t.appears_beside_held.push(as_float(appears && beside));
            t.vanishes_beside_held.push(as_float(vanishes && beside));
        }
        t.box_geometry
            .extend(box_geometry(g, schema).into_iter().flatten());
        t.box_invariant
            .extend(box_geometry_invariant(g, schema).into_iter().flatten());
        for (k, &e) in edge_order(g).iter().enumerate() {
            let rel = &g.relations[e];
            let edge = edge_offset + k;
            t.edge_index[edge] = (node_offset + rel.source) as i64;
            t.edge_index[num_edges + edge] = (node_offset + rel.target) as i64;
            for ty in rel.types.iter() {
                if usize::from(ty) < r {
                    t.edge_attr[edge * r + usize::from(ty)] = 1.0;
                }
            }
        }
        t.y.push(label.map_or(-1, i64::from));
        node_offset += g.objects.len();
        edge_offset += g.relations.len();
    }
    t
}

/// Buckets of [`seen_for_bucket`]: 0, 1, 2, 3, 4-7 or 8+ graphs since the instance came into
/// view, or in view since its sequence began.
pub const SEEN_FOR_BUCKETS: usize = 7;

/// The bucket of a node's `seen_for` (see [`SEEN_FOR_BUCKETS`]). The last bucket also holds
/// the instances nobody counted: nothing says they are new.
pub fn seen_for_bucket(seen_for: Option<u32>) -> usize {
    match seen_for {
        None | Some(SEEN_SINCE_START) => 6,
        Some(graphs @ 0..=3) => graphs as usize,
        Some(4..=7) => 4,
        Some(_) => 5,
    }
}

/// Columns of [`box_geometry`].
pub const BOX_FEATURES: usize = 10;

/// How much a box centre's motion is scaled: Bimacs's past box is 333 ms old, so hand
/// speeds of a few centimetres per frame come out near 1.
const MOTION_SCALE: f64 = 10.0;

/// The hand whose action is labelled: Bimacs's right hand (the left hand's scenes are
/// mirrored, so it too is the right hand there), otherwise the schema's first hand class.
pub fn acting_hand_class(schema: &Schema) -> Option<crate::schema::ClassId> {
    schema
        .objects
        .resolve("right hand")
        .ok()
        .and_then(|k| crate::schema::ClassId::try_from(k).ok())
        .or_else(|| hand_classes(schema).first().copied())
}

/// Per node of the window `graph`, where it has a 3D box: its centre minus the acting
/// hand's centre at the same step (3, metres; zeros when no acting hand is in view then),
/// its full extents (3, metres), its centre's motion since its past box (3, times
/// [`MOTION_SCALE`]; zeros without a past box), and 1 for "has a box"; all zeros for a
/// node without one (MANIAC). Non-finite values become zeros.
///
/// Why: approach, retreat, lift and place share their relations for most of a Bimacs
/// window and differ in where the hand moves (towards, away, up, down); the relation
/// generator's "getting close" / "moving apart" keep no direction and no size.
pub fn box_geometry(graph: &SceneGraph, schema: &Schema) -> Vec<[f32; BOX_FEATURES]> {
    box_rows(graph, schema, |o, b, hand| {
        let mut row = [0.0; BOX_FEATURES - 1];
        if let Some((hand, _)) = hand {
            for k in 0..3 {
                row[k] = b.center[k] - hand[k];
            }
        }
        for k in 0..3 {
            row[3 + k] = 2.0 * b.half_extents[k];
        }
        if let Some(past) = o.past_bbox {
            for k in 0..3 {
                row[6 + k] = MOTION_SCALE * (b.center[k] - past.center[k]);
            }
        }
        row
    })
}

/// The acting hand's centre at one step, with its past centre where it has a past box.
type HandCentres = ([f64; 3], Option<[f64; 3]>);

/// The acting hand's centres at each step of `graph` (the first hand where a step has two).
fn acting_hand_centres(
    graph: &SceneGraph,
    schema: &Schema,
) -> std::collections::HashMap<u32, HandCentres> {
    let acting = acting_hand_class(schema);
    let mut hand_at_step = std::collections::HashMap::new();
    for o in &graph.objects {
        if Some(o.class) == acting
            && let Some(b) = o.bbox
        {
            hand_at_step
                .entry(o.step)
                .or_insert((b.center, o.past_bbox.map(|p| p.center)));
        }
    }
    hand_at_step
}

/// One row per node of `graph`: all zeros for a node without a box; else the first
/// `BOX_FEATURES - 1` columns from `fill` (given the node, its box and the acting hand's
/// centres at its step, if in view) with non-finite values made 0, and 1 ("has a box").
fn box_rows(
    graph: &SceneGraph,
    schema: &Schema,
    fill: impl Fn(&SceneObject, &OrientedBox, Option<&HandCentres>) -> [f64; BOX_FEATURES - 1],
) -> Vec<[f32; BOX_FEATURES]> {
    let hand_at_step = acting_hand_centres(graph, schema);
    graph
        .objects
        .iter()
        .map(|o| {
            let mut row = [0.0f32; BOX_FEATURES];
            let Some(b) = o.bbox else { return row };
            let columns = fill(o, &b, hand_at_step.get(&o.step));
            for (cell, v) in row.iter_mut().zip(columns) {
                *cell = if v.is_finite() { v as f32 } else { 0.0 };
            }
            row[BOX_FEATURES - 1] = 1.0;
            row
        })
        .collect()
}

/// Which camera axis points down: y in the optical frames of the ZED recording and of ROS
/// cameras (the recording's "above" pairs differ by -0.24 m in y on average).
const DOWN_AXIS: usize = 1;

/// Per node of the window `graph`, where it has a 3D box, in quantities that do not change
/// when the camera turns about its vertical axis or stands elsewhere: its centre's distance
/// to the acting hand's centre, how fast that distance shrinks since the past boxes (times
/// [`MOTION_SCALE`]), its own speed and the hand's, its height above the hand and its
/// upward motion, its extents sorted from largest to smallest, and 1 for "has a box".
/// Columns that need a hand or past box read 0 without one; a node without a box is all
/// zeros; non-finite values become zeros.
///
/// Why: [`box_geometry`]'s camera-frame offsets let a model learn where one subject holds
/// the hand against the bowl; another subject stands elsewhere.
pub fn box_geometry_invariant(graph: &SceneGraph, schema: &Schema) -> Vec<[f32; BOX_FEATURES]> {
    let distance =
        |a: &[f64; 3], b: &[f64; 3]| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt();
    box_rows(graph, schema, |o, b, hand| {
        let mut row = [0.0; BOX_FEATURES - 1];
        if let Some((hand, hand_past)) = hand {
            row[0] = distance(&b.center, hand);
            row[4] = hand[DOWN_AXIS] - b.center[DOWN_AXIS];
            if let Some(hand_past) = hand_past {
                row[3] = MOTION_SCALE * distance(hand, hand_past);
                if let Some(past) = o.past_bbox {
                    let shrink = distance(&past.center, hand_past) - distance(&b.center, hand);
                    row[1] = MOTION_SCALE * shrink;
                }
            }
        }
        if let Some(past) = o.past_bbox {
            row[2] = MOTION_SCALE * distance(&b.center, &past.center);
            row[5] = MOTION_SCALE * (past.center[DOWN_AXIS] - b.center[DOWN_AXIS]);
        }
        let mut extents = b.half_extents.map(|h| 2.0 * h);
        extents.sort_by(|x, y| y.total_cmp(x));
        row[6..9].copy_from_slice(&extents);
        row
    })
}

/// Per node of the window `graph`: `[appears, vanishes]`, whether its instance is absent
/// from the step before / after it. The window's first step has no step before and its
/// last no step after, so there both stay false.
///
/// Why: an object covered in hiding leaves the scene graph, one uncovered enters it, while
/// put on top and take down keep every object in view; the class-free structure of these
/// actions is otherwise the same.
pub fn lifetime_flags(graph: &SceneGraph) -> Vec<[bool; 2]> {
    let last_step = graph.frames.len().saturating_sub(1) as u32;
    let present: std::collections::HashSet<(&str, u32)> = graph
        .objects
        .iter()
        .map(|o| (o.instance.as_str(), o.step))
        .collect();
    graph
        .objects
        .iter()
        .map(|o| {
            let instance = o.instance.as_str();
            let appears = o.step > 0 && !present.contains(&(instance, o.step - 1));
            let vanishes = o.step < last_step && !present.contains(&(instance, o.step + 1));
            [appears, vanishes]
        })
        .collect()
}

/// Per object of `graph`: whether it is an object the hand manipulates, i.e. not itself a
/// hand and in contact with a hand (a class whose name contains "hand") through a contact
/// relation ("touching" in MANIAC, "contact" in Bimacs). Temporal edges join one instance
/// across steps, so a contact always lies inside one step's graph.
///
/// Why: an action is about what the hand handles; take down (the hand lifts the cup off
/// the box) and uncover (the hand lifts the bowl off the apple) share every contact and
/// differ in which object the hand holds.
pub fn hand_contacts(graph: &SceneGraph, schema: &Schema) -> Vec<bool> {
    let hands = hand_classes(schema);
    let is_hand: Vec<bool> = graph
        .objects
        .iter()
        .map(|o| hands.contains(&o.class))
        .collect();
    let contact = contact_relations(schema);
    let mut touched = vec![false; graph.objects.len()];
    for relation in &graph.relations {
        if !contact.iter().any(|&c| relation.types.contains(c)) {
            continue;
        }
        let (a, b) = (relation.source, relation.target);
        if is_hand[a] && !is_hand[b] {
            touched[b] = true;
        }
        if is_hand[b] && !is_hand[a] {
            touched[a] = true;
        }
    }
    touched
}

/// Per node of the window `graph`: whether its instance, at some step of the window, is an
/// object a hand touches. Body parts (hands, and MANIAC's "Arm" and "Body") never are.
pub fn held_instances(graph: &SceneGraph, schema: &Schema) -> Vec<bool> {
    spread_over_instances(graph, &HeldObjects::new(schema).held_and_beside(graph).0)
}

/// Per node of the window `graph`: whether its instance, at some step of the window, is an
/// object a hand touches or an object in contact with one. Body parts (hands, and MANIAC's
/// "Arm" and "Body") never are: an arm touches the hand whenever it is in view.
///
/// Why: what tells take down from uncover is how long the object the held one is lifted
/// off has been in view. MANIAC's segments also come into view elsewhere when they flicker
/// (a new apple segment on the far side of a take down), and arms come into view in every
/// action, so the time in view of every node says "new object" in both actions; restricted
/// to these nodes it speaks of the lifted pair only.
pub fn near_held_instances(graph: &SceneGraph, schema: &Schema) -> Vec<bool> {
    let (held, beside) = HeldObjects::new(schema).held_and_beside(graph);
    let near: Vec<bool> = held.iter().zip(&beside).map(|(h, b)| *h || *b).collect();
    spread_over_instances(graph, &near)
}

/// Per node of the window `graph`: whether its instance, at some step of the window, is in
/// contact with an object a hand touches while not touched by a hand itself (the objects of
/// [`near_held_instances`] less the held ones).
///
/// Why: in uncover the lifted cover stood in view from the start and the object under it is
/// new; a held object that is new is mostly a flickering segment of what the hand holds
/// (the covering bowl of a hiding), so its count speaks of no action.
pub fn beside_held_instances(graph: &SceneGraph, schema: &Schema) -> Vec<bool> {
    spread_over_instances(graph, &HeldObjects::new(schema).held_and_beside(graph).1)
}

/// Per node of the window `graph`: whether it came into view at its step (its instance is
/// missing from the window's step before, see [`lifetime_flags`]) touching an object a hand
/// touches, while not touched by a hand itself. Reads the window only.
///
/// Why: an uncover's lift shows the object under the cover as a new segment still touching
/// the lifted cover; a take down lifts an object off one that stood in view all along.
/// Over MANIAC's training and validation keyframes this happens in 12 of the 13 uncover
/// demonstrations, 1 of 13 take down and no hiding, pushing or put on top.
pub fn appears_beside_held(graph: &SceneGraph, schema: &Schema) -> Vec<bool> {
    lifetime_flags_beside_held(graph, schema)
        .iter()
        .map(|[appears, _]| *appears)
        .collect()
}

/// Per node of the window `graph`: whether it goes out of view after its step (its instance
/// is missing from the window's step after, see [`lifetime_flags`]) while touching an object
/// a hand touches, not touched by a hand itself. Reads the window only; the mirror of
/// [`appears_beside_held`].
///
/// Why: a hiding brings the cover down over the object, which touches the held cover in
/// its last keyframe in view. Over MANIAC's training and validation keyframes this happens
/// in all 13 hiding demonstrations, 1 of 13 take down and no pushing, put on top or
/// uncover, the actions hiding is confused with.
pub fn vanishes_beside_held(graph: &SceneGraph, schema: &Schema) -> Vec<bool> {
    lifetime_flags_beside_held(graph, schema)
        .iter()
        .map(|[_, vanishes]| *vanishes)
        .collect()
}

/// Per node: [`lifetime_flags`] (appears, vanishes), kept only where the node touches a held
/// object, not held itself.
fn lifetime_flags_beside_held(graph: &SceneGraph, schema: &Schema) -> Vec<[bool; 2]> {
    let beside = HeldObjects::new(schema).held_and_beside(graph).1;
    lifetime_flags(graph)
        .into_iter()
        .zip(beside)
        .map(|(flags, beside)| flags.map(|flag| flag && beside))
        .collect()
}

/// The classes and relations that decide which objects are held, resolved once per schema
/// (name lookups would otherwise run for every graph of a batch).
struct HeldObjects {
    hands: Vec<crate::schema::ClassId>,
    /// Hands and MANIAC's "Arm" and "Body".
    body_parts: Vec<crate::schema::ClassId>,
    contact: Vec<RelationId>,
}

impl HeldObjects {
    fn new(schema: &Schema) -> Self {
        let hands = hand_classes(schema);
        let mut body_parts = hands.clone();
        body_parts.extend(
            ["Arm", "Body"]
                .iter()
                .filter_map(|name| schema.class_id(name).ok()),
        );
        Self {
            hands,
            body_parts,
            contact: contact_relations(schema),
        }
    }

    /// Per node: (an object a hand touches, an object in contact with one that is not
    /// itself touched by a hand); body parts are neither.
    fn held_and_beside(&self, graph: &SceneGraph) -> (Vec<bool>, Vec<bool>) {
        let is_body: Vec<bool> = graph
            .objects
            .iter()
            .map(|o| self.body_parts.contains(&o.class))
            .collect();
        let contacts: Vec<(usize, usize)> = graph
            .relations
            .iter()
            .filter(|r| self.contact.iter().any(|&c| r.types.contains(c)))
            .map(|r| (r.source, r.target))
            .collect();
        let is_hand = |k: usize| self.hands.contains(&graph.objects[k].class);
        let mut held = vec![false; graph.objects.len()];
        for &(a, b) in &contacts {
            if is_hand(a) && !is_body[b] {
                held[b] = true;
            }
            if is_hand(b) && !is_body[a] {
                held[a] = true;
            }
        }
        let mut beside = vec![false; graph.objects.len()];
        for &(a, b) in &contacts {
            if held[a] && !is_body[b] && !held[b] {
                beside[b] = true;
            }
            if held[b] && !is_body[a] && !held[a] {
                beside[a] = true;
            }
        }
        (held, beside)
    }
}

/// Per node: whether any node of its instance is marked in `marked`. The marked instances
/// are few (the held pair), so a list beats hashing every node's name (this runs in every
/// inference's collate).
fn spread_over_instances(graph: &SceneGraph, marked: &[bool]) -> Vec<bool> {
    let mut instances: Vec<&str> = Vec::new();
    for (o, _) in graph.objects.iter().zip(marked).filter(|&(_, &m)| m) {
        if !instances.contains(&o.instance.as_str()) {
            instances.push(o.instance.as_str());
        }
    }
    graph
        .objects
        .iter()
        .map(|o| instances.contains(&o.instance.as_str()))
        .collect()
}

/// `window` without the objects that take no part: an instance that is not a hand and is
/// in contact with nothing in any step of the window is removed from every step, with its
/// edges (temporal ones included). Where nothing would be left (no hand, no contact), the
/// window is returned as it is.
///
/// Why: MANIAC scenes hold bystanders (objects on the table the action never touches) and
/// a network that sees them learns which object sets go with which action; scenes with
/// other bystanders (new test demonstrations, our synthetic scenes) then mislead it.
pub fn involved_objects(window: &SceneGraph, schema: &Schema) -> SceneGraph {
    keep_instances(window, &involved_instances(window, schema))
}

/// The instances of `window` that take part in it: the hands and every instance in
/// contact with something in any step (what [`involved_objects`] keeps).
pub fn involved_instances<'a>(
    window: &'a SceneGraph,
    schema: &Schema,
) -> std::collections::HashSet<&'a str> {
    involved_instances_of(window, &hand_classes(schema), &contact_relations(schema))
}

/// [`involved_instances`] with the hand classes and contact relations already resolved
/// (for callers that judge many windows against one schema).
pub fn involved_instances_of<'a>(
    window: &'a SceneGraph,
    hands: &[crate::schema::ClassId],
    contact: &[RelationId],
) -> std::collections::HashSet<&'a str> {
    let mut involved = hand_instances(window, hands);
    for relation in &window.relations {
        if contact.iter().any(|&c| relation.types.contains(c)) {
            involved.insert(window.objects[relation.source].instance.as_str());
            involved.insert(window.objects[relation.target].instance.as_str());
        }
    }
    involved
}

/// `window` with only the objects a chain of contacts joins to a hand, in any of its
/// steps (the hand, what it touches, what that touches, ...); the others leave every step
/// with their edges. Without a hand the window is returned as it is.
///
/// Why: with detections from networks, a false contact between two bystanders (a cup
/// seen on the plate) makes both "involved" under [`involved_objects`]; a contact the
/// hand's chain does not reach says nothing about what the hand does.
pub fn hand_connected_objects(window: &SceneGraph, schema: &Schema) -> SceneGraph {
    let hands = hand_classes(schema);
    let contact = contact_relations(schema);
    let mut reached = hand_instances(window, &hands);
    if reached.is_empty() {
        return window.clone();
    }
    let contacts: Vec<(&str, &str)> = window
        .relations
        .iter()
        .filter(|r| contact.iter().any(|&c| r.types.contains(c)))
        .map(|r| {
            (
                window.objects[r.source].instance.as_str(),
                window.objects[r.target].instance.as_str(),
            )
        })
        .collect();
    // Grow the set until no contact adds an instance (instances join the steps).
    loop {
        let before = reached.len();
        for &(a, b) in &contacts {
            if reached.contains(a) {
                reached.insert(b);
            }
            if reached.contains(b) {
                reached.insert(a);
            }
        }
        if reached.len() == before {
            break;
        }
    }
    keep_instances(window, &reached)
}

/// The instances of `window` whose class is one of `hands`.
fn hand_instances<'a>(
    window: &'a SceneGraph,
    hands: &[crate::schema::ClassId],
) -> std::collections::HashSet<&'a str> {
    window
        .objects
        .iter()
        .filter(|o| hands.contains(&o.class))
        .map(|o| o.instance.as_str())
        .collect()
}

/// `window` with only the objects whose instance is in `kept_instances` (all of them, or
/// none left: the window as it is).
pub(crate) fn keep_instances(
    window: &SceneGraph,
    involved: &std::collections::HashSet<&str>,
) -> SceneGraph {
    let kept: Vec<usize> = (0..window.objects.len())
        .filter(|&i| involved.contains(window.objects[i].instance.as_str()))
        .collect();
    if kept.is_empty() || kept.len() == window.objects.len() {
        return window.clone();
    }
    let mut new_index = vec![usize::MAX; window.objects.len()];
    for (new, &old) in kept.iter().enumerate() {
        new_index[old] = new;
    }
    let mut pruned = SceneGraph {
        sequence: window.sequence.clone(),
        frames: window.frames.clone(),
        objects: kept.iter().map(|&i| window.objects[i].clone()).collect(),
        relations: Vec::new(),
    };
    // Relations stay sorted by (source, target): the map keeps the objects' order.
    pruned.relations = window
        .relations
        .iter()
        .filter(|r| new_index[r.source] != usize::MAX && new_index[r.target] != usize::MAX)
        .map(|r| crate::graph::Relation {
            source: new_index[r.source],
            target: new_index[r.target],
            types: r.types,
        })
        .collect();
    pruned
}

/// The object classes that are hands (their names contain "hand").
pub fn hand_classes(schema: &Schema) -> Vec<crate::schema::ClassId> {
    schema
        .objects
        .names()
        .iter()
        .enumerate()
        .filter(|(_, name)| name.to_lowercase().contains("hand"))
        .filter_map(|(k, _)| crate::schema::ClassId::try_from(k).ok())
        .collect()
}

/// The relations that mean contact ("touching" in MANIAC, "contact" in Bimacs).
pub fn contact_relations(schema: &Schema) -> Vec<RelationId> {
    ["touching", "contact"]
        .iter()
        .filter_map(|name| schema.relation_id(name).ok())
        .collect()
}

/// Per edge of a window graph (in [`collate`]'s edge order), the same instance pair's
/// spatial relations one step earlier in the window: `num_relations` columns (multi-hot, the
/// temporal relation never set) and one more set when the pair had no edge then (one of the
/// two absent, or not related). Rows of temporal edges and of step-0 edges are all zero
/// (nothing earlier in the window). `[num_edges, num_relations + 1]`, row-major.
///
/// Why: a keyframe window is a semantic event chain; whether a contact began or ended is
/// what tells put on top from take down, and one step of messages cannot compare a pair's
/// relation with its own earlier relation.
pub fn previous_relation_columns(
    graph: &SceneGraph,
    temporal: RelationId,
    num_relations: usize,
) -> Vec<f32> {
    // Dense look-up tables, not hash maps or sorted tables: the predictor builds these for
    // every window (a dozen instances, four steps), and the searches were an eighth of its
    // time per window. Instances and steps are numbered in order of appearance, so each
    // table has at most nodes x nodes entries whatever the step values are.
    let mut instances: Vec<&str> = Vec::new();
    let mut steps: Vec<u32> = Vec::new();
    let numbered: Vec<(usize, usize)> = graph
        .objects
        .iter()
        .map(|o| {
            let instance = match instances.iter().position(|&i| i == o.instance) {
                Some(k) => k,
                None => {
                    instances.push(&o.instance);
                    instances.len() - 1
                }
            };
            let step = match steps.iter().position(|&s| s == o.step) {
                Some(k) => k,
                None => {
                    steps.push(o.step);
                    steps.len() - 1
                }
            };
            (instance, step)
        })
        .collect();
    // (instance, step) -> node; of two nodes with one key the later one counts.
    let mut node_at = vec![None; instances.len() * steps.len()];
    for (i, &(instance, step)) in numbered.iter().enumerate() {
        node_at[instance * steps.len() + step] = Some(i);
    }
    let node_at = |instance: usize, step: u32| {
        let step = steps.iter().position(|&s| s == step)?;
        node_at[instance * steps.len() + step]
    };
    // (source node, target node) -> spatial relation types, the later one as above.
    let n = graph.objects.len();
    let mut relation_of = vec![None; n * n];
    for r in graph
        .relations
        .iter()
        .filter(|r| is_spatial(r.types, temporal))
    {
        if r.source < n && r.target < n {
            relation_of[r.source * n + r.target] = Some(r.types);
        }
    }
    previous_relation_columns_from(graph, temporal, num_relations, |source, target, before| {
        node_at(numbered[source].0, before)
            .zip(node_at(numbered[target].0, before))
            .and_then(|(a, b)| relation_of[a * n + b])
    })
}

/// Whether `types` holds a relation other than the temporal one.
fn is_spatial(types: crate::graph::RelationSet, temporal: RelationId) -> bool {
    !types.without(temporal).is_empty()
}

/// The columns of [`previous_relation_columns`], given `earlier(source node, target node,
/// step)`: the spatial relations between the two nodes' instances at that step, `None` when
/// either is absent then or they were not related.
fn previous_relation_columns_from(
    graph: &SceneGraph,
    temporal: RelationId,
    num_relations: usize,
    earlier: impl Fn(usize, usize, u32) -> Option<crate::graph::RelationSet>,
) -> Vec<f32> {
    let width = num_relations + 1;
    let order = edge_order(graph);
    let mut columns = vec![0.0f32; order.len() * width];
    for (row, &k) in order.iter().enumerate() {
        let relation = &graph.relations[k];
        let (source, target) = (
            &graph.objects[relation.source],
            &graph.objects[relation.target],
        );
        if !is_spatial(relation.types, temporal) || source.step != target.step || source.step == 0 {
            continue;
        }
        let out = &mut columns[row * width..(row + 1) * width];
        match earlier(relation.source, relation.target, source.step - 1) {
            Some(types) => {
                for t in types.iter().filter(|&t| t != temporal) {
                    if usize::from(t) < num_relations {
                        out[usize::from(t)] = 1.0;
                    }
                }
            }
            None => out[num_relations] = 1.0,
        }
    }
    columns
}

/// `t` with [`previous_relation_columns`] appended to every edge's features (`graphs` are
/// the windows `t` was collated from, in order).
pub fn with_previous_relations(
    t: &GraphTensors,
    graphs: &[&SceneGraph],
    temporal: RelationId,
) -> GraphTensors {
    let r = t.edge_features;
    let width = r + 1;
    let mut edge_attr = Vec::with_capacity(t.num_edges * (r + width));
    let mut edge = 0usize;
    for g in graphs {
        let previous = previous_relation_columns(g, temporal, r);
        for (k, extra) in previous.chunks(width).enumerate() {
            let row = edge + k;
            edge_attr.extend_from_slice(&t.edge_attr[row * r..(row + 1) * r]);
            edge_attr.extend_from_slice(extra);
        }
        edge += g.relations.len();
    }
    GraphTensors {
        edge_features: r + width,
        edge_attr,
        ..t.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::{RelationSet, SceneObject};
    use crate::test_support::maniac_scene;

    /// MANIAC's relation name for a pair that touches or not.
    fn touching_if(touches: bool) -> &'static str {
        if touches { "touching" } else { "noconnection" }
    }

    /// A Bimacs object of class `name` at `step`, its box spanning `now` (min, max) and, where
    /// given, its past box spanning `past`.
    fn boxed_bimacs_object(
        schema: &Schema,
        (instance, name, step): (&str, &str, u32),
        now: ([f64; 3], [f64; 3]),
        past: Option<([f64; 3], [f64; 3])>,
    ) -> SceneObject {
        use crate::graph::OrientedBox;
        let mut o = SceneObject::new(instance, schema.class_id(name).expect("class"));
        o.step = step;
        o.bbox = Some(OrientedBox::from_min_max(now.0, now.1));
        o.past_bbox = past.map(|(min, max)| OrientedBox::from_min_max(min, max));
        o
    }

    #[test]
    fn featurises_one_hot_nodes_and_multi_hot_edges() {
        let schema = Schema::bimacs().expect("schema");
        let mut g = SceneGraph::new("t", 0);
        g.objects.push(SceneObject::new("bowl_1", 0));
        g.objects.push(SceneObject::new("right hand_1", 15));
        g.add_relation(1, 0, RelationSet::single(1).with(14));
        g.add_relation(0, 1, RelationSet::single(2));
        let t = featurize(&g, Some(5), &schema);
        assert_eq!((t.num_nodes, t.num_edges, t.num_graphs), (2, 2, 1));
        assert_eq!(t.x[0], 1.0);
        assert_eq!(t.x[16 + 15], 1.0);
        assert_eq!(t.x.iter().sum::<f32>(), 2.0);
        assert_eq!(t.edge_index, vec![0, 1, 1, 0]);
        assert_eq!(t.edge_attr[2], 1.0);
        assert_eq!(t.edge_attr[16 + 1] + t.edge_attr[16 + 14], 2.0);
        assert_eq!(t.edge_attr.iter().sum::<f32>(), 3.0);
        assert_eq!(t.y, vec![5]);
        assert_eq!(t.node_class, vec![0, 15]);
    }

    #[test]
    fn hand_contacts_mark_the_objects_a_hand_touches() {
        let schema = Schema::maniac().expect("schema");
        // The hand holds the cup, the cup stands on the box, the bowl is near the hand.
        let g = maniac_scene(
            &schema,
            &[
                ("hand", "Hand"),
                ("cup", "Cup"),
                ("box", "Box"),
                ("bowl", "Bowl"),
            ],
            &[
                (0, 1, "touching"),
                (1, 2, "touching"),
                (0, 3, "noconnection"),
            ],
        );
        assert_eq!(hand_contacts(&g, &schema), vec![false, true, false, false]);
        let t = featurize(&g, None, &schema);
        assert_eq!(t.hand_contact, vec![0.0, 1.0, 0.0, 0.0]);
        // Bimacs: "right hand" in "contact" with the bowl.
        let bimacs = Schema::bimacs().expect("schema");
        let mut b = SceneGraph::new("t", 0);
        b.objects.push(SceneObject::new("bowl_1", 0));
        b.objects.push(SceneObject::new("right hand_1", 15));
        b.add_relation(
            1,
            0,
            RelationSet::single(bimacs.relation_id("contact").expect("contact")),
        );
        assert_eq!(hand_contacts(&b, &bimacs), vec![true, false]);
    }

    #[test]
    fn near_held_and_beside_held_mark_the_lifted_pair_at_every_step() {
        use crate::window::concat_window;
        let schema = Schema::maniac().expect("schema");
        // Step 0: the hand holds the cup, the cup stands on the box, the apple lies on the
        // plate. Step 1: the cup is lifted off; the box touches nothing.
        let step = |cup_on_box: bool| {
            let cup_box = touching_if(cup_on_box);
            maniac_scene(
                &schema,
                &[
                    ("hand", "Hand"),
                    ("cup", "Cup"),
                    ("box", "Box"),
                    ("apple", "Apple"),
                    ("plate", "Plate"),
                    ("arm", "Arm"),
                ],
                &[
                    (0, 1, "touching"),
                    (1, 2, cup_box),
                    (3, 4, "touching"),
                    (5, 0, "touching"),
                    (5, 1, "touching"),
                ],
            )
        };
        let (on, off) = (step(true), step(false));
        // The arm touches the hand and the cup, and is a body part: never marked.
        assert_eq!(
            near_held_instances(&on, &schema),
            vec![false, true, true, false, false, false]
        );
        assert_eq!(
            near_held_instances(&off, &schema),
            vec![false, true, false, false, false, false]
        );
        // In a window the box counts at both steps: it touched the held cup in one.
        let window = concat_window(&[&on, &off], schema.temporal_relation);
        let marked: Vec<(u32, &str)> = window
            .objects
            .iter()
            .zip(near_held_instances(&window, &schema))
            .filter(|&(_, near)| near)
            .map(|(o, _)| (o.step, o.instance.as_str()))
            .collect();
        assert_eq!(marked, vec![(0, "cup"), (0, "box"), (1, "cup"), (1, "box")]);
        // Beside the held cup: the box only.
        assert_eq!(
            beside_held_instances(&window, &schema),
            window
                .objects
                .iter()
                .map(|o| o.instance == "box")
                .collect::<Vec<_>>()
        );
        // Held: the cup at both steps, not the arm that also touches the hand.
        let held: Vec<bool> = window.objects.iter().map(|o| o.instance == "cup").collect();
        assert_eq!(held_instances(&window, &schema), held);
        let t = collate(&[(&window, None)], &schema);
        let as_float = |marked: &bool| if *marked { 1.0f32 } else { 0.0 };
        assert_eq!(t.held, held.iter().map(as_float).collect::<Vec<_>>());
        assert_eq!(t.near_held.iter().sum::<f32>(), 4.0);
        assert_eq!(t.near_held.len(), t.num_nodes);
        assert_eq!(t.beside_held.iter().sum::<f32>(), 2.0);
        // Nothing came into view: no node appears beside the held cup.
        assert_eq!(t.appears_beside_held.iter().sum::<f32>(), 0.0);
    }

    #[test]
    fn an_object_appearing_under_a_lifted_cover_appears_beside_held() {
        use crate::window::concat_window;
        let schema = Schema::maniac().expect("schema");
        // Step 0: the hand holds the bowl, nothing under it in view. Step 1: the apple comes
        // into view touching the bowl, and so does a plate far from the hand.
        let covered = maniac_scene(
            &schema,
            &[("hand", "Hand"), ("bowl", "Bowl")],
            &[(0, 1, "touching")],
        );
        let lifted = maniac_scene(
            &schema,
            &[
                ("hand", "Hand"),
                ("bowl", "Bowl"),
                ("apple", "Apple"),
                ("plate", "Plate"),
            ],
            &[
                (0, 1, "touching"),
                (1, 2, "touching"),
                (0, 3, "noconnection"),
            ],
        );
        let window = concat_window(&[&covered, &lifted], schema.temporal_relation);
        let flagged: Vec<(u32, &str)> = window
            .objects
            .iter()
            .zip(appears_beside_held(&window, &schema))
            .filter(|&(_, flag)| flag)
            .map(|(o, _)| (o.step, o.instance.as_str()))
            .collect();
        assert_eq!(flagged, vec![(1, "apple")]);
        let t = collate(&[(&window, None)], &schema);
        let as_float: Vec<f32> = appears_beside_held(&window, &schema)
            .into_iter()
            .map(|flag| if flag { 1.0 } else { 0.0 })
            .collect();
        assert_eq!(t.appears_beside_held, as_float);
        // A window that starts at the lift cannot tell the apple is new.
        let alone = concat_window(&[&lifted], schema.temporal_relation);
        assert!(appears_beside_held(&alone, &schema).iter().all(|f| !f));
        // Nothing goes out of view beside the bowl: the plate is far from the hand.
        assert!(vanishes_beside_held(&window, &schema).iter().all(|f| !f));
    }

    #[test]
    fn box_geometry_is_taken_against_the_acting_hand_of_the_same_step() {
        let schema = Schema::bimacs().expect("schema");
        let boxed = |object, now, past| boxed_bimacs_object(&schema, object, now, past);
        let mut g = SceneGraph::new("t", 0);
        // Step 0: the right hand at (0.1, 0, 1) and a cup 0.2 m to its right, moved 5 mm
        // since its past box; the left hand is no reference.
        let cup_box = ([0.25, -0.1, 0.9], [0.35, 0.1, 1.0]);
        g.objects.extend([
            boxed(
                ("right hand_1", "right hand", 0),
                ([0.05, -0.05, 0.95], [0.15, 0.05, 1.05]),
                None,
            ),
            boxed(
                ("cup_1", "cup", 0),
                cup_box,
                Some(([0.245, -0.1, 0.9], [0.345, 0.1, 1.0])),
            ),
            boxed(
                ("left hand_1", "left hand", 0),
                ([-0.5, 0.0, 1.0], [-0.4, 0.1, 1.1]),
                None,
            ),
            // Step 1: the cup again with no hand in view, and an object without a box.
            boxed(("cup_1", "cup", 1), cup_box, None),
        ]);
        let mut unboxed = SceneObject::new("bowl_1", schema.class_id("bowl").expect("class"));
        unboxed.step = 1;
        g.objects.push(unboxed);
        let rows = box_geometry(&g, &schema);
        let close = |got: &[f32], want: &[f32]| {
            assert_eq!(got.len(), want.len());
            for (a, b) in got.iter().zip(want) {
                assert!((a - b).abs() < 1e-6, "{got:?} != {want:?}");
            }
        };
        close(
            &rows[0],
            &[0.0, 0.0, 0.0, 0.1, 0.1, 0.1, 0.0, 0.0, 0.0, 1.0],
        );
        close(
            &rows[1],
            &[0.2, 0.0, -0.05, 0.1, 0.2, 0.1, 0.05, 0.0, 0.0, 1.0],
        );
        close(
            &rows[2],
            &[-0.55, 0.05, 0.05, 0.1, 0.1, 0.1, 0.0, 0.0, 0.0, 1.0],
        );
        close(
            &rows[3],
            &[0.0, 0.0, 0.0, 0.1, 0.2, 0.1, 0.0, 0.0, 0.0, 1.0],
        );
        close(&rows[4], &[0.0; BOX_FEATURES]);
        // The collated rows are these, in node order.
        let t = featurize(&g, None, &schema);
        assert_eq!(t.box_geometry.len(), 5 * BOX_FEATURES);
        close(&t.box_geometry[BOX_FEATURES..2 * BOX_FEATURES], &rows[1]);
        // A MANIAC scene has no boxes: every row is zero.
        let maniac = Schema::maniac().expect("schema");
        let scene = maniac_scene(
            &maniac,
            &[("hand", "Hand"), ("cup", "Cup")],
            &[(0, 1, "touching")],
        );
        assert!(
            box_geometry(&scene, &maniac)
                .iter()
                .flatten()
                .all(|v| *v == 0.0)
        );
    }

    #[test]
    fn invariant_box_rows_are_distances_speeds_and_heights_against_the_acting_hand() {
        use crate::graph::OrientedBox;
        let schema = Schema::bimacs().expect("schema");
        let boxed = |object, now, past| boxed_bimacs_object(&schema, object, now, past);
        let mut g = SceneGraph::new("t", 0);
        // The right hand at (0.1, 0, 1), 2 cm lower (y points down) at its past box; a cup
        // at (0.3, -0.05, 0.95), 5 mm further left at its past box; the left hand is no
        // reference; a bowl without a past box.
        g.objects.extend([
            boxed(
                ("right hand_1", "right hand", 0),
                ([0.05, -0.05, 0.95], [0.15, 0.05, 1.05]),
                Some(([0.05, -0.03, 0.95], [0.15, 0.07, 1.05])),
            ),
            boxed(
                ("cup_1", "cup", 0),
                ([0.25, -0.15, 0.9], [0.35, 0.05, 1.0]),
                Some(([0.245, -0.15, 0.9], [0.345, 0.05, 1.0])),
            ),
            boxed(
                ("left hand_1", "left hand", 0),
                ([-0.5, 0.0, 1.0], [-0.4, 0.1, 1.1]),
                None,
            ),
            boxed(
                ("bowl_1", "bowl", 0),
                ([0.0, 0.1, 0.7], [0.3, 0.2, 0.9]),
                None,
            ),
            SceneObject::new("whisk_1", schema.class_id("whisk").expect("class")),
        ]);
        let rows = box_geometry_invariant(&g, &schema);
        let close = |got: &[f32], want: &[f64]| {
            assert_eq!(got.len(), want.len());
            for (a, b) in got.iter().zip(want) {
                assert!((f64::from(*a) - b).abs() < 1e-6, "{got:?} != {want:?}");
            }
        };
        // The hand: no distance to itself, its own speed 10 x 0.02 m, 2 cm upwards.
        close(
            &rows[0],
            &[0.0, 0.0, 0.2, 0.2, 0.0, 0.2, 0.1, 0.1, 0.1, 1.0],
        );
        // The cup: 0.2, -0.05, -0.05 from the hand now, 0.195, -0.07, -0.05 before.
        let now = (0.2f64 * 0.2 + 0.05 * 0.05 + 0.05 * 0.05).sqrt();
        let before = (0.195f64 * 0.195 + 0.07 * 0.07 + 0.05 * 0.05).sqrt();
        close(
            &rows[1],
            &[
                now,
                10.0 * (before - now),
                0.05,
                0.2,
                0.05,
                0.0,
                0.2,
                0.1,
                0.1,
                1.0,
            ],
        );
        // The left hand's distance is to the right hand; it has no past box.
        let left = (0.55f64 * 0.55 + 0.05 * 0.05 + 0.05 * 0.05).sqrt();
        close(
            &rows[2],
            &[left, 0.0, 0.0, 0.2, -0.05, 0.0, 0.1, 0.1, 0.1, 1.0],
        );
        let bowl = (0.05f64 * 0.05 + 0.15 * 0.15 + 0.2 * 0.2).sqrt();
        close(
            &rows[3],
            &[bowl, 0.0, 0.0, 0.2, -0.15, 0.0, 0.3, 0.2, 0.1, 1.0],
        );
        close(&rows[4], &[0.0; BOX_FEATURES]);
        // Turning the camera a quarter about its vertical axis and moving it leaves every
        // row as it was (the extents swap x and z, sorted they do not change).
        let turned = |b: OrientedBox| {
            let [x, y, z] = b.center;
            let [hx, hy, hz] = b.half_extents;
            OrientedBox {
                center: [z + 1.0, y - 0.3, -x + 0.5],
                half_extents: [hz, hy, hx],
                rotation: b.rotation,
            }
        };
        let mut moved = g.clone();
        for o in &mut moved.objects {
            o.bbox = o.bbox.map(turned);
            o.past_bbox = o.past_bbox.map(turned);
        }
        for (a, b) in box_geometry_invariant(&moved, &schema).iter().zip(&rows) {
            close(a, &b.map(f64::from));
        }
        // The collated rows are these, in node order.
        let t = featurize(&g, None, &schema);
        assert_eq!(t.box_invariant.len(), 5 * BOX_FEATURES);
        close(
            &t.box_invariant[BOX_FEATURES..2 * BOX_FEATURES],
            &rows[1].map(f64::from),
        );
    }

    #[test]
    fn an_object_going_under_a_lowered_cover_vanishes_beside_held() {
        use crate::window::concat_window;
        let schema = Schema::maniac().expect("schema");
        // Step 0: the held bowl touches the ball, and a plate far from the hand stands in
        // view. Step 1: the bowl covers the ball (out of view), the plate is gone too.
        // Step 2: the hand lets go of the bowl.
        let lowering = maniac_scene(
            &schema,
            &[
                ("hand", "Hand"),
                ("bowl", "Bowl"),
                ("ball", "Ball"),
                ("plate", "Plate"),
            ],
            &[
                (0, 1, "touching"),
                (1, 2, "touching"),
                (0, 3, "noconnection"),
            ],
        );
        let covered = maniac_scene(
            &schema,
            &[("hand", "Hand"), ("bowl", "Bowl")],
            &[(0, 1, "touching")],
        );
        let released = maniac_scene(
            &schema,
            &[("hand", "Hand"), ("bowl", "Bowl")],
            &[(0, 1, "noconnection")],
        );
        let window = concat_window(&[&lowering, &covered, &released], schema.temporal_relation);
        let flagged: Vec<(u32, &str)> = window
            .objects
            .iter()
            .zip(vanishes_beside_held(&window, &schema))
            .filter(|&(_, flag)| flag)
            .map(|(o, _)| (o.step, o.instance.as_str()))
            .collect();
        assert_eq!(flagged, vec![(0, "ball")]);
        let t = collate(&[(&window, None)], &schema);
        let as_float: Vec<f32> = vanishes_beside_held(&window, &schema)
            .into_iter()
            .map(|flag| if flag { 1.0 } else { 0.0 })
            .collect();
        assert_eq!(t.vanishes_beside_held, as_float);
        assert_eq!(t.vanishes_beside_held.iter().sum::<f32>(), 1.0);
        // A window that ends at the lowering cannot tell the ball goes.
        let alone = concat_window(&[&lowering], schema.temporal_relation);
        assert!(vanishes_beside_held(&alone, &schema).iter().all(|f| !f));
        // Nor does anything appear beside the bowl in it.
        assert!(appears_beside_held(&window, &schema).iter().all(|f| !f));
    }

    #[test]
    fn uninvolved_objects_leave_the_window_with_their_edges() {
        use crate::window::concat_window;
        let schema = Schema::maniac().expect("schema");
        let class = |name: &str| schema.class_id(name).expect("class");
        let none = schema.relation_id("noconnection").expect("noconnection");
        // Step 0: hand, cup, box, ball, nothing touches; step 1: the cup on the box.
        let step = |cup_on_box: bool| {
            let cup_box = touching_if(cup_on_box);
            maniac_scene(
                &schema,
                &[
                    ("hand", "Hand"),
                    ("cup", "Cup"),
                    ("box", "Box"),
                    ("ball", "Ball"),
                ],
                &[(1, 2, cup_box), (2, 3, "noconnection")],
            )
        };
        let (first, second) = (step(false), step(true));
        let window = concat_window(&[&first, &second], schema.temporal_relation);
        let kept = involved_objects(&window, &schema);
        // The ball never touches anything: gone from both steps with its edges; the box
        // touches the cup in step 1 only and stays in both.
        let names: Vec<(u32, &str)> = kept
            .objects
            .iter()
            .map(|o| (o.step, o.instance.as_str()))
            .collect();
        assert_eq!(
            names,
            vec![
                (0, "hand"),
                (0, "cup"),
                (0, "box"),
                (1, "hand"),
                (1, "cup"),
                (1, "box")
            ]
        );
        assert!(kept.validate(Some(&schema)).is_ok());
        assert_eq!(window.relations.len() - kept.relations.len(), 2 + 2 + 2);
        // Nothing involved (no hand, no contact): the window as it is.
        let mut idle = SceneGraph::new("d", 0);
        idle.objects.push(SceneObject::new("cup", class("Cup")));
        idle.objects.push(SceneObject::new("box", class("Box")));
        idle.add_symmetric_relation(0, 1, RelationSet::single(none));
        assert_eq!(involved_objects(&idle, &schema), idle);
    }

    #[test]
    fn only_objects_a_contact_chain_joins_to_the_hand_stay() {
        let schema = Schema::maniac().expect("schema");
        // The hand holds the cup, the cup stands on the box; the apple lies on the plate.
        let g = maniac_scene(
            &schema,
            &[
                ("hand", "Hand"),
                ("cup", "Cup"),
                ("box", "Box"),
                ("apple", "Apple"),
                ("plate", "Plate"),
            ],
            &[(0, 1, "touching"), (1, 2, "touching"), (3, 4, "touching")],
        );
        let kept = hand_connected_objects(&g, &schema);
        let names: Vec<&str> = kept.objects.iter().map(|o| o.instance.as_str()).collect();
        assert_eq!(names, ["hand", "cup", "box"]);
        assert_eq!(
            kept.relations.len(),
            4,
            "hand-cup and cup-box, both directions"
        );
        // The apple-plate contact keeps both under the any-contact rule.
        assert_eq!(involved_objects(&g, &schema).objects.len(), 5);
        // No hand: nothing to join to, the window as it is.
        let mut no_hand = g.clone();
        no_hand.objects[0] = SceneObject::new("hand", schema.class_id("Cup").expect("class"));
        assert_eq!(hand_connected_objects(&no_hand, &schema), no_hand);
    }

    /// [`previous_relation_columns`] with its look-ups in hash maps filled in node and
    /// relation order (a later entry replaces an earlier one with the same key).
    fn previous_relation_columns_by_maps(
        graph: &SceneGraph,
        temporal: RelationId,
        num_relations: usize,
    ) -> Vec<f32> {
        use std::collections::HashMap;
        let node_at: HashMap<(&str, u32), usize> = graph
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| ((o.instance.as_str(), o.step), i))
            .collect();
        let relation_of: HashMap<(usize, usize), RelationSet> = graph
            .relations
            .iter()
            .filter(|r| r.types.iter().any(|t| t != temporal))
            .map(|r| ((r.source, r.target), r.types))
            .collect();
        let instance = |node: usize| graph.objects[node].instance.as_str();
        previous_relation_columns_from(graph, temporal, num_relations, |source, target, step| {
            let a = node_at.get(&(instance(source), step))?;
            let b = node_at.get(&(instance(target), step))?;
            relation_of.get(&(*a, *b)).copied()
        })
    }

    #[test]
    fn previous_relation_tables_agree_with_maps_on_awkward_graphs() {
        // Repeated (instance, step) nodes, repeated pairs, gaps in the steps, step values far
        // apart, temporal edges: a small linear congruential generator draws them.
        let schema = Schema::maniac().expect("schema");
        let temporal = schema.temporal_relation;
        let num_relations = schema.relations.len();
        let mut state = 12345u64;
        let mut draw = |below: u64| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) % below
        };
        let step_values = [0u32, 1, 2, 1, 2, 3, 5, 1_000_000];
        let (mut found_earlier, mut found_absent) = (0, 0);
        for case in 0..300 {
            let mut g = SceneGraph::new("random", case);
            let nodes = 1 + draw(14) as usize;
            for _ in 0..nodes {
                let mut o =
                    SceneObject::new(format!("obj_{}", draw(3)), draw(12) as crate::ClassId);
                o.step = step_values[draw(step_values.len() as u64) as usize];
                g.objects.push(o);
            }
            for _ in 0..draw(80) {
                let (a, b) = (draw(nodes as u64) as usize, draw(nodes as u64) as usize);
                let mut types = RelationSet::single(draw(num_relations as u64) as RelationId);
                if draw(3) == 0 {
                    types = types.with(draw(num_relations as u64) as RelationId);
                }
                if draw(2) == 0 {
                    g.add_relation(a, b, types);
                } else {
                    // Unmerged: the same pair may come twice.
                    g.relations.push(crate::graph::Relation {
                        source: a,
                        target: b,
                        types,
                    });
                }
            }
            let columns = previous_relation_columns(&g, temporal, num_relations);
            assert_eq!(
                columns,
                previous_relation_columns_by_maps(&g, temporal, num_relations),
                "case {case}"
            );
            let width = num_relations + 1;
            found_earlier += columns
                .chunks(width)
                .filter(|row| row[..num_relations].contains(&1.0))
                .count();
            found_absent += columns
                .chunks(width)
                .filter(|row| row[num_relations] == 1.0)
                .count();
        }
        // Both outcomes were drawn often, not only the empty one.
        assert!(
            found_earlier > 100 && found_absent > 100,
            "{found_earlier} {found_absent}"
        );
    }

    #[test]
    fn previous_relations_mark_contacts_that_began() {
        use crate::window::concat_window;
        let schema = Schema::maniac().expect("schema");
        let touching = schema.relations.resolve("touching").expect("touching") as RelationId;
        let none = schema
            .relations
            .resolve("noconnection")
            .expect("noconnection") as RelationId;
        let temporal = schema.temporal_relation;
        let pair = |relation| {
            let mut g = SceneGraph::new("d", 0);
            g.objects.push(SceneObject::new("hand", 12));
            g.objects.push(SceneObject::new("cup", 11));
            g.add_symmetric_relation(0, 1, RelationSet::single(relation));
            g
        };
        let (apart, together) = (pair(none), pair(touching));
        let mut alone = SceneGraph::new("d", 0);
        alone.objects.push(SceneObject::new("cup", 11));
        let window = concat_window(&[&alone, &apart, &together], temporal);
        let t = collate(&[(&window, None)], &schema);
        let wide = with_previous_relations(&t, &[&window], temporal);
        assert_eq!(wide.edge_features, 3 + 4);
        let r = usize::from;
        for e in 0..wide.num_edges {
            let row = &wide.edge_attr[e * 7..(e + 1) * 7];
            assert_eq!(
                &row[..3],
                &t.edge_attr[e * 3..(e + 1) * 3],
                "original columns kept"
            );
            let (s, d) = (t.sources()[e] as usize, t.targets()[e] as usize);
            let previous = &row[3..];
            if row[r(temporal)] == 1.0 {
                assert_eq!(previous, &[0.0; 4], "temporal edge {s}->{d}");
            } else if window.objects[s].step == 1 {
                assert_eq!(
                    previous,
                    &[0.0, 0.0, 0.0, 1.0],
                    "the hand was absent at step 0"
                );
            } else {
                let mut expected = [0.0; 4];
                expected[r(none)] = 1.0;
                assert_eq!(previous, &expected, "apart before touching");
            }
        }
        // Step 0 has nothing earlier in the window.
        let single = collate(&[(&together, None)], &schema);
        let wide_single = with_previous_relations(&single, &[&together], temporal);
        assert!(
            wide_single
                .edge_attr
                .chunks(7)
                .all(|row| row[3..] == [0.0; 4])
        );
    }

    #[test]
    fn collate_offsets_node_indices_and_fills_batch() {
        let schema = Schema::maniac().expect("schema");
        let mut g = SceneGraph::new("d", 0);
        g.objects.push(SceneObject::new("1", 12));
        g.objects.push(SceneObject::new("2", 5));
        g.add_symmetric_relation(0, 1, RelationSet::single(2));
        let t = collate(&[(&g, Some(1)), (&g, None)], &schema);
        assert_eq!(t.batch, vec![0, 0, 1, 1]);
        assert_eq!(t.sources(), &[0, 1, 2, 3]);
        assert_eq!(t.targets(), &[1, 0, 3, 2]);
        assert_eq!(t.y, vec![1, -1]);
        assert_eq!(t.edge_attr.len(), 4 * 3);
    }

    #[test]
    fn lifetime_flags_mark_instances_entering_and_leaving_inside_the_window() {
        let schema = Schema::bimacs().expect("schema");
        let mut g = SceneGraph::new("t", 10);
        g.frames = vec![10, 11, 12];
        let node = |instance: &str, step: u32| SceneObject {
            step,
            ..SceneObject::new(instance, 0)
        };
        // "kept" in every step; "covered" only in step 0; "uncovered" from step 1 on;
        // "blink" only in step 1.
        g.objects = vec![
            node("kept", 0),
            node("covered", 0),
            node("kept", 1),
            node("uncovered", 1),
            node("blink", 1),
            node("kept", 2),
            node("uncovered", 2),
        ];
        let flags = lifetime_flags(&g);
        assert_eq!(
            flags,
            vec![
                [false, false],
                [false, true],
                [false, false],
                [true, false],
                [true, true],
                [false, false],
                [false, false],
            ]
        );
        let t = featurize(&g, None, &schema);
        assert_eq!(t.lifetime.len(), 2 * t.num_nodes);
        assert_eq!(&t.lifetime[6..10], &[1.0, 0.0, 1.0, 1.0]);
        // A single graph has no step before or after.
        let single = SceneGraph {
            frames: vec![3],
            objects: vec![node("kept", 0)],
            ..SceneGraph::new("t", 3)
        };
        assert_eq!(lifetime_flags(&single), vec![[false, false]]);
    }

    #[test]
    fn seen_for_is_one_hot_in_seven_buckets_with_unknown_and_start_in_the_last() {
        let schema = Schema::maniac().expect("schema");
        let mut g = SceneGraph::new("t", 0);
        let since_start = Some(SEEN_SINCE_START);
        for seen_for in [
            Some(0),
            Some(3),
            Some(4),
            Some(7),
            Some(8),
            since_start,
            None,
        ] {
            g.objects.push(SceneObject {
                seen_for,
                ..SceneObject::new("o", 0)
            });
        }
        let t = featurize(&g, None, &schema);
        assert_eq!(t.seen_for.len(), SEEN_FOR_BUCKETS * 7);
        let hot: Vec<usize> = t
            .seen_for
            .chunks(SEEN_FOR_BUCKETS)
            .map(|row| {
                assert_eq!(row.iter().sum::<f32>(), 1.0);
                row.iter().position(|&v| v == 1.0).unwrap_or(usize::MAX)
            })
            .collect();
        assert_eq!(hot, vec![0, 3, 4, 4, 5, 6, 6]);
    }
}

/// The distinct edge-feature vectors of a batch and, per edge, which one it has. With
/// one-hot (or few multi-hot) edge features the edge network only needs evaluating once per
/// distinct vector instead of once per edge.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EdgeTypes {
    /// `[num_types, edge_features]`, in order of first appearance.
    pub unique_attr: Vec<f32>,
    pub num_types: usize,
    /// `[num_edges]`: row of `unique_attr` for each edge.
    pub edge_type: Vec<i64>,
}

/// Groups the rows of `edge_attr` into distinct vectors (exact comparison of the bits).
pub fn edge_types(t: &GraphTensors) -> EdgeTypes {
    let r = t.edge_features;
    let mut index: std::collections::HashMap<Vec<u32>, i64> = std::collections::HashMap::new();
    let mut out = EdgeTypes {
        edge_type: Vec::with_capacity(t.num_edges),
        ..Default::default()
    };
    for e in 0..t.num_edges {
        let row = &t.edge_attr[e * r..(e + 1) * r];
        let key: Vec<u32> = row.iter().map(|v| v.to_bits()).collect();
        let next = index.len() as i64;
        let id = *index.entry(key).or_insert_with(|| {
            out.unique_attr.extend_from_slice(row);
            next
        });
        out.edge_type.push(id);
    }
    out.num_types = index.len();
    out
}

#[cfg(test)]
mod edge_type_tests {
    use super::*;

    #[test]
    fn groups_identical_rows_in_first_appearance_order() {
        let t = GraphTensors {
            num_edges: 4,
            edge_features: 2,
            edge_attr: vec![0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0],
            ..Default::default()
        };
        let types = edge_types(&t);
        assert_eq!(types.num_types, 3);
        assert_eq!(types.edge_type, vec![0, 1, 0, 2]);
        assert_eq!(types.unique_attr, vec![0.0, 1.0, 1.0, 0.0, 1.0, 1.0]);
    }
}
